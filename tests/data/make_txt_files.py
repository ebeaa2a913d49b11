"""Type out the text-export records of ``tests/data`` (standard library only).

The header lines of each file are written below literally, as SigLab's exporter
(``toexcel.m``) or a hand re-save writes them; the data rows are ``%6.8f`` values, each
followed by a tab (or not, for the re-saved variant). The committed files are this
script's output (``python tests/data/make_txt_files.py``); fdlab's own writer is not
involved. The conformance test takes its expected values from :data:`GOOD` here.

A data column is ``None`` (a gap: a channel number not in the channel list, all zeros)
or ``(number, label, unit, amp, f_sig, phase, offset)``: the value in engineering units
is ``amp * sin(2 pi f_sig t + phase) + offset`` at ``t = (trig + k) / fs``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

EXACT_HEADER = """\
DSPT SigLab VOS Data File created 14-Mar-2007 at 3:41:7.2031PM for C:\\data\\B13_001.txt

\tGeneral Setup Parameters
Acquired data on 4 channels ( 1,2,3,4 )
Acquired 40 points per channel
Sampled at    2560 Hz
All channels have Engineering Units applied if relevant
No overloads on any channel
Performed 0 averages
Zoom Center Frequency = 0 Hz

Time(sec)\tForce (N)\tAccel (g)\tLDV vel (mm/s)\tLDV disp (um)\t"""

GAP_HEADER = """\
DSPT SigLab VOS Data File created 2-Apr-2007 at 12:05:41AM for C:\\data\\C20_007.txt

\tGeneral Setup Parameters
Acquired data on 3 channels ( 1,2,4 )
Acquired 32 points per channel
Sampled at      51 Hz
All channels have Engineering Units applied if relevant
Had Overloads on \x02 channels: (2 4)
Performed 0 averages
Zoom Center Frequency = 0 Hz

Time(sec)\tForce (kN)\tAccel (m/s\u00b2)\tLDV disp (\u00b5m)\t"""

UNITS_HEADER = """\
DSPT SigLab VOS Data File created by a colleague, some day for D:\\x.txt

\tGeneral Setup Parameters
Acquired data on 2 channels ( 2,3 )
Acquired 36 points per channel
Sampled at    1280 Hz
All channels have Engineering Units applied if relevant
Overload status not implemented
Performed 0 averages
Zoom Center Frequency = 0 Hz

Time(sec)\tShaker force (kip)\tLDV vel (\u00b5m/s)\t"""

OLD_HEADER = """\
DSPT SigLab VOS Data File created 14-Mar-2007 at 3:41:07PM for C:\\data\\B13_002.vos

\tGeneral Setup Parameters
Acquired data on 3 channels ( 1,2,3 )
Acquired 30 points per channel
Sampled at 2560 Hz
All channels have Engineering Units applied if relevant
Channels overloaded: 2
Performed 0 averages
Zoom Center Frequency = 0 Hz

Time(sec)\tForce (lbf)\tAccel (Volts)\tLDV disp (in)"""

OLD_COMPACT_HEADER = """\
DSPT SigLab VOS Data File created 14-Mar-2007 at 9:12:55AM for C:\\data\\B13_003.vos

\tGeneral Setup Parameters
Acquired data on 3 channels ( 1,2,4 )
Acquired 24 points per channel
Sampled at 5120 Hz
All channels have Engineering Units applied if relevant
No channels were overloaded
Performed 0 averages
Zoom Center Frequency = 0 Hz

