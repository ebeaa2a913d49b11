"""Reader of SigLab's tab-delimited ASCII export (``.txt``, "Save to Text").

The layout is what SigLab's exporter writes (``docs/campaign-format.md``, "Text
records"):

1. ``DSPT SigLab VOS Data File created <dd-mmm-yyyy> at <h:mm:s.ssss><AM|PM> for
   <path>``: informational. SigLab's 12-hour rule writes hours 0-12 as ``AM`` unchanged
   and 13-23 as ``1``-``11PM``; the time is decoded with that rule and the banner's
   text is kept in ``format_detail``. A banner whose time cannot be parsed is no reason
   to refuse the record.
2. empty; 3. ``\\tGeneral Setup Parameters``;
4. ``Acquired data on <N> channels ( <c1>,<c2>,... )``: the channel numbers;
5. ``Acquired <TDL> points per channel``;
6. ``Sampled at <fs> Hz``, ``<fs>`` right-aligned in 7 characters and rounded to an
   integer: the sample rate comes from the time column and must agree with the header to
   within the rounding (0.5 Hz);
7. ``All channels have Engineering Units applied if relevant``;
8. ``No overloads on any channel``, ``Overload status not implemented`` or ``Had
   Overloads on <?> channels: (<c> <c> ...)`` (``<?>`` is a stray character: the
   channel numbers come from the parentheses only);
9. ``Performed <n> averages``; 10. ``Zoom Center Frequency = <f> Hz`` (non-zero:
   refused); 11. empty;
12. ``Time(sec)`` and ``<label> (<unit>)`` per listed channel (``(Volts)`` when EU is
    off), each followed by a tab;
13... one row per sample: the time and one column per channel number from 1 to the
    largest listed one, every value ``%6.8f`` followed by a tab. A channel number
    missing from the list gives an all-zero unlabelled column, which is dropped.

Lines end with CRLF (SigLab ran on Windows) or LF. The header variants of files
re-saved by other tools (``Sampled at 2560 Hz``, ``No channels were overloaded``,
``Channels overloaded: 2,4``, rows without the trailing tab, one column per listed
channel) are read too. Values are in engineering units; the export carries neither
the EU value nor the range, so clipping is searched as plateaus at the channel's
extremes. The body is parsed in C (its layout checked on the bytes with numpy, the
numbers read by pandas' CSV reader); only a malformed body is read again line by line,
to name the first bad line.
"""

from __future__ import annotations

import datetime as _dt
import io
import math
import os
import re
from pathlib import Path

import numpy as np

from fdlab.checks import require_int, require_physical
from fdlab.errors import FdlabInputError
from fdlab.io.clipping import clipping_from_plateau
from fdlab.io.guard import guarded
from fdlab.io.mat_vos import MAX_CHANNEL, siglab_rates
from fdlab.io.registry import content_check, file_head
from fdlab.io.source import read_source
from fdlab.record import Channel, Record
from fdlab.units import known_units, lookup_unit

FORMAT = "siglab-txt"
EXTENSIONS = (".txt",)
DESCRIPTION = "SigLab's text export (Save to Text)"
WRITER = "SigLab"
MAGIC = "DSPT SigLab VOS Data File"
#: the banner of any SigLab instrument's export (``VOS``, ``VNA``, ``VSA``)
_BANNER = re.compile(r"DSPT SigLab [A-Z]{2,4} Data File")
HEADER_LINES = 12

