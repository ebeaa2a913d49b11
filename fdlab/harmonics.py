"""Zero crossings of sampled periodic signals and the phase shift the paper reads from them."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def upward_indices(y: np.ndarray) -> np.ndarray:
    """The indices ``i`` where ``y`` passes from ``y[i] <= 0`` to ``y[i + 1] > 0``."""
    return np.flatnonzero((y[:-1] <= 0) & (y[1:] > 0))


def upward_crossings(y: np.ndarray, t: np.ndarray, level: float = 0.0) -> np.ndarray:
    """Instants where ``y`` passes from ``<= level`` to ``> level`` (linear interpolation)."""
    y = np.asarray(y, dtype=float) - level
    i = upward_indices(y)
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
