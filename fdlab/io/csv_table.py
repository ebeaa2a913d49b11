"""Reader of CSV and TSV records: a header row of ``<label> (<unit>)`` columns.

::

    Time (s),Force (N),Disp (mm)
    0.0000,0.125,0.0001
    0.0005,0.131,0.0104
    ...

The delimiter is a comma, a tab or a semicolon (the one that splits the header into
``<label> (<unit>)`` cells). A column whose unit is a time unit (``s``, ``sec``, ``ms``)
is the time axis; without one, the sample rate is ``[csv] sample_rate_hz`` of
``rig.toml``. Every other column is a channel in the unit of its header
(``docs/campaign-format.md``, section 3); ``V`` is a channel recorded in volts whose
sensitivity ``rig.toml`` gives. Parsed with pandas.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.io.channels import TIME_UNITS, rate_from_time, trig_delay, unit_channel
from fdlab.io.guard import guarded
from fdlab.io.registry import content_check, file_head
from fdlab.io.source import read_source
from fdlab.record import Record
from fdlab.units import lookup_unit

FORMAT = "csv"
EXTENSIONS = (".csv", ".tsv")
#: a campaign folder holds manifest.csv (and a synthetic one truth.csv): a CSV file the
#: manifest does not list is another file, not an unlisted record
CLAIMS_FILES = False
OPTIONS = ("sample_rate",)
DESCRIPTION = "CSV or TSV table with a '<label> (<unit>)' header row"
WRITER = "the acquisition software (one header row of '<label> (<unit>)' cells)"

DELIMITERS = ("\t", ",", ";")
_CELL = re.compile(r"^\s*(.*?)\s*\(([^()]*)\)\s*$")

#: ``rate`` given in rig.toml and the time column's agree to this relative difference
#: (a rate typed with six digits)
RATE_RTOL = 1e-6


def _header(raw: bytes) -> tuple[str, list[tuple[str, str]]] | None:
    """The delimiter and (label, unit) of each cell of the first line, or None."""
    first = raw.split(b"\n", 1)[0].rstrip(b"\r")
    text = first.decode("utf-8-sig", "strict")
    for delim in [d for d in DELIMITERS if d in text] or [","]:
        cells = text.split(delim)
        if len(cells) > 1 and not cells[-1].strip():
            cells = cells[:-1]  # a delimiter after every cell, as SigLab's export writes
        parsed = [_CELL.match(c) for c in cells]
        if all(parsed):
            return delim, [(m.group(1), m.group(2).strip()) for m in parsed]
    return None


def _known(unit: str) -> bool:
    return unit in TIME_UNITS or lookup_unit(unit) is not None


@content_check
def is_csv(path: str | os.PathLike) -> bool:
    """True when the first line is a header of ``<label> (<unit>)`` cells with units
    fdlab knows and at least one channel that is not a time column; never raises."""
    head = _header(file_head(path, 65536))
    return (head is not None and all(_known(u) for _, u in head[1])
            and any(u not in TIME_UNITS for _, u in head[1]))


def read_csv(path: str | os.PathLike, sample_rate: float | None = None) -> Record:
    """Read a CSV or TSV record.

    Parameters
    ----------
    path : path-like
    sample_rate : float or None
        Samples per second, from ``rig.toml`` ``[csv] sample_rate_hz``: needed when the
        file has no time column, checked against it when it has one.

    Returns
    -------
    Record
        Channels in SI (``V`` columns stay in volts), ``eu_value`` and ``vrng`` NaN,
        clipping from plateaus at a channel's extremes.

    Raises
    ------
    FdlabInputError
        A header cell without ``(<unit>)``, an unknown unit, two columns with one label,
        two time columns, no time column and no sample rate, a ragged or non-numeric
        row (named by its line), an empty cell, an unevenly sampled time column.
    """
    path = Path(path)
    raw, sha256 = read_source(path)
    with guarded(path, "CSV table", WRITER):
        return _read(path, raw, sha256, sample_rate)


def _cells(path: Path, raw: bytes) -> tuple[str, list[tuple[str, str]]]:
    try:
        head = _header(raw)
    except UnicodeDecodeError:
        raise FdlabInputError(f"{path}: line 1: the header is not UTF-8 text; save the "
                              "table as UTF-8 CSV") from None
    if head is None:
        first = raw.split(b"\n", 1)[0][:60].decode("utf-8", "replace")
        raise FdlabInputError(
            f"{path}: line 1: expected a header of '<label> (<unit>)' cells separated by "
            f"commas, tabs or semicolons, found {first!r}; write the unit of every column "
            "in parentheses, e.g. 'Time (s),Force (N)'")
    return head


def _read(path: Path, raw: bytes, sha256: str, sample_rate: float | None) -> Record:
    import pandas as pd

    delim, cols = _cells(path, raw)
    labels = [label for label, _ in cols]
    for j, label in enumerate(labels):
        if not label:
            raise FdlabInputError(f"{path}: line 1, column {j + 1}: no label before "
                                  f"'({cols[j][1]})'; give every column a label")
        if labels.count(label) > 1:
            raise FdlabInputError(f"{path}: line 1: two columns are labelled {label!r}; give "
                                  "each column its own label")
    time_cols = [j for j, (_, u) in enumerate(cols) if u in TIME_UNITS]
    if len(time_cols) > 1:
        raise FdlabInputError(f"{path}: line 1: {len(time_cols)} time columns "
                              f"({', '.join(repr(labels[j]) for j in time_cols)}); keep one")
    try:
        with warnings.catch_warnings():  # a ragged row is refused below, by its line
            warnings.simplefilter("ignore", pd.errors.ParserWarning)
            frame = pd.read_csv(io.BytesIO(raw), sep=delim, header=0, dtype=np.float64,
                                encoding="utf-8-sig", skip_blank_lines=True,
                                engine="c", index_col=False)
    except (ValueError, pd.errors.ParserError) as exc:
        _locate(path, raw, delim, len(cols), exc)
        raise  # _locate always raises
    values = frame.to_numpy(dtype=float)
    # a header with a delimiter after its last cell gives one more, empty, column
    extra = values[:, len(cols):]
    if extra.size and np.isfinite(extra).any():
        row = int(np.argwhere(np.isfinite(extra))[0][0])
        raise FdlabInputError(f"{path}: line {_data_line(raw, row)}: more values than the "
                              f"header's {len(cols)} columns; the row is damaged")
    values = values[:, :len(cols)]
    if values.shape[0] < 2:
        raise FdlabInputError(f"{path}: {values.shape[0]} data row(s); a record needs at "
                              "least 2 samples")
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise FdlabInputError(f"{path}: line {_data_line(raw, int(row))}: column "
                              f"{labels[col]!r}: empty, NaN or infinite value; the record is "
                              "damaged: export it again")
    if time_cols:
        j = time_cols[0]
        t = values[:, j] * TIME_UNITS[cols[j][1]]
        fs = rate_from_time(path, f"column {labels[j]!r}", t, 2)
        if sample_rate is not None and not math.isclose(fs, sample_rate, rel_tol=RATE_RTOL):
            raise FdlabInputError(
                f"{path}: column {labels[j]!r}: the time column is sampled at {fs:.9g} Hz but "
                f"rig.toml [csv] sample_rate_hz says {sample_rate:g} Hz; correct rig.toml or "
                "remove the key")
        t0 = float(t[0])
    elif sample_rate is None:
        raise FdlabInputError(
            f"{path}: line 1: no time column (a column in s) and no sample rate; add a "
            "'Time (s)' column or [csv] sample_rate_hz to rig.toml")
    else:
        fs, t0 = float(sample_rate), 0.0
    channels = []
    for j, (label, unit) in enumerate(cols):
        if j in time_cols:
            continue
        channels.append(unit_channel(path, f"line 1, column {label!r}", label, len(channels) + 1,
                                     values[:, j], unit, quantum=_quantum(values[:, j])))
    return Record(source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay(t0, fs),
                  channels=tuple(channels), sha256=sha256,
                  format_detail=f"{'TSV' if delim == chr(9) else 'CSV'} table, {len(cols)} "
                                f"columns")


def _quantum(values: np.ndarray) -> float:
    """The resolution the numbers were written with: the smallest step between distinct
    values (0 when the column is constant), for the plateau search of clipping."""
    steps = np.diff(np.unique(values))
    return float(steps.min()) / 2 if steps.size else 0.0


def _data_line(raw: bytes, row: int) -> int:
    """The file line of data row ``row`` (0-based), blank lines counted as pandas skips
    them."""
    line, seen = 1, -1
    for line, text in enumerate(raw.split(b"\n")[1:], start=2):
        if text.strip(b"\r \t"):
            seen += 1
            if seen == row:
                return line
    return line


def _locate(path: Path, raw: bytes, delim: str, ncols: int, exc: Exception) -> None:
    """Refuse the first row that is ragged or not numeric, by its line."""
    sep = delim.encode()
    for line, text in enumerate(raw.split(b"\n")[1:], start=2):
        text = text.rstrip(b"\r")
        if not text.strip():
            continue
        if text.endswith(sep) and not raw.split(b"\n", 1)[0].rstrip(b"\r").endswith(sep):
            pass  # a delimiter after the last value where the header has none: ragged
        elif text.endswith(sep):
            text = text[:-1]
        cells = text.split(sep)
        if len(cells) != ncols:
            raise FdlabInputError(f"{path}: line {line}: {len(cells)} values but the header "
                                  f"has {ncols} columns; the row is damaged or a value holds "
                                  "the delimiter")
        for j, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                shown = cell[:30].decode("utf-8", "replace")
                raise FdlabInputError(
                    f"{path}: line {line}, column {j + 1}: {shown!r} is not a number; the "
                    "table must hold numbers only below its header row") from None
    detail = " ".join(str(exc).split())[:120]
    raise FdlabInputError(f"{path}: cannot be parsed as a table ({detail}); save it again as "
                          "CSV")
