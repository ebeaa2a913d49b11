"""Simulated hysteresis loops to draw beside the measured ones.

Where a scene is given (``fdlab process --scene SCENE.toml``, a scene file of ``fdlab
synth``: the rig model and each series' friction law; ``fdlab demo`` passes its own), a
record's loop is simulated at that record's drive level and frequency with its series'
friction law: the steady periodic solution of the rig (:meth:`fdlab.synth.shaker.Rig.scene`,
:func:`fdlab.simulation.find_periodic_solution`), sampled over one period, read the way
the processing reads a record: the friction force of Eq. 18, ``F_cell - m a`` with ``m``
the sledge mass (what the force cell gives, :meth:`~fdlab.synth.shaker.Rig.force_cell`,
i.e. ``F_r + c_b v + k x``), against the displacement with its period mean removed. Its
area over the period, ``int (F_cell - m a) v dt`` (Eq. 19), is what the record's ``Ed_J``
estimates, and its force amplitude (Eq. 20) what ``F0_N`` estimates: a synthetic record
(made by the same simulator, plus sensor noise and the 16-bit converter) lies on its
simulated loop, a measured one shows how far the model is from the rig.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: samples of the simulated period: the solution is exact between events, so the
#: rectangle rule of the loop area errs only at the kinks of v (O(n^-2), below 1e-5
#: relative at 2048; the records resolve E_d to ~1e-3)
LOOP_SAMPLES = 2048
#: shooting tolerance relative to v0, as fdlab synth's (far below what a record resolves)
SHOOTING_TOL = 1e-10


@dataclass(frozen=True)
class SimulatedLoop:
    """One period of a simulated record, as the processing would read it.

    Attributes
    ----------
    t : numpy.ndarray
        Instants over one period, s (excitation phase 0 at t = 0).
    displacement : numpy.ndarray
        m, the period mean removed (as the measured loops are drawn).
    velocity : numpy.ndarray
        m/s.
    friction : numpy.ndarray
        ``F_cell - m_s a`` (Eq. 18), N.
    Ed_J : float
        The loop's area over one period, ``int friction * v dt`` (Eq. 19), J.
    F0_N : float
        The force cell's amplitude (Eq. 20), N.
    regime : str
        The simulator's regime (``stick``, ``stick-slip``, ``continuous``).
    stick_fraction : float
        The simulated fraction of the period at rest.
    """

    t: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    friction: np.ndarray
    Ed_J: float
    F0_N: float
    regime: str
    stick_fraction: float


def load_loop_scene(path: str | os.PathLike):
    """The scene of ``--scene`` (:func:`fdlab.synth.scene_file.load_scene`: a scene file
    of ``fdlab synth``; its errors name the file and the key)."""
    from fdlab.synth.scene_file import load_scene

    return load_scene(Path(path))


def series_law(scene, series: str):
    """The friction law of ``series`` in ``scene``, or None when the scene has no such
    series (its records get no simulated loop)."""
    return next((s.law for s in scene.series if s.name == str(series)), None)


def simulated_loop(scene, series: str, excitation_hz: float, drive_v: float,
                   n: int = LOOP_SAMPLES) -> SimulatedLoop | None:
    """The simulated loop of a record of ``series`` at ``drive_v`` [V] and
    ``excitation_hz`` (module docstring); None when the scene has no such series, the
    drive or frequency is not a finite positive number, or no periodic solution is found
    (a plot then shows the measured loop alone)."""
    from fdlab.simulation import find_periodic_solution
    from fdlab.synth.truth import eq20_amplitude, period_grid

    law = series_law(scene, series)
    if law is None or not (math.isfinite(drive_v) and drive_v > 0
                           and math.isfinite(excitation_hz) and excitation_hz > 0):
        return None
    rig = scene.rig
    sol = find_periodic_solution(rig.scene(drive_v, excitation_hz, law), tol=SHOOTING_TOL)
    if not sol.converged:
        return None
    T = sol.period
    t = period_grid(T, n)
    state = sol.sample(t)
    friction = rig.force_cell(state) - rig.sledge_mass * state["a"]
    return SimulatedLoop(
        t=t, displacement=state["x"] - float(np.mean(state["x"])), velocity=state["v"],
        friction=friction,
        Ed_J=float(np.sum(friction * state["v"]) * (T / n)),  # periodic rectangle rule
        F0_N=eq20_amplitude(lambda s: rig.force_cell(sol.sample(s)), T),
        regime=sol.regime, stick_fraction=float(sol.stick_fraction))
