"""The SigLab ASCII export reader against records written by the writer."""

from __future__ import annotations

import numpy as np
import pytest

from fdlab.errors import FdlabInputError
from fdlab.io.mat_vos import read_vos
from fdlab.io.siglab_txt import is_siglab_txt, read_siglab_txt
from fdlab.io.siglab_write import ChannelSpec, write_txt, write_vos


def test_txt_and_vos_read_back_to_the_same_si_samples(tmp_path, rawdata):
    volts = rawdata.volts()
    ch = rawdata.channels(volts)
    vos = read_vos(write_vos(tmp_path / "r.vos", ch, rawdata.fs, rawdata.trig))
    txt = read_siglab_txt(write_txt(tmp_path / "r.txt", ch, rawdata.fs, rawdata.trig))
    assert txt.sample_rate == vos.sample_rate and txt.trig_delay == vos.trig_delay
    assert [c.label for c in txt.channels] == [c.label for c in vos.channels]
    assert [c.source_unit for c in txt.channels] == ["N", "g", "mm/s", "um"]
    eu_per_volt = (10.0, 1.0, 100.0, 1000.0)
    for a, b, v, eu, k in zip(txt.channels, vos.channels, volts, eu_per_volt,
                              rawdata.si_per_volt, strict=True):
        # %6.8f rounds the engineering value to 5e-9; the SI value by 5e-9 x (SI per EU)
        tol = 5e-9 * (k / eu) * (1 + 1e-9)
        np.testing.assert_allclose(a.data, v * k, rtol=0, atol=tol)
        np.testing.assert_allclose(a.data, b.data, rtol=0, atol=tol)
        assert np.isnan(a.eu_value) and np.isnan(a.vrng) and a.clipping.method == "plateau"
    assert txt.acquired == "2007-03-14T15:41:07"


def test_overload_line_and_eu_off_column(tmp_path, rawdata):
    v = rawdata.volts()
    specs = rawdata.channels(v, Accel=ChannelSpec("Accel", "Volts", eu_on=False, overload=True,
                                                  volts=v[1]),
                             **{"LDV disp": ChannelSpec("LDV disp", "um", eu_value=1000.0,
                                                        overload=True, volts=v[3])})
    path = write_txt(tmp_path / "o.txt", specs, rawdata.fs)
    lines = path.read_bytes().decode("ascii").split("\r\n")
    # SigLab writes the count as a character code: chr(2) for two channels
    assert lines[7] == "Had Overloads on \x02 channels: (2 4)" and "Accel (Volts)" in lines[11]
    rec = read_siglab_txt(path)
    assert [c.overload for c in rec.channels] == [False, True, False, True]
    assert rec.channel("Accel").quantity == "voltage"


def test_plateau_clipping(tmp_path, rawdata):
    t = np.arange(rawdata.n) / rawdata.fs
    force = np.clip(1.3 * np.sin(2 * np.pi * 13 * t), -1.0, 1.0)  # flat tops at +-1 V
    v = rawdata.volts()
    rec = read_siglab_txt(write_txt(tmp_path / "c.txt", rawdata.channels([force, *v[1:]]),
                                    rawdata.fs))
    f = rec.channel("Force").clipping
    # independent count: samples of the unclipped sine at or beyond the rail
    expected = int(np.sum(np.abs(1.3 * np.sin(2 * np.pi * 13 * t)) >= 1.0))
    assert f.samples == expected and f.runs >= 2 * 41  # 41.6 periods, two flat tops each
    assert not any(c.clipping.clipped for c in rec.channels[1:])


def test_is_siglab_txt_never_raises(tmp_path, rawdata):
    good = write_txt(tmp_path / "g.txt", rawdata.channels(), rawdata.fs)
    vos = write_vos(tmp_path / "g.vos", rawdata.channels(), rawdata.fs)
    other = tmp_path / "notes.txt"
    other.write_text("hello\n")
    assert is_siglab_txt(good)
    for p in (vos, other, tmp_path / "missing.txt", tmp_path):
        assert is_siglab_txt(p) is False


# ---- bad input ----------------------------------------------------------------------------

@pytest.fixture(params=["\r\n", "\n"], ids=["CRLF", "LF"])
def eol(request):
    """The bad-input catalogue holds for SigLab's CRLF files and for LF copies."""
    return request.param


