"""Reader of SigLab's binary records (``.vos``, ``.vna``, ``.vsa``, ``.mat``): MAT-files.

The variable ``key`` says the layout (``docs/campaign-format.md``, "Binary records"):

* ``DSPt <vi>_1 file`` (version 1, MAT Level 4 or 5): flat arrays. ``TimeDat`` holds
  the volts of the channels ``TimeMap`` names, ``ChanStat`` / ``ChanLabel`` /
  ``EULabel`` describe them, ``TrigDelay`` is the trigger delay in samples.
* ``DSPt <vi>_2 file`` (version 2, MAT Level 5, SigLab 3.x on): the struct ``SLm``.
  ``SLm.clist`` lists the channels, ``SLm.scmeas(i)`` is indexed by channel *number*
  ``i`` (entries of channels outside ``clist`` exist and are empty), its ``tdmeas`` is
  the channel's time history in volts, ``eu_on_off`` / ``eu_val`` / ``eu_string`` its
  engineering units, ``fs_val`` its range; the trigger delay is
  ``round(SLm.tdxvec(1) * SampleRate)`` and ``SLm.ovld`` the overload status. The flat
  ``ChanStat`` / ``ChanLabel`` of the file, where present, must agree with the struct.

``<vi>`` is the instrument: ``vos`` (oscilloscope), ``vna`` (network analyzer) or
``vsa`` (spectrum analyzer); all three store the time history. The file is read once
with ``scipy.io.loadmat(squeeze_me=True, struct_as_record=False)``; a variable that
MATLAB held as a 1 x 1 array arrives as a scalar and a 1 x N one as a vector, so every
field is reshaped from its size, never from its squeezed shape. A channel with EU on is
converted to SI with its EU value and unit; a channel with EU off stays in volts.
"""

from __future__ import annotations

import datetime as _dt
import io
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from fdlab.checks import require_int, require_physical, require_range, require_real
from fdlab.errors import FdlabInputError
from fdlab.io.clipping import clipping_from_range
from fdlab.io.guard import describe, guarded
from fdlab.io.registry import content_check
from fdlab.io.source import read_source
from fdlab.record import Channel, Record
from fdlab.units import known_units, lookup_unit

FORMAT = "vos"
EXTENSIONS = (".vos", ".vna", ".vsa", ".mat")
DESCRIPTION = "SigLab MAT-file record, version 1 or 2 (vos, vna, vsa)"
WRITER = "SigLab"
#: the virtual instruments whose records hold time histories
INSTRUMENTS = ("vos", "vna", "vsa")
KEY_PATTERN = re.compile(r"DSPt (\w+)_(\d+) file")
SYSTEM_CLOCKS = (51200.0, 128000.0)
DECIMATIONS = (1, 2, 4, 10, 20, 40, 100, 200, 400, 1000)
#: SigLab channel numbers run from 1 to 16 (four 20-42 units chained)
MAX_CHANNEL = 16
REQUIRED_V1 = ("SampleRate", "ChanStat", "ChanLabel", "EULabel", "TrigDelay", "TimeMap",
               "TimeDat")
REQUIRED_V2 = ("SampleRate", "SLm")

#: Tvec / tdxvec must equal (TrigDelay + k) / SampleRate to a millionth of a sample
#: period: both are doubles computed from the same integers, so only rounding (1e-16
#: relative) separates them in a good file, while a wrong rate or delay is off by >= 1e-4
#: periods.
TVEC_ATOL_PERIODS = 1e-6

#: ``euscale_fac`` equals ``eu_val`` (EU on) or 1 (EU off) up to this relative
#: difference: SigLab copies the one double into the other, so a good file agrees
#: exactly; 1e-12 only forgives a decimal round trip through another tool.
EU_RTOL = 1e-12


