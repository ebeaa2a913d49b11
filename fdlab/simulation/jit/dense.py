"""The dense output of the compiled Radau IIA (:func:`.stiff.radau`): :class:`RadauDense`.

The stick fraction and the phase lag of a smooth law read 8192 and about 7000 samples
of the dense output per solution; in numpy (segment lookup, fancy indexing, broadcasting) that
cost more than the integration itself, so the samples are taken here, compiled. Kept
apart from :mod:`.stiff` (no numba function of one module calls the other's), so that
neither module's cache depends on the other's source.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True, inline="always")
def _piece(TS, YS, QS, seg, j, t):
    """State ``j`` at ``t`` on the piece after ``TS[seg - 1]`` (``seg`` from
    ``searchsorted(TS, t)``; clipped to the first and the last piece)."""
    s = min(max(seg - 1, 0), YS.shape[0] - 1)
    x = (t - TS[s]) / (TS[s + 1] - TS[s])
    return YS[s, j] + x * (QS[s, j, 0] + x * (QS[s, j, 1] + x * QS[s, j, 2]))


@nb.njit(cache=True, nogil=True)
def dense_eval(TS, YS, QS, t):
    """States ``(n, len(t))`` at the instants ``t`` from the pieces ``TS`` (step
    instants), ``YS`` (state at each step start) and ``QS`` (collocation polynomial
    coefficients): piece ``i`` holds ``YS[i] + Q x + Q x^2 + Q x^3`` with
    ``x = (t - TS[i]) / (TS[i+1] - TS[i])``; an instant on a step boundary takes the
    earlier piece, instants outside ``[TS[0], TS[-1]]`` the first or last (scipy's
    ``OdeSolution``)."""
    m = t.shape[0]
    n = YS.shape[1]
    out = np.empty((n, m))
    seg = np.searchsorted(TS, t)
    for i in range(m):
        for j in range(n):
            out[j, i] = _piece(TS, YS, QS, seg[i], j, t[i])
    return out


@nb.njit(cache=True, nogil=True)
def velocity_sorted(TS, YS, QS, t):
    """The velocity (state 1) at the increasing instants ``t``: :func:`dense_eval`'s
    row 1, each piece found by walking along ``t`` instead of a binary search per
    instant (the same piece: the walk stops where ``searchsorted`` would, for instants
    that never decrease, which the callers' grids are)."""
    v = np.empty(t.shape[0])
    seg = 0
    for i in range(t.shape[0]):
        while seg < TS.shape[0] and TS[seg] < t[i]:
            seg += 1
        v[i] = _piece(TS, YS, QS, seg, 1, t[i])
    return v


@nb.njit(cache=True, nogil=True, inline="always")
def _velocity(TS, YS, QS, t):
    return _piece(TS, YS, QS, np.searchsorted(TS, t), 1, t)


@nb.njit(cache=True, nogil=True, inline="always")
def _secant(a, b, fa, fb):
    c = a - fa * (b - a) / (fb - fa) if fb != fa else a
    if not np.isfinite(c):
        c = 0.5 * (a + b)
    return min(max(c, a), b)


@nb.njit(cache=True, nogil=True)
def velocity_crossings(TS, YS, QS, t_start, t_end, per_step, tol):
    """The velocity's sign changes on ``[t_start, t_end]``, compiled:
    :meth:`fdlab.simulation.trajectory.DenseSegment.velocity_crossings` step for step
    (each solver step sampled ``per_step`` times, every bracket refined together by the
    Illinois regula falsi until no root moves by more than ``tol``), on this dense
    output, for ``t_start <= t_end``. Returns (roots, number of upward ones first)."""
    ts = np.unique(np.minimum(np.maximum(TS, t_start), t_end))
    if ts.size < 2:
        ts = np.array([t_start, t_end])
    m = (ts.size - 1) * per_step + 1
    grid = np.empty(m)
    for i in range(ts.size - 1):
        h = ts[i + 1] - ts[i]
        for k in range(per_step):
            grid[i * per_step + k] = ts[i] + h * (k / per_step)
    grid[m - 1] = ts[-1]
    v = velocity_sorted(TS, YS, QS, grid)
    idx = np.empty(m, dtype=np.int64)
    n_up = 0
    for i in range(m - 1):  # upward: v[i] <= 0 < v[i + 1]
        if v[i] <= 0 and v[i + 1] > 0:
            idx[n_up] = i
            n_up += 1
    nb_ = n_up
    for i in range(m - 1):  # downward: v[i] >= 0 > v[i + 1]
        if -v[i] <= 0 and -v[i + 1] > 0:
            idx[nb_] = i
            nb_ += 1
    a, b = np.empty(nb_), np.empty(nb_)
    fa, fb, c = np.empty(nb_), np.empty(nb_), np.empty(nb_)
    side = np.zeros(nb_, dtype=np.int8)
    for r in range(nb_):
        i = idx[r]
        a[r], b[r], fa[r], fb[r] = grid[i], grid[i + 1], v[i], v[i + 1]
        c[r] = _secant(a[r], b[r], fa[r], fb[r])
    for _ in range(40):
        moved = 0.0
        for r in range(nb_):
            fc = _velocity(TS, YS, QS, c[r])
            same = np.sign(fc) == np.sign(fa[r])  # the root lies in [c, b]
            if same:
                a[r], fa[r] = c[r], fc
            else:
                b[r], fb[r] = c[r], fc
            # Illinois: halve the value at the end that stayed twice in a row
            if same and side[r] == 1:
                fb[r] = 0.5 * fb[r]
            if not same and side[r] == -1:
                fa[r] = 0.5 * fa[r]
            side[r] = 1 if same else -1
            new = c[r] if fc == 0 else _secant(a[r], b[r], fa[r], fb[r])
            moved = max(moved, abs(new - c[r]))
            c[r] = new
        if moved <= tol:
            break
    return c, n_up


class RadauDense:
    """The dense output of :func:`.stiff.radau` (scipy's ``OdeSolution`` of
    ``RadauDenseOutput`` pieces): ``dense(t)`` is the state at the instants ``t``, shape
    ``(n,)`` for a scalar, ``(n, *t.shape)`` for an array."""

    def __init__(self, TS: np.ndarray, YS: np.ndarray, QS: np.ndarray):
        self.ts, self.ys, self.qs = TS, YS, QS
        self.t_min, self.t_max = float(TS[0]), float(TS[-1])

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        y = dense_eval(self.ts, self.ys, self.qs, np.ascontiguousarray(t.ravel()))
        return y[:, 0] if t.ndim == 0 else y.reshape((y.shape[0], *t.shape))

    def velocity_sorted(self, t: np.ndarray) -> np.ndarray:
        """The velocity at the increasing instants ``t`` (:func:`velocity_sorted`)."""
        return velocity_sorted(self.ts, self.ys, self.qs, np.ascontiguousarray(t, dtype=float))

    def velocity_crossings(self, t_start: float, t_end: float, per_step: int,
                           tol: float) -> tuple[list[float], list[float]]:
        """Upward and downward zero crossings of the velocity on ``[t_start, t_end]``
        (:func:`velocity_crossings`)."""
        roots, n_up = velocity_crossings(self.ts, self.ys, self.qs, float(t_start),
                                         float(t_end), int(per_step), float(tol))
        return roots[:n_up].tolist(), roots[n_up:].tolist()
