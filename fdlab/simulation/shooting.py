"""Single-point shooting: Newton on the period map with the monodromy matrix.

The monodromy matrix is taken by finite differences of the period map, which is exact
through the stick/slip switches up to the difference step. Where a stick phase resets
the state, the period map is locally constant and Newton's step is the forward
iteration; the Floquet multipliers are then zero.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class ShootingResult:
    """Outcome of :func:`shoot`."""

    state: np.ndarray
    converged: bool
    residual: float
    iterations: int
    monodromy: np.ndarray
    message: str

    @property
    def floquet(self) -> np.ndarray:
        """Floquet multipliers: eigenvalues of the monodromy matrix."""
        return np.linalg.eigvals(self.monodromy)


def shoot(
    period_map: Callable[[np.ndarray], np.ndarray],
    z0: np.ndarray,
    scale: np.ndarray,
    tol: float = 1e-12,
    max_iter: int = 40,
    fd_step: float = 1e-7,
) -> ShootingResult:
    """Find a fixed point ``z = P(z)`` of the period map ``P``.

    Parameters
    ----------
    period_map : callable
        ``P(z)``: the state one period later.
    z0 : numpy.ndarray
        Initial guess.
    scale : numpy.ndarray
        Typical magnitude of each state component (the residual is measured in it).
    tol : float
        Convergence threshold of ``max |P(z) - z| / scale``.
    max_iter : int
        Newton iterations at most.
    fd_step : float
        Finite-difference step of the monodromy matrix, relative to ``scale``.

    Returns
    -------
    ShootingResult
    """
    z = np.asarray(z0, dtype=float).copy()
    n = len(z)
    Pz = period_map(z)
    M = np.zeros((n, n))
    res = np.inf
    for it in range(1, max_iter + 1):
        r = Pz - z
        res = float(np.max(np.abs(r) / scale))
        if not np.all(np.isfinite(r)):
            return ShootingResult(z, False, np.inf, it, M, "period map returned a non-finite state")
        if res <= tol:
            if it == 1 or not np.any(M):
                M = _monodromy(period_map, z, Pz, scale, fd_step)
            return ShootingResult(z, True, res, it, M, "converged")
        M = _monodromy(period_map, z, Pz, scale, fd_step)
        A = np.eye(n) - M
        if np.max(np.abs(M)) < 1e-12:
            z_new = Pz  # the map resets the state: forward iteration is exact
        else:
            try:
                step = np.linalg.solve(A, r)
            except np.linalg.LinAlgError:
                step = r
            if not np.all(np.isfinite(step)) or np.linalg.cond(A) > 1e12:
                step = r
            z_new = z + step
        P_new = period_map(z_new)
        # safeguard: accept the Newton step only if it does not increase the residual much
        r_new = float(np.max(np.abs(P_new - z_new) / scale))
        if r_new > 2 * res and res > tol:
            z_new, P_new = Pz, period_map(Pz)
        z, Pz = z_new, P_new
    r = Pz - z
    res = float(np.max(np.abs(r) / scale))
    ok = res <= tol
    return ShootingResult(z, ok, res, max_iter, M, "converged" if ok else f"no convergence in {max_iter} iterations")


def _monodromy(period_map, z, Pz, scale, fd_step):
    n = len(z)
    M = np.empty((n, n))
    for j in range(n):
        h = fd_step * scale[j]
        zp = z.copy()
        zp[j] += h
        M[:, j] = (period_map(zp) - Pz) / h
    return M
