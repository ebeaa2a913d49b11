"""Plausibility checks of a processed record: what makes a number not a measurement.

A record whose quantities were computed is still rejected, with a status code of
:mod:`fdlab.processing.status`, when

* ``undersampled``: it has fewer than :data:`MIN_SAMPLES_PER_PERIOD` samples per
  excitation period (checked before any processing, :func:`undersampled_detail`);
* ``nonfinite:Q``: a quantity Q of :data:`~fdlab.processing.status.FINITE_WHEN_OK` is NaN
  or Inf (e.g. an EU value of 1e308 makes F0 overflow);
* ``no_signal:ROLE``: the force, acceleration or velocity channel is dead (constant) or
  carries no signal at the excitation frequency (see :func:`check_records`);
* ``negative_input_power``: the mean input power, E_d of Eq. 19, is negative beyond its
  noise: energy flows out of the friction contact, which a damper cannot do; the force
  or the velocity is inverted (a negative EU value).

The checks run on the whole table at once (a few vectorised operations per run), from
what the processing computes anyway (the fundamentals of the force, acceleration and
velocity, :class:`~fdlab.processing.quantities.BlockQuantities`) and the spread of each
channel's samples (two reductions per channel and record).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fdlab.processing.status import FINITE_WHEN_OK, OK, Drop

if TYPE_CHECKING:  # pandas only for the annotations: record.py imports this module
    import pandas as pd

#: fewer samples per excitation period than this reject a record (``undersampled``): the
#: period integrals of Eq. 19 on the piecewise-linear interpolant err by about
#: ``(w h)^3 / (2 pi N)`` (w h = 2 pi / 8 at 8 samples per period: ~0.3 % for a block of
#: 25 periods, growing with the cube below), the parabola through the force extremes
#: (Eq. 20) needs a few samples around each extreme, and the stick detection needs
#: samples inside a stick phase; at 2 or fewer (Nyquist) the excitation is not sampled
MIN_SAMPLES_PER_PERIOD = 8

#: a force fundamental below this fraction of the run's median one is no signal: the
#: median record's amplitude is at most the converter's full range (else it would clip),
#: and 2^-15 of the full range is one step of SigLab's 16-bit converter, below which
#: nothing was measured
FORCE_OF_MEDIAN = 2.0 ** -15
#: a channel whose samples spread over no more than this fraction of its mean is dead:
#: every sample the same (all zeros, a constant), up to rounding (~1e-16 relative); any
#: real sensor's noise spreads its samples over at least a quantisation step
OF_OFFSET = 1e-12
#: the amplitude columns checked for NaN/Inf with :data:`FINITE_WHEN_OK`
AMPLITUDES = ("force_amp_N", "accel_amp_m_s2", "velocity_amp_m_s")
#: the acceleration's fundamental is ``i w`` times the velocity's for any periodic motion
#: (|A1| = w |V1|, up to the sensors' calibration errors of a few percent); one of them
#: below this fraction of the other means that channel does not see the motion
MOTION_RATIO = 0.01
#: ... compared only when the motion is well above the noise, ``m |A1|`` or ``m w |V1|``
#: at least this fraction of the force fundamental (in a stick both channels hold only
#: noise, and the ratio of two noises says nothing)
MOTION_OF_FORCE = 1e-3
#: E_d negative by more than this many standard errors of its per-period values (5: a
#: chance excursion of a record with no dissipation, as in a stick, has probability 3e-7)
NEGATIVE_POWER_SE = 5.0


def undersampled_detail(sample_rate: float, excitation_hz: float) -> str | None:
    """Why a record with this timing is ``undersampled``, or None when it is not."""
    with np.errstate(all="ignore"):
        p = sample_rate / excitation_hz if excitation_hz else math.inf
    if isinstance(p, float | int) and math.isfinite(p) and p >= MIN_SAMPLES_PER_PERIOD:
        return None
    return (f"{p:.3g} samples per period (sample rate {sample_rate:g} Hz / excitation_hz "
            f"{excitation_hz:g} Hz) < {MIN_SAMPLES_PER_PERIOD}")


def _col(table: pd.DataFrame, name: str) -> np.ndarray:
    return table[name].to_numpy(dtype=float) if name in table else np.full(len(table), np.nan)


def check_records(table: pd.DataFrame, mass: float) -> list[tuple[int, Drop]]:
    """(row position, drop-log entry) of each ``ok`` row that a check rejects.

    The first failing check names the status, in the order: a dead channel
    (``no_signal``, the cause of an infinite e_d), ``nonfinite``, a weak channel
    (``no_signal``), ``negative_input_power``.

    No signal. A channel carries no signal when

    * its samples spread over at most :data:`OF_OFFSET` of its mean (all zeros, or a
      constant: a dead channel);

    and no signal at the excitation frequency when the amplitude of its fundamental over
    the blocks

    * for the force (the excitation: every record is driven), is below
      :data:`FORCE_OF_MEDIAN` of the median force fundamental of the run's records,
      one quantisation step of a 16-bit converter at the median record's range;
    * for the velocity and the acceleration, which see one motion, is below
      :data:`MOTION_RATIO` of what the other channel says (``|A1|`` against
      ``w |V1|``) while that motion is clearly there (:data:`MOTION_OF_FORCE`).

    A velocity or acceleration that carries only noise (a record that sticks) is not
    rejected: the motion is then below :data:`MOTION_OF_FORCE` on both channels.
    """
    status = table["status"].to_numpy(dtype=object)
    ok = status == OK
    out: list[tuple[int, Drop]] = []
    if not ok.any():
        return out
    bad = np.zeros(len(table), dtype=bool)

    files = table["file"].to_numpy(dtype=object) if "file" in table else [""] * len(table)

    def reject(mask: np.ndarray, code: str, qualifier: str, detail) -> None:
        for i in np.flatnonzero(mask & ok & ~bad):
            out.append((int(i), Drop(str(files[i]), code, detail(int(i)), qualifier)))
        bad[:] |= mask & ok

    w = 2.0 * np.pi * _col(table, "excitation_hz")
    force, accel, vel = (_col(table, c) for c in ("force_amp_N", "accel_amp_m_s2",
                                                   "velocity_amp_m_s"))
    amps = {"force": force, "acceleration": accel, "velocity": vel}
    offsets = {"force": _col(table, "force_offset_N"),
               "acceleration": _col(table, "accel_offset_m_s2"),
               "velocity": _col(table, "velocity_offset_m_s")}
    ranges = {"force": _col(table, "force_range_N"),
              "acceleration": _col(table, "accel_range_m_s2"),
              "velocity": _col(table, "velocity_range_m_s")}
    units = {"force": "N", "acceleration": "m/s^2", "velocity": "m/s"}

    def no_signal(role: str, mask: np.ndarray, why: str) -> None:
        amp, unit = amps[role], units[role]
        reject(mask, "no_signal", role,
               lambda i: f"{role} fundamental {amp[i]:.3g} {unit}, {why}")

    with np.errstate(all="ignore"):
        # the cause first: a dead channel (zeros, a constant) makes e_d infinite
        for role in ("force", "velocity", "acceleration"):
            spread = ranges[role]
            dead = np.isfinite(spread) & (spread <= OF_OFFSET * np.abs(offsets[role]))
            reject(dead, "no_signal", role,
                   lambda i, role=role, spread=spread: f"{role} constant over the record "
                   f"(samples spread over {spread[i]:.3g} {units[role]}): a dead channel")
        for q in FINITE_WHEN_OK + AMPLITUDES:
            v = _col(table, q)
            reject(~np.isfinite(v), "nonfinite", q, lambda i, q=q, v=v: f"{q} is {v[i]}")
        good = ok & ~bad
        median_force = float(np.median(force[good])) if good.any() else math.nan
        no_signal("force", force < FORCE_OF_MEDIAN * median_force,
                  f"below 2^-15 of the run's median force fundamental {median_force:.3g} N")
        a_motion, v_motion = mass * accel, mass * w * vel
        there = np.maximum(a_motion, v_motion) >= MOTION_OF_FORCE * force
        no_signal("velocity", there & (v_motion < MOTION_RATIO * a_motion),
                  "below 1 % of the motion the acceleration channel sees (|A1| = w |V1|)")
        no_signal("acceleration", there & (a_motion < MOTION_RATIO * v_motion),
                  "below 1 % of the motion the velocity channel sees (|A1| = w |V1|)")
        Ed, Ed_std = _col(table, "Ed_J"), _col(table, "Ed_std_J")
        n = np.maximum(_col(table, "n_periods"), 1.0)
        # E_d's own scale: pi F1 X1 (force amplitude times displacement amplitude) bounds
        # the input per period; 1e-9 of it covers rounding when the periods agree exactly
        noise = np.maximum(NEGATIVE_POWER_SE * Ed_std / np.sqrt(n),
                           1e-9 * np.pi * force * vel / w)
        reject(Ed < -noise, "negative_input_power", "",
               lambda i: f"E_d {Ed[i]:.4g} J, its standard error {Ed_std[i] / math.sqrt(n[i]):.2g} J "
                         "over the periods; the force or velocity polarity is inverted (check "
                         "the sign of its EU value)")
    return sorted(out)


def apply_checks(table: pd.DataFrame, mass: float) -> list[Drop]:
    """Run :func:`check_records` on ``table`` in place: the rejected rows get their status
    (without the detail) and NaN e_d and f_r_direct (as every rejected row); returns their
    drop-log entries."""
    found = check_records(table, mass)
    if not found:
        return []
    rows = [i for i, _ in found]
    col = table.columns.get_loc
    table.iloc[rows, col("status")] = [d.status for _, d in found]
    for c in ("e_d", "f_r_direct"):
        if c in table:
            table.iloc[rows, col(c)] = np.nan
    return [d for _, d in found]


__all__ = ["MIN_SAMPLES_PER_PERIOD", "apply_checks", "check_records", "undersampled_detail"]