#: ``%6.8f`` keeps 8 decimals: a written value is within 5e-9 of the true one.
TEXT_QUANTUM = 1e-8
#: The header's sample rate is ``sprintf('%7.0f', SampleRate)``: within 0.5 Hz.
HEADER_RATE_ROUNDING = 0.5

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_PATTERNS = {
    4: ("channel list", re.compile(r"Acquired data on\s+(\d+)\s+channels?\s*\(([^()]*)\)")),
    5: ("points per channel", re.compile(r"Acquired\s+(\d+)\s+points per channel")),
    6: ("sample rate", re.compile(r"Sampled at\s+(\S+)\s*Hz")),
    8: ("overload line", re.compile(
        r"(No overloads on any channel|Overload status not implemented|No channels were "
        r"overloaded)|Had Overloads on\s?.{0,3}?\s?channels:\s*\(([^()]*)\)|Channels "
        r"overloaded:\s*([\d,\s]+)", re.DOTALL)),
    9: ("averages", re.compile(r"Performed\s+(\d+)\s+averages?")),
    10: ("zoom center frequency", re.compile(r"Zoom Center Frequency\s*=\s*(\S+)\s*Hz")),
}
_COLUMN = re.compile(r"^(.*?)\s*\(([^()]*)\)$")


@content_check
def is_siglab_txt(path: str | os.PathLike) -> bool:
    """True when the file's first line is SigLab's export banner; never raises."""
    return _BANNER.match(file_head(path, 40).decode("ascii", "replace")) is not None


def _header_fail(path: Path, line: int, what: str, text: str) -> FdlabInputError:
    return FdlabInputError(
        f"{path}: line {line}: malformed header, expected the {what}, found {text[:60]!r}; "
        "export the record again from SigLab (File > Save to Text)"
    )


def _split_header(raw: bytes, n: int) -> list[str]:
    """The first ``n`` lines as text, without their line ends. Only ``\\n`` ends a line:
    the stray character of the overload line can be a vertical tab or a form feed, which
    ``str.splitlines`` would also split at."""
    lines, pos = [], 0
    while len(lines) < n and pos <= len(raw):
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        chunk = raw[pos:end]
        try:  # SigLab writes the Windows code page; a file moved through Unix may be UTF-8
            text = chunk.decode("utf-8")
        except UnicodeDecodeError:
            text = chunk.decode("latin-1")
        lines.append(text[:-1] if text.endswith("\r") else text)
        pos = end + 1
    return lines


def _numbers_in(text: str) -> list[str]:
    return [s for s in re.split(r"[,\s]+", text.strip()) if s]


def read_siglab_txt(path: str | os.PathLike) -> Record:
    """Read a SigLab ASCII export.

    Returns
    -------
    Record
        Channels in SI (EU-off ``(Volts)`` columns stay in volts), ``eu_value`` and
        ``vrng`` NaN (the export does not carry them), overload from header line 8,
        clipping from plateaus of >= 3 equal samples at the channel's max or min.

    Raises
    ------
    FdlabInputError
        Malformed header, unknown unit, ragged or non-numeric rows, a time column that
        does not match the sample rate, NaN/Inf values.
    """
    path = Path(path)
    raw, sha256 = read_source(path)
    with guarded(path, "text export"):
        return _read(path, raw, sha256)


