"""Reader of SigLab ``.vos`` records: MATLAB MAT-files, Level 5 and Level 4.

Variables and their meaning are fixed by ``shared/siglab-export.md`` section 1.
``TimeDat`` holds volts at the analyzer input; a channel with EU on is converted to
SI with its EU value and ``EULabel``; a channel with EU off stays in volts.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np
import scipy.io
from scipy.io.matlab import matfile_version

from fdlab.errors import FdlabInputError
from fdlab.io.clipping import clipping_from_range
from fdlab.io.source import read_source
from fdlab.record import Channel, Record
from fdlab.units import known_units, lookup_unit

FORMAT = "vos"
EXTENSIONS = (".vos", ".mat")
KEYS = {"DSPt vos_2 file": 5, "DSPt vos_1 file": 4}
SYSTEM_CLOCKS = (51200.0, 128000.0)
DECIMATIONS = (1, 2, 4, 10, 20, 40, 100, 200, 400, 1000)
REQUIRED = ("key", "SampleRate", "ChanStat", "ChanLabel", "EULabel", "TrigDelay",
            "TimeMap", "TimeDat")

#: Tvec must equal (TrigDelay + k) / SampleRate to a millionth of a sample period:
#: both are doubles computed from the same integers, so only rounding (1e-16 relative)
#: separates them in a good file, while a wrong rate or delay is off by >= 1e-4 periods.
TVEC_ATOL_PERIODS = 1e-6


def system_clock_for(sample_rate: float) -> float:
    """The SigLab base clock of which ``sample_rate`` is a permitted decimation."""
    for clk in SYSTEM_CLOCKS:
        if any(math.isclose(clk / d, sample_rate, rel_tol=1e-12) for d in DECIMATIONS):
            return clk
    raise ValueError(
        f"sample rate {sample_rate} Hz is not SystemClk/d for SystemClk in {SYSTEM_CLOCKS} "
        f"and d in {DECIMATIONS}"
    )


def is_vos(path: str | os.PathLike) -> bool:
    """True when ``path`` is a MAT-file (Level 4 or 5) holding a SigLab ``key``; never raises."""
    try:
        with open(path, "rb") as fh:
            matfile_version(fh)
            fh.seek(0)
            names = {entry[0] for entry in scipy.io.whosmat(fh)}
        return "key" in names
    except Exception:  # noqa: BLE001 - a check, by contract it never raises
        return False


def _text_rows(value: np.ndarray) -> list[str]:
    """Rows of a MATLAB char matrix as Python strings (both loadmat layouts)."""
    arr = np.asarray(value)
    if arr.dtype.kind != "U":
        raise TypeError("not a char array")
    if arr.ndim == 2 and arr.dtype.itemsize == 4:  # N x W array of single characters
        return ["".join(row) for row in arr]
    return [str(s) for s in arr.reshape(-1)]


def _label(text: str) -> str:
    """A SigLab label: the text before the first ``~``, without surrounding blanks."""
    return text.split("~", 1)[0].strip()


def _scalar(path: Path, mat: dict, name: str) -> float:
    arr = np.asarray(mat[name])
    if arr.size != 1 or arr.dtype.kind not in "iuf":
        raise FdlabInputError(
            f"{path}: {name}: expected a real scalar, got shape {arr.shape} of {arr.dtype}"
        )
    return float(arr.reshape(-1)[0])


def _load(path: Path) -> tuple[dict, str, int]:
    raw, sha256 = read_source(path)
    try:
        mat = scipy.io.loadmat(io.BytesIO(raw), chars_as_strings=True, squeeze_me=False)
    except Exception as exc:  # noqa: BLE001 - scipy raises many types for a bad file
        raise FdlabInputError(
            f"{path}: not a readable MAT-file ({type(exc).__name__}: {exc}); the file is "
            "likely truncated or not a SigLab record - copy it again from the rig PC"
        ) from None
    # loadmat gives a Level 5 file's header as "__header__" and a Level 4 file none;
    # asking matfile_version as well would parse the header a second time
    return mat, sha256, 5 if "__header__" in mat else 4


def read_vos(path: str | os.PathLike) -> Record:
    """Read a SigLab ``.vos``/``.mat`` record.

    Parameters
    ----------
    path : path-like
        MAT-file, Level 4 or 5, with the variables of ``siglab-export.md`` section 1.

    Returns
    -------
    Record
        EU-on channels in SI, EU-off channels in volts; clipping found in the samples
        (``|v| >= Vrng (1 - 1e-4)``) and the overload flag of ``ChanStat`` column 4.

    Raises
    ------
    FdlabInputError
        For any departure from the format, naming the file and the variable.
    """
    path = Path(path)
    mat, sha256, level = _load(path)
    for name in REQUIRED:
        if name not in mat:
            raise FdlabInputError(
                f"{path}: variable {name!r} is missing; this is not a complete SigLab "
                "VOS record - export it again"
            )
    try:
        key = _text_rows(mat["key"])[0].strip()
    except (TypeError, IndexError):
        key = repr(mat["key"])
    if key not in KEYS:
        raise FdlabInputError(
            f"{path}: key: {key!r} is not a SigLab VOS file check (expected one of "
            f"{', '.join(map(repr, KEYS))})"
        )

    fs = _scalar(path, mat, "SampleRate")
    if not (math.isfinite(fs) and fs > 0):
        raise FdlabInputError(f"{path}: SampleRate: {fs} is not a positive sample rate")
    if "SystemClk" in mat:
        clk = _scalar(path, mat, "SystemClk")
        if not any(math.isclose(clk / d, fs, rel_tol=1e-12) for d in DECIMATIONS):
            raise FdlabInputError(
                f"{path}: SampleRate: {fs:g} Hz is not SystemClk/d (SystemClk {clk:g} Hz, "
                f"d in {DECIMATIONS})"
            )
    if "CenterFreq" in mat and _scalar(path, mat, "CenterFreq") != 0:
        raise FdlabInputError(
            f"{path}: CenterFreq: {_scalar(path, mat, 'CenterFreq'):g} Hz is non-zero: zoom "
            "was on and TimeDat is complex; record again with zoom off"
        )
    trig = _scalar(path, mat, "TrigDelay")
    if trig != round(trig):
        raise FdlabInputError(f"{path}: TrigDelay: {trig} is not a whole number of samples")
    trig_delay = int(round(trig))

    data = np.asarray(mat["TimeDat"])
    if np.iscomplexobj(data):
        raise FdlabInputError(
            f"{path}: TimeDat: complex samples (zoom record); record again with zoom off"
        )
    if data.ndim != 2 or data.dtype.kind not in "iuf":
        raise FdlabInputError(f"{path}: TimeDat: expected a real TDL x NTDI matrix, got "
                              f"shape {data.shape} of {data.dtype}")
    data = data.astype(float, copy=False)
    tdl, ntdi = data.shape

    chanstat = np.asarray(mat["ChanStat"], dtype=float)
    if chanstat.ndim != 2 or chanstat.shape[1] not in (5, 6):
        raise FdlabInputError(
            f"{path}: ChanStat: expected NCH x 5 (or x 6), got shape {chanstat.shape}"
        )
    try:
        labels = [_label(t) for t in _text_rows(mat["ChanLabel"])]
        units = [_label(t) for t in _text_rows(mat["EULabel"])]
    except TypeError:
        raise FdlabInputError(f"{path}: ChanLabel/EULabel: expected char matrices") from None
    timemap = np.asarray(mat["TimeMap"], dtype=float).reshape(-1)
    counts = {"ChanStat": chanstat.shape[0], "ChanLabel": len(labels), "EULabel": len(units),
              "TimeMap": timemap.size, "TimeDat": ntdi}
    if len(set(counts.values())) != 1:
        detail = ", ".join(f"{k} {v}" for k, v in counts.items())
        raise FdlabInputError(f"{path}: channel counts disagree ({detail}); the record is "
                              "inconsistent - export it again")
    numbers = chanstat[:, 0].tolist()
    rows = []
    for col, n in enumerate(timemap.tolist()):
        hit = [r for r, m in enumerate(numbers) if m == n]
        if len(hit) != 1:
            raise FdlabInputError(
                f"{path}: TimeMap: column {col + 1} is channel {n:g}, which appears "
                f"{len(hit)} times in ChanStat column 1 (channels {numbers})"
            )
        rows.append(hit[0])

    if "Tvec" in mat:
        tvec = np.asarray(mat["Tvec"], dtype=float).reshape(-1)
        expected = np.arange(trig_delay, trig_delay + tdl) / fs
        dev = tvec - expected if tvec.size == tdl else None
        if dev is not None:
            np.abs(dev, out=dev)  # in place: no second temporary
        if dev is None or (tdl and not dev.max() <= TVEC_ATOL_PERIODS / fs):
            raise FdlabInputError(
                f"{path}: Tvec does not match SampleRate {fs:g} Hz and TrigDelay {trig_delay} "
                f"({tvec.size} instants from {tvec[:1].tolist()} s, expected {tdl} from "
                f"{expected[0]:g} s)"
            )
    if not np.isfinite(data).all():
        bad = ~np.isfinite(data)
        row, col = np.argwhere(bad)[0]
        raise FdlabInputError(
            f"{path}: TimeDat: {int(bad.sum())} NaN/Inf samples (first in channel "
            f"{labels[rows[col]]!r}, sample {row}); the record is damaged"
        )

    # max |v| of every column in two reductions: the clipping search of a channel whose
    # peak stays inside its range ends there
    peaks = (np.maximum(data.max(axis=0), -data.min(axis=0)) if tdl
             else np.zeros(ntdi)).tolist()
    channels = []
    for col, r in enumerate(rows):
        number, eu_on, eu_value, overload, vrng = chanstat[r, :5]
        label, unit = labels[r], units[r]
        volts = data[:, col]
        if not (math.isfinite(vrng) and vrng > 0):
            raise FdlabInputError(f"{path}: ChanStat: channel {label!r} has range Vrng "
                                  f"{vrng} V; expected a positive number of volts")
        if eu_on:
            known = lookup_unit(unit)
            if known is None or known[0] == "voltage":
                raise FdlabInputError(
                    f"{path}: EULabel: channel {label!r} has unknown unit {unit!r}; known "
                    f"units are {known_units()}"
                )
            if not (math.isfinite(eu_value) and eu_value != 0):
                raise FdlabInputError(f"{path}: ChanStat: channel {label!r} has EU value "
                                      f"{eu_value}; expected non-zero units per volt")
            quantity, factor = known[0], eu_value * known[1]
        else:
            quantity, factor, eu_value = "voltage", 1.0, 1.0
        channels.append(Channel(
            label=label, number=int(number),
            data=volts * factor if factor != 1.0 else volts.copy(),
            quantity=quantity, source_unit=unit if eu_on else "V", eu_on=bool(eu_on),
            eu_value=float(eu_value), scale_to_si=float(factor), vrng=float(vrng),
            overload=bool(overload), clipping=clipping_from_range(volts, vrng, peaks[col]),
            sensitivity_source="file" if eu_on else "none",
        ))

    return Record(
        source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay,
        channels=tuple(channels), sha256=sha256,
        format_detail=f"MAT level {level}", acquired=_timestamp(mat),
        out_function=_optional_text(mat, "OutFunction"),
        out_f1=_scalar(path, mat, "OutF1") if "OutF1" in mat else math.nan,
    )


def _optional_text(mat: dict, name: str) -> str:
    try:
        return _text_rows(mat[name])[0].strip() if name in mat else ""
    except (TypeError, IndexError):
        return ""


def _timestamp(mat: dict) -> str:
    """``vi_timestamp`` ([Y M D h m s], MATLAB clock) as ISO 8601, or ``""``."""
    if "vi_timestamp" not in mat:
        return ""
    v = np.asarray(mat["vi_timestamp"], dtype=float).reshape(-1).tolist()
    if len(v) != 6 or not all(map(math.isfinite, v)):
        return ""
    sec = v[5]
    whole = int(sec)
    return (f"{int(v[0]):04d}-{int(v[1]):02d}-{int(v[2]):02d}T{int(v[3]):02d}:{int(v[4]):02d}:"
            f"{whole:02d}" + (f".{round((sec - whole) * 1e6):06d}" if sec != whole else ""))
