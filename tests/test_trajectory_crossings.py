"""The velocity crossings of a smooth law's dense output, and the phase lag read from them.

Independent checks: a known velocity (a sine, with and without the half-wave mirror), the
root of the dense output by scipy's brentq, and the phase lag read from many more samples
of the same solution than any estimate here uses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fdlab.excitation import Excitation
from fdlab.friction import make_law
from fdlab.harmonics import crossing_lag
from fdlab.scene import Scene
from fdlab.simulation import find_periodic_solution
from fdlab.simulation.trajectory import DenseSegment, Trajectory


class SineVelocity:
    """A dense output with ``v = sin(t + phi)`` and 40 'steps' over its span."""

    def __init__(self, phi: float, t0: float, t1: float):
        self.phi, self.ts = phi, np.linspace(t0, t1, 41)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.vstack([-np.cos(t + self.phi), np.sin(t + self.phi)])


@pytest.mark.parametrize("phi", [-1.0, 0.3, 2.5])
def test_crossings_of_a_known_velocity_with_and_without_the_mirror(phi):
    T = 2 * math.pi
    truth = (-phi) % T  # sin(t + phi) turns positive at t = -phi (mod T)
    whole = Trajectory([DenseSegment(0.0, T, SineVelocity(phi, 0.0, T), 2)], T)
    assert whole.velocity_upward_crossings() == pytest.approx([truth], abs=1e-13)
    # half a period and its mirror v(t + T/2) = -v(t): the same crossing
    half = Trajectory([DenseSegment(0.0, T / 2, SineVelocity(phi, 0.0, T / 2), 2)], T, mirror=0.0)
    assert half.velocity_upward_crossings() == pytest.approx([truth], abs=1e-13)


SCENES = [("arctan", {"Fd": 0.3, "eps": 1e3}), ("arctan", {"Fd": 0.8, "eps": 1e3}),
          ("viscous", {"Fd": 0.6}), ("lugre", {"Fs": 0.5})]


@pytest.mark.parametrize("law,params", SCENES)
def test_dense_crossings_are_roots_of_the_dense_output_and_give_the_phase_lag(law, params):
    scene = Scene(m=1.0, law=make_law(law, **params), excitation=Excitation.sine(F0=1.0, w0=1.0))
    sol = find_periodic_solution(scene)
    (seg,) = sol.trajectory.segments
    up, down = seg.velocity_crossings()
    assert len(up) == len(down) == 1  # one sign change each way per period here
    for r in up + down:
        v = lambda t: float(seg.solution(np.array([t]))[1][0])  # noqa: E731
        # the root of the same dense output by brentq, to 1e-15 s
        assert r == pytest.approx(brentq(v, r - 1e-4, r + 1e-4, xtol=1e-15), abs=1e-12)
    # the phase lag against 65536 samples per period, whose linear interpolation is off
    # by O(h^2): measured 3e-6 rad at 8192 per period on arctan, so 64x less here; 1e-6
    # rad is above that and far below the 3e-5 the 8192-sample reading erred by on LuGre
    T = sol.period
    t = np.arange(2 * 65536 + 1) * T / 65536
    s = sol.sample(t)
    assert sol.phase_lag == pytest.approx(crossing_lag(t, s["force"], s["v"], T), abs=1e-6)
