"""The compiled stiff integrator and the smooth laws' compiled kernels (issue 13, s. 2).

Two kinds of checks:

* the integrator (:func:`fdlab.simulation.jit.stiff.radau`) against scipy's
  ``solve_ivp(method="Radau")`` on classic stiff problems at several tolerances: it is
  the same algorithm, so the two take the same steps (up to rounding) and end on the same
  state; and both against an independent much tighter solution (their error is the
  method's, of order rtol);
* the smooth laws compiled (arctan, LuGre, viscous stick, tanh) against the pure-Python
  reference (``FDLAB_NO_JIT=1``): with ``method="Radau"`` the same algorithm (the same
  shooting on the same integrator), and at the defaults (compiled Radau at rtol 1e-10
  against LSODA at 1e-11), where the two differ by their integration errors.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fdlab.excitation import Excitation
from fdlab.friction import Arctan, LuGre, TanhCoulomb, ViscousStick
from fdlab.scene import Scene
from fdlab.simulation import find_periodic_solution
from fdlab.simulation.curve import energy_curve
from fdlab.simulation.jit import smoothlaws

SINE = Excitation.sine(1.0, 1.0)
ODD = Excitation.fourier(1.0, sin=[1.0, 0.0, 0.3], cos=[0.0, 0.0, 0.1])




@pytest.fixture(scope="module", autouse=True)
def kernels():
    """The compiled integrator, loaded for this module only: once loaded, every smooth
    arctan or LuGre solution of the process defaults to it, and the other test modules
    test the reference (and the set-valued kernels) as they were written."""
    import importlib
    import sys

    global stiff, RadauDense
    stiff = importlib.import_module("fdlab.simulation.jit.stiff")
    RadauDense = importlib.import_module("fdlab.simulation.jit.dense").RadauDense
    yield
    for name in ("fdlab.simulation.jit.stiff", "fdlab.simulation.jit.dense"):
        sys.modules.pop(name, None)
    assert not smoothlaws.loaded()


stiff = RadauDense = None  # set by the fixture above


# --------------------------------------------------------------------------- integrator


def _problem(kind, mu=0.0):
    P = np.zeros(stiff.N_P)
    P[stiff.I_LAW] = mu
    EX = np.zeros((0, 3))

    def f(t, y):
        out = np.empty(len(y))
        stiff.rhs(kind, P, EX, t, np.asarray(y, dtype=float), out)
        return out

    def j(t, y):
        out = np.empty((len(y), len(y)))
        stiff.jac(kind, P, EX, t, np.asarray(y, dtype=float), out)
        return out

    return P, EX, f, j


#: (kind, mu, y0, t_end): van der Pol at mu = 10 (a relaxation oscillation, stiff on the
#: slow branches) and Robertson's chemical kinetics (eigenvalues to -1e4, three scales)
PROBLEMS = {
    "van der Pol": ("VAN_DER_POL", 10.0, [2.0, 0.0], 3.0),
    "Robertson": ("ROBERTSON", 0.0, [1.0, 0.0, 0.0], 40.0),
}


@pytest.mark.parametrize("name", sorted(PROBLEMS))
@pytest.mark.parametrize("rtol", [1e-4, 1e-7, 1e-10])
def test_radau_is_scipys_radau(name, rtol):
    """The same steps as scipy's Radau, the same end state and dense output; and within
    the method's error of an independent much tighter solution (LSODA at 1e-13)."""
    kind, mu, y0, t_end = PROBLEMS[name]
    kind = getattr(stiff, kind)
    P, EX, f, j = _problem(kind, mu)
    y0 = np.array(y0)
    atol = np.full(len(y0), rtol * (1e-4 if kind == stiff.ROBERTSON else 1.0))
    status, y, _, TS, YS, QS = stiff.radau(kind, P, EX, 0.0, y0, t_end, rtol, atol, np.inf,
                                           10**9, True)
    ref = solve_ivp(f, (0.0, t_end), y0, method="Radau", rtol=rtol, atol=atol, jac=j,
                    dense_output=True)
    assert status == stiff.OK and ref.status == 0
    # the same algorithm: the same steps. The two evaluation orders (inline LU against
    # LAPACK, loops against numpy dots) leave rounding differences, which could flip a
    # step decision: measured identical step counts (30 .. 5037 steps, t_end 6 here), end states to
    # 7e-14 and dense output to 2e-12 of the state scale; bounds 1 % and 1e-9
    assert abs(len(TS) - ref.t.size) <= 0.01 * ref.t.size
    scale = np.maximum(np.abs(ref.y[:, -1]), atol / rtol)
    assert np.max(np.abs(y - ref.y[:, -1]) / scale) <= 1e-9
    t = np.linspace(0.0, t_end, 777)
    dense, want = RadauDense(TS, YS, QS)(t), ref.sol(t)
    assert np.max(np.abs(dense - want) / np.maximum(np.abs(want), atol[:, None] / rtol)) <= 1e-9
    # independent: the error against LSODA at rtol 1e-13 is the method's (measured at
    # most 0.05 rtol on these problems and tolerances): within rtol
    tight = solve_ivp(f, (0.0, t_end), y0, method="LSODA", rtol=1e-13, atol=atol * 1e-13 / rtol)
    assert np.max(np.abs(y - tight.y[:, -1]) / scale) <= rtol


