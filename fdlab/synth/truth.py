"""Ground truth of one synthetic record, from the periodic solution (never from a record).

All quantities are over one period of the steady periodic state, evaluated on a dense
grid of :data:`DENSE` instants (the solution is exact between events, so this grid only
serves the integrals and to bracket the extremes):

* ``E_d``: friction energy per cycle, ``int F_r v dt`` (Eq. 7), from the simulator;
* ``F0``: force amplitude by Eq. 20 on the noise-free force-cell signal. The steady
  state is periodic, so every period has the same ``max - min`` and Eq. 20 is half the
  ``max - min`` of one period. Each extreme is refined by a bounded scalar search
  around the best grid point, so it does not depend on the grid;
* ``e_d = m_s w^2 E_d / F0^2`` (Eq. 10) with the sledge mass of ``rig.toml`` and
  ``f_r = Fs / F0`` (Eq. 2) with the static friction force;
* ``E_eq19 = E_d + c_b int v^2 dt``: what Eq. 19 gives on the noise-free record, since
  ``F_cell - m_s a = F_r + c_b v + k x`` and ``k x v`` integrates to zero over a period;
* ``stick_definition``: what ``stick_fraction`` and ``regime`` count. A set-valued law
  (Coulomb, Stribeck) rests exactly, v = 0 over an interval: ``rest``, a fact of the
  motion. A smooth law (viscous, arctan, switch, LuGre, tanh) never rests; it creeps,
  and its stick fraction is the simulator's convention, the time with
  ``|v| <= 1 % v0`` and ``|a| <= 1 % F0/m`` (:data:`fdlab.friction.base.STICK_V`,
  ``STICK_A``): a different band gives a different number for the same motion, and a
  rig reads the rest its own noise resolves. Only ``rest`` values are a truth to score a
  measured stick fraction or threshold against.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from fdlab.friction import FrictionLaw
from fdlab.friction.base import STICK_A, STICK_V
from fdlab.normalise import normalised_energy, normalised_friction
from fdlab.synth.shaker import Rig

#: Instants per period of the dense grid. The periodic rectangle rule of int v^2 dt has an
#: error O(DENSE^-2) at the kinks of v (stick onsets): below 1e-6 relative for 4096.
DENSE = 4096


def dynamic_force(law: FrictionLaw) -> float:
    """The sliding friction force ``Fd`` [N] of a law (``gamma Fs`` where it has gamma)."""
    params = law.describe()
    if "Fd" in params:
        return float(params["Fd"])
    if "gamma" in params:
        return float(params["gamma"]) * law.static_force
    return law.static_force


def period_grid(period: float, n: int = DENSE) -> np.ndarray:
    """``n`` equidistant instants of one period, the end point not repeated."""
    return np.arange(n) * (period / n)


def eq20_amplitude(signal, period: float, n: int = DENSE) -> float:
    """Half of ``max - min`` over one period of a periodic ``signal(t)`` (Eq. 20).

    The extremes of the grid are refined by a bounded search within one grid step on
    each side (``xatol`` = 1e-12 of the period), which also finds a one-sided limit at a
    jump of the signal.
    """
    t = period_grid(period, n)
    y = signal(t)
    dt = period / n
    out = []
    for sign, i in ((1.0, int(np.argmax(y))), (-1.0, int(np.argmin(y)))):
        res = minimize_scalar(lambda s, sign=sign: -sign * float(signal(np.array([s]))[0]),
                              bounds=(t[i] - dt, t[i] + dt), method="bounded",
                              options={"xatol": 1e-12 * period})
        out.append(max(sign * y[i], -res.fun))
    return 0.5 * (out[0] + out[1])


#: ``stick_definition`` of a law with an exact rest
REST = "rest"


def stick_definition(law: FrictionLaw) -> str:
    """What the truth's stick fraction counts for ``law`` (see the module docstring):
    :data:`REST`, or the convention of a smooth law, in words."""
    if law.set_valued:
        return REST
    return (f"convention (no rest): |v| <= {100 * STICK_V:g} % v0 and "
            f"|a| <= {100 * STICK_A:g} % F0/m")


def record_truth(sol, rig: Rig, law: FrictionLaw, f: float, drive_v: float) -> dict[str, Any]:
    """The ground-truth columns of one record (see the module docstring).

    ``sol`` is the :class:`PeriodicSolution` of ``rig.scene(drive_v, f, law)``.
    """
    T = sol.period
    t = period_grid(T)
    state = sol.sample(t)
    v2 = float(np.sum(state["v"] ** 2) * (T / DENSE))  # periodic rectangle rule
    F0 = eq20_amplitude(lambda s: rig.force_cell(sol.sample(s)), T)
    w = 2.0 * math.pi * f
    Fs = law.static_force
    return {
        "law": law.name,
        "Fs_N": Fs,
        "Fd_N": dynamic_force(law),
        "coil_force_N": rig.gain(f) * drive_v,
        "F0_N": F0,
        "E_d_J": float(sol.E_d),
        "E_eq19_J": float(sol.E_d) + rig.bearing_damping * v2,
        "E_shaker_J": rig.back_emf_damping * v2,
        "W_in_J": float(sol.W_in),
        "e_d": normalised_energy(float(sol.E_d), rig.sledge_mass, w, F0),
        "f_r": normalised_friction(Fs, F0),
        "regime": sol.regime,
        "stick_fraction": float(sol.stick_fraction),
        "stick_definition": stick_definition(law),
        "converged": bool(sol.converged),
        "residual": float(sol.residual),
    }


def threshold_drive(rig: Rig, law: FrictionLaw, f: float, stick_v: float, slide_v: float,
                    rel_tol: float = 1e-5) -> dict[str, float]:
    """The true stick-slip / continuous threshold of one rig, law and frequency.

    Bisection on the drive amplitude between ``stick_v`` (a level whose periodic solution
    sticks) and ``slide_v`` (one that slides continuously) on the simulator's regime,
    until the bracket is narrower than ``rel_tol`` of it: the level where the stick
    fraction reaches 0 (section 2). Returns ``drive_v``, ``F0_N`` (Eq. 20 on the
    noise-free force-cell signal there, as :func:`record_truth`) and ``f_r`` (``Fs / F0``).
    """
    from fdlab.errors import FdlabConvergenceError
    from fdlab.simulation import find_periodic_solution

    def solve(v: float):
        sol = find_periodic_solution(rig.scene(v, f, law), tol=1e-10)
        if not sol.converged:
            raise FdlabConvergenceError(f"no periodic solution at {f:g} Hz, {v:g} V")
        return sol

    lo, hi = float(stick_v), float(slide_v)
    if solve(lo).stick_fraction <= 0 or solve(hi).stick_fraction > 0:
        raise ValueError(f"{lo:g} V must stick and {hi:g} V slide continuously at {f:g} Hz")
    while abs(hi - lo) > rel_tol * abs(hi):
        mid = 0.5 * (lo + hi)
        if solve(mid).stick_fraction > 0:
            lo = mid
        else:
            hi = mid
    sol = solve(hi)
    F0 = eq20_amplitude(lambda s: rig.force_cell(sol.sample(s)), sol.period)
    return {"drive_v": hi, "F0_N": F0, "f_r": law.static_force / F0}
