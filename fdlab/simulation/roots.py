"""Locating the first sign change of an event function, to near machine precision.

The event functions of the event-driven integrator start at (or near) zero: a slip that
starts from v = 0 has ``s v(t) ~ (t - t0)^2`` just after ``t0``. A generic event finder
sees the zero at ``t0`` and either stops there or misses the next crossing; here the
search starts strictly after ``t0`` and, when the first grid point is already past a
crossing, probes geometrically towards ``t0`` for a point where the function is still
positive.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: Relative tolerance of the located instants: a few ulp of t.
RTOL = 4.0 * np.finfo(float).eps
_STEPS = np.arange(1, 65, dtype=float)


def first_nonpositive(
    g: Callable[[np.ndarray], np.ndarray],
    t0: float,
    t1: float,
    h: float,
    xtol: float,
    g_at: Callable[[float], float] | None = None,
    dg_at: Callable[[float], float] | None = None,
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
    g_at, dg_at : callable, optional
        Scalar ``g`` and its derivative: the bracket is then refined by a safeguarded
        Newton iteration (a few evaluations) instead of Brent's method.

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
        ts = a + ((b - a) / n) * _STEPS[:n] if n <= n_chunk else a + (b - a) * np.arange(1, n + 1) / n
        ts[-1] = b
        gs = g(ts)
        bad = (gs <= 0).nonzero()[0]
        dip = _hidden_dip(g, a, g_left, ts, gs, bad[0] if bad.size else len(ts), xtol)
        if dip is not None:
            lo, hi = dip
            return _refine(g, lo, hi, xtol, g_at, dg_at)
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
            return _refine(g, lo, hi, xtol, g_at, dg_at, float(gs[j - 1]) if j > 0 else None, float(gs[j]))
        g_left = float(gs[-1])
        a = b
    return None


def _refine(g, lo: float, hi: float, xtol: float, g_at, dg_at, g_lo=None, g_hi=None) -> float:
    """The crossing in ``[lo, hi]`` (``g(lo) > 0 >= g(hi)``) to ``xtol``."""
    if g_at is None or dg_at is None:
        from scipy.optimize import brentq  # heavy: only where a bracket needs it

        return float(brentq(lambda t: float(g(np.array([t]))[0]), lo, hi, xtol=xtol, rtol=RTOL))
    start = None
    if g_lo is not None and g_hi is not None and g_lo > g_hi:
        start = lo + (hi - lo) * g_lo / (g_lo - g_hi)  # secant through the grid values
    return newton_bracketed(g_at, dg_at, lo, hi, xtol, start=start)


def newton_bracketed(f, df, lo: float, hi: float, xtol: float, max_iter: int = 100,
                     start: float | None = None) -> float:
    """Root of ``f`` in ``[lo, hi]`` with ``f(lo) > 0 >= f(hi)``: Newton steps kept inside
    the shrinking bracket, bisection where Newton would leave it or stalls."""
    t = start if start is not None and lo < start < hi else 0.5 * (lo + hi)
    for _ in range(max_iter):
        ft = f(t)
        if ft > 0:
            lo = t
        else:
            hi = t
            if ft == 0:
                return t
        d = df(t)
        t_new = t - ft / d if d != 0 and math.isfinite(d) else 0.5 * (lo + hi)
        if not (lo < t_new < hi):
            t_new = 0.5 * (lo + hi)
        tol = xtol + RTOL * abs(t_new)
        if abs(t_new - t) <= tol or hi - lo <= tol:
            return _nonpositive_side(f, t_new, hi, tol)
        t = t_new
    return hi


def _nonpositive_side(f, t: float, hi: float, tol: float) -> float:
    """The first of ``t, t + tol, t + 2 tol, t + 4 tol, ...`` (capped at ``hi``) where
    ``f <= 0``: the event is returned on its far side so that it is not found again."""
    step = tol
    while t < hi:
        if f(t) <= 0:
            return t
        t = min(t + step, hi)
        step *= 2
    return hi


def _hidden_dip(g, a, g_left, ts, gs, stop, xtol):
    """A crossing hidden between grid points: ``g`` dips below zero and back within a step.

    Every local minimum ``i`` of the sampled ``g`` whose neighbours are both positive
    (grid indices ``0 <= i <= stop - 2``, ``stop`` being the first non-positive sample or
    the chunk length) is refined by a bounded scalar minimisation; returns a bracket
    ``(lo, hi)`` with ``g(lo) > 0 >= g(hi)`` for the first dip found, or None.
    """
    last = min(stop, len(gs)) - 2
    if last < 0:
        return None
    d = gs[1 : last + 2] - gs[: last + 1]
    # interior minima: falling into i, rising out of it (i >= 1); i = 0 against g_left
    turn = (d[:-1] <= 0) & (d[1:] >= 0)
    if not (turn.any() or (gs[0] <= g_left and d[0] >= 0)):
        return None  # the usual case: no local minimum before the crossing
    cand = turn.nonzero()[0] + 1
    if gs[0] <= g_left and d[0] >= 0:
        cand = np.concatenate(([0], cand))
    from scipy.optimize import minimize_scalar  # heavy: only where a dip is refined

    for i in cand:
        lo = ts[i - 1] if i > 0 else a
        hi = ts[i + 1]
        res = minimize_scalar(lambda t: float(g(np.array([t]))[0]), bounds=(lo, hi),
                              method="bounded", options={"xatol": max(xtol, 1e-13 * abs(hi))})
        if res.fun <= 0:
            return lo, float(res.x)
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
