"""energy_curve: the e_d(f_r) table of `fdlab curve`, with continuation along f_r."""

import numpy as np
import pytest

from fdlab import theory
from fdlab.excitation import Excitation
from fdlab.friction import make_law
from fdlab.scene import Scene
from fdlab.simulation.curve import CURVE_COLUMNS, energy_curve, extrapolated_state

SINE = Excitation.sine(1.0, 1.0)


def test_extrapolation_is_exact_for_a_parabola():
    f = [0.1, 0.2, 0.35]
    states = [np.array([0.0, 1 - 2 * x + 3 * x * x]) for x in f]
    assert extrapolated_state(f, states, 0.5)[1] == pytest.approx(1 - 1.0 + 0.75, abs=1e-14)
    assert extrapolated_state(f[-1:], states[-1:], 0.5)[1] == states[-1][1]  # constant


@pytest.mark.parametrize("name,params,monotone", [
    ("coulomb", {"Fs": 1.0}, True), ("coulomb", {"Fs": 1.0, "Fd": 0.7}, False),
    ("viscous", {"Fd": 1.0}, True), ("arctan", {"Fd": 1.0}, True),
    ("stribeck", {"Fs": 1.0, "gamma": 0.7, "vs": 0.1}, False),
    ("switch", {"Fd": 1.0}, False), ("lugre", {"Fs": 1.0, "gamma": 0.7, "vs": 0.1}, False),
])
def test_monotone_laws(name, params, monotone):
    assert make_law(name, **params).monotone is monotone


def _coulomb(f):
    return Scene(m=1.0, law=make_law("coulomb", Fs=f), excitation=SINE)


def test_continuation_gives_the_same_curve_in_fewer_newton_steps():
    fr = np.linspace(0.01, 0.99, 60)
    cont = energy_curve(_coulomb, fr)
    cold = energy_curve(_coulomb, fr, continuation=False)
    assert list(cont.columns) == list(CURVE_COLUMNS)
    assert cont["converged"].all() and cold["converged"].all()
    # both closed form up to event location: 1e-12 is far above their ~1e-14 errors
    assert np.max(np.abs(cont["e_d"] - theory.coulomb_ed(fr))) < 1e-12
    assert np.max(np.abs(cont["e_d"] - cold["e_d"])) < 1e-12
    assert (cont["regime"] == cold["regime"]).all()
    sliding = (cont["regime"] == "continuous").to_numpy()
    # the extrapolated start saves Newton steps on the sliding levels (measured: 2-3
    # instead of 4); stick-slip levels are answered from rest, except next to the
    # switch, where rest is not yet on the solution and Newton starts from the
    # extrapolated sliding state (one more step there)
    assert cont["iterations"][sliding].sum() < cold["iterations"][sliding].sum() - len(fr) // 3
    extra = cont["iterations"][~sliding] - cold["iterations"][~sliding]
    assert extra.min() >= 0 and extra.max() <= 1 and extra.sum() <= 1
    assert np.allclose(cont["e_d_theory"], theory.coulomb_ed(fr), rtol=0, atol=1e-15)


def test_continuation_is_not_used_where_several_solutions_may_exist():
    """Stribeck (Fs > Fd) can have a sticking and a sliding solution: every level is shot
    from rest, so the table is the same with and without continuation, step for step."""
    def scene_at(f):
        return Scene(m=1.0, law=make_law("stribeck", Fs=f, gamma=0.7, vs=0.1), excitation=SINE)

    fr = np.linspace(0.2, 0.7, 6)
    a = energy_curve(scene_at, fr)
    b = energy_curve(scene_at, fr, continuation=False)
    assert (a["iterations"] == b["iterations"]).all()
    assert np.array_equal(a["e_d"].to_numpy(), b["e_d"].to_numpy())


def test_continuation_on_a_smooth_monotone_law():
    def scene_at(f):
        return Scene(m=1.0, law=make_law("arctan", Fd=f, eps=100.0), excitation=SINE)

    fr = np.linspace(0.1, 0.4, 5)
    a = energy_curve(scene_at, fr)
    b = energy_curve(scene_at, fr, continuation=False)
    assert a["converged"].all() and b["converged"].all()
    # LSODA at rtol 1e-11 and shooting to 1e-10: both ends agree to 1e-8
    assert np.max(np.abs(a["e_d"] - b["e_d"])) < 1e-8


@pytest.mark.parametrize("name,params", [
    ("stribeck", {"Fs": 0.5, "gamma": 0.7, "vs": 0.1}),
    ("viscous", {"Fd": 0.5}),
])
def test_a_scene_gives_the_curve_of_its_levels_for_every_law(name, params, no_jit):
    """``energy_curve(scene)`` sets the law's level force (Fs, or Fd for a law without a
    static force) to f_r F0 and keeps its other parameters: the same table as the
    levels built one by one (the reference path; Coulomb's compiled form is in
    test_simulation_jit)."""
    scene = Scene(m=2.0, law=make_law(name, **params), excitation=Excitation.sine(1.5, 1.0))
    levels = [0.2, 0.6]
    by_scene = no_jit(energy_curve, scene, levels)
    by_hand = no_jit(energy_curve, lambda f: Scene(
        m=2.0, law=make_law(name, **{**params, scene.law.level: f * 1.5}),
        excitation=Excitation.sine(1.5, 1.0)), levels)
    assert by_scene["e_d"].tolist() == by_hand["e_d"].tolist()
    assert by_scene["f_r"].tolist() == pytest.approx(levels, rel=1e-15)
    assert scene.at_level(0.6).law.describe() == {**scene.law.describe(), scene.law.level: 0.6 * 1.5}