# --------------------------------------------------------------------------- the laws

SCENES = {
    "free": dict(m=1.0, excitation=SINE),
    "spring-damper-odd": dict(m=1.0, excitation=ODD, k=0.5, c=0.2),
}


def _scene(law, kind, fr):
    return Scene(law=law, **SCENES[kind]).with_law(law.scaled(fr / law.static_force))


def _loaded():
    smoothlaws.load()
    assert smoothlaws.loaded()


#: the laws compiled by default, at stiff parameters (the paper's arctan eps = 1e3,
#: LuGre's default bristles sigma0 = 1e5 over a Stribeck curve)
DEFAULT_LAWS = {"arctan": Arctan(Fd=0.4, eps=1e3), "lugre": LuGre(Fs=0.4, gamma=0.8, vs=0.01)}


@pytest.mark.parametrize("kind", sorted(SCENES))
@pytest.mark.parametrize("law", sorted(DEFAULT_LAWS))
@pytest.mark.parametrize("fr", [0.3, 0.8])
def test_compiled_defaults_meet_the_reference(law, kind, fr, no_jit):
    """At the defaults the compiled path runs Radau at rtol 1e-10, the reference LSODA at
    1e-11: two integrators, each within its error of the exact solution. Against a much
    tighter run (the compiled Radau at 1e-12; Radau at 1e-12 against 1e-13 differs by
    1e-13 .. 2e-12) the compiled default is at least as accurate as the reference's
    (the issue's "same e_d error"; floor 1e-11 for the tight run's own error; measured
    compiled errors at most 3.5e-12, the reference's 1e-11 .. 2.1e-9); the two agree to
    1e-8 in e_d, input work and the other energies, and input work = dissipated energy
    on both (the energy balance). Phase lag and stick fraction come from the velocity
    crossings / 8192 samples of each one's dense output (a sample may flip at the stick
    threshold: 2/8192)."""
    _loaded()
    scene = _scene(DEFAULT_LAWS[law], kind, fr)
    fast = find_periodic_solution(scene)
    ref = no_jit(find_periodic_solution, scene)
    tight = find_periodic_solution(scene, rtol=1e-12)
    assert (fast.method, ref.method, tight.method) == ("Radau", "LSODA", "Radau")
    assert fast.converged and ref.converged and fast.regime == ref.regime
    assert abs(fast.e_d - tight.e_d) <= max(abs(ref.e_d - tight.e_d), 1e-11)
    for name in ("e_d", "E_d", "W_in", "E_damper", "drift"):
        assert getattr(fast, name) == pytest.approx(getattr(ref, name), abs=1e-8), name
    assert abs(fast.W_in - fast.E_d - fast.E_damper) <= 1e-8 * abs(fast.W_in)
    np.testing.assert_allclose(fast.state0, ref.state0, rtol=0, atol=1e-8)
    # Floquet multipliers: finite differences of the period map (steps sqrt(rtol) = 1e-5
    # and 3e-6 of the scale) on two integrators: their truncation errors are of the
    # step's order times the map's curvature (measured 1.3e-4 on LuGre stick-slip with
    # a spring, a multiplier of 0.135)
    np.testing.assert_allclose(np.sort(np.abs(fast.floquet)), np.sort(np.abs(ref.floquet)),
                               rtol=0, atol=5e-4)
    assert fast.phase_lag == pytest.approx(ref.phase_lag, abs=1e-7)
    assert fast.stick_fraction == pytest.approx(ref.stick_fraction, abs=2.0 / 8192)
    t = np.linspace(-1.0, 2.5 * fast.period, 301)
    sf, sr = fast.sample(t), ref.sample(t)
    for key in ("x", "v", "force"):
        np.testing.assert_allclose(sf[key], sr[key], rtol=0, atol=1e-7, err_msg=key)