def system_clock_for(sample_rate: float) -> float:
    """The SigLab base clock of which ``sample_rate`` is a permitted decimation."""
    for clk in SYSTEM_CLOCKS:
        if any(math.isclose(clk / d, sample_rate, rel_tol=1e-12) for d in DECIMATIONS):
            return clk
    raise ValueError(
        f"sample rate {sample_rate} Hz is not SystemClk/d for SystemClk in {SYSTEM_CLOCKS} "
        f"and d in {DECIMATIONS}"
    )


def siglab_rates() -> list[float]:
    """Every sample rate SigLab can record at, ``SystemClk / d``, ascending."""
    return sorted({clk / d for clk in SYSTEM_CLOCKS for d in DECIMATIONS})


@content_check
def is_vos(path: str | os.PathLike) -> bool:
    """True when ``path`` is a MAT-file (Level 4 or 5) holding a SigLab ``key``; never raises."""
    import scipy.io
    from scipy.io.matlab import matfile_version

    with open(path, "rb") as fh:
        matfile_version(fh)
        fh.seek(0)
        names = {entry[0] for entry in scipy.io.whosmat(fh)}
    return "key" in names


# ---- typed access to loadmat's values --------------------------------------------------

def _is_struct(value: Any) -> bool:
    return hasattr(value, "_fieldnames")


def _real_array(path: Path, name: str, value: Any) -> np.ndarray:
    """A numeric variable as a float array; refuse sparse, cell, struct, char, complex."""
    if hasattr(value, "nnz") or _is_struct(value) or isinstance(value, str):
        raise FdlabInputError(f"{path}: {name}: expected a real numeric array, got "
                              f"{describe(value)}")
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise FdlabInputError(f"{path}: {name}: complex values (a zoom record); record "
                              "again with zoom off")
    if arr.dtype.kind not in "biuf":
        raise FdlabInputError(f"{path}: {name}: expected a real numeric array, got "
                              f"{describe(value)}")
    return arr.astype(float, copy=False)


def _scalar(path: Path, name: str, value: Any) -> float:
    """A real, finite scalar variable."""
    arr = _real_array(path, name, value)
    if arr.size != 1:
        raise FdlabInputError(f"{path}: {name}: expected one number, got {arr.size} "
                              f"(shape {arr.shape})")
    return require_real(float(arr.reshape(-1)[0]), str(path), name)


def _text_rows(path: Path, name: str, value: Any) -> list[str]:
    """Rows of a MATLAB char matrix as Python strings (loadmat gives str or str array)."""
    if isinstance(value, str):
        return [value]
    arr = np.asarray(value) if not hasattr(value, "nnz") else None
    if arr is None or arr.dtype.kind != "U":
        raise FdlabInputError(f"{path}: {name}: expected a char matrix, got {describe(value)}")
    if arr.ndim == 2 and arr.dtype.itemsize == 4:  # N x W array of single characters
        return ["".join(row) for row in arr]
    return [str(s) for s in arr.reshape(-1)]


def _text(path: Path, name: str, value: Any) -> str:
    """A char field of a struct; ``""`` for MATLAB's empty ``[]`` (an empty entry)."""
    if isinstance(value, str):
        return value
    arr = np.asarray(value) if not (hasattr(value, "nnz") or _is_struct(value)) else None
    if arr is not None and arr.size == 0:
        return ""
    if arr is None or arr.dtype.kind != "U" or arr.size != 1:
        raise FdlabInputError(f"{path}: {name}: expected text, got {describe(value)}")
    return str(arr.reshape(-1)[0])


def _label(text: str) -> str:
    """A SigLab label: the text before the first ``~``, without surrounding blanks."""
    return text.split("~", 1)[0].strip()


def _channel_number(path: Path, name: str, value: float) -> int:
    return require_int(value, str(path), name, 1, MAX_CHANNEL)


