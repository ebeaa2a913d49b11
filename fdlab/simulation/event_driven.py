"""Event-driven integration of set-valued friction laws with exact stick.

Stick starts when the velocity reaches zero and the applied force
``|F_ex(t) - k x|`` does not exceed the static force ``Fs``; it ends exactly when that
force reaches ``Fs``. No velocity window, no chattering: during stick ``v = 0`` holds
exactly and the friction force is whatever balances the applied force (Eq. 1).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fdlab.errors import FdlabConvergenceError
from fdlab.simulation import budget
from fdlab.simulation.phases import slip_until_rest, stick_phase
from fdlab.simulation.roots import first_nonpositive
from fdlab.simulation.trajectory import Segment

if TYPE_CHECKING:
    from fdlab.scene import Scene

#: A period with more phases than this is refused (it would mean chattering).
MAX_PHASES_PER_PERIOD = 2000


def grid_step(scene: Scene) -> float:
    """Grid step on which events are bracketed before they are located exactly: 64 per
    period of the highest harmonic and, with a spring, of the natural frequency
    ``sqrt(k/m)`` (a stiff spring's oscillation reverses the velocity between coarser
    points: measured e_d 1 % off at w_n = 100 w0 on T/64). Normal scenes (``w_n <= w0``)
    keep ``T / 64`` per harmonic."""
    h = scene.period / (64.0 * scene.excitation.n_harmonics)
    if scene.k is not None:
        h = min(h, 2.0 * math.pi / (64.0 * math.sqrt(scene.k / scene.m)))
    return h


def integrate(scene: Scene, t0: float, x0: float, v0: float, t1: float, rtol: float = 1e-12,
              keep: bool = True, sensitivity: bool = False
              ) -> tuple[list[Segment], float, float] | tuple[list[Segment], float, float, float | None]:
    """Integrate a scene with a set-valued law from ``t0`` to ``t1``.

    Parameters
    ----------
    scene : Scene
        Its law must be set-valued (Coulomb, Stribeck, Stribeck + viscous).
    t0, x0, v0 : float
        Initial instant and state.
    t1 : float
        Final instant.
    rtol : float
        Relative tolerance of the numerical slip phases (closed-form phases are exact).
    keep : bool
        Keep the phases (False to save memory when only the end state is wanted).
    sensitivity : bool
        Also return ``dv1/dv0`` for a scene without spring (position neutral): the
        product of the variational factors of the slip phases,
        ``exp(-int (c + dFslip/d|v|) / m dt)``, and of the saltation factors
        ``a+ / a-`` of the velocity reversals; 0 once a stick phase resets the state;
        None where a reversal is grazing (``a- = 0``).

    Returns
    -------
    phases, x1, v1 (, dv1_dv0)
        The phases in order and the state at ``t1``.
    """
    if sensitivity and not scene.position_neutral:
        raise ValueError("sensitivity is implemented for scenes without a spring only")
    law, exc = scene.law, scene.excitation
    k = scene.stiffness
    Fs = float(law.static_force)
    h = grid_step(scene)
    xtol = 1e-15 * scene.period
    phases: list[Segment] = []
    t, x, v = float(t0), float(x0), float(v0)
    sens: float | None = 1.0
    m, c = scene.m, scene.damping
    n = 0
    # the DOP853 step budget of the numerical slip phases over [t0, t1]
    steps_left = [int(budget.MAX_STEPS_PER_PERIOD * budget.periods(scene, t0, t1))]
    while t < t1:
        n += 1
        if n > MAX_PHASES_PER_PERIOD * max(1, int(np.ceil((t1 - t0) / scene.period))):
            raise FdlabConvergenceError(
                f"event-driven integration: more than {MAX_PHASES_PER_PERIOD} stick/slip phases "
                f"per period near t = {t:.6g} s (chattering); check the scene parameters"
            )
        if v == 0.0:
            xs = x
            applied = exc.force_at(t) - k * xs
            if abs(applied) <= Fs:
                sens = 0.0
                t_break = stick_end(exc, k * xs, Fs, t, t1, h, xtol)
                if t_break is None:
                    if keep:
                        phases.append(stick_phase(t, t1, xs))
                    return (phases, xs, 0.0, sens) if sensitivity else (phases, xs, 0.0)
                if t_break > t and keep:
                    phases.append(stick_phase(t, t_break, xs))
                t = t_break
                applied = exc.force_at(t) - k * xs
            elif sens and phases:
                # reversal without stick: saltation factor a+/a- of the crossing
                f_slip = float(law.slip_force_at(0.0))
                s_old = phases[-1].direction
                a_minus = applied - s_old * f_slip
                sens = None if a_minus == 0 else sens * (applied + s_old * f_slip) / a_minus
            direction = 1 if applied > 0 else -1
        else:
            direction = 1 if v > 0 else -1
        phase, x, v, _ = slip_until_rest(scene, t, x, v, direction, t1, rtol, h, xtol, steps_left)
        if sensitivity and sens:
            sens *= _slip_factor(scene, phase, m, c)
        if keep or sensitivity:
            phases.append(phase)
        t = phase.t_end
    return (phases, x, v, sens) if sensitivity else (phases, x, v)


def stick_end(exc, spring_force: float, Fs: float, t0: float, t1: float, h: float,
              xtol: float) -> float | None:
    """First instant after ``t0`` where the applied force ``|F(t) - k x|`` reaches ``Fs``."""
    return first_nonpositive(
        lambda tt: Fs - np.abs(exc.force(tt) - spring_force), t0, t1, h, xtol,
        g_at=lambda tt: Fs - abs(exc.force_at(tt) - spring_force),
        dg_at=lambda tt: -math.copysign(1.0, exc.force_at(tt) - spring_force) * exc.dforce_at(tt),
    )


def _slip_factor(scene, phase: Segment, m: float, c: float) -> float:
    """``exp(-int (c + dFslip/d|v|) dt / m)`` over a slip phase: the variational factor."""
    return float(np.exp(-phase.variational_exponent(scene) / m))
