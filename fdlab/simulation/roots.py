"""Locating the first sign change of an event function, to near machine precision.

The event functions of the event-driven integrator start at (or near) zero: a slip that
starts from v = 0 has ``s v(t) ~ (t - t0)^2`` just after ``t0``. A generic event finder
sees the zero at ``t0`` and either stops there or misses the next crossing; here the
search starts strictly after ``t0`` and, when the first grid point is already past a
crossing, probes geometrically towards ``t0`` for a point where the function is still
positive.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq, minimize_scalar

#: Relative tolerance of the located instants: a few ulp of t.
RTOL = 4.0 * np.finfo(float).eps


def first_nonpositive(
    g: Callable[[np.ndarray], np.ndarray],
    t0: float,
    t1: float,
    h: float,
    xtol: float,
) -> float | None:
    """First instant in ``(t0, t1]`` where ``g`` drops to zero or below.

    Parameters
    ----------
    g : callable
        Vectorised event function, expected positive just after ``t0``.
    t0, t1 : float
        Search interval.
    h : float
        Grid step: crossings are bracketed on this grid (two crossings closer than ``h``
        are not resolved) and then located by Brent's method.
    xtol : float
        Absolute tolerance of the located instant.

    Returns
    -------
    float or None
        The crossing instant, ``t0`` when ``g`` is not positive anywhere just after
        ``t0`` (an immediate crossing), or None when ``g`` stays positive up to ``t1``.
    """
    a = t0
    g_left = -np.inf  # g just after t0 is not a candidate minimum
    n_chunk = 64
    while a < t1:
        b = min(a + n_chunk * h, t1)
        n = max(2, int(np.ceil((b - a) / h)))
        ts = a + (b - a) * np.arange(1, n + 1) / n
        ts[-1] = b
        gs = g(ts)
        bad = np.flatnonzero(gs <= 0)
        dip = _hidden_dip(g, a, g_left, ts, gs, bad[0] if bad.size else len(ts), xtol)
        if dip is not None:
            lo, hi = dip
            return float(brentq(lambda t: float(g(np.array([t]))[0]), lo, hi, xtol=xtol, rtol=RTOL))
        if bad.size:
            j = int(bad[0])
            hi = float(ts[j])
            if gs[j] == 0:
                return hi
            if j > 0:
                lo = float(ts[j - 1])
            else:
                lo = _positive_probe(g, a, hi)
                if lo is None:
                    return a
            return float(brentq(lambda t: float(g(np.array([t]))[0]), lo, hi, xtol=xtol, rtol=RTOL))
        g_left = float(gs[-1])
        a = b
    return None


def _hidden_dip(g, a, g_left, ts, gs, stop, xtol):
    """A crossing hidden between grid points: ``g`` dips below zero and back within a step.

    Every interior local minimum of the sampled ``g`` before index ``stop`` is refined by
    a bounded scalar minimisation; returns a bracket ``(lo, hi)`` with ``g(lo) > 0 >= g(hi)``
    for the first dip found, or None.
    """
    if stop < 1:
        return None
    full_t = np.concatenate(([a], ts[: stop + 1] if stop < len(ts) else ts))
    full_g = np.concatenate(([g_left], gs[: stop + 1] if stop < len(ts) else gs))
    for i in range(1, min(stop, len(full_t) - 1)):
        if full_g[i] <= full_g[i - 1] and full_g[i] <= full_g[i + 1]:
            lo, hi = full_t[i - 1], full_t[i + 1]
            res = minimize_scalar(lambda t: float(g(np.array([t]))[0]), bounds=(lo, hi),
                                  method="bounded", options={"xatol": max(xtol, 1e-13 * abs(hi))})
            if res.fun <= 0:
                t_min = float(res.x)
                return lo, t_min
    return None


def _positive_probe(g, t0: float, hi: float) -> float | None:
    """A point in (t0, hi) where g > 0, probing t0 + (hi - t0) 2^-k; None if there is none."""
    k = np.arange(1, 60)
    ts = t0 + (hi - t0) * 2.0 ** (-k)
    ts = ts[ts > t0]
    if ts.size == 0:
        return None
    gs = g(ts)
    good = np.flatnonzero(gs > 0)
    return float(ts[good[0]]) if good.size else None