def _load(path: Path) -> tuple[dict, str, int]:
    import scipy.io

    raw, sha256 = read_source(path)
    try:
        mat = scipy.io.loadmat(io.BytesIO(raw), chars_as_strings=True, squeeze_me=True,
                               struct_as_record=False)
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - scipy raises many types for a bad file
        raise FdlabInputError(
            f"{path}: not a readable MAT-file ({type(exc).__name__}: {exc}); the file is "
            "likely truncated or not a SigLab record - copy it again from the rig PC"
        ) from None
    # loadmat gives a Level 5 file's header as "__header__" and a Level 4 file none;
    # asking matfile_version as well would parse the header a second time
    return mat, sha256, 5 if "__header__" in mat else 4


def _key(path: Path, mat: dict) -> tuple[str, str, int]:
    """(key text, instrument, version) of a SigLab record."""
    if "key" not in mat:
        raise FdlabInputError(f"{path}: variable 'key' is missing; this is not a SigLab "
                              "record (SigLab writes key = 'DSPt <vi>_<version> file')")
    try:
        key = _text_rows(path, "key", mat["key"])[0].strip()
    except (FdlabInputError, IndexError):
        key = describe(mat["key"])
    m = KEY_PATTERN.fullmatch(key)
    if m is None or m.group(1) not in INSTRUMENTS or m.group(2) not in ("1", "2"):
        raise FdlabInputError(
            f"{path}: key: {key!r} is not a SigLab record key (expected 'DSPt <vi>_1 file' "
            f"or 'DSPt <vi>_2 file' with <vi> one of {', '.join(INSTRUMENTS)})"
        )
    return key, m.group(1), int(m.group(2))


def _require(path: Path, mat: dict, names: tuple[str, ...], version: int) -> None:
    for name in names:
        if name not in mat:
            raise FdlabInputError(
                f"{path}: variable {name!r} is missing; this is not a complete version-"
                f"{version} SigLab record - export it again"
            )


# ---- the parts both versions share -----------------------------------------------------

def _sample_rate(path: Path, mat: dict) -> float:
    fs = require_physical("sample_rate_hz", _scalar(path, "SampleRate", mat["SampleRate"]),
                          f"{path}: SampleRate")
    if "SystemClk" in mat:
        clk = _scalar(path, "SystemClk", mat["SystemClk"])
        if not any(math.isclose(clk / d, fs, rel_tol=1e-12) for d in DECIMATIONS):
            raise FdlabInputError(
                f"{path}: SampleRate: {fs:g} Hz is not SystemClk/d (SystemClk {clk:g} Hz, "
                f"d in {DECIMATIONS})"
            )
    return fs


def _refuse_zoom(path: Path, name: str, value: Any) -> None:
    centre = _scalar(path, name, value)
    if centre != 0:
        raise FdlabInputError(
            f"{path}: {name}: {centre:g} Hz is non-zero: zoom was on and the time data are "
            "complex; record again with zoom off"
        )


def _check_time_vector(path: Path, name: str, vec: np.ndarray, fs: float, trig: int,
                       tdl: int) -> None:
    """``vec`` must be ``(trig + k) / fs`` for ``k = 0 .. tdl-1`` (TVEC_ATOL_PERIODS)."""
    expected = np.arange(trig, trig + tdl) / fs
    dev = np.abs(vec - expected) if vec.size == tdl else None
    if dev is None or (tdl and not dev.max() <= TVEC_ATOL_PERIODS / fs):
        raise FdlabInputError(
            f"{path}: {name} does not match SampleRate {fs:g} Hz and trigger delay {trig} "
            f"({vec.size} instants from {vec[:1].tolist()} s, expected {tdl} from "
            f"{expected[:1].tolist()} s)"
        )


