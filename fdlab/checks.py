"""Validation in one place: the checks every input of fdlab goes through.

Each function raises :class:`fdlab.errors.FdlabInputError` with a one-line message that
names where the value came from (``where``: a file, a file and a field, a CLI flag),
what is wrong, and what is allowed, in the form "allowed ... but got ... instead".
Readers, the campaign, the run-file validator, the scene loader and the processing all
call these, so a quantity is checked the same way wherever it enters.

:data:`PHYSICAL_RANGES` is the table of sane ranges for the physical quantities of a
record and a campaign: wide enough for any real rig, narrow enough that a value outside
cannot be a measurement (and could make a loop run forever, as an excitation of 1e20 Hz
or a sample rate of 1e-300 Hz would).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from fdlab.errors import FdlabInputError

#: name -> (low, high, unit, why the bounds). Inclusive bounds; every value must also be
#: a finite real number.
PHYSICAL_RANGES: dict[str, tuple[float, float, str, str]] = {
    # SigLab's slowest decimated rate is 51.2 Hz (51200 / 1000); other DAQs go lower, but
    # below 1e-3 Hz a record of 8192 samples would last over three months
    "sample_rate_hz": (1e-3, 1e7, "Hz", "a DAQ sample rate"),
    # a shaker drive frequency; above 1 MHz is no mechanical excitation
    "excitation_hz": (1e-6, 1e6, "Hz", "a mechanical excitation frequency"),
    "sledge_mass_kg": (1e-9, 1e6, "kg", "a moving mass"),
    # 2**31 samples per channel is 16 GiB of float64: far beyond any record
    "n_samples": (1, 2**31, "samples", "a record length"),
    # the amplitude of the voltage sent to the amplifier (manifest.csv): never negative;
    # signal generators give +-10 V, 10 kV is no drive signal
    "drive_v": (0.0, 1e4, "V", "an amplifier drive amplitude"),
    # engineering units per volt of a transducer (rig.toml [sensitivity] value, a record's
    # EU value), in the unit it names: real ones lie within 1e-6 (kN/V of a small cell)
    # and 1e6 (um/V); a negative one inverts the channel's polarity
    "eu_per_volt": (1e-12, 1e12, "units/V", "a transducer sensitivity"),
    # time of a record's first sample from the trigger: SigLab's pre-trigger is at most
    # one frame, a post-trigger delay hours at the most
    "t0_s": (-1e6, 1e6, "s", "a trigger delay"),
    # what took the file's numbers (volts or engineering units) to SI
    "scale_to_si": (1e-15, 1e15, "SI units per file unit", "a scale factor"),
    # the analyzer's input range; SigLab's run from 10 mV to 10 V
    "vrng_v": (1e-6, 1e4, "V", "an analyzer input range"),
    # the simulator's scene (fdlab simulate / curve, scene files, the synth rig): wide
    # enough for any bench, narrow enough that no scale (v0 = F0/(m w0), x = v0/w0,
    # E = F0 v0/w0, e_d = m w0^2 E_d/F0^2) overflows or underflows a float
    "mass_kg": (1e-9, 1e6, "kg", "a moving mass"),
    "force_amplitude_n": (1e-9, 1e9, "N", "an excitation force amplitude"),
    "excitation_rad_s": (2 * math.pi * 1e-6, 2 * math.pi * 1e6, "rad/s",
                         "a mechanical excitation frequency"),
    # the spring and the damper relative to the scene, k/(m w0^2) and c/(m w0): below
    # 1e-4 (1e-5 for a damper without spring) the closed-form slip phases lose e_d to
    # rounding (their constant-force offset F/k, F/c is that many times the motion;
    # measured: e_d off by 1e-5 at k/(m w0^2) = 1e-12, by 75 % at 1e-16); such a spring
    # changes e_d by less than ~1e-4 anyway. Above, the spring's oscillation (w_n > 100
    # w0) needs 64 event-grid points per natural period: 1e4 is 6400 per period, seconds
    # per solution; the damper's decay is resolved by graded quadrature up to 1e6
    "spring_ratio": (1e-4, 1e4, "", "a spring the simulator resolves; omit k for a free "
                     "mass"),
    "damper_ratio": (1e-5, 1e6, "", "a damper the simulator resolves; omit c for none"),
    # Fs/F0: 1e6 is a mass that never moves
    "friction_ratio": (0.0, 1e6, "", "a normalised friction force Fs/F0"),
    # the simulator's integrator tolerance: below 1e-14 it is under the rounding of the
    # states (DOP853 and solve_ivp refuse or crawl), above 1e-2 no digit of e_d is right
    "rtol": (1e-14, 1e-2, "", "an integrator tolerance"),
    # fdlab synth: the time between two records of a campaign; over 11 days is no sweep
    "record_interval_s": (1e-3, 1e6, "s", "a time between two records"),
}


def _fmt(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def require_real(value: Any, where: str, what: str) -> float:
    """``value`` as a finite float; refuse booleans, strings, arrays, NaN and Inf."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise FdlabInputError(f"{where}: {what} must be a number, but got {_fmt(value)} "
                              f"({type(value).__name__}) instead")
    out = float(value)
    if not math.isfinite(out):
        raise FdlabInputError(f"{where}: {what} must be a finite number, but got {out!r} instead")
    return out


