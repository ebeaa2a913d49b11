"""Thin dispatch from the simulator to the compiled kernels, and back to its objects.

:func:`periodic_solution` and :func:`curve_rows` return None where no compiled kernel
applies (or ``FDLAB_NO_JIT=1``, or the kernel reports a case the reference handles with
an error of its own): the caller then runs the pure-Python reference.
"""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING

import numpy as np

from fdlab.simulation import jit

if TYPE_CHECKING:
    from fdlab.scene import Scene
    from fdlab.simulation.periodic import PeriodicSolution

def loaded() -> bool:
    """True once the kernel module (numba, its cache) is loaded in this process. One
    periodic solution takes milliseconds in Python, loading numba and the cache about
    1.5 s CPU: :func:`fdlab.simulation.find_periodic_solution` uses the kernels only
    when a curve (or an earlier import) has loaded them, so ``fdlab simulate`` never
    loads numba."""
    return "fdlab.simulation.jit.setvalued" in sys.modules


def load() -> None:
    """Load (or compile, the first time after install) the set-valued kernels: single
    periodic solutions then use them (:func:`loaded`)."""
    from fdlab.simulation.jit import setvalued  # noqa: F401


def applies(scene: Scene) -> bool:
    """True where a compiled kernel of this module applies to ``scene``."""
    law = scene.law
    if not (jit.enabled() and law.set_valued):
        return False
    if not law.constant_slip:  # numerical slip: the Stribeck curve of Eq. 16 (+ d v)
        return all(hasattr(law, name) for name in ("gamma", "vs", "delta", "_s_cut"))
    if not scene.free_mass:
        # the reference refuses an undamped resonance when a slip starts: leave it to it
        exc = scene.excitation
        om = exc._n * exc.w0
        kk, cc = scene.stiffness / scene.m, scene.damping / scene.m
        den = kk - om**2 + 1j * om * cc
        if np.any(np.abs(den) <= 1e-12 * np.maximum(om**2, kk)):
            return False
    return True


def _excitation_rows(scene: Scene) -> np.ndarray:
    exc = scene.excitation
    terms = exc._terms
    EX = np.zeros((5, len(terms)))
    for j, (om, a, b) in enumerate(terms):
        EX[0, j], EX[1, j], EX[2, j] = om, a, b
    if not scene.free_mass:
        kk, cc = scene.stiffness / scene.m, scene.damping / scene.m
        om = EX[0]
        X = ((EX[1] - 1j * EX[2]) / scene.m) / (kk - om**2 + 1j * om * cc)
        EX[3], EX[4] = X.real, X.imag
    return EX


def scene_vector(scene: Scene, rtol: float) -> np.ndarray:
    """The scene's scalars in the kernel's layout."""
    from fdlab.simulation.budget import MAX_STEPS_PER_PERIOD
    from fdlab.simulation.event_driven import grid_step
    from fdlab.simulation.jit import setvalued as k

    law = scene.law
    P = np.zeros(k.N_SCENE)
    if not law.constant_slip:
        P[k.I_NUMERIC] = 1.0
        P[k.I_GAMMA], P[k.I_VS], P[k.I_DELTA] = law.gamma, law.vs, law.delta
        P[k.I_VISC], P[k.I_SCUT] = law.viscous, law._s_cut
    P[k.I_RTOL] = rtol
    P[k.I_XS], P[k.I_ES] = scene.v0 / scene.w0, scene.F0 * scene.v0 / scene.w0
    P[k.I_STEPS] = MAX_STEPS_PER_PERIOD
    m, c = scene.m, scene.damping
    P[k.I_M], P[k.I_K], P[k.I_C] = m, scene.stiffness, c
    P[k.I_FS] = float(law.static_force)
    P[k.I_FD] = float(law.slip_force_at(0.0))
    P[k.I_T], P[k.I_H], P[k.I_XTOL] = scene.period, grid_step(scene), 1e-15 * scene.period
    P[k.I_A0] = scene.excitation.a0
    P[k.I_FREE] = 1.0 if scene.free_mass else 0.0
    P[k.I_V0], P[k.I_W0], P[k.I_F0] = scene.v0, scene.w0, scene.F0
    kk, cc = scene.stiffness / m, c / m
    mu = -0.5 * cc
    P[k.I_KK], P[k.I_CC], P[k.I_MU], P[k.I_Q2] = kk, cc, mu, mu**2 - kk
    P[k.I_NEUTRAL] = 1.0 if scene.position_neutral else 0.0
    P[k.I_TRANSIENT] = m / c if c else 0.0
    P[k.I_HALFWAVE] = 1.0 if scene.excitation.half_wave_symmetric else 0.0
    return P


def _gauss_legendre() -> np.ndarray:
    from fdlab.simulation.quadrature import GL_W, GL_X

    return np.vstack([GL_X, GL_W])