class _ChanTable:
    """The flat ``ChanStat`` / ``ChanLabel`` / ``EULabel`` tables, one row per channel."""

    def __init__(self, path: Path, mat: dict) -> None:
        with guarded(path, "ChanStat"):
            stat = _real_array(path, "ChanStat", mat["ChanStat"])
            if stat.ndim == 1 and stat.size in (5, 6):  # one channel, squeezed
                stat = stat.reshape(1, -1)
            if stat.ndim != 2 or stat.shape[1] not in (5, 6):
                raise FdlabInputError(f"{path}: ChanStat: expected NCH x 5 (or x 6), got "
                                      f"shape {stat.shape}")
            if not np.isfinite(stat[:, :5]).all():
                raise FdlabInputError(f"{path}: ChanStat: NaN or Inf in the channel table")
            self.numbers = [_channel_number(path, f"ChanStat row {r + 1} channel number", n)
                            for r, n in enumerate(stat[:, 0].tolist())]
            for r, (eu_on, overload) in enumerate(stat[:, [1, 3]].tolist()):
                require_int(eu_on, str(path), f"ChanStat row {r + 1} EU on (column 2)", 0, 1)
                require_int(overload, str(path), f"ChanStat row {r + 1} overload (column 4)",
                            0, 1)
        self.stat = stat
        with guarded(path, "ChanLabel"):
            self.labels = [_label(t) for t in _text_rows(path, "ChanLabel", mat["ChanLabel"])]
        with guarded(path, "EULabel"):
            self.units = [_label(t) for t in _text_rows(path, "EULabel", mat["EULabel"])]

    def row_of(self, number: int) -> int | None:
        hit = [r for r, n in enumerate(self.numbers) if n == number]
        return hit[0] if len(hit) == 1 else None


def _make_channel(path: Path, number: int, label: str, volts: np.ndarray, eu_on: bool,
                  eu_value: float, unit: str, vrng: float, overload: bool, peak: float,
                  where: str, unit_field: str = "EULabel") -> Channel:
    """A :class:`Channel` in SI (EU on) or volts (EU off), its range and clipping checked."""
    if not (math.isfinite(vrng) and vrng > 0):
        raise FdlabInputError(f"{path}: {where}: channel {label!r} has range {vrng} V; "
                              "expected a positive number of volts")
    if eu_on:
        known = lookup_unit(unit)
        if known is None or known[0] == "voltage":
            raise FdlabInputError(
                f"{path}: {unit_field}: channel {label!r} has unknown unit {unit!r}; known "
                f"units are {known_units()}"
            )
        if not (math.isfinite(eu_value) and eu_value != 0):
            raise FdlabInputError(f"{path}: {where}: channel {label!r} has EU value "
                                  f"{eu_value}; expected non-zero units per volt")
        quantity, factor = known[0], eu_value * known[1]
    else:
        quantity, factor, eu_value = "voltage", 1.0, 1.0
    return Channel(
        label=label, number=number,
        data=volts * factor if factor != 1.0 else volts.copy(),
        quantity=quantity, source_unit=unit if eu_on else "V", eu_on=bool(eu_on),
        eu_value=float(eu_value), scale_to_si=float(factor), vrng=float(vrng),
        overload=bool(overload), clipping=clipping_from_range(volts, vrng, peak),
        sensitivity_source="file" if eu_on else "none",
    )


def _peaks(columns: list[np.ndarray]) -> list[float]:
    """max |v| of every channel (the clipping search of a channel whose peak stays inside
    its range ends there). NaN when a channel holds a NaN, inf when it holds an Inf: the
    finiteness check reads the peaks instead of scanning the samples again. Reduced per
    contiguous column (a C-ordered TDL x N matrix reduced along axis 0 is ~25x slower)."""
    return [max(float(c.max()), -float(c.min())) if c.size else 0.0 for c in columns]


def _refuse_non_finite(path: Path, name: str, columns: list[np.ndarray], labels: list[str],
                       peaks: list[float]) -> None:
    for col, (c, peak) in enumerate(zip(columns, peaks, strict=True)):
        if not math.isfinite(peak):
            bad = ~np.isfinite(c)
            n_bad = int(sum(int((~np.isfinite(x)).sum()) for x in columns))
            raise FdlabInputError(
                f"{path}: {name}: {n_bad} NaN/Inf samples (first in channel "
                f"{labels[col]!r}, sample {int(np.argmax(bad))}); the record is damaged"
            )