@pytest.mark.parametrize("law", [Arctan(Fd=0.3, eps=100.0), LuGre(Fs=0.3, sigma0=1e3, sigma1=10.0),
                                 ViscousStick(Fd=0.3, eta=0.05), TanhCoulomb(Fd=0.3, eta=0.05)],
                         ids=["arctan", "lugre", "viscous", "tanh"])
def test_compiled_radau_is_the_reference_radau(law, no_jit):
    """Asked for Radau, every law with compiled kernels (viscous and tanh only so) runs
    the same algorithm as the reference's Radau: the same shooting on the same steps up
    to rounding. Mild parameters and rtol 1e-7 (scipy's Radau in Python is slow); the
    two agree to that rtol (where the law's force has a kink, the viscous band's edge,
    rounding moves a step across it and the two then differ by their integration
    errors, measured 1.3e-9 at rtol 1e-9)."""
    _loaded()
    scene = _scene(law, "spring-damper-odd", 0.5)
    fast = find_periodic_solution(scene, method="Radau", rtol=1e-7)
    ref = no_jit(find_periodic_solution, scene, method="Radau", rtol=1e-7)
    assert fast.converged and ref.converged
    for name in ("e_d", "W_in", "E_damper", "phase_lag", "stick_fraction"):
        assert getattr(fast, name) == pytest.approx(getattr(ref, name), abs=1e-7), name
    np.testing.assert_allclose(np.abs(fast.floquet), np.abs(ref.floquet), rtol=0, atol=1e-4)


class _PlainDense:
    """A dense output without the compiled crossings: the numpy code path on the same
    pieces."""

    def __init__(self, dense):
        self.dense, self.ts = dense, dense.ts

    def __call__(self, t):
        return self.dense(t)


@pytest.mark.parametrize("law,kind", [(Arctan(Fd=0.3, eps=1e3), "free"),
                                      (Arctan(Fd=0.8, eps=1e3), "free"),
                                      (LuGre(Fs=0.4, gamma=0.8, vs=0.01), "spring-damper-odd")],
                         ids=["arctan-continuous", "arctan-stick-slip", "lugre-odd"])
def test_compiled_velocity_crossings_are_the_numpy_ones(law, kind):
    """The phase lag's velocity crossings, compiled on the compiled Radau's dense output,
    against the numpy code on the same dense output: the same grid, brackets and
    Illinois steps, so the same roots, to the last bit. Each is a root of that dense
    output, by brentq to 1e-15 s."""
    from scipy.optimize import brentq

    from fdlab.simulation.trajectory import DenseSegment

    _loaded()
    sol = find_periodic_solution(_scene(law, kind, law.static_force))
    assert sol.method == "Radau" and sol.converged
    for seg in sol.trajectory.segments:
        assert isinstance(seg.solution, RadauDense)
        up, down = seg.velocity_crossings()
        plain = DenseSegment(seg.t_start, seg.t_end, _PlainDense(seg.solution), seg.n)
        want_up, want_down = plain.velocity_crossings()
        assert len(up) == len(want_up) >= 1 and len(down) == len(want_down)
        assert up + down == want_up + want_down
        v = lambda t, seg=seg: float(seg.solution(np.array([t]))[1][0])  # noqa: E731
        for r in up + down:
            assert r == pytest.approx(brentq(v, r - 1e-4, r + 1e-4, xtol=1e-15), abs=1e-12)


def _stuck_time_at_every_sample(seg, scene) -> float:
    """The stick time as it was computed before the law was evaluated only at the slow
    samples: states, force and law at all 8192 samples (section 4.2's criterion)."""
    from fdlab.friction.base import STICK_A
    from fdlab.simulation.smooth import friction_force

    t = seg.t_start + (np.arange(8192) + 0.5) * seg.duration / 8192
    y = seg.solution(t)
    x, v = y[0], y[1]
    fr = friction_force(scene, t, x, v, y[2 : seg.n])
    a = (scene.excitation.force(t) - scene.damping * v - scene.stiffness * x - fr) / scene.m
    stuck = (np.abs(v) <= scene.law.stick_velocity(scene)) & (np.abs(a) <= STICK_A * scene.F0 / scene.m)
    return float(np.mean(stuck)) * seg.duration