def _read(path: Path, raw: bytes, sha256: str) -> Record:
    lines = _split_header(raw, HEADER_LINES + 1)
    if not _BANNER.match(lines[0]):
        raise _header_fail(path, 1, f"banner {MAGIC!r}", lines[0])
    shift = 0  # 1 when the overload line's stray character was a line feed (10 channels)
    if (len(lines) > 8 and lines[7].strip() == "Had Overloads on"
            and lines[8].lstrip().startswith("channels:")):
        lines[7:9] = [lines[7] + " " + lines[8]]
        shift = 1
    if len(lines) < HEADER_LINES:
        raise _header_fail(path, len(lines) + 1, "rest of the header (12 lines)", "")
    lines = lines[:HEADER_LINES]
    body_start = _line_offset(raw, HEADER_LINES + shift)
    found = {}
    for n, (what, pattern) in _PATTERNS.items():
        m = pattern.fullmatch(lines[n - 1].strip())
        if m is None:
            raise _header_fail(path, n + (shift if n > 8 else 0), what, lines[n - 1])
        found[n] = m

    def line_no(n: int) -> int:  # the file line of header line n
        return n + (shift if n > 8 else 0)

    nch = int(found[4].group(1))
    tokens = _numbers_in(found[4].group(2))
    if len(tokens) != nch or not all(t.isdigit() for t in tokens):
        raise _header_fail(path, 4, f"{nch} channel numbers", lines[3])
    numbers = [require_int(int(t), f"{path}: line 4", "channel number", 1, MAX_CHANNEL)
               for t in tokens]
    if len(set(numbers)) != nch:
        raise _header_fail(path, 4, "distinct channel numbers", lines[3])
    npts = int(require_physical("n_samples", int(found[5].group(1)),
                                f"{path}: line 5 (points per channel)"))
    try:
        fs_header = float(found[6].group(1))
    except ValueError:
        raise _header_fail(path, 6, "sample rate", lines[5]) from None
    if not (math.isfinite(fs_header) and fs_header >= 0):
        raise _header_fail(path, 6, "a non-negative sample rate", lines[5])
    overloaded = _overloaded(path, found[8], numbers, lines[7])
    try:
        zoom = float(found[10].group(1))
    except ValueError:
        raise _header_fail(path, line_no(10), "zoom center frequency", lines[9]) from None
    if zoom != 0:
        raise FdlabInputError(
            f"{path}: line {line_no(10)}: Zoom Center Frequency is non-zero: zoom was on; "
            "record again with zoom off"
        )

    hline = line_no(HEADER_LINES)
    columns = lines[HEADER_LINES - 1].rstrip("\t").split("\t")
    if len(columns) != nch + 1 or not columns[0].startswith("Time"):
        raise _header_fail(path, hline, f"'Time(sec)' and {nch} channel columns",
                           lines[HEADER_LINES - 1])
    labels, units = [], []
    for col in columns[1:]:
        m = _COLUMN.match(col.strip())
        if m is None:
            raise _header_fail(path, hline, "'<label> (<unit>)'", col)
        labels.append(m.group(1))
        units.append(m.group(2).strip())
    known = []
    for label, unit in zip(labels, units, strict=True):
        k = lookup_unit(unit)
        if k is None:
            raise FdlabInputError(
                f"{path}: line {hline}: column {label!r} has unknown unit {unit!r}; "
                f"known units are {known_units()}"
            )
        known.append(k)

    body = raw[body_start:].replace(b"\r", b"")
    end = len(body.rstrip(b" \t\n"))
    if body[end:end + 1] == b"\t":  # keep the last row's trailing tab
        end += 1
    body = body[:end]
    first = hline + 1
    # one data column per channel number up to the largest (SigLab), or per listed channel
    first_row = body.split(b"\n", 1)[0]
    n_fields = len(first_row[:-1].split(b"\t") if first_row.endswith(b"\t")
                   else first_row.split(b"\t"))
    ncols = 1 + max(numbers)
    if n_fields != ncols and n_fields == nch + 1:
        ncols = nch + 1
    values = _parse_body(path, body, ncols, npts, first)
    if ncols == nch + 1 and ncols != 1 + max(numbers):
        data_cols = list(range(1, nch + 1))
    else:
        data_cols = numbers
        for c in sorted(set(range(1, max(numbers) + 1)) - set(numbers)):
            if values[:, c].any():
                row = int(np.flatnonzero(values[:, c])[0])
                raise FdlabInputError(
                    f"{path}: line {first + row}: data column {c + 1} (channel {c}, not in the "
                    f"channel list of line 4) is not all zero; the export is inconsistent"
                )
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        where = "Time" if col == 0 else (
            repr(labels[data_cols.index(col)]) if col in data_cols else f"{col + 1}")
        raise FdlabInputError(f"{path}: line {first + row}: column {where}: NaN/Inf value; "
                              "the record is damaged")

    t = values[:, 0]
    fs, trig_delay = _sample_rate(path, t, fs_header, line_no(6), first)

    channels = []
    for j, (label, unit, number) in enumerate(zip(labels, units, numbers, strict=True)):
        quantity, factor = known[j]
        eng = values[:, data_cols[j]]
        channels.append(Channel(
            label=label, number=number, data=eng * factor, quantity=quantity,
            source_unit="V" if quantity == "voltage" else unit,
            eu_on=quantity != "voltage", eu_value=math.nan, scale_to_si=factor,
            vrng=math.nan, overload=number in overloaded,
            clipping=clipping_from_plateau(eng, TEXT_QUANTUM),
            sensitivity_source="export" if quantity != "voltage" else "none",
        ))
    banner = re.search(r"created\s+(.*?)(?:\s+for\s|$)", lines[0])
    detail = "ASCII export" + (f", created {banner.group(1)}" if banner else "")
    return Record(
        source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay,
        channels=tuple(channels), sha256=sha256,
        format_detail=detail, acquired=_created(lines[0]),
    )