def _solve(scene: Scene, full0: np.ndarray, guess, tol: float, max_iter: int, use_symmetry: bool,
           rtol: float):
    """Run the compiled shooting from ``full0``; (result vector, phase rows) or None."""
    from fdlab.simulation.jit import setvalued as k

    P = scene_vector(scene, rtol)
    neutral = scene.position_neutral
    if guess is None:
        zg, has = np.zeros(1 if neutral else 2), False
    else:
        zg, has = (np.array([guess[1]]) if neutral else np.asarray(guess[:2], dtype=float)), True
    direct = has and scene.law.monotone
    PH = np.empty((3, k.CAP, k.N_COL))
    R = np.zeros(k.N_RESULT)
    slot = k.solve_level(P, _excitation_rows(scene), scene.excitation.upward_zero_crossings,
                         _gauss_legendre(), PH, np.asarray(full0, dtype=float)[:2].copy(), zg, has,
                         direct, use_symmetry, tol, max_iter, R)
    if R[k.R_STATUS] != k.OK:
        return None
    return R, PH[slot, : int(R[k.R_NPH])].copy()


def _phases(scene: Scene, rows: np.ndarray, rtol: float) -> list:
    """The reference's :class:`~fdlab.simulation.phases.Phase` objects of the phase rows
    (for sampling: the dense output is the reference's own, the closed form or a DOP853
    dense output over the phase's span)."""
    from fdlab.simulation.event_driven import grid_step
    from fdlab.simulation.phases import NumericSlip, Phase, closed_form_slip, stick_phase

    piece = 16 * grid_step(scene)
    transient = scene.m / scene.damping if scene.damping else 0.0
    out = []
    for kind, t0, t1, d, x, v, e, w, c, expo in rows:
        t0, t1, x, v, d = float(t0), float(t1), float(x), float(v), int(d)
        if kind == 0.0:
            out.append(stick_phase(t0, t1, x))
        elif scene.law.constant_slip:
            traj = closed_form_slip(scene, t0, x, v, d)
            out.append(Phase("slip", t0, t1, d, traj, piece=piece, transient=transient))
        else:
            traj = NumericSlip(scene, t0, x, v, d, rtol)
            traj.t_end = t1
            traj.y_end = [float("nan"), 0.0, float(e), float(w), float(c), float(expo)]
            out.append(Phase("slip", t0, t1, d, traj, piece=piece))
    return out


_MESSAGES = {0: "converged", 1: "converged (half-period symmetric shooting)",
             2: "period map returned a non-finite state"}


def periodic_solution(scene: Scene, full0: np.ndarray, guess, tol: float, max_iter: int,
                      use_symmetry: bool, rtol: float) -> PeriodicSolution | None:
    """The compiled counterpart of ``_finish(scene, *_solve_from(...))`` for a constant
    slip force, or None (then the caller runs the reference)."""
    from fdlab.simulation.jit import setvalued as k
    from fdlab.simulation.periodic import PeriodicSolution
    from fdlab.simulation.trajectory import Trajectory

    out = _solve(scene, full0, guess, tol, max_iter, use_symmetry, rtol)
    if out is None:
        return None
    R, rows = out
    n = 1 if scene.position_neutral else 2
    M = np.array([[R[k.R_M00], R[k.R_M01]], [R[k.R_M10], R[k.R_M11]]])[:n, :n]
    floquet = M[0].copy() if n == 1 else np.linalg.eigvals(M)
    frac = float(R[k.R_FRAC])
    regime = "stick" if frac >= 1 - 1e-12 else ("stick-slip" if frac > 0 else "continuous")
    msg = _MESSAGES.get(int(R[k.R_MSG]), f"no convergence in {max_iter} iterations")
    mirror = None if math.isnan(R[k.R_MIRROR]) else float(R[k.R_MIRROR])
    return PeriodicSolution(
        scene=scene, state0=np.array([R[k.R_X0], R[k.R_V0]]), converged=bool(R[k.R_CONV]),
        residual=float(R[k.R_RES]), iterations=int(R[k.R_IT]), floquet=floquet,
        E_d=float(R[k.R_E]), W_in=float(R[k.R_W]), E_damper=float(R[k.R_C]),
        drift=float(R[k.R_DRIFT]), regime=regime, stick_fraction=frac,
        method=scene.law.method_name, message=msg,
        trajectory=Trajectory(_phases(scene, rows, rtol), scene.period, mirror),
    )


