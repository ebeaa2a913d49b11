"""Pseudo-arclength continuation (fdlab.simulation.continuation) against independent results:
Den Hartog's exact steady state, a brute-force run to steady state, fdlab's own shooting,
the free mass's closed form; and a folding branch with its unstable middle part."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from fdlab import den_hartog, theory
from fdlab.scene import build_scene, paper_scene
from fdlab.simulation import find_periodic_solution
from fdlab.simulation.continuation import (
    branch_table,
    continue_periodic,
    frequency_response,
    response_measures,
    scene_family,
)
from fdlab.simulation.periodic import period_map

# the command's scene: m = 1, k = 1, c = 0.05, F0 = 1, Coulomb Fs = Fd = 0.3
M, K, C, F0, FD = 1.0, 1.0, 0.05, 1.0, 0.3


def _scene(w: float, c: float | None = C, **law):
    law = law or {"law": "coulomb", "fr": FD}
    return build_scene({"k": K, **({"c": c} if c else {})}, {"F0": F0, "w0": w}, law)


@pytest.fixture(scope="module")
def frc():
    """The response curve of the command's scene over 0.5 .. 2 rad/s (continuous sliding)."""
    return frequency_response(_scene(0.5), 0.5, 2.0, count=16, max_step=0.3)


# --------------------------------------------------------------------------- Den Hartog


def test_den_hartog_general_solution_reduces_to_the_textbook_closed_form():
    # c = 0: the transition-matrix solution against Den Hartog's closed form
    # X/(F0/k) = sqrt(1/(1-r^2)^2 - (f U)^2); two different formulas, the same motion:
    # equal to rounding (1e-12 relative: a few operations on numbers of order 1/(1-r^2))
    for r in (0.6, 0.8, 0.95, 1.3, 2.0, 3.0):
        st = den_hartog.steady_state(r, 1.0, 1.0, 0.0, 1.0, 0.3)
        assert st.valid
        assert st.amplitude == pytest.approx(den_hartog.amplitude_undamped(r, 0.3), rel=1e-12)


def test_den_hartog_without_friction_is_the_linear_oscillator():
    # Fd -> 0: the amplitude of the linear frequency response F0/sqrt((k-mw^2)^2+(cw)^2)
    # and its phase lag atan2(c w, k - m w^2) (1e-9: Fd = 1e-9 F0 changes X by ~1e-9)
    for w in (0.4, 1.0, 1.7):
        st = den_hartog.steady_state(w, 2.0, 3.0, 0.2, 1.5, 1e-9)
        lin = 1.5 / math.hypot(3.0 - 2.0 * w * w, 0.2 * w)
        assert st.amplitude == pytest.approx(lin, rel=1e-8)
        assert st.phase_lag == pytest.approx(math.atan2(0.2 * w, 3.0 - 2.0 * w * w), abs=1e-8)


def test_frequency_response_matches_den_hartog_where_the_mass_slides(frc):
    branch, table = frc
    assert branch.complete and table["converged"].all()
    assert table["stable"].all()  # Coulomb with Fs = Fd: one solution, stable
    n = 0
    for _, row in table.iterrows():
        st = den_hartog.steady_state(row["w0"], M, K, C, F0, FD)
        if not st.valid:
            continue
        n += 1
        # closed-form slip phases are exact to rounding and the shooting residual is
        # 1e-12: measured agreement 1e-13 .. 1e-15 (amplitude, E_d); 1e-9 leaves room
        # for the residual amplified by 1/(1 - mu) (mu <= 0.86 here)
        assert row["amplitude"] == pytest.approx(st.amplitude, rel=1e-9)
        assert row["E_d"] == pytest.approx(st.E_d, rel=1e-9)
        # phase from 4096 samples per period (trapezoid: error ~ N^-3 ~ 1e-11): 1e-8
        assert row["phase_rad"] == pytest.approx(st.phase_lag, abs=1e-8)
    assert n >= 14  # the whole range slides, but for the first points near w = 0.5


