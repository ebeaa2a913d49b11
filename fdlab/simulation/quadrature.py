"""Gauss-Legendre quadrature on the smooth pieces of a phase."""

from __future__ import annotations

import numpy as np

#: Nodes per smooth sub-interval: exact for polynomials of degree 23, machine precision
#: for the analytic integrands of closed-form phases on sub-intervals of T/16 or less.
GL_X, GL_W = np.polynomial.legendre.leggauss(12)


def integrate_on(fun, breakpoints) -> float:
    """``int fun(t) dt`` over ``[breakpoints[0], breakpoints[-1]]``, 12 nodes per piece."""
    bp = np.asarray(breakpoints, dtype=float)
    if len(bp) < 2:
        return 0.0
    a, b = bp[:-1], bp[1:]
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    t = (mid[:, None] + half[:, None] * GL_X[None, :]).ravel()
    w = (half[:, None] * GL_W[None, :]).ravel()
    return float(np.sum(w * fun(t)))
