"""Pieces the readers of other rigs' formats (CSV, TDMS, UFF58) share.

Those formats carry a channel's samples in engineering units with a unit text, and
neither an EU value nor an input range nor an overload flag: a channel is built from
its label, unit and samples (:func:`unit_channel`), clipping looked for as plateaus at
its extremes, as for a SigLab text export.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fdlab.checks import require_physical
from fdlab.errors import FdlabInputError
from fdlab.io.clipping import clipping_from_plateau
from fdlab.record import Channel
from fdlab.units import known_units, lookup_unit

#: time units of a time axis or time column -> factor to seconds
TIME_UNITS: dict[str, float] = {"s": 1.0, "sec": 1.0, "ms": 1e-3}

#: a time axis is evenly sampled when every instant lies within this fraction of a sample
#: period of ``t0 + k / fs``: a time column written with 6 significant digits at 10 kHz
#: is off by up to 5e-3 periods, a skipped or doubled sample by a whole period.
TIME_ATOL_PERIODS = 0.05


def unit_quantity(path: Path | str, where: str, unit: str, what: str) -> tuple[str, float]:
    """``(quantity, factor to SI)`` of a unit text, or a one-line refusal naming ``where``
    (the file's channel or column) and the units fdlab knows."""
    known = lookup_unit(unit) if isinstance(unit, str) else None
    if known is None:
        raise FdlabInputError(
            f"{path}: {where}: unknown unit {unit!r}{what}; write the unit as one of "
            f"{known_units()}"
        )
    return known


def unit_channel(path: Path | str, where: str, label: str, number: int, values: np.ndarray,
                 unit: str, what: str = "", quantum: float = 0.0) -> Channel:
    """A channel of samples in the engineering unit ``unit`` (converted to SI).

    ``quantum`` is the resolution of the file's numbers (0 for binary floats), for the
    plateau search of :func:`fdlab.io.clipping.clipping_from_plateau`. A ``V`` channel
    is an EU-off channel: it stays in volts for ``rig.toml`` ``[sensitivity]``.
    """
    quantity, factor = unit_quantity(path, where, unit, what)
    eng = np.asarray(values, dtype=float)
    if eng.ndim != 1:
        raise FdlabInputError(f"{path}: {where}: expected one row of samples, got shape "
                              f"{eng.shape}")
    volts = quantity == "voltage"
    return Channel(
        label=label, number=number, data=eng * factor, quantity=quantity,
        source_unit="V" if volts else unit.strip(), eu_on=not volts, eu_value=math.nan,
        scale_to_si=factor, vrng=math.nan, overload=False,
        clipping=clipping_from_plateau(eng, quantum),
        sensitivity_source="none" if volts else "export",
    )


def trig_delay(t0: float, fs: float) -> int:
    """The first sample's time ``t0`` in whole samples (the record's trigger delay)."""
    t0 = require_physical("t0_s", t0, "time of the first sample")
    return int(round(t0 * fs))


def rate_from_time(path: Path | str, where: str, t: np.ndarray, first_line: int) -> float:
    """The sample rate a time column follows (seconds), or a one-line refusal naming the
    line where it is not evenly sampled or not increasing."""
    n = t.size
    if n < 2:
        raise FdlabInputError(f"{path}: {where}: {n} sample(s); a record needs at least 2")
    steps = np.diff(t)
    if not (steps > 0).all():
        k = int(np.flatnonzero(~(steps > 0))[0]) + 1
        raise FdlabInputError(f"{path}: line {first_line + k}: {where} does not increase "
                              f"({t[k - 1]:.9g} then {t[k]:.9g} s); the time column is damaged")
    # least squares: the rounding of the written times averages out
    period, start = (float(v) for v in np.polyfit(np.arange(n), t, 1))
    dev = np.abs(t - (start + np.arange(n) * period))
    k = int(np.argmax(dev))
    if dev[k] > TIME_ATOL_PERIODS * period:
        raise FdlabInputError(
            f"{path}: line {first_line + k}: {where} {t[k]:.9g} s is {dev[k] / period:.2g} "
            f"sample periods off an even sampling at {1 / period:.6g} Hz; the time column "
            "is not evenly sampled (a sample is missing or doubled)")
    return require_physical("sample_rate_hz", 1.0 / period, f"{path}: {where}")
