"""Tests of the closed-form Coulomb theory (fdlab.theory, section 2 of the paper).

Independent references: the numbers printed in the issue (Eqs. 6, 8, 9), a numerical
maximisation, numerical quadrature of the piecewise velocity, the input work (energy
conservation), and the equation of motion itself checked by finite differences.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from fdlab import theory
from fdlab.errors import FdlabInputError


def test_constants_match_the_paper() -> None:
    # the issue gives six decimals, so 1e-6 is the precision of the reference itself
    assert abs(theory.THRESHOLD - 0.537029) < 1e-6
    assert abs(theory.F_OPT - 0.450158) < 1e-6
    assert abs(theory.ED_MAX - 1.273240) < 1e-6
    assert theory.PHASE_OPT == pytest.approx(np.pi / 4, abs=1e-15)
    assert theory.stick_slip_threshold(1.0) == pytest.approx(theory.THRESHOLD, abs=1e-15)


def test_numerical_optimum_is_eqs_8_and_9() -> None:
    res = minimize_scalar(lambda f: -theory.coulomb_ed(f), bounds=(0.01, 0.99),
                          method="bounded", options={"xatol": 1e-10})
    # e_d is quadratic at the optimum: an xatol of 1e-10 locates f to ~1e-8 at best,
    # while the maximum value itself is found to ~1e-15
    assert abs(res.x - np.sqrt(2) / np.pi) < 1e-7
    assert abs(-res.fun - 4 / np.pi) < 1e-12
    assert theory.coulomb_phase_shift(theory.F_OPT) == pytest.approx(np.pi / 4, abs=1e-14)


def test_continuous_formula_and_regimes() -> None:
    f = np.array([0.05, 0.2, 0.45, 0.53])
    assert_allclose(theory.coulomb_ed(f), 4 * f * np.sqrt(1 - np.pi**2 * f**2 / 4), rtol=1e-15)
    regime = theory.coulomb_regime([0.0, 0.3, 0.5369, 0.5371, 0.99, 1.0, 2.0])
    assert list(regime) == ["continuous"] * 3 + ["stick-slip"] * 2 + ["stick"] * 2
    assert_allclose(theory.coulomb_ed([0.0, 1.0, 1.7]), 0.0, atol=0)
    assert_allclose(theory.coulomb_stick_fraction([0.3, 1.2]), [0.0, 1.0])


@pytest.mark.parametrize("gamma", [1.0, 0.7, 0.5])
def test_continuity_at_the_threshold(gamma: float) -> None:
    f_star = theory.stick_slip_threshold(gamma)
    h = 1e-9
    below, at, above = theory.coulomb_ed([f_star - h, f_star, f_star + h], gamma)
    # |de_d/df| < 10 near f*, so a jump smaller than 1e-7 over 2h = 2e-9 means no jump
    assert abs(above - below) < 1e-7
    assert abs(at - below) < 1e-7
    # the stick-slip solution at f* slides the whole half period: stick fraction -> 0
    assert theory.coulomb_stick_fraction(f_star + h, gamma) < 1e-6


def _quad_period(func, sol) -> float:
    """Integral over one period, split at the phase switches so quad sees smooth pieces."""
    start, stop = float(sol.tau_start), float(sol.tau_stop)
    knots = [start, stop, start + np.pi, stop + np.pi, start + 2 * np.pi]
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        if b > a:
            total += quad(func, a, b, epsabs=1e-14, epsrel=1e-12, limit=200)[0]
    return total


@pytest.mark.parametrize("gamma", [1.0, 0.7, 0.5])
@pytest.mark.parametrize("f", [0.1, 0.45, 0.6, 0.75, 0.9, 0.98])
def test_energy_equals_quadrature_and_input_work(f: float, gamma: float) -> None:
    sol = theory.coulomb_periodic(f, gamma)
    fd = gamma * f

    def v(tau: float) -> float:
        return float(theory.coulomb_velocity(tau, f, gamma))

    dissipated = _quad_period(lambda t: fd * abs(v(t)), sol)  # Eq. 7, F_r v = fd |v| in slip
    input_work = _quad_period(lambda t: np.sin(t) * v(t), sol)
    # quad is asked for 1e-12 relative on smooth pieces; 1e-11 leaves room for the sum
    assert_allclose(dissipated, float(sol.e_d), rtol=1e-11, atol=1e-14)
    assert_allclose(input_work, float(sol.e_d), rtol=1e-11, atol=1e-14)


@pytest.mark.parametrize("gamma", [1.0, 0.7, 0.5])
@pytest.mark.parametrize("f", [0.2, 0.5, 0.68, 0.8, 0.95])
def test_velocity_solves_the_equation_of_motion(f: float, gamma: float) -> None:
    """Central differences of v against sin(tau) - f_d sgn(v) in slip; stick only if |sin| <= f."""
    tau = np.linspace(0.0, 2 * np.pi, 4001)[:-1] + 1e-4
    v = theory.coulomb_velocity(tau, f, gamma)
    h = 1e-6
    dv = (theory.coulomb_velocity(tau + h, f, gamma) - theory.coulomb_velocity(tau - h, f, gamma)) / (2 * h)
    sliding = np.abs(v) > 1e-6  # away from the switches, where the difference straddles a kink
    # central-difference error ~ h^2 |v'''| / 6 plus rounding ~ 1e-16 / h: below 1e-8
    assert_allclose(dv[sliding], np.sin(tau[sliding]) - gamma * f * np.sign(v[sliding]), atol=1e-8)
    at_rest = v == 0.0
    assert np.all(np.abs(np.sin(tau[at_rest])) <= f + 1e-12)
    assert_allclose(theory.coulomb_velocity(tau + np.pi, f, gamma), -v, atol=1e-12)  # symmetry
    sol = theory.coulomb_periodic(f, gamma)
    frac = np.mean(at_rest)  # sampled stick fraction, resolution 1/4000
    assert abs(frac - float(sol.stick_fraction)) < 2e-3


def test_gamma_one_is_coulomb_and_gamma_scales_the_continuous_branch() -> None:
    f = np.linspace(0.0, 1.2, 61)
    assert_allclose(theory.coulomb_ed(f, gamma=1.0), theory.coulomb_ed(f), rtol=0, atol=0)
    # continuous sliding depends on the dynamic force only: e_d(f, gamma) = e_d_Coulomb(gamma f)
    gamma = 0.7
    f_c = f[f < theory.stick_slip_threshold(gamma)]
    assert_allclose(theory.coulomb_ed(f_c, gamma), theory.coulomb_ed(gamma * f_c), rtol=1e-15)


def test_branches_are_complementary() -> None:
    f = np.linspace(0.0, 0.999, 400)
    for gamma in (1.0, 0.7, 0.5, 0.2):
        ss = theory.coulomb_ed(f, gamma, branch="stick-slip")
        cs = theory.coulomb_ed(f, gamma, branch="continuous")
        rest = theory.coulomb_ed(f, gamma)
        assert np.all(np.isnan(ss) != np.isnan(cs))
        assert_allclose(rest, np.where(np.isnan(ss), cs, ss), rtol=0, atol=0)


@pytest.mark.parametrize("gamma", [1.0, 0.7, 0.65, 0.6, 0.5, 0.2])
def test_optimum_for_fs_above_fd(gamma: float) -> None:
    f_opt, e_max = theory.coulomb_optimum(gamma)
    if gamma >= 2 / np.pi:  # the Coulomb optimum at the dynamic force f_d = sqrt(2)/pi (Eqs. 8, 9)
        assert f_opt == pytest.approx(np.sqrt(2) / np.pi / gamma, rel=1e-15)
        assert e_max == pytest.approx(4 / np.pi, rel=1e-15)
    else:  # the optimum is the switch point and lies below 4/pi
        assert f_opt == theory.stick_slip_threshold(gamma)
        assert e_max < 4 / np.pi
    # independent: a bounded numerical maximisation over the whole range of the curve
    res = minimize_scalar(lambda f: -theory.coulomb_ed(f, gamma), bounds=(0.01, 0.999),
                          method="bounded", options={"xatol": 1e-11})
    # no point of the curve may lie above the claimed maximum (rounding: 1e-15)
    assert -res.fun <= e_max + 1e-15
    # at a smooth top Brent's method gives e_d to ~1e-15 and f to ~1e-7; at the kink
    # (gamma < 2/pi) it stalls ~2e-8 from it, where the O(1) slopes cost < 1e-7 in e_d
    assert abs(-res.fun - e_max) < 1e-7
    assert abs(res.x - f_opt) < 1e-6
    # the stick-slip branch falls with f (the premise of coulomb_optimum)
    grid = np.linspace(theory.stick_slip_threshold(gamma), 0.9999, 20001)
    assert np.all(np.diff(theory.coulomb_ed(grid, gamma)) < 0)


def test_bad_input_is_refused() -> None:
    with pytest.raises(FdlabInputError, match="f = "):
        theory.coulomb_ed(-0.1)
    with pytest.raises(FdlabInputError, match="gamma"):
        theory.coulomb_ed(0.3, gamma=1.5)
    with pytest.raises(FdlabInputError, match="branch"):
        theory.coulomb_ed(0.3, branch="upper")
    with pytest.raises(FdlabInputError, match="f = "):
        theory.coulomb_ed([0.1, np.nan])


@pytest.mark.parametrize("gamma", [0.7, 0.5])
def test_one_periodic_solution_on_both_sides_of_the_switch(gamma: float) -> None:
    """The event-driven simulator (independent: exact stick, shooting) reaches the theory's
    branch from rest and finds no second stable solution from the sliding start."""
    from fdlab.excitation import Excitation
    from fdlab.friction import Coulomb
    from fdlab.scene import Scene
    from fdlab.simulation import find_periodic_solution

    f_star = theory.stick_slip_threshold(gamma)
    for f in (f_star - 0.02, f_star - 1e-4, f_star + 1e-4, f_star + 0.02):
        scene = Scene(m=1.0, law=Coulomb(Fs=f, Fd=gamma * f), excitation=Excitation.sine(1.0, 1.0))
        sol = find_periodic_solution(scene, check_alternatives=True)
        assert sol.converged
        assert sol.regime == theory.coulomb_regime(f, gamma)
        # both sides are closed form up to event location: 1e-12 is far above rounding
        assert sol.e_d == pytest.approx(theory.coulomb_ed(f, gamma), abs=1e-12)
        assert not sol.alternatives