def _timestamp(path: Path, mat: dict) -> str:
    """``vi_timestamp`` ([Y M D h m s], MATLAB clock) as ISO 8601, or ``""`` when absent."""
    if "vi_timestamp" not in mat:
        return ""
    with guarded(path, "vi_timestamp"):
        v = _real_array(path, "vi_timestamp", mat["vi_timestamp"]).reshape(-1).tolist()
        if len(v) != 6:
            raise FdlabInputError(f"{path}: vi_timestamp: expected 6 numbers [Y M D h m s], "
                                  f"got {len(v)}")
        where = str(path)
        y, mo, d, h, mi = (require_int(x, where, f"vi_timestamp {what}")
                           for x, what in zip(v[:5], ("year", "month", "day", "hour", "minute"),
                                              strict=True))
        sec = require_range(v[5], where, "vi_timestamp seconds", 0.0, 61.0, low_open=False)
        try:
            when = _dt.datetime(y, mo, d, h, mi) + _dt.timedelta(seconds=sec)
        except (ValueError, OverflowError) as exc:
            raise FdlabInputError(f"{path}: vi_timestamp: {v} is not a date and time "
                                  f"({exc})") from None
        return when.isoformat()


def _optional_text(path: Path, mat: dict, name: str) -> str:
    if name not in mat:
        return ""
    with guarded(path, name):
        rows = _text_rows(path, name, mat[name])
        return rows[0].strip() if rows else ""


def _out_f1(path: Path, mat: dict) -> float:
    if "OutF1" not in mat:
        return math.nan
    return require_physical("excitation_hz", _scalar(path, "OutF1", mat["OutF1"]),
                            f"{path}: OutF1")


# ---- the two layouts -------------------------------------------------------------------

def read_vos(path: str | os.PathLike) -> Record:
    """Read a SigLab binary record, version 1 or 2.

    Parameters
    ----------
    path : path-like
        MAT-file (``.vos``, ``.vna``, ``.vsa``, ``.mat``) written by a SigLab VI.

    Returns
    -------
    Record
        EU-on channels in SI, EU-off channels in volts; clipping found in the samples
        (``|v| >= Vrng (1 - 1e-4)``) and the analyzer's overload flags.

    Raises
    ------
    FdlabInputError
        For any departure from the format, naming the file and the variable.
    """
    path = Path(path)
    mat, sha256, level = _load(path)
    key, vi, version = _key(path, mat)
    with guarded(path, f"{key} record"):
        if version == 1:
            return _read_v1(path, mat, sha256, level, key)
        if level != 5:  # pragma: no cover - Level 4 cannot hold the SLm struct
            raise FdlabInputError(f"{path}: key: {key!r} in a MAT Level 4 file")
        return _read_v2(path, mat, sha256, key)


def _common(path: Path, mat: dict) -> dict:
    """Record fields both layouts take from the flat variables."""
    return dict(acquired=_timestamp(path, mat), out_function=_optional_text(path, mat,
                "OutFunction"), out_f1=_out_f1(path, mat))