@pytest.mark.parametrize("law,kind,sticks", [(Arctan(Fd=0.3, eps=1e3), "free", False),
                                             (Arctan(Fd=0.8, eps=1e3), "free", True),
                                             (Arctan(Fd=0.8, eps=1e3), "spring-damper-odd", True),
                                             (LuGre(Fs=0.8, gamma=0.8, vs=0.01), "free", True)],
                         ids=["arctan-continuous", "arctan-stick-slip", "arctan-spring-damper",
                              "lugre-stick-slip"])
def test_stick_time_is_the_every_sample_criterion(law, kind, sticks, no_jit):
    """The stick time evaluates the law only where the velocity is within the stick band:
    the same samples, so exactly the stick time of the criterion at all 8192, on the
    compiled Radau's dense output and on the reference's (scipy's); a stick-slip case
    sticks for a good part of the period, a continuous one never."""
    _loaded()
    scene = _scene(law, kind, law.static_force)
    for sol in (find_periodic_solution(scene), no_jit(find_periodic_solution, scene)):
        assert sol.converged
        for seg in sol.trajectory.segments:
            assert seg.stuck_time(scene) == _stuck_time_at_every_sample(seg, scene)
        # above the free mass's Coulomb threshold (Eq. 6, 0.537) it sticks, below never
        # (with the spring and damper: 13 % of the period, measured)
        assert (sol.stick_fraction > 0.1) if sticks else (sol.stick_fraction == 0.0)


def test_curve_runs_compiled_and_matches_reference(no_jit):
    """``energy_curve`` of arctan on the loaded kernels: every level meets the reference's
    (continuation along f_r for the monotone arctan on both paths); bound as in
    :func:`test_compiled_defaults_meet_the_reference`. A curve long enough loads them
    itself (:func:`fdlab.simulation.curve.worth_loading`)."""
    from fdlab.friction import Arctan as A
    from fdlab.simulation.curve import worth_loading

    assert worth_loading(20, A(Fd=0.3), False) and not worth_loading(10, A(Fd=0.3), False)
    _loaded()
    base = Scene(m=1.0, law=Arctan(Fd=0.3, eps=100.0), excitation=SINE)
    levels = np.linspace(0.1, 0.9, 5)

    def curve():
        return energy_curve(lambda f: base.with_law(Arctan(Fd=f, eps=100.0)), levels)

    ref = no_jit(curve)
    fast = curve()
    assert smoothlaws.loaded()
    assert fast["method"].eq("Radau").all() and ref["method"].eq("LSODA").all()
    assert fast["converged"].all()
    for col in ("e_d", "W_in"):
        np.testing.assert_allclose(fast[col], ref[col], rtol=0, atol=1e-8, err_msg=col)
    np.testing.assert_allclose(fast["phase_lag_rad"], ref["phase_lag_rad"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(fast["stick_fraction"], ref["stick_fraction"], rtol=0, atol=2 / 8192)


def test_no_jit_keeps_smooth_laws_off_the_kernels(monkeypatch):
    """``FDLAB_NO_JIT=1``: the reference's method and integrator, the kernels never called."""
    _loaded()

    def refuse(*args, **kw):
        raise AssertionError("compiled kernel called under FDLAB_NO_JIT=1")

    monkeypatch.setattr(smoothlaws, "periodic_solution", refuse)
    monkeypatch.setenv("FDLAB_NO_JIT", "1")
    scene = Scene(m=1.0, law=Arctan(Fd=0.3, eps=10.0), excitation=SINE)
    sol = find_periodic_solution(scene)
    assert sol.converged and sol.method == "LSODA"
    monkeypatch.delenv("FDLAB_NO_JIT")
    with pytest.raises(AssertionError, match="compiled kernel called"):
        find_periodic_solution(scene)
    # an explicit other method stays on the reference
    assert find_periodic_solution(scene, method="BDF").method == "BDF"


def test_compiled_failure_falls_back_to_the_reference_error(monkeypatch):
    """Past the work budget the compiled integrator stops, and the reference then runs
    and gives its one-line "too stiff" error (here a budget of 200 right-hand sides per
    period, which neither integrator meets on this scene)."""
    from fdlab.simulation import budget

    _loaded()
    calls = []
    real = stiff.radau

    def counted(*args):
        out = real(*args)
        calls.append(out[0])
        return out

    monkeypatch.setattr(budget, "MAX_RHS_PER_PERIOD", 200)
    monkeypatch.setattr(stiff, "radau", counted)
    scene = Scene(m=1.0, law=Arctan(Fd=0.3, eps=1e3), excitation=SINE)
    with pytest.raises(budget.TooStiffError, match="too stiff"):
        find_periodic_solution(scene)
    assert calls == [stiff.BUDGET]
