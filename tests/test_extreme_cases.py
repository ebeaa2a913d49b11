"""Stiff and extreme cases of the simulator (issue 6, part 2).

Every case must give a finite result or a clear FdlabError, never NaN or a hang (each
runs under a generous wall-clock guard, a hang guard and not a speed test), and lie
within a stated tolerance of a reference that does not come from the code under test:
the closed form (fdlab.theory), the set-valued limit of a regularised law, the same
normalised problem at another scale, an independent scipy integration of one period, or
the energy balance. The wider grid is in ``scripts/extreme_cases.py``.

Genuinely ill-posed cases are documented where they are tested:

* ``f_r`` exactly at the threshold (Eq. 6): both branches are the same motion there
  (the slip lasts the whole half period); fdlab reports "continuous" with stick
  fraction 0 and the common e_d.
* ``f_r`` exactly 1: the force touches Fs only at its peaks; the mass never moves
  (Eq. 3), e_d = 0.
* switch model with ``alpha * eta >= F0 - Fd``: inside the band the mass creeps at
  ``v ~ (F - Fd) / alpha < eta`` and never leaves it, so Eq. 13 gives a creeping
  "stick" instead of slip; fdlab returns that solution (checked against the
  quasi-static creep formula), which is far from the Coulomb curve.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fdlab import theory
from fdlab.errors import FdlabError, FdlabInputError
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb, make_law
from fdlab.scene import Scene, build_law, paper_scene
from fdlab.simulation import find_periodic_solution

#: hang guard per case [s]: ~100x the measured time of the slowest case (~2 s)
GUARD_S = 180.0


def solve(scene, **kw):
    """find_periodic_solution under the hang guard; returns the solution or raises."""
    box: dict = {}

    def work():
        try:
            box["sol"] = find_periodic_solution(scene, **kw)
        except BaseException as exc:  # re-raised in the test thread
            box["exc"] = exc

    th = threading.Thread(target=work, daemon=True)
    th.start()
    th.join(GUARD_S)
    assert not th.is_alive(), f"no result within {GUARD_S} s (hang guard)"
    if "exc" in box:
        raise box["exc"]
    sol = box["sol"]
    assert sol.converged, sol.message
    assert np.isfinite(sol.e_d) and np.all(np.isfinite(sol.state0))
    assert 0.0 <= sol.stick_fraction <= 1.0
    return sol


def scaled_scene(law: str, fr: float, m: float, w0: float, F0: float, **norm) -> Scene:
    """The paper's normalised problem at mass m, frequency w0 and amplitude F0.

    ``norm`` holds normalised parameters: velocities in v0 (eta, vs), eps in 1/v0,
    damping coefficients in m w0 (d, alpha).
    """
    v0 = F0 / (m * w0)
    si = {}
    for k, val in norm.items():
        si[k] = val * v0 if k in ("eta", "vs") else val / v0 if k == "eps" else \
            val * m * w0 if k in ("d", "alpha") else val
    exc = Excitation.sine(F0, w0)
    return Scene(m=m, law=build_law({"law": law, "fr": fr, **si}, F0), excitation=exc)


# --------------------------------------------------------------------------- f_r


F_STAR = theory.THRESHOLD


@pytest.mark.parametrize("fr", [1e-6, F_STAR - 1e-9, F_STAR, F_STAR + 1e-9, 0.999999])
def test_coulomb_friction_levels_match_the_closed_form(fr):
    sol = solve(paper_scene("coulomb", fr))
    ref = theory.coulomb_periodic(fr)
    # closed-form slip phases and events located to a few ulp: e_d to rounding (~1e-15
    # of e_d ~ 1); at f_r -> 1 e_d ~ 1e-11 and the theory's own floor is 1e-15
    assert sol.e_d == pytest.approx(float(ref.e_d), rel=1e-12, abs=1e-15)
    # stick fraction: event instants to ~1e-15 T; at f* +- 1e-9 the stick phase lasts ~1e-9 T
    assert sol.stick_fraction == pytest.approx(float(ref.stick_fraction), abs=1e-12)
    if fr == F_STAR:
        # ill-posed: both branches coincide (tau2 = tau1 + pi, zero stick); fdlab picks
        # "continuous", the theory "stick-slip" (f >= f*), with the same e_d and motion
        assert sol.regime in ("continuous", "stick-slip")
    else:
        assert sol.regime == str(ref.regime)


@pytest.mark.parametrize("fr", [1.0, 1.0 + 1e-9, 1.5, 1e3])
def test_coulomb_at_and_above_one_sticks_for_good(fr):
    sol = solve(paper_scene("coulomb", fr))
    assert sol.regime == "stick" and sol.stick_fraction == 1.0 and sol.e_d == 0.0  # Eq. 3


@pytest.mark.parametrize("gamma", [0.05, 0.3])
@pytest.mark.parametrize("fr", [0.45, 0.9, 0.99])
def test_small_gamma_matches_the_fs_fd_closed_form(gamma, fr):
    sol = solve(paper_scene("coulomb", fr, gamma=gamma))
    ref = theory.coulomb_periodic(fr, gamma=gamma)
    assert sol.regime == str(ref.regime)
    assert sol.e_d == pytest.approx(float(ref.e_d), rel=1e-12, abs=1e-15)


# --------------------------------------------------------------------------- Stribeck


@pytest.mark.parametrize("gamma, fr", [(0.7, 0.45), (0.7, 0.7), (0.05, 0.9)])
def test_stribeck_with_tiny_vs_tends_to_the_fs_fd_law(gamma, fr):
    """v_s = 1e-6 m/s (v0 = 1 m/s): the Fs > Fd Coulomb law is the set-valued limit.
    The gap shrinks like v_s (3.3e-5 at 1e-6, 4.0e-6 at 1e-7 in stick-slip, measured
    with fdlab and with an independent scipy event integration); tolerance 100 v_s/v0."""
    vs = 1e-6
    sol = solve(paper_scene("stribeck", fr, gamma=gamma, vs=vs))
    assert sol.e_d == pytest.approx(theory.coulomb_ed(fr, gamma=gamma), abs=100 * vs)


def test_stribeck_with_huge_vs_is_classical_coulomb():
    """v_s = 1e3 m/s: g(v) = Fs (1 - (1 - gamma) |v|/v_s + ...), |v| <= 1.3 v0, so the slip
    force is within 0.3 * 1.3e-3 Fs of Fs: e_d within 4e-4 of the gamma = 1 curve."""
    sol = solve(paper_scene("stribeck", 0.45, gamma=0.7, vs=1e3))
    assert sol.e_d == pytest.approx(theory.coulomb_ed(0.45), abs=4e-4)
    assert sol.e_d < theory.coulomb_ed(0.45)  # the slip force is below Fs: less dissipation


# --------------------------------------------------------------------------- smooth laws


@pytest.mark.parametrize("fr, tol", [(0.45, 1e-5), (0.7, 1e-5)])
def test_viscous_stick_eta_1e_6_is_the_coulomb_law(fr, tol):
    # eta = 1e-6 v0: stiffness Fd/(m eta) ~ 1e6 /s; the bias is O(eta/v0) (8e-7 and 3.8e-6
    # measured), tolerance 1e-5
    sol = solve(paper_scene("viscous", fr, eta=1e-6))
    assert sol.e_d == pytest.approx(theory.coulomb_ed(fr), abs=tol)


@pytest.mark.parametrize("fr, tol", [(0.45, 1e-4), (0.7, 2e-3)])
def test_arctan_eps_1e6_is_the_coulomb_law(fr, tol):
    # eps = 1e6 s/m: the arctan bias decays like 1/eps in sliding (2.6e-5 measured) and
    # more slowly in stick-slip, where the mass creeps (6.6e-4 measured)
    sol = solve(paper_scene("arctan", fr, eps=1e6))
    assert sol.e_d == pytest.approx(theory.coulomb_ed(fr), abs=tol)
    assert sol.regime == theory.coulomb_regime(fr)


@pytest.mark.parametrize("alpha", [1e-3, 1e2])
def test_switch_model_small_and_large_alpha(alpha):
    # eta = 1e-3 m/s, alpha * eta <= 0.1 < F0 - Fd: the band is left normally and the
    # result is within the paper's "almost identical" (2e-3 measured at alpha 1e-3)
    sol = solve(paper_scene("switch", 0.45, eta=1e-3, alpha=alpha), rtol=1e-6)
    assert sol.e_d == pytest.approx(theory.coulomb_ed(0.45), abs=5e-3)
    assert abs(sol.energy_mismatch) < 1e-4  # rtol 1e-6: balance to ~1e-6 of W_in


def test_switch_model_alpha_1e4_traps_the_mass_in_the_band():
    """Ill-posed parameters: alpha eta = 10 N > F0 - Fd. Inside the band
    m dv/dt = F - clip(F, Fd) - alpha v, so v follows (F - Fd sgn F)/alpha quasi-statically
    (time constant m/alpha = 1e-4 s) and E_d = int (clip(F) + alpha v) v dt
    = (2/alpha) int_{tau1}^{pi - tau1} (sin t - f) sin t dt, tau1 = arcsin f: the creep
    formula, with an error O(m w0 / alpha) = 1e-4 relative."""
    fr, alpha = 0.45, 1e4
    sol = solve(paper_scene("switch", fr, eta=1e-3, alpha=alpha))
    t1 = math.asin(fr)
    creep = (2 / alpha) * ((math.pi - 2 * t1) / 2 + math.sin(2 * t1) / 2 - 2 * fr * math.cos(t1))
    assert sol.e_d == pytest.approx(creep, rel=1e-2)
    assert sol.e_d < 1e-3 * theory.coulomb_ed(fr)  # far from the Coulomb curve: documented


# --------------------------------------------------------------------------- scaling

SCALES = [(1e-3, 1e4, 1.0), (1e3, 1e-1, 1.0), (1e-3, 1e-1, 50.0), (1e3, 1e4, 1e-2)]
#: the same corners of m and w0 with v0 between 1e-2 and 5e5 m/s (v0 = 1e-9 m/s is a known
#: failure of the numerical slip phases, listed in the issue-6 report)
SCALES_NUMERIC = SCALES[:3] + [(1e3, 1e4, 1e5)]


@pytest.mark.parametrize("m, w0, F0", SCALES)
def test_coulomb_same_normalised_problem_same_e_d(m, w0, F0):
    for fr in (0.3, 0.7):
        sol = solve(scaled_scene("coulomb", fr, m, w0, F0))
        assert sol.e_d == pytest.approx(theory.coulomb_ed(fr), rel=1e-11)


@pytest.mark.parametrize("m, w0, F0", SCALES_NUMERIC)
def test_stribeck_viscous_same_normalised_problem_same_e_d(m, w0, F0):
    # DOP853 slip phases at rtol 1e-12 with atol scaled by v0: the normalised runs agree
    # to the integrator's error (~1e-11 measured); tolerance 1e-9
    norm = {"gamma": 0.7, "vs": 0.01, "d": 0.1}
    ref = solve(scaled_scene("stribeck-viscous", 0.45, 1.0, 1.0, 1.0, **norm)).e_d
    sol = solve(scaled_scene("stribeck-viscous", 0.45, m, w0, F0, **norm))
    assert sol.e_d == pytest.approx(ref, abs=1e-9)


@pytest.mark.parametrize("m, w0, F0", SCALES[:2])
def test_arctan_same_normalised_problem_same_e_d(m, w0, F0):
    # Radau at rtol 1e-9, tolerances scaled by v0: agreement to ~1e-9; tolerance 1e-7
    ref = solve(scaled_scene("arctan", 0.45, 1.0, 1.0, 1.0, eps=100.0)).e_d
    sol = solve(scaled_scene("arctan", 0.45, m, w0, F0, eps=100.0))
    assert sol.e_d == pytest.approx(ref, abs=1e-7)


# --------------------------------------------------------------------------- springs


def scipy_period(scene, x0: float, v0: float, rtol: float = 1e-12):
    """One period of a Coulomb/Stribeck scene with spring and damper, integrated
    independently of fdlab: DOP853 slip phases with a terminal event at v = 0, and a
    stick phase that lasts until |F(t) - k x| reaches Fs (located by a second event).
    Steps are capped at T/1000: without a cap DOP853 now and then steps over the sharp
    rise of the Stribeck curve just before v = 0 (1e-5 errors near resonance).
    Returns (x, v, E_d) at t = T."""
    law, exc, m = scene.law, scene.excitation, scene.m
    k, c, T = scene.stiffness, scene.damping, scene.period
    Fs = law.static_force
    F = exc.force
    scale = np.array([scene.v0 / scene.w0, scene.v0, scene.F0 * scene.v0 / scene.w0])
    t, x, v, E = 0.0, x0, v0, 0.0
    for _ in range(1000):
        if t >= T:
            return x, v, E
        if v == 0.0 and abs(F(t) - k * x) <= Fs:
            def brk(tt, y, xs=x):
                return abs(float(F(tt)) - k * xs) - Fs
            brk.terminal, brk.direction = True, 1
            s = solve_ivp(lambda tt, y: [0.0], (t, T), [0.0], events=brk, max_step=T / 200,
                          rtol=1e-13, atol=1e-15)
            if s.status != 1:
                return x, 0.0, E
            t = float(s.t_events[0][0])
        d = np.sign(v) if v != 0.0 else np.sign(float(F(t)) - k * x)

        def rhs(tt, y, d=d):
            fr = d * float(law.slip_force(abs(y[1])))
            return [y[1], (float(F(tt)) - c * y[1] - k * y[0] - fr) / m, fr * y[1]]

        def stop(tt, y):
            return y[1]
        stop.terminal, stop.direction = True, -d
        s = solve_ivp(rhs, (t, T), [x, v, E], method="DOP853", events=stop, rtol=rtol,
                      atol=rtol * scale, max_step=T / 1000)
        if s.status == 1:
            t, (x, v, E) = float(s.t_events[0][0]), s.y_events[0][0]
            v = 0.0
        else:
            t, (x, v, E) = T, s.y[:, -1]
    raise AssertionError("scipy reference: too many phases")


@pytest.mark.parametrize("ratio", [0.0, 0.3, 0.6, 0.9, 0.99])
@pytest.mark.parametrize("fr", [0.2, 0.7])
def test_spring_scenes_are_fixed_points_of_an_independent_period_map(ratio, fr):
    """w_n/w0 from 0 to 0.99 (c = 0): fdlab's periodic state, integrated over one period
    by scipy, comes back to itself, with the same E_d, and W_in = E_d (no damper).
    Tolerance 1e-8 of the response scale (scipy DOP853 at rtol 1e-12; near resonance
    the response is ~50 v0 and the period map amplifies errors)."""
    scene = Scene(m=1.0, law=Coulomb(Fs=fr), excitation=Excitation.sine(1.0, 1.0),
                  k=ratio**2 if ratio else None)
    sol = solve(scene)
    x1, v1, E = scipy_period(scene, sol.state0[0], sol.state0[1])
    amp = max(1.0, float(np.max(np.abs(sol.state0))))
    assert abs(v1 - sol.state0[1]) < 1e-8 * amp
    if ratio:
        assert abs(x1 - sol.state0[0]) < 1e-8 * amp
    assert E == pytest.approx(sol.E_d, rel=1e-8)
    assert abs(sol.energy_mismatch) < 1e-10


def test_stribeck_near_resonance_with_damper():
    """w_n/w0 = 0.999 with a light damper (zeta = 0.01) and Stribeck friction."""
    scene = Scene(m=1.0, law=make_law("stribeck", Fs=0.5, gamma=0.7, vs=0.01),
                  excitation=Excitation.sine(1.0, 1.0), k=0.999**2, c=0.02)
    sol = solve(scene)
    x1, v1, E = scipy_period(scene, sol.state0[0], sol.state0[1], rtol=1e-11)
    amp = max(1.0, float(np.max(np.abs(sol.state0))))
    # DOP853 slip phases in fdlab at rtol 1e-12, shooting to 1e-9 (1e3 rtol): 1e-7 of amp
    assert abs(v1 - sol.state0[1]) < 1e-7 * amp and abs(x1 - sol.state0[0]) < 1e-7 * amp
    assert E == pytest.approx(sol.E_d, rel=1e-7)
    assert abs(sol.energy_mismatch) < 1e-8


def test_exact_undamped_resonance_is_a_clear_error():
    scene = Scene(m=1.0, law=Coulomb(Fs=0.3), excitation=Excitation.sine(1.0, 1.0), k=1.0)
    with pytest.raises(FdlabInputError, match="resonance"):
        find_periodic_solution(scene)
    assert issubclass(FdlabInputError, FdlabError)


def test_stribeck_viscous_d_100_balances_energy():
    """d = 100 N s/m (1e4 times the realistic 0.01): the viscous term dominates, the mass
    barely moves. Reference: one period of the independent scipy integration and the
    energy balance W_in = E_d."""
    scene = paper_scene("stribeck-viscous", 0.45, gamma=0.7, vs=0.01, d=100.0)
    sol = solve(scene)
    x1, v1, E = scipy_period(scene, sol.state0[0], sol.state0[1])
    assert abs(v1 - sol.state0[1]) < 1e-9
    assert E == pytest.approx(sol.E_d, rel=1e-8)
    assert abs(sol.energy_mismatch) < 1e-9
    # an upper bound from the viscous law: |v| <= (F0 - 0)/d while sliding, so
    # E_d <= int F v dt <= F0^2 T / d
    assert 0 < sol.E_d <= 2 * math.pi / 100.0


@pytest.mark.parametrize("fr", [0.2, 0.7])
def test_coulomb_just_below_undamped_resonance(fr):
    """w_n/w0 = 0.999, no damper: the amplitude is ~200-500 v0/w0 (below pi/4 F0 Coulomb
    friction cannot bound the response at resonance itself, Den Hartog), I - M is nearly
    singular (multipliers ~0.999) and the full Newton step overshoots; the damped Newton
    step must still reach it. Reference: one period of the independent scipy integration
    from fdlab's state, and the energy balance W_in = E_d."""
    scene = Scene(m=1.0, law=Coulomb(Fs=fr), excitation=Excitation.sine(1.0, 1.0), k=0.999**2)
    sol = solve(scene)
    assert sol.converged and sol.regime == "continuous"
    amp = float(np.max(np.abs(sol.state0)))
    assert amp > 100
    x1, v1, E = scipy_period(scene, sol.state0[0], sol.state0[1])
    # scipy DOP853 at rtol 1e-12 over one period of a response of amplitude ~amp: 1e-9 amp
    assert abs(x1 - sol.state0[0]) < 1e-9 * amp and abs(v1 - sol.state0[1]) < 1e-9 * amp
    assert E == pytest.approx(sol.E_d, rel=1e-9)
    assert abs(sol.energy_mismatch) < 1e-9