def test_frequency_response_points_are_fdlabs_own_shooting_solutions(frc):
    # each continuation point against find_periodic_solution from rest at its frequency
    # (a different path: half-period Newton from the forward map of the rest state);
    # both meet a residual of 1e-12 on the same unique solution, so the states agree
    # to ~1e-12 / (1 - mu); 1e-9 relative to the amplitude
    branch, _ = frc
    for pt in branch.points[::3]:
        sol = find_periodic_solution(_scene(pt.p))
        assert sol.converged
        amp = response_measures(sol)[0]
        assert np.max(np.abs(sol.state0 - pt.state)) <= 1e-9 * amp
        # multipliers from finite-difference monodromy matrices (steps 1e-7 of the
        # scale, at the two states): 1e-5
        assert np.max(np.abs(sol.floquet)) == pytest.approx(pt.floquet_max, abs=1e-5)


# --------------------------------------------------------------------------- brute force


def _brute_force(w: float, periods: int, c: float = C) -> float:
    """Amplitude over the last period of a run from rest: an event-driven integration of
    m x'' + c x' + k x = F0 sin(w t) - Fd sgn(x') by scipy's DOP853, written here from
    the equation alone (stick while |F0 sin(w t) - k x| <= Fd, located by brentq)."""
    T = 2 * math.pi / w
    t_end = periods * T
    t, x, v = 0.0, 0.0, 0.0
    last = []

    def applied(tt, xx):
        return F0 * math.sin(w * tt) - K * xx

    while t < t_end:
        if v == 0.0:
            if abs(applied(t, x)) <= FD:  # stick: until the applied force reaches Fd
                grid = np.arange(t, t_end + T / 256, T / 256)[1:]
                g = [abs(applied(tt, x)) - FD for tt in grid]
                hit = next((i for i, gi in enumerate(g) if gi > 0), None)
                if hit is None:
                    break
                lo = t if hit == 0 else grid[hit - 1]
                t = brentq(lambda tt, xs=x: abs(applied(tt, xs)) - FD, lo, grid[hit], xtol=1e-14)
            s = 1.0 if applied(t, x) > 0 else -1.0
        else:
            s = 1.0 if v > 0 else -1.0

        def rhs(tt, y, s=s):
            return [y[1], (F0 * math.sin(w * tt) - c * y[1] - K * y[0] - FD * s) / M]

        def stop(tt, y, s=s):
            return y[1]
        stop.terminal = True
        stop.direction = -s
        sol = solve_ivp(rhs, (t, t_end), [x, v], method="DOP853", rtol=1e-11, atol=1e-13,
                        events=stop, dense_output=True)
        t1 = sol.t[-1]
        if t1 > t_end - T:  # keep the last period's samples
            tt = np.linspace(max(t, t_end - T), t1, 4000)
            last.append(sol.sol(tt)[0])
        if sol.status == 1:
            t, x, v = float(sol.t_events[0][0]), float(sol.y_events[0][0][0]), 0.0
        else:
            t = t_end
    xs = np.concatenate(last)
    return 0.5 * (xs.max() - xs.min())


@pytest.mark.parametrize("w", [0.7, 1.2, 1.8])
def test_frequency_response_matches_a_brute_force_run_to_steady_state(frc, w):
    branch, table = frc
    st = den_hartog.steady_state(w, M, K, C, F0, FD)
    # 60 periods from rest: the Floquet multipliers are <= 0.81 per period here, so the
    # transient is below 0.81^60 ~ 3e-6 of the start; the amplitude from samples every
    # T/4000 at the extremes is low by at most (2 pi / 4000)^2 / 2 ~ 1.2e-6 of it: 1e-5
    bf = _brute_force(w, 60)
    assert bf == pytest.approx(st.amplitude, rel=1e-5)
    # the continuation's curve at w, interpolated between its points (their spacing is
    # at most 0.1 in w and far less near the peak: linear interpolation within 2 %)
    amp = np.interp(w, table["w0"], table["amplitude"])
    assert amp == pytest.approx(bf, rel=2e-2)
    # and the point itself, corrected at w by fdlab's shooting from the nearest point
    near = min(branch.points, key=lambda p: abs(p.p - w))
    sol = find_periodic_solution(_scene(w), guess=near.state)
    assert response_measures(sol)[0] == pytest.approx(bf, rel=1e-5)


