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
    last = YS.shape[0] - 1
    out = np.empty((n, m))
    seg = np.searchsorted(TS, t)
    for i in range(m):
        s = min(max(seg[i] - 1, 0), last)
        x = (t[i] - TS[s]) / (TS[s + 1] - TS[s])
        for j in range(n):
            out[j, i] = YS[s, j] + x * (QS[s, j, 0] + x * (QS[s, j, 1] + x * QS[s, j, 2]))
    return out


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