def require_range(value: Any, where: str, what: str, low: float | None = None,
                  high: float | None = None, unit: str = "", *, low_open: bool = False) -> float:
    """A finite real within [low, high] (``low_open``: (low, high]); None = no bound."""
    out = require_real(value, where, what)
    below = low is not None and (out <= low if low_open else out < low)
    above = high is not None and out > high
    if below or above:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        bracket = f"{'(' if low_open else '['}{lo}, {hi}]"
        u = f" {unit}" if unit else ""
        raise FdlabInputError(f"{where}: {what} must lie in {bracket}{u}, but got {out:g}{u} "
                              "instead")
    return out


def require_int(value: Any, where: str, what: str, low: int | None = None,
                high: int | None = None) -> int:
    """A whole number within [low, high]; floats with an integral value are accepted."""
    if isinstance(value, bool):
        raise FdlabInputError(f"{where}: {what} must be a whole number, but got {value!r} instead")
    if isinstance(value, numbers.Integral):
        out = int(value)
    elif isinstance(value, numbers.Real) and math.isfinite(float(value)) \
            and float(value).is_integer():
        out = int(value)
    else:
        raise FdlabInputError(f"{where}: {what} must be a whole number, but got {_fmt(value)} "
                              "instead")
    if (low is not None and out < low) or (high is not None and out > high):
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise FdlabInputError(f"{where}: {what} must lie in [{lo}, {hi}], but got {out} instead")
    return out


def require_physical(name: str, value: Any, where: str, what: str | None = None) -> float:
    """Check ``value`` against :data:`PHYSICAL_RANGES` ``[name]``; the message calls it
    ``what`` (default ``name``), e.g. a record's ``eu_value`` checked as ``eu_per_volt``."""
    low, high, unit, why = PHYSICAL_RANGES[name]
    try:
        return require_range(value, where, what or name, low, high, unit)
    except FdlabInputError as exc:
        raise FdlabInputError(f"{exc} (not {why})") from None


def in_physical_range(name: str, value: Any) -> bool:
    """Whether ``value`` passes :func:`require_physical` ``(name, value, ...)``, without a
    message: one comparison for the common case (a float or int in range), for checks
    run once per record; NaN, strings and booleans are never in range."""
    low, high = PHYSICAL_RANGES[name][:2]
    kind = type(value)
    if kind is not float and kind is not int:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
    return low <= value <= high


def nonfinite_samples(data: Any) -> tuple[int, int] | None:
    """(how many, index of the first) NaN/Inf samples of an array, or None when all are
    finite. One sum proves the common case clean (a sum of finite samples is finite unless
    it overflows; only then are the samples looked at one by one)."""
    x = np.asarray(data)
    if x.dtype.kind not in "fc":
        return None
    with np.errstate(over="ignore", invalid="ignore"):
        if math.isfinite(float(np.add.reduce(x, axis=None))):
            return None
    bad = np.flatnonzero(~np.isfinite(x))
    return (int(bad.size), int(bad[0])) if bad.size else None


def require_finite_samples(data: Any, where: str, what: str) -> None:
    """Refuse an array with NaN or Inf samples, naming how many and the first."""
    found = nonfinite_samples(data)
    if found is not None:
        raise FdlabInputError(f"{where}: {what}: {found[0]} NaN/Inf value(s), the first at "
                              f"index {found[1]}; samples must be finite numbers (check the "
                              "recording or the export)")


def require_start_stop_count(text: str, where: str, example: str, max_count: int,
                             low: float | None = None, high: float | None = None,
                             unit: str = "") -> tuple[float, float, int]:
    """``START:STOP:COUNT`` -> ``(start, stop, count)``: two finite numbers within
    ``[low, high]`` and a whole COUNT in ``[1, max_count]`` (a range like numpy.linspace).
    ``example`` is shown when the text does not have that form."""
    parts = str(text).split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise FdlabInputError(f"{where}: expected START:STOP:COUNT, e.g. {example}") from None
    start = require_range(start, where, "START", low, high, unit)
    stop = require_range(stop, where, "STOP", low, high, unit)
    count = require_int(count, where, "COUNT", 1, max_count)
    return start, stop, count


def require_choice(value: Any, where: str, what: str, allowed: tuple[str, ...] | list[str]) -> str:
    """One of ``allowed`` (strings)."""
    if value not in allowed:
        raise FdlabInputError(f"{where}: {what} allowed values are "
                              f"{', '.join(map(repr, allowed))}, but got {_fmt(value)} instead")
    return value


def require_keys(table: dict, where: str, allowed: tuple[str, ...] | list[str] | set[str]) -> None:
    """Refuse keys of ``table`` outside ``allowed`` (a misspelled key is never ignored)."""
    unknown = sorted(str(k) for k in table if k not in allowed)
    if unknown:
        raise FdlabInputError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
                              f"{', '.join(map(repr, unknown))}; allowed keys are "
                              f"{', '.join(map(repr, sorted(allowed)))}")


__all__ = [
    "PHYSICAL_RANGES", "in_physical_range", "nonfinite_samples", "require_choice",
    "require_finite_samples", "require_int", "require_keys", "require_physical",
    "require_range", "require_real", "require_start_stop_count",
]
