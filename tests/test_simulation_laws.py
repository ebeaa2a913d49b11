"""Regularised and Stribeck laws against the Coulomb theory (Figs. 3-5) and the energy
balance of every periodic solution."""

import numpy as np
import pytest

from fdlab import theory
from fdlab.errors import FdlabInputError
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb, make_law
from fdlab.scene import Scene, paper_scene
from fdlab.simulation import find_periodic_solution

FR = [0.45, 0.7]  # errors are monotone in the parameter here (curves cross near 0.3)


def _err(law, fr, **kw):
    sol = find_periodic_solution(paper_scene(law, fr, **kw))
    assert sol.converged
    return abs(sol.e_d - theory.coulomb_ed(fr))


@pytest.mark.parametrize("fr", FR)
def test_viscous_stick_converges_to_coulomb(fr):
    errs = [_err("viscous", fr, eta=eta) for eta in (0.1, 0.01, 0.001)]
    assert errs[0] > errs[1] > errs[2]
    # Fig. 3a: at eta = 0.001 v0 the curves are "nearly the same"
    assert errs[2] < 0.01


@pytest.mark.parametrize("fr", FR)
def test_arctan_converges_to_coulomb(fr):
    errs = [_err("arctan", fr, eps=eps) for eps in (10.0, 100.0, 1000.0)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.08  # Fig. 3b at eps = 1000 (a slow O(1/eps^(1/2)) approach in stick-slip)


def test_stiff_arctan_is_close_to_coulomb():
    # eps = 1e6 is very stiff; Radau stays stable and lands within 1e-3 of the closed form
    assert _err("arctan", 0.45, eps=1e6) < 1e-3


@pytest.mark.parametrize("fr", FR)
def test_switch_model_is_almost_the_analytical_curve(fr):
    # the paper: eta = 0.001 m/s and alpha = 10 N s/m give "almost identical" results
    assert _err("switch", fr, eta=1e-3, alpha=10.0) < 0.01


@pytest.mark.parametrize("gamma", [0.7, 0.5])
@pytest.mark.parametrize("fr", [0.3, 0.6, 0.9])
def test_steep_stribeck_is_close_to_gamma_curve(gamma, fr):
    # Fig. 4: v_s = 0.001 m/s is "very similar" to the analytical Fs > Fd curve
    sol = find_periodic_solution(paper_scene("stribeck", fr, gamma=gamma, vs=1e-3))
    assert sol.e_d == pytest.approx(theory.coulomb_ed(fr, gamma=gamma), abs=0.03)


def _optimum(law, **kw):
    """Optimum (f_r, e_d) from a grid with a parabola through the best three points."""
    f = np.linspace(0.44, 0.74, 11)
    e = np.array([find_periodic_solution(paper_scene(law, x, **kw)).e_d for x in f])
    i = int(np.clip(np.argmax(e), 1, len(f) - 2))
    c = np.polyfit(f[i - 1 : i + 2], e[i - 1 : i + 2], 2)
    f_opt = -c[1] / (2 * c[0])
    return f_opt, float(np.polyval(c, f_opt))


# gamma, vs, d -> optimum static friction force relative to the Coulomb Fs > Fd optimum
# (Fig. 4's analytical curve, sqrt(2)/(pi gamma)), as measured; see the issue note.
REALISTIC = [
    ((0.7, 0.01, 0.0), 0.10), ((0.8, 0.01, 0.0), 0.10), ((0.8, 0.1, 0.0), 0.10),
    ((0.8, 0.01, 0.05), 0.10),
]


@pytest.mark.parametrize("params, f_tol", REALISTIC)
def test_realistic_stribeck_optimum_within_ten_percent(params, f_tol):
    """Section 3.2: for gamma in [0.7, 0.8], v_s in [0.01, 0.1] m/s, d < 0.1 N s/m the
    maximum e_d stays within 10 % of 4/pi and the optimum (static) friction force within
    10 % of the Coulomb optimum with the same Fs/Fd (the analytical curves of Fig. 4)."""
    gamma, vs, d = params
    law = "stribeck-viscous" if d else "stribeck"
    kw = {"gamma": gamma, "vs": vs, **({"d": d} if d else {})}
    f_opt, ed_max = _optimum(law, **kw)
    f_th, ed_th = theory.coulomb_optimum(gamma)
    assert abs(ed_max / theory.ED_MAX - 1) < 0.10
    assert abs(f_opt / f_th - 1) < f_tol


def test_slow_stribeck_decay_moves_the_optimum_more_than_ten_percent():
    """The corner gamma = 0.7, v_s = 0.1 m/s of the paper's realistic range: e_d max
    still within 10 %, but the optimum friction force is 11 % below the Fs > Fd Coulomb
    optimum (0.57 against 0.643), and more with viscous friction. fdlab reports what it
    computes; this documents where the paper's 10 % statement is only approximate."""
    f_opt, ed_max = _optimum("stribeck", gamma=0.7, vs=0.1)
    f_th, _ = theory.coulomb_optimum(0.7)
    assert abs(ed_max / theory.ED_MAX - 1) < 0.10
    assert 0.10 < 1 - f_opt / f_th < 0.15


def test_spring_damper_curve_has_the_same_shape():
    """Fig. 1a with w_n/w0 < 1 and zeta < 0.5: one interior maximum, zero at both ends."""
    k, c = 0.36, 2 * 0.2 * np.sqrt(0.36)  # w_n/w0 = 0.6, zeta = 0.2
    fr = np.linspace(0.0, 1.1, 23)[1:]
    ed = []
    for f in fr:
        sol = find_periodic_solution(Scene(m=1.0, law=Coulomb(Fs=f), excitation=Excitation.sine(1, 1), k=k, c=c))
        assert sol.converged
        ed.append(sol.E_d - 0.0)
    ed = np.array(ed)
    i = int(np.argmax(ed))
    assert 0 < i < len(ed) - 3
    assert np.all(np.diff(ed[: i + 1]) > 0) and np.all(np.diff(ed[i:]) <= 1e-12)
    assert ed[-1] == 0.0  # f_r > 1 can stick for good


CASES = [
    ("coulomb", {}), ("coulomb", {"gamma": 0.6}), ("stribeck", {"gamma": 0.7, "vs": 0.01}),
    ("stribeck-viscous", {"gamma": 0.7, "vs": 0.01, "d": 0.1}), ("viscous", {"eta": 0.01}),
    ("arctan", {"eps": 100.0}), ("switch", {}), ("lugre", {"gamma": 0.8, "vs": 0.01}),
]


@pytest.mark.parametrize("law, kw", CASES)
@pytest.mark.parametrize("spring", [False, True])
def test_input_work_equals_dissipation(law, kw, spring):
    """Over one period of a periodic solution W_in = E_d + E_damper (no net change of
    kinetic or potential energy)."""
    scene = paper_scene(law, 0.5, **kw)
    if spring:
        scene = Scene(m=1.0, law=scene.law, excitation=scene.excitation, k=0.3, c=0.1)
    sol = find_periodic_solution(scene)
    assert sol.converged
    # event-driven: exact phases, quadrature ~1e-13; smooth laws: Radau at rtol 1e-9,
    # energies integrated as states, so the balance holds to ~1e-7 of W_in
    tol = 1e-9 if scene.law.set_valued else 1e-6
    assert abs(sol.energy_mismatch) < tol
    assert sol.E_d > 0


def test_unknown_law_and_parameters_are_clear_errors():
    with pytest.raises(FdlabInputError, match="allowed values are"):
        make_law("dahl", Fs=1.0)
    with pytest.raises(FdlabInputError, match="takes no parameter eps"):
        make_law("stribeck", Fs=1.0, eps=3.0)
    with pytest.raises(FdlabInputError, match="gamma"):
        make_law("stribeck", Fs=1.0, gamma=1.5)
    with pytest.raises(FdlabInputError, match="mass"):
        Scene(m=0.0, law=Coulomb(Fs=1.0), excitation=Excitation.sine(1, 1))
    with pytest.raises(FdlabInputError, match="resonance"):
        find_periodic_solution(Scene(m=1.0, law=Coulomb(Fs=0.1), excitation=Excitation.sine(1, 1), k=1.0))


@pytest.mark.parametrize("fr", [0.85, 0.95, 0.98])
def test_switch_model_does_not_step_over_the_break_away(fr):
    """Near f_r = 1 the slip lasts a short window around the force peak, after a stick in
    which the switch model's state is frozen (v' = 0): without a step cap the solver's
    step grew over that window and returned e_d = 0 or half of it. With eta = 1e-6 v0 the
    regularisation bias is ~2 eta/v0 (work-precision report), so 1e-5 against Coulomb."""
    sol = find_periodic_solution(paper_scene("switch", fr, eta=1e-6, alpha=10.0))
    assert sol.converged and sol.regime == "stick-slip"
    assert sol.e_d == pytest.approx(float(theory.coulomb_ed(fr)), abs=1e-5)