def _read_v1(path: Path, mat: dict, sha256: str, level: int, key: str) -> Record:
    _require(path, mat, REQUIRED_V1, 1)
    fs = _sample_rate(path, mat)
    if "CenterFreq" in mat:
        _refuse_zoom(path, "CenterFreq", mat["CenterFreq"])
    trig_delay = require_int(_scalar(path, "TrigDelay", mat["TrigDelay"]), str(path),
                             "TrigDelay", -2**31, 2**31)
    table = _ChanTable(path, mat)
    with guarded(path, "TimeMap"):
        timemap = [_channel_number(path, f"TimeMap entry {i + 1}", n) for i, n in
                   enumerate(_real_array(path, "TimeMap", mat["TimeMap"]).reshape(-1).tolist())]
    with guarded(path, "TimeDat"):
        data = _real_array(path, "TimeDat", mat["TimeDat"])
        if data.ndim < 2:  # squeezed: one channel (TDL x 1) or one sample (1 x NTDI)
            data = data.reshape(-1, 1) if len(timemap) == 1 else data.reshape(1, -1)
        if data.ndim != 2:
            raise FdlabInputError(f"{path}: TimeDat: expected a TDL x NTDI matrix, got shape "
                                  f"{data.shape}")
    tdl, ntdi = data.shape
    counts = {"ChanStat": len(table.numbers), "ChanLabel": len(table.labels),
              "EULabel": len(table.units), "TimeMap": len(timemap), "TimeDat": ntdi}
    if len(set(counts.values())) != 1:
        detail = ", ".join(f"{k} {v}" for k, v in counts.items())
        raise FdlabInputError(f"{path}: channel counts disagree ({detail}); the record is "
                              "inconsistent - export it again")
    for r, label in enumerate(table.labels):
        if not label:
            raise FdlabInputError(f"{path}: ChanLabel: row {r + 1} (channel "
                                  f"{table.numbers[r]}) has no label; give each channel a "
                                  "label in SigLab and save again")
    rows = []
    for col, n in enumerate(timemap):
        r = table.row_of(n)
        if r is None:
            raise FdlabInputError(
                f"{path}: TimeMap: column {col + 1} is channel {n}, which appears "
                f"{table.numbers.count(n)} times in ChanStat column 1 (channels "
                f"{table.numbers})"
            )
        rows.append(r)
    if "Tvec" in mat:
        with guarded(path, "Tvec"):
            tvec = _real_array(path, "Tvec", mat["Tvec"]).reshape(-1)
            _check_time_vector(path, "Tvec", tvec, fs, trig_delay, tdl)
    columns = [data[:, col] for col in range(ntdi)]  # contiguous: MATLAB is column-major
    peaks = _peaks(columns)
    _refuse_non_finite(path, "TimeDat", columns, [table.labels[r] for r in rows], peaks)
    channels = []
    for col, r in enumerate(rows):
        number, eu_on, eu_value, overload, vrng = table.stat[r, :5].tolist()
        channels.append(_make_channel(
            path, int(number), table.labels[r], columns[col], bool(eu_on), eu_value,
            table.units[r], vrng, bool(overload), peaks[col], "ChanStat"))
    return Record(source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay,
                  channels=tuple(channels), sha256=sha256,
                  format_detail=f"MAT level {level}, {key}", **_common(path, mat))


def _field(path: Path, struct: Any, owner: str, name: str, default: Any = KeyError) -> Any:
    """``struct.name``; a missing field refused naming it (unless a default is given)."""
    if name in struct._fieldnames:
        return getattr(struct, name)
    if default is KeyError:
        raise FdlabInputError(f"{path}: {owner}.{name} is missing; this is not a complete "
                              "version-2 SigLab record - export it again")
    return default


def _struct_entries(path: Path, name: str, value: Any) -> list[Any]:
    """A struct array as a list of structs (loadmat squeezes a 1 x 1 one to the struct)."""
    if _is_struct(value):
        return [value]
    arr = np.asarray(value) if not (hasattr(value, "nnz") or isinstance(value, str)) else None
    if arr is None or arr.dtype.kind != "O" or not all(_is_struct(e) for e in arr.flat):
        raise FdlabInputError(f"{path}: {name}: expected a struct array indexed by channel "
                              f"number, got {describe(value)}")
    return list(arr.reshape(-1, order="F"))