def _line_offset(raw: bytes, n: int) -> int:
    """Byte offset of the start of line ``n + 1`` (after ``n`` line feeds)."""
    pos = 0
    for _ in range(n):
        end = raw.find(b"\n", pos)
        if end < 0:
            return len(raw)
        pos = end + 1
    return pos


def _overloaded(path: Path, m: re.Match, numbers: list[int], text: str) -> set[int]:
    """Channel numbers flagged by the overload line (header line 8)."""
    listed = m.group(2) if m.group(2) is not None else m.group(3)
    if listed is None:  # no overloads, or not reported
        return set()
    tokens = _numbers_in(listed)
    if not all(t.isdigit() for t in tokens):
        raise _header_fail(path, 8, "overloaded channel numbers", text)
    flagged = {require_int(int(t), f"{path}: line 8", "overloaded channel number", 1,
                           MAX_CHANNEL) for t in tokens}
    # "had overloads" without a list: every channel is suspect, none is silently clean
    return flagged or set(numbers)


def _sample_rate(path: Path, t: np.ndarray, fs_header: float, hline: int,
                 first: int) -> tuple[float, int]:
    """The sample rate and trigger delay the time column follows.

    Tried in turn: the SigLab rates (``SystemClk / d``) within the header's rounding,
    the header value itself, and the rate fitted to the time column. The first one the
    time column follows (every instant within 2e-8 s of ``(TrigDelay + k) / fs``: the
    8 decimals written plus the rounding of the time itself) is taken; it must lie
    within 0.5 Hz of the header.
    """
    n = t.size

    def candidates():
        yield from (r for r in siglab_rates() if abs(r - fs_header) <= HEADER_RATE_ROUNDING)
        yield fs_header
        if n >= 2 and t[-1] > t[0]:  # least squares: the rounding averages out
            slope = np.polyfit(np.arange(n), t, 1)[0]
            yield 1.0 / slope if slope > 0 else 0.0

    for fs in candidates():
        if not fs > 0:
            continue
        trig = int(round(t[0] * fs))
        expected = (trig + np.arange(n)) / fs
        if np.allclose(t, expected, rtol=0, atol=2 * TEXT_QUANTUM):
            if abs(fs - fs_header) > HEADER_RATE_ROUNDING:
                raise FdlabInputError(
                    f"{path}: line {hline}: the header says {fs_header:g} Hz but the time "
                    f"column is sampled at {fs:.6g} Hz; the export is inconsistent"
                )
            fs = require_physical("sample_rate_hz", fs, f"{path}: Time(sec)")
            return fs, trig
    fs = fs_header if fs_header > 0 else math.nan
    trig = int(round(t[0] * fs)) if fs > 0 else 0
    expected = (trig + np.arange(n)) / fs if fs > 0 else np.full(n, math.nan)
    dev = np.abs(t - expected)
    k = int(np.nanargmax(dev)) if np.isfinite(dev).any() else 0
    raise FdlabInputError(
        f"{path}: line {first + k}: Time(sec) {t[k]:.8f} does not match {fs_header:g} Hz "
        f"sampling from {expected[0]:.8f} s (expected {expected[k]:.8f}); the time column "
        "is not evenly sampled"
    )