def _edit(tmp_path, rawdata, fn, eol="\n"):
    good = write_txt(tmp_path / "g.txt", rawdata.channels(), rawdata.fs, rawdata.trig)
    lines = good.read_bytes().decode("cp1252").split("\r\n")[:-1]
    fn(lines)
    bad = tmp_path / "bad.txt"
    bad.write_bytes((eol.join(lines) + eol).encode("cp1252"))
    return bad


def _refused(path, *words):
    with pytest.raises(FdlabInputError) as info:
        read_siglab_txt(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("line, text, where", [
    (0, "SigLab data", "line 1"),
    (3, "Acquired data on four channels", "line 4"),
    (4, "Acquired many points per channel", "line 5"),
    (5, "Sampled at fast Hz", "line 6"),
    (7, "Some channels overloaded", "line 8"),
    (9, "Zoom Center Frequency = off", "line 10"),
    (11, "Time(sec)\tForce N\tAccel (g)\tLDV vel (mm/s)\tLDV disp (um)\t", "line 12"),
    (11, "Time(sec)\tForce (N)\tAccel (g)\tLDV vel (mm/s)\t", "line 12"),
])
def test_malformed_header(tmp_path, rawdata, line, text, where, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.__setitem__(line, text)), where,
             "malformed header")


def test_header_missing_a_line(tmp_path, rawdata, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.pop(4)), "malformed header")


def test_ragged_row(tmp_path, rawdata, eol):
    def cut(ls):
        ls[20] = "\t".join(ls[20].split("\t")[:3]) + "\t"
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=cut), "line 21", "ragged row")


def test_non_numeric_value(tmp_path, rawdata, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.__setitem__(30, ls[30].replace(".", ",", 1))),
             "line 31", "non-numeric")


def test_truncated_rows(tmp_path, rawdata, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.__delitem__(slice(-100, None))),
             "line 5", "truncated")


def test_nan_value(tmp_path, rawdata, eol):
    def put(ls):
        f = ls[40].split("\t")
        f[2] = "NaN"
        ls[40] = "\t".join(f)
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=put), "line 41", "'Accel'", "NaN/Inf")


def test_unknown_unit(tmp_path, rawdata, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.__setitem__(11, ls[11].replace("(g)", "(G)"))),
             "'Accel'", "unknown unit 'G'")


def test_time_column_off_the_sample_rate(tmp_path, rawdata, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.__setitem__(5, "Sampled at 5120 Hz")),
             "line 6", "5120 Hz", "time column is sampled at 2560 Hz")


def test_zoom_refused(tmp_path, rawdata, eol):
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=lambda ls: ls.__setitem__(9, "Zoom Center Frequency = 50 Hz")),
             "line 10", "zoom")


def test_rest_at_the_end_of_a_stroke_is_not_clipping():
    """The displacement of a sticking sledge sits at its extreme for many samples but
    arrives there with zero slope; a clipped sine arrives with a steep slope."""
    from fdlab.io.clipping import clipping_from_plateau

    t = np.linspace(0, 4 * np.pi, 4000)
    stick = np.clip(np.sin(t), -0.8, 0.8)  # clipped sine: steep entry into +-0.8
    assert clipping_from_plateau(np.round(stick, 8), 1e-8).runs >= 2
    # strokes that come to rest at both ends (velocity goes smoothly to zero), with rests
    u = np.linspace(0, 1, 500)
    down = 0.5 * (1 + np.cos(np.pi * u))
    stroke = np.concatenate([down[::-1], np.ones(300), down, np.zeros(300), down[::-1]])
    assert clipping_from_plateau(np.round(stroke, 8), 1e-8).runs == 0


# ---- the exact export: fast and slow body parsers, the overload line's stray character ----

def test_exports_take_the_fast_parser(tmp_path, rawdata, monkeypatch):
    """SigLab's export (trailing tabs, CRLF) and the re-saved variant (no trailing tab,
    LF) are parsed in C; the line-by-line parser is only for malformed bodies."""
    import fdlab.io.siglab_txt as st

    def slow(*args):
        raise AssertionError("line-by-line parser used")
    monkeypatch.setattr(st, "_slow_body", slow)
    for layout in ("exact", "old"):
        path = write_txt(tmp_path / f"{layout}.txt", rawdata.channels(), rawdata.fs, rawdata.trig,
                         layout=layout)
        assert read_siglab_txt(path).n_samples == rawdata.n
    assert b"\r\n" in (tmp_path / "exact.txt").read_bytes()
    assert b"\r" not in (tmp_path / "old.txt").read_bytes()