def _read_v2(path: Path, mat: dict, sha256: str, key: str) -> Record:
    _require(path, mat, REQUIRED_V2, 2)
    fs = _sample_rate(path, mat)
    if "CenterFreq" in mat:
        _refuse_zoom(path, "CenterFreq", mat["CenterFreq"])
    slm = mat["SLm"]
    if not _is_struct(slm):
        raise FdlabInputError(f"{path}: SLm: expected SigLab's measurement struct, got "
                              f"{describe(slm)}")
    zoomcf = _field(path, slm, "SLm", "zoomcf", None)
    if zoomcf is not None and np.size(zoomcf):
        _refuse_zoom(path, "SLm.zoomcf", zoomcf)
    with guarded(path, "SLm.clist"):
        values = _real_array(path, "SLm.clist", _field(path, slm, "SLm", "clist"))
        clist = [_channel_number(path, "SLm.clist", n) for n in values.reshape(-1).tolist()]
        if not clist or len(set(clist)) != len(clist):
            raise FdlabInputError(f"{path}: SLm.clist: {clist} must list each active channel "
                                  "once")
    with guarded(path, "SLm.scmeas"):
        scmeas = _struct_entries(path, "SLm.scmeas", _field(path, slm, "SLm", "scmeas"))
    with guarded(path, "SLm.ovld"):
        ovld = _real_array(path, "SLm.ovld", _field(path, slm, "SLm", "ovld", np.zeros(0)))
        # 0 = no overload, otherwise the channel numbers; empty = not reported
        overloaded = ({_channel_number(path, "SLm.ovld", n) for n in ovld.reshape(-1).tolist()
                       if n != 0} if ovld.size else None)
    table = None
    if all(name in mat for name in ("ChanStat", "ChanLabel", "EULabel")):
        table = _ChanTable(path, mat)

    # the time histories, channel by channel number
    volts, entries = [], []
    for n in clist:
        if n > len(scmeas):
            raise FdlabInputError(f"{path}: SLm.scmeas has {len(scmeas)} entries, none for "
                                  f"channel {n} of SLm.clist {clist}")
        entry = scmeas[n - 1]
        name = f"SLm.scmeas({n}).tdmeas"
        with guarded(path, name):
            td = _real_array(path, name, _field(path, entry, f"SLm.scmeas({n})", "tdmeas"))
            if td.ndim == 2 and 1 in td.shape:  # row or column
                td = td.reshape(-1)
            if td.ndim > 1:
                raise FdlabInputError(f"{path}: {name}: expected a row or column of samples, "
                                      f"got shape {td.shape}")
        volts.append(td.reshape(-1))
        entries.append(entry)
    empty = [n for n, v in zip(clist, volts, strict=True) if v.size == 0]
    if len(empty) == len(clist):
        raise FdlabInputError(f"{path}: SLm.scmeas(i).tdmeas: empty for every channel of "
                              f"SLm.clist {clist}: this is a spectrum file without a time "
                              "history; save the time data (or use the oscilloscope VI)")
    if empty:
        raise FdlabInputError(f"{path}: SLm.scmeas({empty[0]}).tdmeas: empty, but channel "
                              f"{empty[0]} is in SLm.clist {clist}; the record is incomplete")
    with guarded(path, "SLm.tdxvec"):
        tdxvec = _real_array(path, "SLm.tdxvec", _field(path, slm, "SLm", "tdxvec")).reshape(-1)
    lengths = {n: v.size for n, v in zip(clist, volts, strict=True)}
    bad = {n: k for n, k in lengths.items() if k != tdxvec.size}
    if bad:
        n = next(iter(bad))
        raise FdlabInputError(f"{path}: SLm.scmeas({n}).tdmeas: {bad[n]} samples, but "
                              f"SLm.tdxvec has {tdxvec.size} instants (channel lengths "
                              f"{lengths})")
    tdl = tdxvec.size
    if not tdl:
        raise FdlabInputError(f"{path}: SLm.tdxvec is empty: the record holds no samples")
    t0 = require_real(float(tdxvec[0]), str(path), "SLm.tdxvec(1)")
    trig_delay = require_int(round(t0 * fs), str(path), "trigger delay round(SLm.tdxvec(1) "
                             "* SampleRate)", -2**31, 2**31)
    with guarded(path, "SLm.tdxvec"):
        _check_time_vector(path, "SLm.tdxvec", tdxvec, fs, trig_delay, tdl)
    volts = [np.ascontiguousarray(v) for v in volts]
    specs = [_v2_channel(path, n, entry, table, overloaded)
             for n, entry in zip(clist, entries, strict=True)]
    peaks = _peaks(volts)
    _refuse_non_finite(path, "SLm.scmeas(i).tdmeas", volts, [s["label"] for s in specs], peaks)
    channels = [_make_channel(path, volts=v, peak=peak, **spec)
                for v, peak, spec in zip(volts, peaks, specs, strict=True)]
    return Record(source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay,
                  channels=tuple(channels), sha256=sha256,
                  format_detail=f"MAT level 5, {key}", **_common(path, mat))