def _parse_body(path: Path, body: bytes, ncols: int, npts: int, first: int) -> np.ndarray:
    """The data rows as an ``npts x ncols`` array: numpy's parser when the body is
    well-formed, else line by line to name the first bad line."""
    values = _fast_body(body, ncols, npts)
    return values if values is not None else _slow_body(path, body, ncols, npts, first)


def _fast_body(body: bytes, ncols: int, npts: int) -> np.ndarray | None:
    """Parse with pandas' C reader; None when the body is not plainly well-formed: every
    line ``ncols`` tab-separated fields, all lines with or all without a trailing tab
    (checked on the bytes, per line, before parsing), every field a number (an empty
    field is an error of the parser: ``na_filter=False``)."""
    if not body:
        return None
    a = np.frombuffer(body, np.uint8)
    nl = np.flatnonzero(a == 10)
    if nl.size + 1 != npts:
        return None
    tabs = np.flatnonzero(a == 9)
    per_line = np.diff(np.searchsorted(tabs, np.concatenate(([0], nl, [a.size]))))
    trailing = bool(a[-1] == 9)
    if (per_line != (ncols if trailing else ncols - 1)).any():
        return None
    if nl.size and ((a[nl - 1] == 9) != trailing).any():
        return None
    import pandas as pd

    try:
        frame = pd.read_csv(io.BytesIO(body), sep="\t", header=None, usecols=range(ncols),
                            dtype=float, engine="c", na_filter=False)
    except (ValueError, pd.errors.ParserError):
        return None
    values = frame.to_numpy()
    return values if values.shape == (npts, ncols) else None


def _slow_body(path: Path, body: bytes, ncols: int, npts: int, first: int) -> np.ndarray:
    rows = body.split(b"\n") if body else []
    if len(rows) != npts:
        raise FdlabInputError(
            f"{path}: header line 5 says {npts} points per channel but {len(rows)} data rows "
            "follow; the file is likely truncated"
        )
    values = np.empty((len(rows), ncols))
    for i, line in enumerate(rows):
        text = line.decode("latin-1").rstrip(" ")
        fields = (text[:-1] if text.endswith("\t") else text).split("\t")
        if len(fields) != ncols:
            raise FdlabInputError(
                f"{path}: line {first + i}: ragged row with {len(fields)} values, expected "
                f"{ncols} (time and {ncols - 1} channel columns)"
            )
        try:
            values[i] = [float(f) for f in fields]
        except ValueError:
            raise FdlabInputError(
                f"{path}: line {first + i}: non-numeric value in {text[:60]!r}"
            ) from None
    return values


_CREATED = re.compile(r"created\s+(\d{1,2})-(\w{3})-(\d{4})\s+at\s+(\d{1,2}):(\d{1,2}):"
                      r"(\d{1,2}(?:\.\d*)?)\s*([AP]M)")
_MONTHS = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"]


def _created(banner: str) -> str:
    """The banner's creation time as ISO 8601, or ``""`` when it cannot be parsed.

    SigLab's own 12-hour rule: hours 0-12 are written as ``AM`` unchanged (noon is
    ``12:..AM``, midnight ``0:..AM``), hours 13-23 as ``1``-``11PM``.
    """
    m = _CREATED.search(banner)
    if m is None or m.group(2).title() not in _MONTHS:
        return ""
    day, mon, year, hh, mm, ss, ampm = m.groups()
    hour = int(hh) + (12 if ampm == "PM" and int(hh) < 12 else 0)
    try:
        when = _dt.datetime(int(year), _MONTHS.index(mon.title()) + 1, int(day), hour,
                            int(mm)) + _dt.timedelta(seconds=float(ss))
    except (ValueError, OverflowError):
        return ""
    if float(ss) >= 60:
        return ""
    return when.isoformat()
