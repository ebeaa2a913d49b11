"""How many digits each reported quantity gets: one table, used by every report.

``threshold.md``, the console summary and ``report.html`` all print numbers through
:func:`fmt`, so a quantity has the same fixed number of decimals everywhere (a bracket
reads ``1.052 - 1.138 N``, never ``1.09 - 1.208``, and no ``0.7`` stands beside
``0.6999``). The decimals follow what the processing resolves on the rig of the paper
(2560 Hz, 16-bit, 25-period blocks): F0 and the friction force to ~0.1 % of ~1 N, e_d and
f_r to ~0.1 %, the drive level to 0.1 mV (4 decimals of a volt): the finest drive step of
the campaigns that bracket the threshold finely (``synthetic/threshold_fine.toml`` steps
by 0.1 mV), so that neighbouring drive levels never print alike.

Pure Python (no numpy): the CLI imports it at start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Format:
    """The format of one quantity: a :func:`format` spec, a unit and a scale.

    The value is multiplied by ``scale`` before formatting (``100`` for a fraction shown
    in percent) and ``unit`` is what follows the number when it is printed with its unit.
    """

    spec: str
    unit: str = ""
    scale: float = 1.0


#: quantity -> its format. Keys are the names of records.csv and threshold.json where one
#: exists (``F0_N``, ``e_d``, ...); :func:`fmt` accepts them with a ``_lo``/``_hi``/
#: ``_low``/``_high``/``_median``/``_std`` suffix too (an interval has the quantity's format).
FORMATS: dict[str, Format] = {
    # drive level of the signal generator, V: 0.1 mV resolution (the fine threshold
    # campaigns step by 0.1 mV; 3 decimals printed two such levels alike)
    "drive_v": Format(".4f", "V"),
    # forces, N: ~0.1 % of ~1 N
    "F0_N": Format(".3f", "N"),
    "F0_threshold": Format(".3f", "N"),
    "friction_N": Format(".3f", "N"),
    "friction_N_direct": Format(".3f", "N"),
    "implied_friction_N": Format(".3f", "N"),
    "force_offset_N": Format(".3f", "N"),
    # energy dissipated per period, J: a few 1e-4 J on the paper's rig; 3 significant digits
    "Ed_J": Format(".3e", "J"),
    # normalised quantities (Eqs. 10, 21, 6, 8, 9)
    "e_d": Format(".3f"),
    "f_r": Format(".3f"),
    "f_r_direct": Format(".3f"),
    "threshold_fr": Format(".4f"),
    # fractions shown in percent
    "stick_fraction": Format(".2f", "%", 100.0),
    "stick_fraction_se": Format(".2f", "%", 100.0),
    "regime_confidence": Format(".2f"),
    "confidence": Format(".2f"),
    # minimum |acceleration| at a velocity crossing over its peak: 0.002-0.008 in true
    # stick-slip, >= 0.017 just above the threshold; 4 decimals give 2 digits there
    "crossing_accel": Format(".4f"),
    # deviation from theory, percent, signed
    "error_pct": Format("+.1f", "%"),
    # phases, rad
    "phase_rad": Format(".3f", "rad"),
    "phase_friction_rad": Format(".3f", "rad"),
    # excitation frequency, Hz: an identifier of the sweep (13, 13.5)
    "excitation_hz": Format("g", "Hz"),
    # sledge mass, kg
    "sledge_mass_kg": Format(".3f", "kg"),
    # record counts
    "count": Format("d"),
}

_SUFFIXES = ("_lo", "_hi", "_low", "_high", "_median", "_std", "_max", "_opt")
#: what an absent or non-finite number prints as
MISSING = "-"


def _lookup(quantity: str) -> Format:
    if quantity in FORMATS:
        return FORMATS[quantity]
    if quantity.endswith("_error_pct"):
        return FORMATS["error_pct"]
    # F0_threshold_lo_N -> F0_threshold; F0_low -> F0_N; e_d_max -> e_d
    base = quantity
    for unit in ("_N", "_V", "_J", "_rad"):
        if base.endswith(unit):
            base = base[: -len(unit)]
            break
    for suffix in _SUFFIXES:
        if base.endswith(suffix):
            base = base[: -len(suffix)]
            break
    for candidate in (base, base + "_N", base + "_v", base + "_J", base + "_rad"):
        if candidate in FORMATS:
            return FORMATS[candidate]
    raise KeyError(f"no number format for {quantity!r}; add it to fdlab.report.numbers.FORMATS")


def number_format(quantity: str) -> Format:
    """The :class:`Format` of ``quantity`` (a key of :data:`FORMATS`, possibly with an
    interval suffix such as ``F0_threshold_lo_N`` or ``drive_low``)."""
    return _lookup(quantity)


def _finite(x) -> bool:
    if x is None or isinstance(x, (str, bool)):
        return False
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def fmt(x, quantity: str, unit: bool = False) -> str:
    """``x`` with the fixed precision of ``quantity``; :data:`MISSING` when absent or
    not finite. With ``unit``, the unit follows (``1.052 N``, ``1.7 %``)."""
    f = _lookup(quantity)
    if not _finite(x):
        return MISSING
    v = float(x) * f.scale
    if f.spec == "d":
        text = str(int(round(v)))
    else:
        text = format(v, f.spec)
        if text.lstrip("+-").strip("0.") == "":
            text = format(0.0, f.spec)  # no "-0.000"; a signed zero reads "+0.0"
    return f"{text} {f.unit}" if unit and f.unit else text


def fmt_range(lo, hi, quantity: str, unit: bool = False) -> str:
    """``lo - hi`` of one quantity, both ends with the same precision (``1.052 - 1.138``;
    ``1.052 - 1.138 N`` with ``unit``)."""
    f = _lookup(quantity)
    text = f"{fmt(lo, quantity)} - {fmt(hi, quantity)}"
    return f"{text} {f.unit}" if unit and f.unit and (_finite(lo) or _finite(hi)) else text
