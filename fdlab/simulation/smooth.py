"""Integration of the smooth (regularised) friction laws with a stiff solver.

Viscous stick (Eq. 11), arctan (Eq. 12), the switch model (Eq. 13) and LuGre are stiff
when their parameter is tight (arctan eps up to 1e6, eta down to 1e-6 v0, a large
bristle stiffness). They are integrated by a stiff solver of ``solve_ivp`` (LSODA, BDF or
Radau IIA, defaults below) with the analytic Jacobian; the energies of Eq. 7 are
integrated as extra states.

State vector: ``[x, v]`` plus ``z`` for LuGre, and in energy runs
``[E_friction, W_input, E_damper]`` after them.
"""

from __future__ import annotations

import warnings

import numpy as np

from fdlab.friction.base import SOLVER_RTOL
from fdlab.simulation import budget
from fdlab.simulation.event_driven import grid_step

#: Default relative tolerance per method (the laws' own: :attr:`SmoothLaw.solver_rtol`).
DEFAULT_RTOL = SOLVER_RTOL


def default_method(law, scene=None) -> str:
    """The default solver of a smooth law (:meth:`SmoothLaw.default_method`)."""
    return law.default_method(scene)


def default_rtol(law, method: str) -> float:
    """The default relative tolerance of a smooth law integrated by ``method``."""
    return law.default_rtol(method)


def n_states(law) -> int:
    return 2 + law.n_states


def friction_force(scene, t, x, v, z=None):
    """Friction force of a smooth law at the given states (arrays; ``z`` of shape
    ``(n_states, ...)`` or None)."""
    applied = scene.excitation.force(t) - scene.damping * v - scene.stiffness * x
    return scene.law.force(v, applied, z)


def make_rhs(scene, energies: bool):
    """Right-hand side and Jacobian of ``[x, v, z..., (E_friction, W_input, E_damper)]``
    from the law's :meth:`~fdlab.friction.SmoothLaw.rhs` and
    :meth:`~fdlab.friction.SmoothLaw.jac` (the chain rule through ``applied = F - c v - k x``
    is applied here)."""
    law, exc, m = scene.law, scene.excitation, scene.m
    k, c = scene.stiffness, scene.damping
    ns = law.n_states
    law_rhs, law_jac = law.rhs, law.jac

    def rhs(t, y):
        x, v = y[0], y[1]
        F = float(exc.force(np.array([t]))[0])
        fr, zd = law_rhs(v, F - c * v - k * x, y[2 : 2 + ns])
        a = (F - c * v - k * x - fr) / m
        out = [v, a, *zd]
        if energies:
            out += [fr * v, F * v, c * v * v]
        return np.array(out)

    def jac(t, y):
        x, v = y[0], y[1]
        n = len(y)
        J = np.zeros((n, n))
        J[0, 1] = 1.0
        F = float(exc.force(np.array([t]))[0])
        fr, dfr_dv, da, dfr_dz, dzd_dv, dzd_dz = law_jac(v, F - c * v - k * x, y[2 : 2 + ns])
        dfr_dv = dfr_dv - c * da
        dfr_dx = -k * da
        J[1, 0] = (-k - dfr_dx) / m
        J[1, 1] = (-c - dfr_dv) / m
        for i in range(ns):
            J[1, 2 + i] = -dfr_dz[i] / m
            J[2 + i, 1] = dzd_dv[i]
            for j in range(ns):
                J[2 + i, 2 + j] = dzd_dz[i][j]
        if energies:
            ie = n - 3
            J[ie, 0] = dfr_dx * v
            J[ie, 1] = fr + dfr_dv * v
            for i in range(ns):
                J[ie, 2 + i] = dfr_dz[i] * v
            J[ie + 1, 1] = F
            J[ie + 2, 1] = 2 * c * v
        return J

    return rhs, jac


def state_scales(scene) -> np.ndarray:
    """Scales of ``[x, v, z...]``: ``v0 / w0``, ``v0`` and the law's state scales."""
    return np.array([scene.v0 / scene.w0, scene.v0, *scene.law.state_scales(scene)])


def atol_vector(scene, rtol: float, energies: bool) -> np.ndarray:
    """Absolute tolerances: ``rtol`` times the scales of :func:`state_scales` (and of
    the energies, ``F0 v0 / w0``)."""
    v0 = scene.v0
    tol = [rtol * v0 / scene.w0, rtol * v0, *scene.law.state_scales(scene, rtol)]
    if energies:
        e = scene.F0 * scene.v0 / scene.w0
        tol += [rtol * e] * 3
    return np.array(tol)


class _OutOfBudget(Exception):
    """Raised inside the right-hand side once the work budget is spent (it propagates
    through solve_ivp, LSODA's Fortran included)."""


def integrate_smooth(scene, t0: float, y0: np.ndarray, t1: float, rtol: float = 1e-9,
                     method: str = "Radau", energies: bool = False, dense: bool = False):
    """Integrate a smooth-law scene from ``t0`` to ``t1``; returns the solve_ivp result.

    At most :data:`fdlab.simulation.budget.MAX_RHS_PER_PERIOD` right-hand-side evaluations
    per period; past them a "too stiff" :class:`~fdlab.errors.FdlabConvergenceError`.
    """
    from scipy.integrate import solve_ivp  # heavy (scipy.optimize too): only where used

    rhs, jac = make_rhs(scene, energies)
    y0 = np.asarray(y0, dtype=float)
    if energies:
        y0 = np.concatenate([y0, np.zeros(3)])
    kw = {"jac": jac} if method in ("Radau", "BDF", "LSODA") else {}
    if scene.law.cap_step:
        # a law whose state can freeze exactly (the switch model at rest in its band):
        # steps are capped at the event grid of the set-valued laws, T / 64 per harmonic
        kw["max_step"] = grid_step(scene)
    limit = int(budget.MAX_RHS_PER_PERIOD * budget.periods(scene, t0, t1))
    count = 0

    def counted(t, y):
        nonlocal count
        count += 1
        if count > limit:
            raise _OutOfBudget
        return rhs(t, y)

    try:
        with warnings.catch_warnings():  # LSODA's and numpy's warnings: the error says it
            warnings.simplefilter("ignore")
            sol = solve_ivp(counted, (t0, t1), y0, method=method, rtol=rtol,
                            atol=atol_vector(scene, rtol, energies), dense_output=dense, **kw)
    except _OutOfBudget:
        raise budget.too_stiff(scene, budget.MAX_RHS_PER_PERIOD, "right-hand-side evaluations",
                               f"{method}, rtol {rtol:g}") from None
    except (ValueError, FloatingPointError, ZeroDivisionError, OverflowError) as exc:
        # the state overflowed (a law parameter of 1e300): no solution to report
        raise budget.too_stiff(scene, budget.MAX_RHS_PER_PERIOD, "right-hand-side evaluations",
                               f"{method}, rtol {rtol:g}",
                               f"overflows the integration ({exc})") from None
    if sol.status != 0:
        # the step size underflowed: the law's stiff parameters are named
        raise budget.too_stiff(scene, budget.MAX_RHS_PER_PERIOD, "right-hand-side evaluations",
                               f"{method}, rtol {rtol:g}",
                               f"makes {method} fail ({sol.message.rstrip('.')})")
    return sol
