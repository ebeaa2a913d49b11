"""Issue 10 item 8, the readers: a malformed field refuses its record in one line
(file and field named), never a traceback, and an ingest goes on with the other records.

The faults are injected into the variables of good records (version 1 and version 2
MAT-files, the text export); each case failed with a raw numpy/Python exception before
the readers checked the field.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.errors import FdlabInputError
from fdlab.io import read_record
from fdlab.io.siglab_write import save_mat, txt_text, vos2_variables, vos_variables


def _refused(path, *words) -> str:
    with pytest.raises(FdlabInputError) as info:
        read_record(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, msg
    return msg


def _v1(tmp_path, rawdata, change, level=5):
    d = vos_variables(rawdata.channels(), rawdata.fs, rawdata.trig)
    change(d)
    return save_mat(tmp_path / "bad.vos", d, level)


def _v2(tmp_path, rawdata, change):
    d = vos2_variables(rawdata.channels(), rawdata.fs, rawdata.trig)
    change(d)
    return save_mat(tmp_path / "bad.vos", d, 5)


def _sc(d, n):
    return d["SLm"]["scmeas"][0, n - 1]


# ---- version 1 and the flat variables of version 2 --------------------------------------

@pytest.mark.parametrize("layout", [_v1, _v2])
@pytest.mark.parametrize("name, value, words", [
    ("vi_timestamp", np.array(["14-Mar-2007 15:41"]), ["vi_timestamp", "text"]),
    ("vi_timestamp", np.array([[2007.0, 13, 14, 15, 41, 7]]), ["vi_timestamp", "date"]),
    ("vi_timestamp", np.array([[2007.0, 3, 14, 15, 41, np.nan]]), ["vi_timestamp", "nan"]),
    ("ChanStat", np.array(["1 1 10 0 1"]), ["ChanStat", "text"]),
    ("ChanStat", np.array([[1.0, "on"]], dtype=object), ["ChanStat", "cell"]),
    ("ChanStat", scipy.sparse.csc_matrix(np.eye(4, 6)), ["ChanStat", "sparse"]),
    ("SampleRate", np.array([[np.nan]]), ["SampleRate", "nan"]),
    ("SampleRate", np.array(["fast"]), ["SampleRate", "text"]),
])
def test_malformed_flat_variable(tmp_path, rawdata, layout, name, value, words):
    _refused(layout(tmp_path, rawdata, lambda d: d.update({name: value})), *words)


def test_sparse_timemap(tmp_path, rawdata):
    _refused(_v1(tmp_path, rawdata, lambda d: d.update(TimeMap=scipy.sparse.csc_matrix(
        d["TimeMap"]))), "TimeMap", "sparse")


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_trigdelay_not_finite(tmp_path, rawdata, value):
    _refused(_v1(tmp_path, rawdata, lambda d: d.update(TrigDelay=np.array([[value]]))),
             "TrigDelay", "finite")


@pytest.mark.parametrize("level", [5, 4])
def test_infinite_channel_number(tmp_path, rawdata, level):
    _refused(_v1(tmp_path, rawdata, lambda d: d["TimeMap"].__setitem__((2, 0), np.inf), level),
             "TimeMap entry 3", "whole number")
    _refused(_v1(tmp_path, rawdata, lambda d: d["ChanStat"].__setitem__((2, 0), -np.inf), level),
             "ChanStat", "NaN or Inf")


@pytest.mark.parametrize("layout", [_v1, _v2])
@pytest.mark.parametrize("col, value, words", [
    (1, 2.5, ["EU on (column 2)", "whole number"]), (1, 3.0, ["EU on (column 2)", "[0, 1]"]),
    (3, -1.0, ["overload (column 4)", "[0, 1]"])])
def test_chanstat_flags_not_zero_or_one(tmp_path, rawdata, layout, col, value, words):
    _refused(layout(tmp_path, rawdata, lambda d: d["ChanStat"].__setitem__((0, col), value)),
             "ChanStat row 1", *words)


def test_empty_label(tmp_path, rawdata):
    def blank(d):
        d["ChanLabel"][0] = "~".ljust(20, "~")
    _refused(_v1(tmp_path, rawdata, blank), "ChanLabel", "row 1", "no label")
    # version 2: the struct's label and ChanLabel must agree, an empty one included
    _refused(_v2(tmp_path, rawdata, blank), "channel 1", "'Force'", "ChanLabel ''")
    _refused(_v2(tmp_path, rawdata, lambda d: _sc(d, 1).__setitem__("label", "")),
             "channel 1", "label ''", "ChanLabel 'Force'")


def test_channel_number_out_of_range(tmp_path, rawdata):
    _refused(_v1(tmp_path, rawdata, lambda d: d["ChanStat"].__setitem__((1, 0), 1e300)),
             "ChanStat row 2 channel number", "[1, 16]")


# ---- version 2: the SLm struct -----------------------------------------------------------

@pytest.mark.parametrize("value", [np.array([[3.0]]), np.array(["SLm"]),
                                   np.array([[1.0, 2.0]], dtype=object)])
def test_slm_not_a_struct(tmp_path, rawdata, value):
    _refused(_v2(tmp_path, rawdata, lambda d: d.update(SLm=value)), "SLm", "struct")


@pytest.mark.parametrize("value", [np.ones((1, 4)), np.array(["scmeas"]),
                                   scipy.sparse.csc_matrix(np.ones((1, 4))),
                                   np.array([[1.0, "x"]], dtype=object)])
def test_scmeas_wrong_type(tmp_path, rawdata, value):
    _refused(_v2(tmp_path, rawdata, lambda d: d["SLm"].update(scmeas=value)),
             "SLm.scmeas", "struct")


@pytest.mark.parametrize("value, words", [
    (np.array([[1.0, np.nan, 3, 4]]), ["SLm.clist", "whole number"]),
    (np.array([[1.0, 2, 3, np.inf]]), ["SLm.clist", "whole number"]),
    (np.array([[1.0, 2, 2, 4]]), ["SLm.clist", "once"]),
    (np.array([[1.5, 2, 3, 4]]), ["SLm.clist", "whole number"]),
    (np.array(["1 2 3 4"]), ["SLm.clist", "text"]),
    (np.zeros((0, 0)), ["SLm.clist", "once"]),
])
def test_clist_malformed(tmp_path, rawdata, value, words):
    _refused(_v2(tmp_path, rawdata, lambda d: d["SLm"].update(clist=value)), *words)


@pytest.mark.parametrize("n", [100, 8193])
def test_tdmeas_wrong_length(tmp_path, rawdata, n):
    _refused(_v2(tmp_path, rawdata, lambda d: _sc(d, 3).__setitem__("tdmeas", np.zeros((1, n)))),
             "SLm.scmeas(3).tdmeas", f"{n} samples", "8192")


@pytest.mark.parametrize("field, value, words", [
    ("tdmeas", np.array(["volts"]), ["SLm.scmeas(2).tdmeas", "text"]),
    ("tdmeas", np.ones((2, 8192)), ["SLm.scmeas(2).tdmeas", "row or column"]),
    ("eu_on_off", np.array(["on"]), ["SLm.scmeas(2).eu_on_off", "text"]),
    ("eu_on_off", 2.0, ["SLm.scmeas(2).eu_on_off", "[0, 1]"]),
    ("eu_val", np.nan, ["SLm.scmeas(2).eu_val", "finite"]),
    ("fs_val", np.array([[1.0, 2.0]]), ["SLm.scmeas(2).fs_val", "one number"]),
    ("label", np.array([[1.0]]), ["SLm.scmeas(2).label", "text"]),
])
def test_scmeas_field_malformed(tmp_path, rawdata, field, value, words):
    _refused(_v2(tmp_path, rawdata, lambda d: _sc(d, 2).__setitem__(field, value)), *words)


@pytest.mark.parametrize("value, words", [
    (np.array([[np.nan]]), ["SLm.ovld", "whole number"]), (np.array(["2"]), ["SLm.ovld", "text"]),
    (np.array([[99.0]]), ["SLm.ovld", "[1, 16]"])])
def test_ovld_malformed(tmp_path, rawdata, value, words):
    _refused(_v2(tmp_path, rawdata, lambda d: d["SLm"].update(ovld=value)), *words)


@pytest.mark.parametrize("value", [np.array([[np.nan]]), np.zeros((1, 0))])
def test_tdxvec_malformed(tmp_path, rawdata, value):
    _refused(_v2(tmp_path, rawdata, lambda d: d["SLm"].update(tdxvec=value)), "SLm.tdxvec")


# ---- the text export -----------------------------------------------------------------------

def _txt(tmp_path, rawdata, line: int, text: str):
    lines = txt_text(rawdata.channels(), rawdata.fs, rawdata.trig).split("\n")
    lines[line - 1] = text
    path = tmp_path / "bad.txt"
    path.write_text("\n".join(lines))
    return path


@pytest.mark.parametrize("line, text, words", [
    (6, "Sampled at 1.2.3 Hz", ["line 6", "sample rate"]),
    (6, "Sampled at 1e999 Hz", ["line 6", "sample rate"]),
    (6, "Sampled at nan Hz", ["line 6", "sample rate"]),
    (5, "Acquired 0 points per channel", ["line 5", "n_samples"]),
    (5, "Acquired 99999999999999999999 points per channel", ["line 5", "n_samples"]),
    (4, "Acquired data on 4 channels ( 1,2,3,99 )", ["line 4", "channel number"]),
    (4, "Acquired data on 4 channels ( 1,2,3,3 )", ["line 4", "distinct"]),
    (8, "Had Overloads on \x02 channels: (2 x)", ["line 8", "overload"]),
    (8, "Had Overloads on \x01 channels: (99)", ["line 8", "overloaded channel number"]),
    (10, "Zoom Center Frequency = 1.2.3 Hz", ["line 10", "zoom"]),
])
def test_malformed_text_header(tmp_path, rawdata, line, text, words):
    _refused(_txt(tmp_path, rawdata, line, text), *words)


# ---- the rule: any parsing error of a reader is a refusal naming the file ----------------

def _broken_reader(tmp_path, rawdata, monkeypatch, exc):
    """A good text record whose parser raises ``exc`` (a reader bug or a missed case)."""
    path = tmp_path / "r.txt"
    path.write_text(txt_text(rawdata.channels(), rawdata.fs, rawdata.trig))

    def broken(*args):
        raise exc
    monkeypatch.setattr("fdlab.io.siglab_txt._read", broken)
    return path


@pytest.mark.parametrize("exc", [IndexError("index 3 is out of bounds"), KeyError("x"),
                                 TypeError("bad operand"), AttributeError("no attribute"),
                                 ValueError("could not broadcast")])
def test_parse_errors_become_one_line_refusals(tmp_path, rawdata, monkeypatch, exc):
    _refused(_broken_reader(tmp_path, rawdata, monkeypatch, exc), "malformed",
             type(exc).__name__)


@pytest.mark.parametrize("exc", [MemoryError(), RuntimeError("a bug"), NameError("typo")])
def test_other_errors_are_not_masked_as_user_errors(tmp_path, rawdata, monkeypatch, exc):
    with pytest.raises(type(exc)):
        read_record(_broken_reader(tmp_path, rawdata, monkeypatch, exc))


def test_one_malformed_record_does_not_stop_the_ingest(tmp_path, rawdata):
    camp = rawdata.make_campaign(tmp_path / "c")
    d = vos2_variables(rawdata.channels(rawdata.volts(14.0)), rawdata.fs, rawdata.trig)
    d["vi_timestamp"] = np.array(["yesterday"])
    save_mat(camp / "B14_002.vos", d)
    out = tmp_path / "run.h5"
    r = CliRunner().invoke(main, ["ingest", str(camp), "-o", str(out), "--no-progress"])
    assert r.exit_code == 1 and "Traceback" not in r.output, r.output
    assert "B14_002.vos: vi_timestamp" in r.output
    import h5py

    with h5py.File(out) as f:
        assert sorted(f["records"]) == ["B13_001.vos", "B13_003.txt"]


# ---- issue 15: CSV/TSV and TDMS records -----------------------------------------------------

CSV_GOOD = "Time (s),Force (N),Disp (mm)\n" + "".join(
    f"{k / 1000:.3f},{np.sin(k / 10):.6f},{np.cos(k / 10):.6f}\n" for k in range(50))


def _csv(tmp_path, text: str, name: str = "bad.csv"):
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return path


def _csv_row(line: int, value: str) -> str:
    rows = CSV_GOOD.split("\n")
    rows[line - 1] = value
    return "\n".join(rows)


@pytest.mark.parametrize("text, words", [
    (_csv_row(5, "0.003,abc,0.1"), ["line 5, column 2", "'abc' is not a number"]),
    (_csv_row(5, "0.003,1.0"), ["line 5", "column 'Disp'", "empty"]),
    (_csv_row(5, "0.003,1.0,2.0,3.0"), ["line 5", "4 values", "3 columns"]),
    (_csv_row(5, "0.003,nan,0.1"), ["line 5", "column 'Force'", "NaN"]),
    (_csv_row(5, "0.003,inf,0.1"), ["line 5", "column 'Force'", "infinite"]),
    (_csv_row(5, "0.0031,1.0,0.1"), ["line 5", "not evenly sampled"]),
    (_csv_row(5, "0.002,1.0,0.1"), ["line 5", "does not increase"]),
    (_csv_row(1, "Time (s),Force (N),Force (mm)"), ["line 1", "'Force'", "own label"]),
    (_csv_row(1, "Time (s),t (ms),Force (N)"), ["line 1", "2 time columns"]),
    ("Time (s),Force (N)\n0,1\n", ["1 data row", "at least 2"]),
    ("Time (s),Force (N)\n", ["0 data row"]),
    (b"Time (s),Force (\xb5m\xff)\n0,1\n", ["line 1", "not UTF-8"]),
])
def test_malformed_csv(tmp_path, text, words):
    _refused(_csv(tmp_path, text), *words)


@pytest.mark.parametrize("header, words", [
    ("Time (s),Force (furlong),Disp (mm)", ["column 'Force'", "unknown unit 'furlong'"]),
    ("Time (s),Force,Disp (mm)", ["line 1", "'<label> (<unit>)'", "'Time (s),Force,"]),
])
def test_csv_header_faults(tmp_path, header, words):
    # a .csv goes to the CSV reader, which names the column; with another extension the
    # content is no format fdlab knows: the file is named with the formats that exist
    _refused(_csv(tmp_path, _csv_row(1, header)), *words)
    _refused(_csv(tmp_path, _csv_row(1, header), "bad.dat"),
             "not a record of any supported format", "csv (.csv, .tsv)")


def _tdms_good(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "good.tdms"
    props = {"wf_increment": 1e-3, "wf_start_offset": 0.0, "unit_string": "N"}
    with TdmsWriter(str(path)) as w:
        w.write_segment([ChannelObject("g", "Force", np.sin(np.arange(200) / 7.0), props)])
    return path.read_bytes()


@pytest.mark.parametrize("cut", [8, 28, 60, 120, -100, -1])
def test_truncated_tdms(tmp_path, cut):
    raw = _tdms_good(tmp_path)
    path = tmp_path / "bad.tdms"
    path.write_bytes(raw[:cut])
    _refused(path)


@pytest.mark.parametrize("content", [b"", b"TDSm", b"TDSm" + bytes(range(256)) * 4,
                                     b"garbage that is no TDMS"])
def test_damaged_tdms(tmp_path, content):
    path = tmp_path / "bad.tdms"
    path.write_bytes(content)
    _refused(path)


def _uff_good(tmp_path) -> bytes:
    import pyuff

    path = tmp_path / "good.uff"
    t = np.arange(64) / 1000.0
    sets = [pyuff.prepare_58(
        func_type=1, rsp_node=n, rsp_dir=3, ref_node=0, ref_dir=0, id1=label, data=np.sin(t * n),
        x=t, abscissa_spacing=1, abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
        ordinate_spec_data_type=spec, ordinate_axis_units_lab=unit, orddenom_spec_data_type=0,
        orddenom_axis_units_lab="", z_axis_spec_data_type=0, z_axis_axis_units_lab="",
        num_pts=64, load_case_id=1, binary=0)
        for n, label, unit, spec in ((1, "Force", "N", 13), (2, "Disp", "mm", 8))]
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path.read_bytes()


@pytest.mark.parametrize("frac", [0.02, 0.1, 0.3, 0.45, 0.6, 0.75, 0.99])
def test_truncated_uff(tmp_path, frac):
    # (a cut at exactly 1/2 leaves the first dataset whole: a valid one-channel file,
    # refused by ingest only if a role is mapped to the lost channel)
    raw = _uff_good(tmp_path)
    path = tmp_path / "bad.uff"
    path.write_bytes(raw[:int(len(raw) * frac)])
    _refused(path)


@pytest.mark.parametrize("old, new", [
    (b"         1       NONE", b"         x       NONE"),  # function type not a number
    (b"  1.00000e-03", b"  abcdefghijk"),         # abscissa increment not a number
    (b"\n    -1\n", b"\n"),                       # the first dataset's end marker gone
])
def test_damaged_uff(tmp_path, old, new):
    raw = _uff_good(tmp_path)
    assert old in raw
    path = tmp_path / "bad.uff"
    path.write_bytes(raw.replace(old, new, 1))
    _refused(path)