def curve_rows(scenes: list[Scene], fr_values: np.ndarray, continuation: bool, tol: float,
               max_iter: int, use_symmetry: bool, rtol: float) -> dict[str, np.ndarray] | None:
    """The columns of :func:`fdlab.simulation.curve.energy_curve` for levels of one scene
    family (the same mass, spring, damper and excitation; a constant slip force), all in
    one compiled loop; None where that does not apply, or where the kernel leaves a level
    to the reference (status not OK: it raises its own error there)."""
    from fdlab.simulation.jit import setvalued as k

    if not scenes or not applies(scenes[0]):
        return None
    s0 = scenes[0]
    kind = type(s0.law)
    if not all(type(s.law) is kind for s in scenes):
        return None
    exc0 = s0.excitation
    for s in scenes:
        if (s.m, s.k, s.c) != (s0.m, s0.k, s0.c) or not (
                s.excitation is exc0 or (s.excitation.w0 == exc0.w0 and s.excitation.a0 == exc0.a0
                                         and np.array_equal(s.excitation.cos, exc0.cos)
                                         and np.array_equal(s.excitation.sin, exc0.sin))):
            return None
    PS = np.array([scene_vector(s, rtol) for s in scenes]) if not s0.law.constant_slip else None
    if PS is None:  # one scene vector, the friction forces per level
        PS = np.repeat(scene_vector(s0, rtol)[None, :], len(scenes), axis=0)
        PS[:, k.I_FS] = [float(s.law.static_force) for s in scenes]
        PS[:, k.I_FD] = [float(s.law.slip_force_at(0.0)) for s in scenes]
    monotone = np.array([bool(s.law.monotone) for s in scenes])
    return _rows(s0, PS, monotone, fr_values, continuation, tol, max_iter, use_symmetry, rtol)


def family_rows(scene: Scene, fr_values: np.ndarray, continuation: bool, tol: float,
                max_iter: int, use_symmetry: bool, rtol: float) -> dict[str, np.ndarray] | None:
    """:func:`curve_rows` for the levels ``scene.at_level(f_r)`` of a constant-slip law,
    without a scene or a law per level: the friction forces come from the law's
    ``level_forces`` (the products :meth:`~fdlab.friction.base.FrictionLaw.at_level`
    forms). Without ``e_d_theory``; None where the kernel does not apply."""
    from fdlab.simulation.jit import setvalued as k

    law = scene.law
    if not (law.constant_slip and applies(scene)):
        return None
    fr = np.asarray(fr_values, dtype=float)
    PS = np.repeat(scene_vector(scene, rtol)[None, :], fr.size, axis=0)
    PS[:, k.I_FS], PS[:, k.I_FD] = law.level_forces(fr * scene.F0)
    monotone = PS[:, k.I_FD] == PS[:, k.I_FS]
    return _rows(scene, PS, monotone, fr, continuation, tol, max_iter, use_symmetry, rtol)


#: the regimes by (stick fraction > 0) + (stick fraction >= 1 - 1e-12), as the reference
#: names them (fdlab.simulation.periodic._finish)
_REGIMES = np.array(["continuous", "stick-slip", "stick"], dtype=object)


def _rows(s0: Scene, PS: np.ndarray, monotone: np.ndarray, fr_values: np.ndarray,
          continuation: bool, tol: float, max_iter: int, use_symmetry: bool,
          rtol: float) -> dict[str, np.ndarray] | None:
    """The compiled loop over the levels ``PS`` of the scene family of ``s0``, and its
    result rows as the table's columns (all but ``e_d_theory``)."""
    from fdlab.normalise import normalised_energy
    from fdlab.simulation.jit import setvalued as k
    from fdlab.simulation.periodic import START_LIMIT, energy_tolerance

    exc0 = s0.excitation
    n = PS.shape[0]
    RS = np.zeros((n, k.N_RESULT))
    fr = np.asarray(fr_values, dtype=float)
    k.solve_curve(PS, _excitation_rows(s0), exc0.upward_zero_crossings, _gauss_legendre(), fr,
                  monotone, continuation, use_symmetry, tol, max_iter, energy_tolerance(s0, rtol),
                  START_LIMIT, RS)
    if np.any(RS[:, k.R_STATUS] != k.OK):
        return None
    frac = RS[:, k.R_FRAC]
    F0 = s0.F0
    cols = {
        "f_r": PS[:, k.I_FS] / F0, "E_d": RS[:, k.R_E], "W_in": RS[:, k.R_W],
        "E_damper": RS[:, k.R_C], "stick_fraction": frac, "phase_lag_rad": RS[:, k.R_LAG],
        "converged": RS[:, k.R_CONV] != 0.0, "residual": RS[:, k.R_RES],
        "iterations": RS[:, k.R_IT].astype(int), "floquet_max": RS[:, k.R_FLOQ],
        "regime": _REGIMES[(frac > 0).astype(np.intp) + (frac >= 1 - 1e-12)],
    }
    cols["e_d"] = np.where(cols["converged"], normalised_energy(RS[:, k.R_E], s0.m, s0.w0, F0), np.nan)
    ref = np.maximum(np.abs(cols["W_in"]), 1e-3 * F0 * s0.v0 * s0.period)
    cols["energy_mismatch"] = (cols["W_in"] - cols["E_d"] - cols["E_damper"]) / ref
    cols["method"] = np.full(n, s0.law.method_name, dtype=object)
    return cols
