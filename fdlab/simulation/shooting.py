"""Single-point shooting: Newton on the period map with the monodromy matrix.

The period map may return its own monodromy matrix (the event-driven integrator does for
scenes without spring: variational and saltation factors through the stick/slip
switches); otherwise it is taken by finite differences of the period map. Where a stick
phase resets the state, the period map is locally constant and Newton's step is the
forward iteration; the Floquet multipliers are then zero.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

#: ``period_map(z) -> (P(z), monodromy or None, payload)``
PeriodMap = Callable[[np.ndarray], tuple[np.ndarray, "np.ndarray | None", Any]]


@dataclass
class ShootingResult:
    """Outcome of :func:`shoot`; ``payload`` is what the period map returned at ``state``."""

    state: np.ndarray
    converged: bool
    residual: float
    iterations: int
    monodromy: np.ndarray
    message: str
    payload: Any = None
    #: the state is a fixed point of the half-period map ``-P_{T/2}`` (payload over [0, T/2))
    half_period: bool = False

    @property
    def floquet(self) -> np.ndarray:
        """Floquet multipliers: eigenvalues of the monodromy matrix."""
        if self.monodromy.shape == (1, 1):
            return self.monodromy[0].copy()
        return np.linalg.eigvals(self.monodromy)


def shoot(
    period_map: PeriodMap,
    z0: np.ndarray,
    scale: np.ndarray,
    tol: float = 1e-12,
    max_iter: int = 40,
    fd_step: float = 1e-7,
    first: tuple[np.ndarray, np.ndarray | None, Any] | None = None,
) -> ShootingResult:
    """Find a fixed point ``z = P(z)`` of the period map ``P``.

    Parameters
    ----------
    period_map : callable
        ``period_map(z) -> (P(z), M, payload)`` with ``M`` the monodromy matrix or None
        (then finite differences are used).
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
    first : tuple, optional
        ``period_map(z0)`` when the caller has it already (not evaluated again).

    Returns
    -------
    ShootingResult
    """
    z = np.asarray(z0, dtype=float).copy()
    n = len(z)
    Pz, M, payload = period_map(z) if first is None else first
    res = np.inf
    for it in range(1, max_iter + 1):
        r = Pz - z
        if not np.all(np.isfinite(r)):
            return ShootingResult(z, False, np.inf, it, np.zeros((n, n)), "period map returned a non-finite state", payload)
        res = float(np.max(np.abs(r) / scale))
        if M is None:
            M = _monodromy(period_map, z, Pz, scale, fd_step)
        if res <= tol:
            return ShootingResult(z, True, res, it, M, "converged", payload)
        newton = np.max(np.abs(M)) >= 1e-12
        if newton:
            step = _newton_step(M, r)
            z_new = z + step
        else:
            z_new = Pz  # the map resets the state: forward iteration is exact
        P_new, M_new, pay_new = period_map(z_new)
        # safeguard: where the full Newton step increases the residual (the stick/slip
        # pattern changed on the way, or I - M is nearly singular), halve it up to six
        # times, then fall back to the forward iteration
        r_new = float(np.max(np.abs(P_new - z_new) / scale))
        lam = 1.0
        while newton and (not np.isfinite(r_new) or r_new > 2 * res) and lam > 1 / 64:
            lam *= 0.5
            z_new = z + lam * step
            P_new, M_new, pay_new = period_map(z_new)
            r_new = float(np.max(np.abs(P_new - z_new) / scale))
        if not np.isfinite(r_new) or r_new > 2 * res:
            z_new = Pz
            P_new, M_new, pay_new = period_map(z_new)
        z, Pz, M, payload = z_new, P_new, M_new, pay_new
    r = Pz - z
    res = float(np.max(np.abs(r) / scale))
    if M is None:
        M = _monodromy(period_map, z, Pz, scale, fd_step)
    ok = res <= tol
    return ShootingResult(z, ok, res, max_iter, M, "converged" if ok else f"no convergence in {max_iter} iterations", payload)


def _newton_step(M: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solution of ``(I - M) step = r``; the forward step ``r`` where that is singular."""
    if M.shape == (1, 1):  # the free mass: one shooting variable, no LAPACK call
        a = 1.0 - float(M[0, 0])
        step = r / a if a != 0.0 else r
        return step if np.all(np.isfinite(step)) else r
    A = np.eye(len(r)) - M
    try:
        step = np.linalg.solve(A, r)
        if not np.all(np.isfinite(step)) or np.linalg.cond(A) > 1e12:
            step = r
    except np.linalg.LinAlgError:
        step = r
    return step


def _monodromy(period_map, z, Pz, scale, fd_step):
    n = len(z)
    M = np.empty((n, n))
    for j in range(n):
        h = fd_step * scale[j]
        zp = z.copy()
        zp[j] += h
        M[:, j] = (period_map(zp)[0] - Pz) / h
    return M
