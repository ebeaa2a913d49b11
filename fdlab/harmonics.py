"""Fundamental-harmonic quantities of periodic signals sampled over whole periods."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def fundamental(samples: ArrayLike, n_periods: int = 1) -> complex:
    """Complex amplitude ``C`` of the fundamental of a signal sampled over whole periods.

    The signal is ``Re(C exp(i w0 t)) + ...`` with ``t`` starting at the first sample;
    the samples must cover exactly ``n_periods`` periods (end point not repeated).
    """
    y = np.asarray(samples, dtype=float)
    return complex(2.0 * np.fft.rfft(y)[n_periods] / len(y))


def phase_lag(force: ArrayLike, velocity: ArrayLike, n_periods: int = 1) -> float:
    """Phase lag [rad] of the velocity's fundamental behind the force's, in (-pi, pi].

    0 means velocity in phase with force; pi/2 is the frictionless free mass. The paper
    reads pi/4 at the optimum friction force (section 4.1, Fig. 9d).
    """
    cf = fundamental(force, n_periods)
    cv = fundamental(velocity, n_periods)
    lag = np.angle(cf) - np.angle(cv)
    return float((lag + np.pi) % (2 * np.pi) - np.pi)


def upward_crossings(y: np.ndarray, t: np.ndarray, level: float = 0.0) -> np.ndarray:
    """Instants where ``y`` passes from ``<= level`` to ``> level`` (linear interpolation)."""
    y = np.asarray(y, dtype=float) - level
    i = np.flatnonzero((y[:-1] <= 0) & (y[1:] > 0))
    frac = -y[i] / (y[i + 1] - y[i])
    return t[i] + frac * (t[i + 1] - t[i])


def crossing_lag(t: ArrayLike, force: ArrayLike, velocity: ArrayLike, period: float,
                 v_level: float = 0.0) -> float:
    """Phase shift [rad] from the force's upward zero crossing to the velocity's next one.

    This is the phase shift the paper reads off the time plots (section 4.1, Fig. 9d): the
    velocity leaves zero (or crosses it) a time ``dt`` after the force does, and the
    phase shift is ``2 pi dt / T``; the Coulomb optimum gives pi/4 exactly. For
    stick-slip the velocity's crossing is the break-away. ``v_level`` > 0 makes the
    velocity crossing robust to noise. Returns NaN when the velocity never crosses
    (permanent stick). The median over all periods sampled is returned.
    """
    t = np.asarray(t, dtype=float)
    tf = upward_crossings(np.asarray(force), t)
    tv = upward_crossings(np.asarray(velocity), t, v_level)
    if tf.size == 0 or tv.size == 0:
        return float("nan")
    j = np.searchsorted(tv, tf)
    ok = j < tv.size
    if not np.any(ok):
        return float("nan")
    dt = (tv[j[ok]] - tf[ok]) % period
    return float(np.median(2 * np.pi * dt / period))
