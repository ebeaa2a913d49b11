"""Issue 10 item 8, the campaign's share: faults in manifest.csv and rig.toml.

Each fault is tried through ``fdlab ingest`` (click's CliRunner, in-process) on the
good three-record campaign of ``conftest.rawdata_make_campaign`` (B13_001.vos MAT 5,
B14_002.vos MAT 4, B13_003.txt). The contract for every case: exit status 1, no
traceback, and one line naming the file and the field. A fault in one manifest row
refuses that record only: the other two are still stored in the run file. A fault in
rig.toml concerns every record: it is refused before any record is read, and no run
file is written.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
from click.testing import CliRunner

from fdlab.cli import main


def _ingest(camp: Path, out: Path):
    r = CliRunner().invoke(main, ["ingest", str(camp), "-o", str(out), "--no-progress"])
    # CliRunner keeps an uncaught exception in r.exception: only exits are allowed
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert "Traceback" not in r.output
    return r


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, (old, text)
    path.write_text(text.replace(old, new, 1))


def _stored(out: Path) -> list[str]:
    with h5py.File(out) as f:
        return list(f["records"])


def _refused_line(camp: Path, out: Path, old: str, new: str) -> str:
    """Edit manifest.csv, ingest: exit 1 and exactly one refusal, returned."""
    _edit(camp / "manifest.csv", old, new)
    r = _ingest(camp, out)
    assert r.exit_code == 1, r.output
    (line,) = [s for s in r.output.splitlines() if s.startswith("refused:")]
    return line


# ---- manifest.csv: a fault in one row refuses that record, the rest goes on -------------

#: the first data row of the fixture's manifest is "B13_001.vos,B,13,0.060,up,1"
ROW = "B13_001.vos,B,13,0.060,up,1"


@pytest.mark.parametrize("row, words", [
    # before: OverflowError from np.int64 in the run-file writer (traceback)
    ("B13_001.vos,B,13,0.060,up,99999999999999999999", ["sequence", "must lie in"]),
    ("B13_001.vos,B,13,0.060,up,1e30", ["sequence", "must lie in", "1000000000"]),
    ("B13_001.vos,B,13,0.060,up,-3", ["sequence", "must lie in"]),
    # before: NaN and inf gave a campaign-wide abort, 1e300 V was stored as a drive level
    ("B13_001.vos,B,nan,0.060,up,1", ["excitation_hz", "finite"]),
    ("B13_001.vos,B,inf,0.060,up,1", ["excitation_hz", "finite"]),
    ("B13_001.vos,B,13,nan,up,1", ["drive_v", "finite"]),
    ("B13_001.vos,B,13,-inf,up,1", ["drive_v", "finite"]),
    ("B13_001.vos,B,13,1e300,up,1", ["drive_v", "must lie in [0, 10000] V"]),
])
def test_bad_manifest_value_refuses_its_record_only(tmp_path, rawdata_campaign, row, words):
    manifest = rawdata_campaign / "manifest.csv"
    _edit(manifest, ROW, row)
    out = tmp_path / "run.h5"
    r = _ingest(rawdata_campaign, out)
    assert r.exit_code == 1, r.output
    (line,) = [s for s in r.output.splitlines() if s.startswith("refused:")]
    for w in [str(manifest), "line 2", "B13_001.vos", *words]:
        assert w in line, line
    assert "not listed" not in r.output  # the refused row's file is not reported twice
    assert _stored(out) == ["B14_002.vos", "B13_003.txt"]


def test_absurd_excitation_on_a_record_without_outf1(tmp_path, rawdata_campaign):
    # the .txt record carries no OutF1 to disagree with: before, 1e20 Hz passed ingest
    # (0.0 samples per period) and made `process` loop forever (issue 10 item 9)
    out = tmp_path / "run.h5"
    line = _refused_line(rawdata_campaign, out, "B13_003.txt,B,13,", "B13_003.txt,B,1e20,")
    assert "line 4 (B13_003.txt)" in line and "excitation_hz" in line and "1e+20" in line
    assert _stored(out) == ["B13_001.vos", "B14_002.vos"]


@pytest.mark.parametrize("where", ["B,13,0.060", "B13_001.vos", "up,1"])
def test_nul_byte_in_manifest(tmp_path, rawdata_campaign, where):
    # before: "ValueError: VLEN strings do not support embedded NULLs" from h5py when the
    # NUL was in the series (or a misleading direction error when it was after 'up')
    manifest = rawdata_campaign / "manifest.csv"
    data = manifest.read_bytes()
    i = data.index(where.encode()) + 1
    manifest.write_bytes(data[:i] + b"\x00" + data[i:])
    out = tmp_path / "run.h5"
    r = _ingest(rawdata_campaign, out)
    assert r.exit_code == 1
    (line,) = [s for s in r.output.splitlines() if s.startswith("Error:")]
    assert str(manifest) in line and "line 2" in line and "NUL byte" in line
    assert not out.exists()


# ---- rig.toml: wrong types and unknown keys, named -----------------------------------

RIG = "[rig]\nsledge_mass_kg = 1.32\n"
CHANNELS = ('[channels]\nforce = "Force"\nacceleration = "Accel"\nvelocity = "LDV vel"\n'
            'displacement = "LDV disp"\n')


@pytest.mark.parametrize("text, words", [
    # before: AttributeError: 'str' object has no attribute 'items' (traceback)
    ('sensitivity = "abc"\n' + RIG + CHANNELS, ["sensitivity must be a table", "'abc'"]),
    ('rig = 3\n' + CHANNELS, ["rig must be a table", "3"]),
    # before: "[channels] is missing" although it was there, as a string
    ('channels = "Force"\n' + RIG, ["channels must be a table", "'Force'"]),
    (RIG.replace("1.32", '"1.32"') + CHANNELS, ["sledge_mass_kg must be a number", "'1.32'"]),
    (RIG.replace("1.32", "[1.32]") + CHANNELS, ["sledge_mass_kg must be a number"]),
    (RIG + CHANNELS + '[sensitivity]\nforce = { value = "ten", unit = "N" }\n',
     ["[sensitivity] force.value", "must be a number", "'ten'"]),
    (RIG + CHANNELS + '[sensitivity]\nforce = { value = 1e300, unit = "N" }\n',
     ["[sensitivity] force.value", "must lie in"]),
    (RIG + CHANNELS + '[sensitivity]\nforce = { value = 10, unit = 3 }\n',
     ["[sensitivity] force", "unit 3"]),
    (RIG + CHANNELS + '[sensitivity]\nforce = 10\n',
     ["[sensitivity] force", "expected { value"]),
    ('channels = { force = 1, acceleration = "Accel", velocity = "LDV vel" }\n' + RIG,
     ["[channels] force", "expected a channel label"]),
    # before: unknown tables and keys were ignored in silence
    (RIG + CHANNELS + "[sensitivty]\nforce = { value = 1, unit = 'N' }\n",
     ["top level", "unknown key 'sensitivty'", "'sensitivity'"]),
    (RIG + "sledge_mas_kg = 1.3\n" + CHANNELS, ["[rig]", "unknown key 'sledge_mas_kg'"]),
    (RIG + CHANNELS + '[sensitivity]\nforce = { value = 1, unit = "N", offset = 2 }\n',
     ["[sensitivity] force", "unknown key 'offset'"]),
    (RIG + CHANNELS.replace("force", "forse"), ["[channels] forse", "unknown role"]),
])
def test_bad_rig_toml_is_named(tmp_path, rawdata_campaign, text, words):
    rig = rawdata_campaign / "rig.toml"
    rig.write_text(text)
    out = tmp_path / "run.h5"
    r = _ingest(rawdata_campaign, out)
    assert r.exit_code == 1
    (line,) = [s for s in r.output.splitlines() if s.startswith("Error:")]
    for w in [str(rig), *words]:
        assert w in line, line
    assert not out.exists()


def test_excitation_above_nyquist_refuses_its_record(tmp_path, rawdata_campaign):
    # the text record (2560 Hz, no OutF1): before, 1500 Hz was ingested, and process gave
    # e_d inf with status ok (issue 10 item 6); 1280 Hz is exactly the Nyquist frequency
    out = tmp_path / "run.h5"
    line = _refused_line(rawdata_campaign, out, "B13_003.txt,B,13,", "B13_003.txt,B,1280,")
    assert "B13_003.txt" in line and "excitation_hz 1280 Hz" in line and "line 4" in line
    assert "Nyquist frequency 1280 Hz" in line
    assert _stored(out) == ["B13_001.vos", "B14_002.vos"]


def test_row_with_more_values_than_the_header(tmp_path, rawdata_campaign):
    # before: the extra value was dropped in silence and the row ingested
    manifest = rawdata_campaign / "manifest.csv"
    out = tmp_path / "run.h5"
    line = _refused_line(rawdata_campaign, out, ROW, ROW + ",B13 repeat")
    assert "line 2 (B13_001.vos): 7 values but the header has 6 columns" in line
    assert _stored(out) == ["B14_002.vos", "B13_003.txt"]
    # an empty value after a trailing comma is harmless
    _edit(manifest, ROW + ",B13 repeat", ROW + ",")
    assert _ingest(rawdata_campaign, out).exit_code == 0