Time(sec)\tForce (N)\tAccel (Gs)\tLDV vel (m/s)\t"""

#: name -> the file's inputs: header text, line end, encoding, sample rate, trigger delay,
#: rows, trailing tab, data columns (None = gap), overloaded channel numbers, the
#: acquisition time the banner says (SigLab's 12-hour rule) or "" when it has none
GOOD = {
    "exact_crlf.txt": dict(
        header=EXACT_HEADER, eol="\r\n", encoding="cp1252", fs=2560.0, trig=-8, rows=40,
        trailing_tab=True, overload=set(), acquired="2007-03-14T15:41:07.203100",
        columns=[(1, "Force", "N", 5.0, 13.0, 0.0, 0.2), (2, "Accel", "g", 0.3, 13.0, 1.0, 0.0),
                 (3, "LDV vel", "mm/s", 20.0, 13.0, -0.7, 0.0),
                 (4, "LDV disp", "um", 100.0, 13.0, 0.3, 0.0)]),
    "exact_gap_lf.txt": dict(
        header=GAP_HEADER, eol="\n", encoding="cp1252", fs=51.2, trig=0, rows=32,
        trailing_tab=True, overload={2, 4}, acquired="2007-04-02T12:05:41",
        columns=[(1, "Force", "kN", 0.02, 1.0, 0.0, 0.0), (2, "Accel", "m/s\u00b2", 3.0, 1.0, 0.5, 0.0),
                 None, (4, "LDV disp", "\u00b5m", 250.0, 1.0, 2.0, 5.0)]),
    "exact_units_utf8_crlf.txt": dict(
        header=UNITS_HEADER, eol="\r\n", encoding="utf-8", fs=1280.0, trig=-4, rows=36,
        trailing_tab=True, overload=set(), acquired="",
        columns=[None, (2, "Shaker force", "kip", 0.001, 20.0, 0.1, 0.0),
                 (3, "LDV vel", "\u00b5m/s", 900.0, 20.0, 1.3, 0.0)]),
    "old_header.txt": dict(
        header=OLD_HEADER, eol="\n", encoding="ascii", fs=2560.0, trig=-3, rows=30,
        trailing_tab=False, overload={2}, acquired="2007-03-14T15:41:07",
        columns=[(1, "Force", "lbf", 1.2, 40.0, 0.0, 0.0), (2, "Accel", "Volts", 0.4, 40.0, 0.2, 0.0),
                 (3, "LDV disp", "in", 0.001, 40.0, 1.0, 0.0)]),
    "old_compact_crlf.txt": dict(
        header=OLD_COMPACT_HEADER, eol="\r\n", encoding="ascii", fs=5120.0, trig=0, rows=24,
        trailing_tab=True, overload=set(), acquired="2007-03-14T09:12:55",
        columns=[(1, "Force", "N", 3.0, 100.0, 0.0, 0.0), (2, "Accel", "Gs", 0.5, 100.0, 0.7, 0.0),
                 (4, "LDV vel", "m/s", 0.01, 100.0, 1.9, 0.0)]),
}


def value(spec: dict, col, k: int) -> float:
    """The engineering value of data column ``col`` at row ``k``, before rounding."""
    if col is None:
        return 0.0
    _, _, _, amp, f_sig, phase, offset = col
    t = (spec["trig"] + k) / spec["fs"]
    return amp * math.sin(2 * math.pi * f_sig * t + phase) + offset


def time(spec: dict, k: int) -> float:
    return (spec["trig"] + k) / spec["fs"]


def rows(spec: dict) -> list[str]:
    end = "\t" if spec["trailing_tab"] else ""
    return ["\t".join("%6.8f" % x for x in  # noqa: UP031 - the exporter's own format
                      [time(spec, k)] + [value(spec, c, k) for c in spec["columns"]]) + end
            for k in range(spec["rows"])]


def text(spec: dict, header: str | None = None, body: list[str] | None = None) -> bytes:
    lines = (header or spec["header"]).split("\n") + (rows(spec) if body is None else body)
    return (spec["eol"].join(lines) + spec["eol"]).encode(spec["encoding"])


def _replace_line(name: str, n: int, line: str) -> bytes:
    """Good file ``name`` with file line ``n`` (1-based) replaced."""
    spec = GOOD[name]
    lines = spec["header"].split("\n") + rows(spec)
    lines[n - 1] = line
    return (spec["eol"].join(lines) + spec["eol"]).encode(spec["encoding"])


def _edit_row(name: str, k: int, fn) -> bytes:
    spec = GOOD[name]
    body = rows(spec)
    body[k] = fn(body[k])
    return text(spec, body=body)


def _gap_not_zero(row: str) -> str:
    fields = row.split("\t")
    fields[3] = "0.00100000"  # the gap column of channel 3
    return "\t".join(fields)


def _nan(row: str) -> str:
    fields = row.split("\t")
    fields[2] = "NaN"
    return "\t".join(fields)


_slow = dict(GOOD["exact_crlf.txt"], fs=1280.0)  # the time column at half the header's rate

#: name -> (bytes, words the refusal must contain); line numbers count from 1 (data
#: rows start at line 13)
BAD = {
    "bad_banner.txt": (_replace_line("exact_crlf.txt", 1, "SigLab data file"), ["line 1"]),
    "bad_rate_1.2.3.txt": (_replace_line("exact_crlf.txt", 6, "Sampled at 1.2.3 Hz"),
                           ["line 6", "sample rate"]),
    "bad_zero_points.txt": (_replace_line("exact_crlf.txt", 5, "Acquired 0 points per channel"),
                            ["line 5", "n_samples"]),
    "bad_channel_count.txt": (_replace_line("exact_crlf.txt", 4,
                                            "Acquired data on 5 channels ( 1,2,3,4 )"),
                              ["line 4", "channel numbers"]),
    "bad_overload_line.txt": (_replace_line("exact_crlf.txt", 8, "Some channels overloaded"),
                              ["line 8", "overload"]),
    "bad_zoom.txt": (_replace_line("exact_crlf.txt", 10, "Zoom Center Frequency = 200 Hz"),
                     ["line 10", "zoom"]),
    "bad_unknown_unit.txt": (_replace_line("exact_crlf.txt", 12, EXACT_HEADER.split("\n")[11]
                                           .replace("(g)", "(furlong)")),
                             ["line 12", "'Accel'", "'furlong'"]),
    "bad_ragged.txt": (_edit_row("exact_crlf.txt", 7, lambda r: r.rsplit("\t", 2)[0] + "\t"),
                       ["line 20", "ragged row"]),
    "bad_non_numeric.txt": (_edit_row("exact_crlf.txt", 10, lambda r: r.replace(".", ",", 2)),
                            ["line 23", "non-numeric"]),
    "bad_nan.txt": (_edit_row("exact_crlf.txt", 4, _nan), ["line 17", "'Accel'", "NaN/Inf"]),
    "bad_gap_not_zero.txt": (_edit_row("exact_gap_lf.txt", 3, _gap_not_zero),
                             ["channel 3", "not all zero"]),
    "bad_time_column.txt": (text(_slow), ["line 6", "2560", "1280"]),
    "bad_truncated.txt": (text(GOOD["exact_crlf.txt"], body=rows(GOOD["exact_crlf.txt"])[:30]),
                          ["line 5", "40", "30", "truncated"]),
}


def write(folder: Path = HERE) -> list[Path]:
    written = []
    for sub, table in (("good", {n: text(s) for n, s in GOOD.items()}),
                       ("bad", {n: b for n, (b, _) in BAD.items()})):
        (folder / sub).mkdir(parents=True, exist_ok=True)
        for name, data in table.items():
            path = folder / sub / name
            path.write_bytes(data)
            written.append(path)
    return written


if __name__ == "__main__":
    for p in write(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE):
        print(p, p.stat().st_size)