# --------------------------------------------------------------------------- other parameters


def test_continuation_in_the_damper_follows_den_hartog_at_resonance():
    at = scene_family(_scene(1.0), "c")
    branch = continue_periodic(at, 0.05, 0.5, "c", max_dp=0.15, max_step=0.3)
    assert branch.complete
    for pt in branch.points:
        sol = find_periodic_solution(at(pt.p), guess=pt.state)
        st = den_hartog.steady_state(1.0, M, K, pt.p, F0, FD)
        # same reasoning as the frequency response: exact to the shooting residual
        assert response_measures(sol)[0] == pytest.approx(st.amplitude, rel=1e-9)


def test_continuation_in_the_friction_force_of_the_free_mass_follows_the_closed_form():
    # the free mass of Fig. 1b: the state is the velocity only (analytic 1x1 monodromy)
    scene = paper_scene("coulomb", fr=0.1)
    at = scene_family(scene, "fr")
    branch = continue_periodic(at, 0.1, 0.5, "fr", max_dp=0.05)
    assert branch.complete and len(branch.points) >= 9
    table = branch_table(branch, at)
    # e_d of Eqs. 5-9 in closed form (theory.py); exact slip phases: 1e-10
    assert np.allclose(table["e_d"], theory.coulomb_ed(table["fr"].to_numpy()), rtol=0, atol=1e-10)
    assert table["stable"].all()
    # the same branch run downwards ends on 0.1 with the start's solution (1e-10: both
    # are shot to 1e-12 on the one solution of a monotone law)
    down = continue_periodic(at, 0.5, 0.1, "fr", max_dp=0.1)
    assert down.complete and down.points[-1].p == 0.1
    assert np.allclose(down.points[-1].state, branch.points[0].state, rtol=0, atol=1e-10)
    assert all(b.p < a.p for a, b in zip(down.points[:-1], down.points[1:], strict=True))


def test_a_smooth_law_converges_to_den_hartog_as_its_regularisation_tightens():
    # tanh-regularised Coulomb friction, Fd tanh(v/eta), integrated by LSODA (not the
    # event-driven path): its bias against the exact Coulomb solution is of first order
    # in eta (measured 1.1e-3 at eta = 1e-2 and 1.1e-4 at 1e-3 relative in amplitude), so
    # the error at 1e-3 is below 3e-4 and 5 to 20 times smaller than at 1e-2
    errors = []
    for eta in (1e-2, 1e-3):
        _, table = frequency_response(_scene(1.3, law="tanh", fr=FD, eta=eta), 1.3, 1.6, 4,
                                      max_step=0.3)
        assert table["converged"].all() and table["stable"].all()
        errors.append(max(abs(r["amplitude"] / den_hartog.steady_state(r["w0"], M, K, C, F0, FD)
                              .amplitude - 1) for _, r in table.iterrows()))
    assert errors[1] < 3e-4
    assert 5 < errors[0] / errors[1] < 20


def test_scene_family_varies_one_parameter_and_refuses_unknown_ones():
    scene = _scene(1.0, law="stribeck", fr=0.9, gamma=0.4, vs=0.5)
    assert scene_family(scene, "vs")(0.2).law.vs == 0.2
    assert scene_family(scene, "fr")(0.5).law.Fs == pytest.approx(0.5)
    assert scene_family(scene, "w0")(2.0).w0 == 2.0
    assert scene_family(scene, "F0")(3.0).F0 == pytest.approx(3.0)
    assert scene_family(scene, "k")(4.0).k == 4.0
    with pytest.raises(ValueError, match="parameter"):
        scene_family(scene, "nope")
    with pytest.raises(ValueError, match="has no c"):
        scene_family(paper_scene(), "c")


