"""Reader of SigLab's tab-delimited ASCII export (``.txt``).

Layout (``shared/siglab-export.md`` section 2): header lines 1-11, the column header
on line 12 (``Time(sec)`` then ``<label> (<unit>)`` per channel, ``(Volts)`` when EU is
off), then one row per sample, every value ``%6.8f`` followed by a tab. Values are in
engineering units. The export carries neither the EU value nor the range, so
clipping is searched as plateaus at the channel's extremes.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.io.clipping import clipping_from_plateau
from fdlab.io.source import read_source
from fdlab.record import Channel, Record
from fdlab.units import known_units, lookup_unit

FORMAT = "siglab-txt"
EXTENSIONS = (".txt",)
MAGIC = "DSPT SigLab VOS Data File"
HEADER_LINES = 12

#: ``%6.8f`` keeps 8 decimals: a written value is within 5e-9 of the true one.
TEXT_QUANTUM = 1e-8

_PATTERNS = {
    4: ("channel list", re.compile(r"Acquired data on (\d+) channels \(\s*([\d,\s]+)\)")),
    5: ("points per channel", re.compile(r"Acquired (\d+) points per channel")),
    6: ("sample rate", re.compile(r"Sampled at ([-+\d.eE]+) Hz")),
    8: ("overload line", re.compile(r"No channels were overloaded|Channels overloaded:\s*([\d,\s]+)")),
    9: ("averages", re.compile(r"Performed (\d+) averages")),
    10: ("zoom center frequency", re.compile(r"Zoom Center Frequency = ([-+\d.eE]+) Hz")),
}
_COLUMN = re.compile(r"^(.*?)\s*\(([^()]*)\)$")


def is_siglab_txt(path: str | os.PathLike) -> bool:
    """True when the file's first line is SigLab's export banner; never raises."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)).decode("ascii", "replace") == MAGIC
    except Exception:  # noqa: BLE001 - a check, by contract it never raises
        return False


def _header_fail(path: Path, line: int, what: str, text: str) -> FdlabInputError:
    return FdlabInputError(
        f"{path}: line {line}: malformed header, expected the {what}, found {text[:60]!r}; "
        "export the record again from SigLab (File > Export)"
    )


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
    text = raw.decode("latin-1")
    lines = text.splitlines()
    if len(lines) < HEADER_LINES or not lines[0].startswith(MAGIC):
        raise _header_fail(path, 1, f"banner {MAGIC!r}", lines[0] if lines else "")
    found = {}
    for n, (what, pattern) in _PATTERNS.items():
        m = pattern.fullmatch(lines[n - 1].strip())
        if m is None:
            raise _header_fail(path, n, what, lines[n - 1])
        found[n] = m
    nch = int(found[4].group(1))
    numbers = [int(s) for s in re.split(r"[,\s]+", found[4].group(2).strip()) if s]
    npts = int(found[5].group(1))
    fs = float(found[6].group(1))
    if len(numbers) != nch:
        raise _header_fail(path, 4, f"{nch} channel numbers", lines[3])
    if not (math.isfinite(fs) and fs > 0):
        raise _header_fail(path, 6, "a positive sample rate", lines[5])
    over_text = found[8].group(1)
    overloaded = {int(s) for s in re.split(r"[,\s]+", over_text.strip()) if s} if over_text else set()
    if float(found[10].group(1)) != 0:
        raise FdlabInputError(
            f"{path}: line 10: Zoom Center Frequency is non-zero: zoom was on; record again "
            "with zoom off"
        )

    columns = lines[HEADER_LINES - 1].rstrip("\t").split("\t")
    if len(columns) != nch + 1 or not columns[0].startswith("Time"):
        raise _header_fail(path, HEADER_LINES, f"'Time(sec)' and {nch} channel columns",
                           lines[HEADER_LINES - 1])
    labels, units = [], []
    for col in columns[1:]:
        m = _COLUMN.match(col.strip())
        if m is None:
            raise _header_fail(path, HEADER_LINES, "'<label> (<unit>)'", col)
        labels.append(m.group(1))
        units.append(m.group(2).strip())

    body = lines[HEADER_LINES:]
    while body and not body[-1].strip():
        body.pop()
    if len(body) != npts:
        raise FdlabInputError(
            f"{path}: header line 5 says {npts} points per channel but {len(body)} data rows "
            "follow; the file is likely truncated"
        )
    values = np.empty((npts, nch + 1))
    for i, line in enumerate(body):
        fields = line.rstrip("\t").split("\t")
        if len(fields) != nch + 1:
            raise FdlabInputError(
                f"{path}: line {HEADER_LINES + 1 + i}: ragged row with {len(fields)} values, "
                f"expected {nch + 1} (time and {nch} channels)"
            )
        try:
            values[i] = [float(f) for f in fields]
        except ValueError:
            raise FdlabInputError(
                f"{path}: line {HEADER_LINES + 1 + i}: non-numeric value in {line[:60]!r}"
            ) from None
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        where = "Time" if col == 0 else repr(labels[col - 1])
        raise FdlabInputError(f"{path}: line {HEADER_LINES + 1 + row}: column {where}: "
                              "NaN/Inf value; the record is damaged")

    t = values[:, 0]
    trig_delay = int(round(t[0] * fs)) if npts else 0
    expected = (trig_delay + np.arange(npts)) / fs
    # Time is written with 8 decimals (error <= 5e-9 s); 2e-8 s allows that plus the
    # rounding of the time itself, and is far below any real sample period (<= 1/128000 s).
    if npts and not np.allclose(t, expected, rtol=0, atol=2 * TEXT_QUANTUM):
        k = int(np.argmax(np.abs(t - expected)))
        raise FdlabInputError(
            f"{path}: line {HEADER_LINES + 1 + k}: Time(sec) {t[k]:.8f} does not match "
            f"{fs:g} Hz sampling from {expected[0]:.8f} s (expected {expected[k]:.8f})"
        )

    channels = []
    for j, (label, unit, number) in enumerate(zip(labels, units, numbers, strict=True)):
        known = lookup_unit(unit)
        if known is None:
            raise FdlabInputError(
                f"{path}: line {HEADER_LINES}: column {label!r} has unknown unit {unit!r}; "
                f"known units are {known_units()}"
            )
        quantity, factor = known
        eng = values[:, j + 1]
        channels.append(Channel(
            label=label, number=number, data=eng * factor, quantity=quantity,
            source_unit="V" if quantity == "voltage" else unit,
            eu_on=quantity != "voltage", eu_value=math.nan, scale_to_si=factor,
            vrng=math.nan, overload=number in overloaded,
            clipping=clipping_from_plateau(eng, TEXT_QUANTUM),
            sensitivity_source="export" if quantity != "voltage" else "none",
        ))
    return Record(
        source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay,
        channels=tuple(channels), sha256=sha256,
        format_detail="ASCII export", acquired=_created(lines[0]),
    )


_CREATED = re.compile(r"created (\d{1,2})-(\w{3})-(\d{4}) at (\d{1,2}):(\d{2}):(\d{2})([AP]M)")
_MONTHS = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"]


def _created(banner: str) -> str:
    """The banner's creation time as ISO 8601, or ``""``."""
    m = _CREATED.search(banner)
    if m is None or m.group(2) not in _MONTHS:
        return ""
    day, mon, year, hh, mm, ss, ampm = m.groups()
    hour = int(hh) % 12 + (12 if ampm == "PM" else 0)
    return f"{year}-{_MONTHS.index(mon) + 1:02d}-{int(day):02d}T{hour:02d}:{mm}:{ss}"
