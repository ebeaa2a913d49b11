"""Issue 15 section 1: the reader registry (built-in table + ``fdlab.readers`` entry
points), formats sniffed from content, ``--format`` from the registry, unknown formats
refused naming the file and the formats supported."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.errors import FdlabInputError
from fdlab.io import detect, formats, names, read_record, resolve
from fdlab.io.siglab_write import txt_text, write_vos

PLUGIN = '''
"""A lab's own format: 'LABDAT' then one float per line, force in N at 1 kHz."""
import numpy as np
from fdlab.record import Channel, Record
from fdlab.io.source import read_source

FORMAT = "lab-dat"
EXTENSIONS = (".dat",)
OPTIONS = ("sample_rate",)


def is_lab_dat(path):
    try:
        with open(path, "rb") as fh:
            return fh.read(6) == b"LABDAT"
    except Exception:
        return False


def read_lab_dat(path, sample_rate=1000.0):
    raw, sha = read_source(path)
    x = np.array([float(v) for v in raw.split()[1:]])
    ch = Channel("Force", 1, x, "force", "N", True, float("nan"), 1.0, float("nan"), False)
    return Record(path, FORMAT, sample_rate, 0, (ch,), sha)
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A reader package installed for this test only: its module and a ``.dist-info``
    declaring it in the ``fdlab.readers`` group, on ``sys.path``."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "labdat_reader.py").write_text(PLUGIN)
    info = site / "labdat_reader-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: labdat-reader\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent("""\
        [fdlab.readers]
        lab-dat = labdat_reader
        broken = labdat_reader_missing
        vos = labdat_reader
        """))
    monkeypatch.syspath_prepend(str(site))
    formats.cache_clear()
    yield site
    formats.cache_clear()
    sys.modules.pop("labdat_reader", None)


def test_builtin_table_holds_the_siglab_readers_and_the_new_formats():
    f = formats()
    assert list(f)[:2] == ["vos", "siglab-txt"]
    assert list(f)[2:5] == ["uff58", "tdms", "csv"]
    assert f["vos"].extensions == (".vos", ".vna", ".vsa", ".mat")
    assert all(fmt.origin == "fdlab" for fmt in f.values())


def test_entry_point_adds_a_format_and_bad_ones_are_left_out_with_a_note(plugin, tmp_path,
                                                                         caplog):
    f = formats()
    assert "lab-dat" in f and f["lab-dat"].origin.startswith("entry point lab-dat")
    # a plugin that cannot be imported, and one that takes a built-in name, are named
    assert "broken" not in f and f["vos"].origin == "fdlab"
    notes = " ".join(r.getMessage() for r in caplog.records)
    assert "labdat_reader_missing" in notes and "registered already" in notes
    p = tmp_path / "x.bin"  # sniffed from the content: the extension is no format's
    p.write_bytes(b"LABDAT\n1.5\n-2.0\n0.25\n")
    assert detect(p).name == "lab-dat"
    rec = read_record(p, sample_rate=250.0)  # a rig.toml option reaches the reader
    np.testing.assert_array_equal(rec.channels[0].data, [1.5, -2.0, 0.25])
    assert rec.sample_rate == 250.0 and "lab-dat" in names()


def test_format_choices_of_ingest_come_from_the_registry(plugin, tmp_path):
    r = CliRunner().invoke(main, ["ingest", "--help"])
    assert "lab-dat" in r.output and "csv" in r.output
    r = CliRunner().invoke(main, ["ingest", str(tmp_path), "-o", str(tmp_path / "r.h5"),
                                  "--format", "nope"])
    assert r.exit_code == 2 and "'nope' is not one of" in r.output and "lab-dat" in r.output


def test_content_decides_over_the_extension(tmp_path, rawdata):
    """A SigLab text export saved as .csv and a MAT record saved as .txt are read as
    what they are."""
    txt = tmp_path / "export.csv"
    txt.write_text(txt_text(rawdata.channels(), rawdata.fs, rawdata.trig))
    mat = write_vos(tmp_path / "rec.txt", rawdata.channels(), rawdata.fs, rawdata.trig)
    assert resolve(txt).name == "siglab-txt" and resolve(mat).name == "vos"
    assert read_record(txt).n_samples == read_record(mat).n_samples == rawdata.n


def test_damaged_file_goes_to_the_reader_its_extension_names(tmp_path):
    p = tmp_path / "r.vos"
    p.write_bytes(b"not a MAT-file at all")
    with pytest.raises(FdlabInputError) as info:
        read_record(p)
    assert str(info.value).startswith(f"{p}: ") and "\n" not in str(info.value)
    assert resolve(p).name == "vos"


def test_unknown_format_names_the_file_and_the_formats(tmp_path):
    p = tmp_path / "r.xyz"
    p.write_bytes(b"\x00garbage\n")
    with pytest.raises(FdlabInputError) as info:
        read_record(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: not a record of any supported format") and "\n" not in msg
    for name in ("vos (.vos", "siglab-txt (.txt)", "uff58 (.uff, .unv, .uf)", "tdms (.tdms)",
                 "csv (.csv, .tsv)", "fdlab.readers"):
        assert name in msg
    with pytest.raises(FdlabInputError, match=r"r\.xyz: unknown format 'uff'; allowed values"):
        read_record(p, format="uff")


def test_is_functions_never_raise(tmp_path):
    bad = [tmp_path / "missing", tmp_path, tmp_path / "empty"]
    (tmp_path / "empty").write_bytes(b"")
    for fmt in formats().values():
        for p in bad:
            assert fmt.is_format(p) is False, (fmt.name, p)
