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
from scipy.integrate import solve_ivp

from fdlab.errors import FdlabConvergenceError
from fdlab.friction import LuGre, Switch
from fdlab.simulation import budget
from fdlab.simulation.event_driven import grid_step

#: Default solver per smooth law, from measured error against time (issue 6 note,
#: ``scripts/work_precision.py``): LSODA at rtol 1e-11 reaches the error of Radau at 1e-9
#: (1e-11 .. 1e-9 in e_d) in a third to a tenth of the time for the viscous, arctan and
#: LuGre laws; on the switch model (discontinuous inside the band) LSODA chatters, and
#: BDF at 1e-10 has Radau's error at 1e-9 or less in 0.5-0.7 of its time.
DEFAULT_METHODS = {"viscous": "LSODA", "arctan": "LSODA", "lugre": "LSODA", "switch": "BDF"}
#: Default relative tolerance per method.
DEFAULT_RTOL = {"LSODA": 1e-11, "Radau": 1e-9, "BDF": 1e-9}
#: ... and where a law's default method needs another one: BDF at 1e-9 on the switch
#: model has twice the error of 1e-10 (5e-8 against 2e-8 in e_d) for 0.75 of the time.
DEFAULT_LAW_RTOL = {("switch", "BDF"): 1e-10}
DEFAULT_METHOD = "Radau"


#: LuGre: above this bristle stiffness ratio sigma0 / (m w0^2) the lightly damped bristle
#: oscillation makes LSODA crawl (measured on the paper scene: sigma0 = 1e5 -> LSODA 5x
#: faster than Radau; sigma0 = 1e6 at f_r = 0.2 -> LSODA 924 s, Radau 1.6 s; 2e5 and 5e5
#: are fine with LSODA), so Radau is used above it.
LUGRE_LSODA_MAX_STIFFNESS = 5e5


def default_method(law, scene=None) -> str:
    """The default solver of a smooth law (in a scene, for LuGre's stiffness ratio)."""
    if law.name == "lugre" and scene is not None:
        ratio = law.sigma0 / (scene.m * scene.w0**2)
        return "LSODA" if ratio <= LUGRE_LSODA_MAX_STIFFNESS else "Radau"
    return DEFAULT_METHODS.get(law.name, DEFAULT_METHOD)


def default_rtol(law, method: str) -> float:
    """The default relative tolerance of a smooth law integrated by ``method``."""
    return DEFAULT_LAW_RTOL.get((law.name, method), DEFAULT_RTOL.get(method, 1e-9))


def n_states(law) -> int:
    return 2 + law.n_states


def friction_force(scene, t, x, v, z=None):
    """Friction force of a smooth law at the given state (arrays)."""
    law = scene.law
    if isinstance(law, LuGre):
        return law.force_state(v, z)
    if isinstance(law, Switch):
        applied = scene.excitation.force(t) - scene.damping * v - scene.stiffness * x
        return law.force(v, applied)
    return law.force(v)


def make_rhs(scene, energies: bool):
    law, exc, m = scene.law, scene.excitation, scene.m
    k, c = scene.stiffness, scene.damping
    lugre = isinstance(law, LuGre)
    switch = isinstance(law, Switch)

    def rhs(t, y):
        x, v = y[0], y[1]
        F = float(exc.force(np.array([t]))[0])
        if lugre:
            z = y[2]
            zd = law.bristle_rate(v, z)
            fr = law.sigma0 * z + law.sigma1 * zd + law.sigma2 * v
        elif switch:
            fr = float(law.force(v, F - c * v - k * x))
        else:
            fr = float(law.force(v))
        a = (F - c * v - k * x - fr) / m
        out = [v, a]
        if lugre:
            out.append(zd)
        if energies:
            out += [fr * v, F * v, c * v * v]
        return np.array(out)

    def jac(t, y):
        x, v = y[0], y[1]
        n = len(y)
        J = np.zeros((n, n))
        J[0, 1] = 1.0
        F = float(exc.force(np.array([t]))[0])
        if lugre:
            z = y[2]
            g = float(law.stribeck_curve(v))
            speed = abs(v)
            sgn = np.sign(v)
            s = speed / law.vs
            dg = -law.Fs * (1 - law.gamma) * law.delta * s ** (law.delta - 1) * np.exp(-(s**law.delta)) / law.vs if s > 0 else 0.0
            d_ratio = sgn / g - speed * dg * sgn / g**2
            dzd_dv = 1.0 - law.sigma0 * z * d_ratio
            dzd_dz = -law.sigma0 * speed / g
            dfr_dv = law.sigma1 * dzd_dv + law.sigma2
            dfr_dz = law.sigma0 + law.sigma1 * dzd_dz
            J[1, 0] = -k / m
            J[1, 1] = (-c - dfr_dv) / m
            J[1, 2] = -dfr_dz / m
            J[2, 1] = dzd_dv
            J[2, 2] = dzd_dz
            fr = law.force_state(v, z)
            dfr_dx = 0.0
        else:
            applied = F - c * v - k * x
            if switch:
                da = float(law.force_da(v, applied))
                dfr_dv = float(law.force_dv(v, applied)) - c * da
                dfr_dx = -k * da
                fr = float(law.force(v, applied))
            else:
                dfr_dv = float(law.force_dv(v))
                dfr_dx = 0.0
                fr = float(law.force(v))
            J[1, 0] = (-k - dfr_dx) / m
            J[1, 1] = (-c - dfr_dv) / m
        if energies:
            ie = n - 3
            J[ie, 0] = dfr_dx * v
            J[ie, 1] = fr + dfr_dv * v
            if lugre:
                J[ie, 2] = dfr_dz * v
            J[ie + 1, 1] = F
            J[ie + 2, 1] = 2 * c * v
        return J

    return rhs, jac


def atol_vector(scene, rtol: float, energies: bool) -> np.ndarray:
    v0 = scene.v0
    tol = [rtol * v0 / scene.w0, rtol * v0]
    if isinstance(scene.law, LuGre):
        tol.append(rtol * scene.law.Fs / scene.law.sigma0)
    if energies:
        e = scene.F0 * v0 / scene.w0
        tol += [rtol * e] * 3
    return np.array(tol)


class _OutOfBudget(Exception):
    """Raised inside the right-hand side once the work budget is spent (it propagates
    through solve_ivp, LSODA's Fortran included)."""


def integrate_smooth(scene, t0: float, y0: np.ndarray, t1: float, rtol: float = 1e-9,
                     method: str = DEFAULT_METHOD, energies: bool = False, dense: bool = False):
    """Integrate a smooth-law scene from ``t0`` to ``t1``; returns the solve_ivp result.

    At most :data:`fdlab.simulation.budget.MAX_RHS_PER_PERIOD` right-hand-side evaluations
    per period; past them a "too stiff" :class:`~fdlab.errors.FdlabConvergenceError`.
    """
    rhs, jac = make_rhs(scene, energies)
    y0 = np.asarray(y0, dtype=float)
    if energies:
        y0 = np.concatenate([y0, np.zeros(3)])
    kw = {"jac": jac} if method in ("Radau", "BDF", "LSODA") else {}
    if isinstance(scene.law, Switch):
        # at rest inside the band the switch model's state is frozen (v' = 0 exactly), so
        # the error estimate is zero and the step grows until it jumps over the short
        # break-away window near the force peak (e_d = 0 or half of it at f_r >= 0.85):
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
        raise FdlabConvergenceError(f"smooth integration ({method}) failed: {sol.message}")
    return sol