def test_lenient_body_reads_the_same_values(tmp_path, rawdata):
    """Blanks after the tabs (a hand-edited file) take the line-by-line parser, which
    must give the very same numbers."""
    good = write_txt(tmp_path / "g.txt", rawdata.channels(), rawdata.fs, rawdata.trig)
    lines = good.read_bytes().split(b"\r\n")
    lines[12:] = [line.replace(b"\t", b"\t ") for line in lines[12:]]
    loose = tmp_path / "loose.txt"
    loose.write_bytes(b"\r\n".join(lines))
    a, b = read_siglab_txt(good), read_siglab_txt(loose)
    for ca, cb in zip(a.channels, b.channels, strict=True):
        np.testing.assert_array_equal(ca.data, cb.data)


def test_ten_overloaded_channels(tmp_path):
    """SigLab writes the count as a character: chr(10) is a line feed, which splits the
    overload line in two; the channels still come from the parentheses."""
    n = np.arange(64)
    specs = [ChannelSpec(f"c{i}", "V", eu_on=False, overload=True, volts=np.sin(n * 0.1 * i))
             for i in range(1, 11)]
    path = write_txt(tmp_path / "o.txt", specs, 2560.0)
    assert b"Had Overloads on \r\n channels: (1 2 3 4 5 6 7 8 9 10)\r\n" in path.read_bytes()
    rec = read_siglab_txt(path)
    assert [c.overload for c in rec.channels] == [True] * 10 and rec.n_samples == 64


@pytest.mark.parametrize("fs, written", [(51.2, "Sampled at      51 Hz"),
                                         (128000.0, "Sampled at  128000 Hz"),
                                         (6400.0, "Sampled at    6400 Hz")])
def test_rounded_header_rate_and_rate_from_the_time_column(tmp_path, rawdata, fs, written):
    v = [x[:64] for x in rawdata.volts()]
    path = write_txt(tmp_path / "r.txt", rawdata.channels(v), fs, -3)
    assert path.read_bytes().split(b"\r\n")[5].decode() == written
    rec = read_siglab_txt(path)
    assert rec.sample_rate == fs and rec.trig_delay == -3


@pytest.mark.parametrize("stamp, iso", [
    ("created 14-Mar-2007 at 3:41:7.2031PM", "2007-03-14T15:41:07.203100"),
    ("created 14-Mar-2007 at 12:00:0AM", "2007-03-14T12:00:00"),  # SigLab's noon
    ("created 14-Mar-2007 at 0:05:59.5AM", "2007-03-14T00:05:59.500000"),  # midnight
    ("created 14-Mar-2007 at 11:59:59PM", "2007-03-14T23:59:59"),
    ("created 31-Feb-2007 at 3:41:7PM", ""),  # no such day: kept as text, read anyway
    ("created yesterday", ""),
])
def test_banner_time_is_informational(tmp_path, rawdata, stamp, iso):
    good = write_txt(tmp_path / "g.txt", rawdata.channels(), rawdata.fs, rawdata.trig)
    lines = good.read_bytes().split(b"\r\n")
    lines[0] = f"DSPT SigLab VOS Data File {stamp} for C:\\x.txt".encode()
    path = tmp_path / "b.txt"
    path.write_bytes(b"\r\n".join(lines))
    rec = read_siglab_txt(path)
    assert rec.acquired == iso and rec.n_samples == rawdata.n
    assert rec.format_detail == "ASCII export, " + stamp


@pytest.mark.parametrize("k", [1, 4])  # the first data column, the last
def test_empty_field(tmp_path, rawdata, eol, k):
    def blank(ls):
        f = ls[25].split("\t")
        f[k] = ""
        ls[25] = "\t".join(f)
    _refused(_edit(tmp_path, rawdata, eol=eol, fn=blank), "line 26", "non-numeric")


def test_banner_of_another_instrument(tmp_path, rawdata):
    """The network and spectrum analyzers' exports say VNA / VSA in the banner."""
    good = write_txt(tmp_path / "g.txt", rawdata.channels(), rawdata.fs, rawdata.trig)
    path = tmp_path / "vna.txt"
    path.write_bytes(good.read_bytes().replace(b"SigLab VOS Data", b"SigLab VNA Data", 1))
    assert is_siglab_txt(path) and read_siglab_txt(path).n_samples == rawdata.n
