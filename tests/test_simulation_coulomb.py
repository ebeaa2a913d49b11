"""Event-driven Coulomb simulation against the closed form of section 2 (Fig. 2)."""

import numpy as np
import pytest

from fdlab import theory
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb, Stribeck
from fdlab.scene import Scene, paper_scene
from fdlab.simulation import find_periodic_solution

LEVELS = np.concatenate([np.linspace(0.01, 0.99, 25), [theory.THRESHOLD - 1e-3, theory.THRESHOLD + 1e-3]])


@pytest.mark.parametrize("fr", LEVELS)
def test_event_driven_equals_closed_form(fr):
    sol = find_periodic_solution(paper_scene("coulomb", fr))
    assert sol.converged
    # the issue asks 1e-8; closed-form slip phases and events located to ~1e-15 T give
    # errors of order 1e-13, so 1e-8 leaves a wide margin for the root finder
    assert abs(sol.e_d - theory.coulomb_ed(fr)) < 1e-8
    assert sol.regime == theory.coulomb_regime(fr)
    assert abs(sol.stick_fraction - theory.coulomb_stick_fraction(fr)) < 1e-8


@pytest.mark.parametrize("fr", [1.0, 1.0 + 1e-9, 1.5, 10.0])
def test_permanent_stick_dissipates_nothing(fr):
    sol = find_periodic_solution(paper_scene("coulomb", fr))
    assert sol.regime == "stick"
    assert sol.e_d == 0.0
    assert sol.stick_fraction == 1.0


def test_very_short_slip_near_full_stick_is_found():
    # f = 1 - 1e-6: the force exceeds Fs for ~3e-3 rad around its peak, far less than the
    # event grid step; the slip must still be found (e_d ~ 9e-12, closed form)
    fr = 1 - 1e-6
    sol = find_periodic_solution(paper_scene("coulomb", fr))
    assert sol.regime == "stick-slip"
    assert sol.e_d == pytest.approx(theory.coulomb_ed(fr), rel=1e-6)


def test_optimum_phase_shift_is_quarter_pi():
    sol = find_periodic_solution(paper_scene("coulomb", theory.F_OPT))
    # the velocity's crossing is an event located to ~1e-15 T, the force's by Newton
    assert sol.phase_lag == pytest.approx(np.pi / 4, abs=1e-12)


@pytest.mark.parametrize("m, w0, F0", [(1e-3, 1e-1, 1.0), (1e3, 1e4, 5.0), (2.5, 2 * np.pi * 13, 0.7)])
def test_same_normalised_problem_at_other_scales(m, w0, F0):
    for fr in (0.3, 0.7):
        scene = Scene(m=m, law=Coulomb(Fs=fr * F0), excitation=Excitation.sine(F0, w0))
        sol = find_periodic_solution(scene)
        assert sol.e_d == pytest.approx(theory.coulomb_ed(fr), abs=1e-9)


@pytest.mark.parametrize("k, c", [(None, None), (0.25, None), (0.3, 0.2), (0.0, 0.4), (0.81, 0.05)])
@pytest.mark.parametrize("fr", [0.2, 0.45, 0.75])
def test_closed_form_slip_matches_dop853(k, c, fr):
    """The closed-form slip phases against DOP853: Stribeck with gamma = 1 is Coulomb
    friction integrated numerically, an independent path through the same events."""
    exc = Excitation.fourier(1.0, a0=0.0, cos=[0.1, 0.05], sin=[1.0, 0.0, 0.08])
    a = Scene(m=1.0, law=Coulomb(Fs=fr), excitation=exc, k=k, c=c)
    b = Scene(m=1.0, law=Stribeck(Fs=fr, gamma=1.0, vs=1.0), excitation=exc, k=k, c=c)
    sa, sb = find_periodic_solution(a), find_periodic_solution(b, rtol=1e-12)
    assert sa.converged and sb.converged
    # DOP853 at rtol 1e-12 over one period: errors ~1e-10 in the energy
    assert sa.E_d == pytest.approx(sb.E_d, rel=1e-8, abs=1e-10)
    assert sa.stick_fraction == pytest.approx(sb.stick_fraction, abs=1e-8)
    t = np.linspace(0, a.period, 50)
    np.testing.assert_allclose(sa.sample(t)["v"], sb.sample(t)["v"], atol=1e-8)


