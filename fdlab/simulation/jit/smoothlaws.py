"""Dispatch of the smooth laws to the compiled stiff integrator (:mod:`.stiff`).

The smooth laws with a compiled right-hand side (:attr:`SmoothLaw.compiled_kind`:
arctan, LuGre, viscous stick, tanh) name this module as their ``kernels``; it has the
interface of :mod:`.dispatch` (``loaded``, ``applies``, ``periodic_solution``,
``curve_rows``). The compiled part is the integration (:func:`.stiff.radau` with the
law's compiled right-hand side and Jacobian): the shooting, the half-period
symmetry, the energies, the closure check, the stick fraction, the phase lag and the
dense output are the reference's own code (:mod:`fdlab.simulation.periodic`), run on
the compiled period map, so every answer is computed the same way as on the
pure-Python path with ``method="Radau"``. A compiled integration that fails (step
size underflow, work budget, overflow) is run again by the reference, which then
gives its own answer or error.

The Python overhead per friction level (the Newton loop, the solution object, the 8192
samples of the stick fraction and the velocity crossings of the phase lag) is measured by
``scripts/bench_simulate.py --smooth``.
"""

from __future__ import annotations

import importlib
import math
import sys
from typing import TYPE_CHECKING

import numpy as np

from fdlab.simulation import jit

if TYPE_CHECKING:
    from fdlab.scene import Scene
    from fdlab.simulation.periodic import PeriodicSolution

_KERNELS = "fdlab.simulation.jit.stiff"


def loaded() -> bool:
    """True once the compiled integrator (numba and its cache) is loaded in this
    process: a single periodic solution uses it only then (loading costs about a
    second; :func:`fdlab.simulation.curve.energy_curve` loads it for a curve)."""
    return _KERNELS in sys.modules


def load() -> None:
    """Load (or compile, the first time after install) the compiled integrator."""
    importlib.import_module(_KERNELS)


def applies(scene: Scene) -> bool:
    """True for a smooth law with compiled kernels (unless ``FDLAB_NO_JIT=1``)."""
    law = scene.law
    return jit.enabled() and not law.set_valued and law.compiled_kind is not None


class CompiledRun:
    """What :func:`integrator`'s function returns: the fields of ``solve_ivp``'s result
    that the simulator reads (``y[:, -1]``, the end state; ``sol``, the dense output)."""

    def __init__(self, y_end: np.ndarray, dense=None):
        self.y = y_end[:, None]
        self.sol = dense
        self.status = 0


def integrator(scene: Scene):
    """A drop-in for :func:`fdlab.simulation.smooth.integrate_smooth` on ``scene`` that
    integrates by the compiled Radau IIA (``method`` must be Radau), with the same
    absolute tolerances, step cap and work budget."""
    from fdlab.simulation import budget, smooth
    from fdlab.simulation.event_driven import grid_step
    from fdlab.simulation.jit import stiff
    from fdlab.simulation.jit.dense import RadauDense

    kind, P = law_vector(scene)
    EX = excitation_rows(scene)
    max_step = grid_step(scene) if scene.law.cap_step else math.inf
    n_motion = 2 + scene.law.n_states

    def integrate(_scene, t0, y0, t1, rtol=1e-9, method="Radau", energies=False, dense=False):
        y = np.asarray(y0, dtype=float)
        if energies:
            y = np.concatenate([y, np.zeros(3)])
        limit = int(budget.MAX_RHS_PER_PERIOD * budget.periods(scene, t0, t1))
        try:
            status, y_end, _, TS, YS, QS = stiff.radau(
                kind, P, EX, float(t0), y, float(t1), float(rtol),
                smooth.atol_vector(scene, rtol, energies), max_step, limit, dense)
        except (ZeroDivisionError, OverflowError, ValueError):  # a singular step matrix
            status, y_end = stiff.NON_FINITE, y
        if status != stiff.OK or not np.all(np.isfinite(y_end)):
            # the reference decides (its own error, or an answer)
            return smooth.integrate_smooth(scene, t0, y[:n_motion], t1, rtol=rtol, method="Radau",
                                           energies=energies, dense=dense)
        return CompiledRun(y_end, RadauDense(TS, YS, QS) if dense else None)

    return integrate


def law_vector(scene) -> tuple[int, np.ndarray]:
    """``(kind, P)`` of a smooth-law scene in the layout of :mod:`.stiff`."""
    from fdlab.simulation.jit import stiff as k

    law = scene.law
    kind = {"arctan": k.ARCTAN, "lugre": k.LUGRE, "viscous": k.VISCOUS, "tanh": k.TANH}[law.compiled_kind]
    P = np.zeros(k.N_P)
    P[k.I_M], P[k.I_K], P[k.I_C] = scene.m, scene.stiffness, scene.damping
    P[k.I_A0], P[k.I_NS] = scene.excitation.a0, law.n_states
    if kind == k.ARCTAN:
        P[k.I_LAW], P[k.I_LAW + 1] = law.Fd, law.eps
    elif kind in (k.VISCOUS, k.TANH):
        P[k.I_LAW], P[k.I_LAW + 1] = law.Fd, law.eta
    else:
        P[k.I_LAW: k.I_LAW + 8] = (law.Fs, law.gamma, law.vs, law.delta, law.sigma0,
                                    law.sigma1, law.sigma2, law._s_cut)
    return kind, P


def excitation_rows(scene) -> np.ndarray:
    """The excitation's harmonics as rows ``(omega, a, b)``."""
    terms = scene.excitation._terms
    EX = np.zeros((len(terms), 3))
    for j, term in enumerate(terms):
        EX[j] = term
    return EX


def periodic_solution(scene: Scene, full0: np.ndarray, guess, tol: float, max_iter: int,
                      use_symmetry: bool, rtol: float) -> PeriodicSolution | None:
    """The periodic solution by the reference's shooting on the compiled period map
    (the law's :attr:`~fdlab.friction.SmoothLaw.compiled_solver`, Radau)."""
    from fdlab.simulation import periodic

    method = scene.law.compiled_solver
    integrate = integrator(scene)
    res, y0 = periodic._solve_from(scene, full0, tol, rtol, method, max_iter, use_symmetry, guess,
                                   integrate=integrate)
    return periodic._finish(scene, res, y0, rtol, method, tol, integrate=integrate)


def curve_rows(*_args, **_kw) -> None:
    """No compiled curve loop for smooth laws: :func:`~fdlab.simulation.curve.energy_curve`
    runs its levels one by one (each through :func:`periodic_solution`)."""
    return None