def _v2_channel(path: Path, n: int, entry: Any, table: _ChanTable | None,
                overloaded: set[int] | None) -> dict:
    """The description of channel ``n`` from ``SLm.scmeas(n)``, checked against the flat
    channel table where the file has one."""
    owner = f"SLm.scmeas({n})"
    where = str(path)
    with guarded(path, f"{owner}.label"):
        label = _label(_text(path, f"{owner}.label", _field(path, entry, owner, "label", "")))
    with guarded(path, f"{owner}.eu_on_off"):
        eu_on = require_int(_scalar(path, f"{owner}.eu_on_off",
                                    _field(path, entry, owner, "eu_on_off")),
                            where, f"{owner}.eu_on_off", 0, 1) == 1
    with guarded(path, f"{owner}.eu_val"):
        eu_val = _scalar(path, f"{owner}.eu_val", _field(path, entry, owner, "eu_val"))
    with guarded(path, f"{owner}.eu_string"):
        unit = _label(_text(path, f"{owner}.eu_string", _field(path, entry, owner,
                                                                "eu_string", "")))
    with guarded(path, f"{owner}.fs_val"):
        vrng = _scalar(path, f"{owner}.fs_val", _field(path, entry, owner, "fs_val"))
    with guarded(path, f"{owner}.euscale_fac"):
        fac = _field(path, entry, owner, "euscale_fac", None)
        if fac is not None and np.size(fac):
            fac = _scalar(path, f"{owner}.euscale_fac", fac)
            rule = eu_val if eu_on else 1.0
            if not math.isclose(fac, rule, rel_tol=EU_RTOL):
                raise FdlabInputError(
                    f"{path}: {owner}.euscale_fac: channel {n} ({label!r}) has scale factor "
                    f"{fac:g} but EU is {'on' if eu_on else 'off'}, so it must be "
                    f"{'eu_val ' if eu_on else ''}{rule:g}; the record is inconsistent"
                )
    overload = False if overloaded is None else n in overloaded
    r = table.row_of(n) if table is not None else None
    if r is not None:
        flat_label = table.labels[r] if r < len(table.labels) else ""
        # ChanLabel holds 19 characters and the '~': a longer struct label is cut there
        if not (label == flat_label or (len(flat_label) >= 19 and label.startswith(flat_label))):
            raise FdlabInputError(f"{path}: channel {n}: {owner}.label {label!r} disagrees "
                                  f"with ChanLabel {flat_label!r}; the record is inconsistent")
        stat_on = table.stat[r, 1] != 0
        if stat_on != eu_on:
            raise FdlabInputError(
                f"{path}: channel {n} ({label!r}): {owner}.eu_on_off {int(eu_on)} disagrees "
                f"with ChanStat EU on {int(stat_on)}; the record is inconsistent")
        if eu_on and not math.isclose(table.stat[r, 2], eu_val, rel_tol=EU_RTOL):
            raise FdlabInputError(
                f"{path}: channel {n} ({label!r}): {owner}.eu_val {eu_val:g} disagrees with "
                f"ChanStat EU value {table.stat[r, 2]:g}; the record is inconsistent")
        if overloaded is None:  # SLm.ovld not reported by this VI: the flat table's flag
            overload = bool(table.stat[r, 3])
    if not label:
        raise FdlabInputError(f"{path}: {owner}.label: channel {n} has no label; give "
                              "each channel a label in SigLab and save again")
    return dict(number=n, label=label, eu_on=eu_on, eu_value=eu_val, unit=unit, vrng=vrng,
                overload=overload, where=owner, unit_field=f"{owner}.eu_string")