def test_sample_satisfies_equation_of_motion():
    scene = Scene(m=2.0, law=Coulomb(Fs=0.5, Fd=0.4), excitation=Excitation.sine(1.0, 3.0), k=1.0, c=0.3)
    sol = find_periodic_solution(scene)
    t = np.linspace(0, 2 * scene.period, 2001)
    s = sol.sample(t)
    # velocity is the derivative of position, acceleration of velocity (central differences,
    # step T/1000: truncation ~1e-6, except at the velocity kinks of stick/slip switches)
    dv = np.gradient(s["x"], t)
    assert np.median(np.abs(dv - s["v"])) < 1e-5
    lhs = scene.m * s["a"]
    rhs = s["force"] - scene.damping * s["v"] - scene.stiffness * s["x"] - s["friction"]
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    # friction never exceeds the static force, and equals Fd while sliding
    assert np.all(np.abs(s["friction"]) <= 0.5 + 1e-12)
    sliding = np.abs(s["v"]) > 0
    np.testing.assert_allclose(np.abs(s["friction"][sliding]), 0.4)


def test_fs_above_fd_matches_gamma_theory():
    for fr in (0.3, 0.6, 0.8, 0.95):
        sol = find_periodic_solution(paper_scene("coulomb", fr, gamma=0.5))
        assert sol.e_d == pytest.approx(theory.coulomb_ed(fr, gamma=0.5), abs=1e-9)


@pytest.mark.parametrize("fr", [0.05, 0.2, float(theory.F_OPT), 0.5, 0.53])
def test_event_phase_lag_equals_closed_form_in_continuous_sliding(fr):
    sol = find_periodic_solution(paper_scene("coulomb", fr))
    assert sol.regime == "continuous"
    # both exact up to the event location (~1e-15 T) and rounding
    assert sol.phase_lag == pytest.approx(float(theory.coulomb_phase_shift(fr)), abs=1e-10)


@pytest.mark.parametrize("fr", [0.6, 0.8, 0.99])
def test_event_phase_lag_is_the_break_away_in_stick_slip(fr):
    # the velocity leaves zero at the break-away tau1 = arcsin f (section 2)
    sol = find_periodic_solution(paper_scene("coulomb", fr))
    assert sol.regime == "stick-slip"
    assert sol.phase_lag == pytest.approx(np.arcsin(fr), abs=1e-10)


@pytest.mark.parametrize("fr", [0.2, 0.5, 0.9])
def test_event_phase_lag_matches_the_sampled_definition(fr):
    """A non-sine force: the event-based lag against crossing_lag on 8192 samples per
    period (linear interpolation; within one sample, 2 pi / 8192 = 7.7e-4 rad)."""
    from fdlab.harmonics import crossing_lag

    exc = Excitation.fourier(1.0, sin=[1.0, 0.2], cos=[0.1, 0.0, 0.1])
    sol = find_periodic_solution(Scene(m=1.0, law=Coulomb(Fs=fr), excitation=exc))
    t = np.arange(2 * 8192 + 1) * sol.period / 8192
    s = sol.sample(t)
    assert sol.phase_lag == pytest.approx(crossing_lag(t, s["force"], s["v"], sol.period), abs=2 * np.pi / 8192)


@pytest.mark.parametrize("exc", [Excitation.sine(1.0, 1.0),
                                 Excitation.fourier(2.0, a0=0.05, cos=[0.1, 0.05], sin=[1.0, 0.0, 0.08])],
                         ids=["sine", "fourier"])
def test_free_mass_input_work_in_closed_form_equals_quadrature(exc):
    """The closed-form input work of a free-mass slip (FreeMassSlip.energies) against
    the Gauss-Legendre quadrature of int F v dt that the other closed-form slips use, on
    slips of every length from 1e-6 T to three periods, in both directions, from rest
    and from a moving start. Rounding of O(1) terms: 1e-13 of the scale F0 v0 T."""
    from fdlab.simulation.phases import ClosedFormSlip, FreeMassSlip

    scene = Scene(m=1.5, law=Coulomb(Fs=0.4, Fd=0.3), excitation=exc)
    T = scene.period
    rng = np.random.default_rng(7)
    for dur in [1e-6 * T, 0.01 * T, 0.3 * T, 0.5 * T, 1.0 * T, 3.0 * T]:
        t0, v0, s = rng.uniform(0, T), rng.choice([0.0, rng.normal()]), rng.choice([-1.0, 1.0])
        phase = FreeMassSlip(exc, scene.m, t0, 0.2, v0, s * 0.3).ended(t0 + dur, T / 16)
        e, w, c = phase.energies(scene)
        e_q, w_q, c_q = ClosedFormSlip.energies(phase, scene)
        scale = scene.F0 * scene.v0 * T
        assert (e, c) == (e_q, c_q)
        assert w == pytest.approx(w_q, abs=1e-13 * scale * max(1.0, dur / T)), dur