# --------------------------------------------------------------------------- folds


@pytest.fixture(scope="module")
def folding():
    """Stribeck friction (Fs = 0.9 F0, Fd = 0.36 F0, vs = 0.5 m/s) on the same oscillator:
    below resonance a small stick-slip motion and a large sliding one coexist (Fs > pi F0/4
    stops small motions, Fd < pi F0/4 lets large ones grow), joined by an unstable branch
    between two folds. Continued downward from 1.4 rad/s (from rest: the small motion)."""
    scene = _scene(1.4, law="stribeck", fr=0.9, gamma=0.4, vs=0.5)
    at = scene_family(scene, "w0")
    branch = continue_periodic(at, 1.4, 1.1, "w0", max_dp=0.3 / 8, max_step=0.3, rtol=1e-10)
    return at, branch


def test_continuation_passes_both_folds_and_marks_the_middle_branch_unstable(folding):
    at, branch = folding
    assert branch.complete, branch.stop_reason
    folds = [i for i, pt in enumerate(branch.points) if "fold" in pt.event]
    assert len(folds) == 2
    lo, hi = folds
    w = np.array([pt.p for pt in branch.points])
    # the branch turns back twice: down to the lower fold, up to the upper, down again
    assert w[lo] < w[hi] and w[lo] < 1.2 and w[hi] > 1.3
    # stable outside the folds, unstable between (a Floquet multiplier > 1): the
    # multiplier leaves the unit circle at +1, as at a fold (within 0.1: the fold is
    # marked at the first point past it, a step of <= 0.0375 in w away)
    assert all(pt.stable for pt in branch.points[:lo])
    assert all(not pt.stable for pt in branch.points[lo:hi])
    assert all(pt.stable for pt in branch.points[hi:])
    mu = branch.points[lo].floquet
    assert abs(mu[np.argmax(np.abs(mu))] - 1.0) < 0.1
    assert "loses stability: mu = +1" in branch.points[lo].event


def test_the_three_coexisting_solutions_are_confirmed_independently(folding):
    at, branch = folding
    w = 1.25
    pts = branch.points
    crossings = []  # the branch's state at w, corrected there by fdlab's shooting
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if (a.p - w) * (b.p - w) <= 0 and a.p != b.p:
            lam = (w - a.p) / (b.p - a.p)
            guess = (1 - lam) * a.state + lam * b.state
            sol = find_periodic_solution(at(w), start=guess, guess=guess, rtol=1e-10)
            assert sol.converged
            crossings.append((response_measures(sol)[0], sol, a.stable and b.stable))
    assert len(crossings) == 3
    crossings.sort(key=lambda c: c[0])
    (a_low, low, s_low), (a_mid, mid, s_mid), (a_up, up, s_up) = crossings
    assert s_low and not s_mid and s_up
    assert a_low < a_mid < a_up
    # shooting at the middle solution reports a multiplier outside the unit circle
    assert np.max(np.abs(mid.floquet)) > 1.0
    # brute force: 80 periods of the event-driven integration from the middle solution
    # nudged by +-0.5 % of its state: it leaves for the small and for the large solution
    scene = at(w)
    pmap = period_map(scene, 1e-10, None, keep=False)
    ends = []
    for f in (0.995, 1.005):
        z = mid.state0 * f
        for _ in range(80):
            z = pmap(z)[0]
        ends.append(z)
    # each lands on a stable solution to 1e-4 of its size: the middle one's multiplier
    # (~1.5) takes the 0.5 % nudge to the size of the motion in ~13 periods, and the
    # stable ones' (<= 0.84) shrink what is left by 0.84^65 ~ 1e-5 in the rest
    targets = [low.state0, up.state0]
    for z in ends:
        err = min(np.max(np.abs(z - t)) / np.max(np.abs(t)) for t in targets)
        assert err < 1e-4
    assert not np.allclose(ends[0], ends[1], rtol=1e-2)
