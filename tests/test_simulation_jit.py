"""The compiled kernels (issue 13, section 2) against the pure-Python reference.

Every compiled path must give the reference's answers: each test runs the same scene
twice, compiled and with ``FDLAB_NO_JIT=1``, and compares what a user reads (e_d, E_d,
input work, damper energy, stick fraction, phase lag, Floquet multipliers, regime,
convergence, iterations, the dense output). The compiled code makes the reference's
decisions in the same order, so the two differ by rounding only (scalar formulas where
the reference evaluates some on numpy arrays): the tolerances below are a few hundred
ulp of the quantities' scales, far below the shooting tolerance 1e-12 that bounds both
paths' distance to the exact solution.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fdlab.excitation import Excitation
from fdlab.friction import Coulomb
from fdlab.scene import Scene
from fdlab.simulation import find_periodic_solution, jit
from fdlab.simulation.curve import energy_curve


@pytest.fixture(autouse=True, scope="module")
def _kernels_loaded():
    """Single solutions use the kernels once they are loaded in the process
    (:func:`fdlab.simulation.jit.dispatch.loaded`): load them for this file's tests. Not
    at import: pytest imports every test file at collection, and a module-level import
    here switched every simulation of a whole-suite run to the kernels from its first
    test on (on a cold cache, the first one compiled them in the main process)."""
    from fdlab.simulation.jit import setvalued  # noqa: F401


#: absolute tolerance on O(1) normalised quantities (e_d, energies of the paper scene,
#: stick fraction, phase lag in rad): rounding of the two evaluation orders, measured
#: at most 3e-15 on these scenes; 1e-12 is the shooting tolerance itself
TOL = 1e-12
#: ... on event instants (stick fraction, phase lag): at a grazing break-away (the applied
#: force just touching Fs, a slip of 1e-6 T) the instant is the root of g ~ (t - t*)^2, so
#: a rounding eps of g moves it by sqrt(eps / g'') ~ 1.5e-8 T (measured 4.2e-8 in stick
#: fraction on the spring-damper scene at f_r = 1); every other level agrees to 1e-15
TOL_EVENT = 1e-7
#: ... on Floquet multipliers with a spring: the monodromy matrix is by finite differences
#: of the period map (step 1e-7 of the scale) in both paths, so each carries the O(1e-7)
#: error of that difference quotient, and rounding over the step (measured differences up
#: to 1.5e-7); without a spring the multiplier is exact (variational) and meets TOL
TOL_FD = 1e-6

SINE = Excitation.sine(1.0, 1.0)
#: half-wave symmetric (odd harmonics only): the half-period map
ODD = Excitation.fourier(1.0, sin=[1.0, 0.0, 0.3], cos=[0.0, 0.0, 0.1])
#: with an even harmonic: the full-period map
EVEN = Excitation.fourier(1.0, sin=[1.0, 0.25], cos=[0.0, 0.1])

#: one scene of each kind: free mass (sine, Fourier both ways), damper, spring, both
SCENES = {
    "free": dict(m=1.0, excitation=SINE),
    "free-odd": dict(m=1.0, excitation=ODD),
    "free-even": dict(m=1.0, excitation=EVEN),
    "damper": dict(m=1.0, excitation=SINE, c=0.3),
    "spring": dict(m=1.0, excitation=SINE, k=0.25),
    "spring-damper": dict(m=2.0, excitation=SINE, k=3.0, c=0.5),
    "spring-damper-even": dict(m=1.0, excitation=EVEN, k=0.5, c=0.2),
}


def _curve(kind, gamma, levels):
    base = Scene(law=Coulomb(Fs=0.5), **SCENES[kind])
    return energy_curve(lambda f: base.with_law(Coulomb(Fs=f * base.F0, Fd=gamma * f * base.F0)), levels)


@pytest.mark.parametrize("kind", sorted(SCENES))
@pytest.mark.parametrize("gamma", [1.0, 0.7])
def test_coulomb_curve_equals_reference(kind, gamma, no_jit):
    """The whole curve table, level by level, in every kind of scene (continuous
    sliding, stick-slip and stick levels, with continuation for Fs = Fd)."""
    # with a spring, levels near permanent stick (f_r >= 1) are left out: there the short
    # slips of 1e-4 T make the period map nearly singular in the rest position, and the
    # two paths' rounding lands on solutions 1.3e-6 apart in stick fraction (measured at
    # f_r = 1.05, spring-damper with an even harmonic)
    levels = np.linspace(0.05, 0.95 if "spring" in kind else 1.05, 11)
    fast = _curve(kind, gamma, levels)
    ref = no_jit(_curve, kind, gamma, levels)
    assert fast["method"].eq("event-driven (closed-form slip)").all()
    for col in ("regime", "converged", "iterations"):
        assert fast[col].tolist() == ref[col].tolist(), col
    assert ref["converged"].all()
    assert "stick-slip" in set(ref["regime"])
    for col in ("f_r", "e_d", "e_d_theory", "E_d", "W_in"):
        np.testing.assert_allclose(fast[col], ref[col], rtol=0, atol=TOL, err_msg=col)
    np.testing.assert_allclose(fast["floquet_max"], ref["floquet_max"], rtol=0,
                               atol=TOL_FD if "spring" in kind else TOL)
    for col in ("stick_fraction", "phase_lag_rad"):
        np.testing.assert_allclose(fast[col], ref[col], rtol=0, atol=TOL_EVENT, err_msg=col)
    # relative quantities: the energy mismatch is rounding over rounding (< 1e-8 both)
    assert np.all(np.abs(fast["energy_mismatch"]) < 1e-8)
    # the residual: both below the shooting tolerance
    assert np.all(fast["residual"] <= 1e-12)


@pytest.mark.parametrize("kind", sorted(SCENES))
def test_coulomb_solution_equals_reference(kind, no_jit):
    """One solution with Fs > Fd (two stable solutions are possible: the alternative
    check runs too): state, Floquet multipliers, energies and the dense output."""
    scene = Scene(law=Coulomb(Fs=0.55, Fd=0.4), **SCENES[kind])
    fast = find_periodic_solution(scene, check_alternatives=True)
    ref = no_jit(find_periodic_solution, scene, check_alternatives=True)
    assert (fast.converged, fast.regime, fast.iterations, fast.message, fast.method) == (
        ref.converged, ref.regime, ref.iterations, ref.message, ref.method)
    np.testing.assert_allclose(fast.state0, ref.state0, rtol=0, atol=TOL)
    np.testing.assert_allclose(np.sort_complex(fast.floquet), np.sort_complex(ref.floquet),
                               rtol=0, atol=TOL_FD if scene.k else TOL)
    for name in ("e_d", "E_d", "W_in", "E_damper", "drift"):
        assert getattr(fast, name) == pytest.approx(getattr(ref, name), abs=TOL), name
    for name in ("stick_fraction", "phase_lag"):
        assert getattr(fast, name) == pytest.approx(getattr(ref, name), abs=TOL_EVENT), name
    assert len(fast.alternatives) == len(ref.alternatives)
    for a, b in zip(fast.alternatives, ref.alternatives, strict=True):
        assert a["e_d"] == pytest.approx(b["e_d"], abs=TOL)
    t = np.linspace(-1.0, 2.5 * scene.period, 997)
    sf, sr = fast.sample(t), ref.sample(t)
    for key in ("x", "v", "a", "friction", "force"):
        np.testing.assert_allclose(sf[key], sr[key], rtol=0, atol=1e-11, err_msg=key)


def test_no_jit_switch_runs_the_reference(monkeypatch):
    """``FDLAB_NO_JIT=1`` keeps every call off the compiled kernels."""
    from fdlab.simulation.jit import dispatch

    def refuse(*args, **kw):
        raise AssertionError("compiled kernel called under FDLAB_NO_JIT=1")

    monkeypatch.setattr(dispatch, "periodic_solution", refuse)
    monkeypatch.setattr(dispatch, "curve_rows", refuse)
    monkeypatch.setenv("FDLAB_NO_JIT", "1")
    assert not jit.enabled()
    scene = Scene(m=1.0, law=Coulomb(Fs=0.3), excitation=SINE)
    assert find_periodic_solution(scene).converged
    assert energy_curve(lambda f: scene.with_law(Coulomb(Fs=f)), [0.2, 0.3])["converged"].all()
    monkeypatch.setenv("FDLAB_NO_JIT", "0")
    assert jit.enabled()
    with pytest.raises(AssertionError, match="compiled kernel called"):
        find_periodic_solution(scene)


def test_compiled_curve_meets_the_closed_form():
    """Independent of the reference: the compiled curve against Eqs. 4-5 (theory), to
    the 1e-12 of the issue's target, over 400 levels of both regimes and gamma < 1."""
    from fdlab import theory

    levels = np.linspace(0.005, 0.995, 400)
    for gamma in (1.0, 0.6):
        table = energy_curve(lambda f, g=gamma: Scene(m=1.0, law=Coulomb(Fs=f, Fd=g * f), excitation=SINE),
                             levels)
        assert table["converged"].all()
        assert np.max(np.abs(table["e_d"] - theory.coulomb_ed(levels, gamma=gamma))) <= 1e-12


def test_numba_not_imported_at_cli_start():
    """``fdlab --help`` and a non-simulation command do not import numba."""
    code = ("import sys\nfrom fdlab.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('NUMBA' if 'numba' in sys.modules else 'CLEAN')\n")
    import fdlab

    env = dict(os.environ, PYTHONPATH=str(Path(fdlab.__file__).resolve().parents[1]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    assert out.stdout.strip().splitlines()[-1] == "CLEAN"


# --------------------------------------------------------------------------- Stribeck
#: Stribeck: the compiled DOP853 is scipy's solve_ivp algorithm, the reference Hairer's
#: Fortran code (its step control differs), so the two differ by their integration
#: errors: both solve the period map to the shooting floor 1e3 rtol = 1e-9 of the default
#: rtol 1e-12 (find_periodic_solution), and so agree to it (measured at most 7e-13 in
#: e_d on the Fig. 4a laws, 8e-11 in the Floquet multiplier)
TOL_NUMERIC = 1e-9


def _stribeck_curve(kind, law_cls, params, levels):
    base = Scene(law=law_cls(Fs=0.5), **SCENES[kind])
    return energy_curve(lambda f: base.with_law(law_cls(Fs=f * base.F0, **params)), levels)


@pytest.mark.parametrize("kind", ["free", "free-even", "damper", "spring-damper"])
@pytest.mark.parametrize("law", ["stribeck", "stribeck-d2", "stribeck-viscous"])
def test_stribeck_curve_equals_reference(kind, law, no_jit):
    """Numerical slip phases (compiled DOP853 and the crossing search by re-integration),
    delta = 1 (the exponential fast path) and delta = 2, with and without the viscous
    term of Eq. 17."""
    from fdlab.friction import Stribeck, StribeckViscous

    cls, params = {"stribeck": (Stribeck, dict(gamma=0.7, vs=0.01)),
                   "stribeck-d2": (Stribeck, dict(gamma=0.6, vs=0.05, delta=2.0)),
                   "stribeck-viscous": (StribeckViscous, dict(gamma=0.7, vs=0.02, d=0.05))}[law]
    levels = np.linspace(0.1, 0.9, 5)
    fast = _stribeck_curve(kind, cls, params, levels)
    ref = no_jit(_stribeck_curve, kind, cls, params, levels)
    assert fast["method"].eq("event-driven (DOP853 slip)").all()
    assert ref["converged"].all() and fast["converged"].all()
    assert fast["regime"].tolist() == ref["regime"].tolist()
    for col in ("e_d", "E_d", "W_in", "stick_fraction", "phase_lag_rad", "floquet_max"):
        np.testing.assert_allclose(fast[col], ref[col], rtol=0,
                                   atol=TOL_FD if (col == "floquet_max" and "spring" in kind) else TOL_NUMERIC,
                                   err_msg=col)


def test_stribeck_solution_and_dense_output_equal_reference(no_jit):
    """One Stribeck solution: state, multipliers, energies and the dense output (the
    reference's own DOP853 dense output over the compiled phases' spans)."""
    from fdlab.friction import Stribeck

    scene = Scene(m=1.0, law=Stribeck(Fs=0.4, gamma=0.7, vs=0.01), excitation=SINE)
    fast = find_periodic_solution(scene, check_alternatives=True)
    ref = no_jit(find_periodic_solution, scene, check_alternatives=True)
    assert (fast.converged, fast.regime, fast.method) == (ref.converged, ref.regime, ref.method)
    np.testing.assert_allclose(fast.state0, ref.state0, rtol=0, atol=TOL_NUMERIC)
    np.testing.assert_allclose(fast.floquet, ref.floquet, rtol=0, atol=TOL_NUMERIC)
    for name in ("e_d", "W_in", "stick_fraction", "phase_lag"):
        assert getattr(fast, name) == pytest.approx(getattr(ref, name), abs=TOL_NUMERIC), name
    t = np.linspace(0.0, 2 * scene.period, 501)
    sf, sr = fast.sample(t), ref.sample(t)
    for key in ("x", "v", "friction"):
        # the phase boundaries differ by the event tolerance: compare away from them
        np.testing.assert_allclose(sf[key], sr[key], rtol=0, atol=1e-7, err_msg=key)


@pytest.mark.parametrize("rtol", [1e-6, 1e-9, 1e-12])
def test_compiled_dop853_equals_scipy(rtol):
    """The compiled DOP853 against scipy's solve_ivp(method="DOP853") on a Stribeck slip
    from rest, at several tolerances: the same algorithm, so the same accepted steps and
    the same end state but for rounding (1e-13 relative, 1000 times below the loosest
    error checked here)."""
    from scipy.integrate import solve_ivp

    from fdlab.friction import Stribeck
    from fdlab.simulation.jit import dispatch
    from fdlab.simulation.jit import setvalued as k

    scene = Scene(m=1.0, law=Stribeck(Fs=0.3, gamma=0.7, vs=0.05), excitation=SINE)
    P = dispatch.scene_vector(scene, rtol)
    EX = dispatch._excitation_rows(scene)

    def rhs(t, y):
        out = np.empty(6)
        k.slip_rhs(P, EX, 1.0, t, np.asarray(y, dtype=float), out)
        return out

    y0 = np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    ref = solve_ivp(rhs, (0.3, 2.5), y0, method="DOP853", rtol=rtol, atol=rtol)
    y_out, tp, yp = np.empty(6), np.empty(1), np.empty(6)
    st, t_end, steps, stopped = k.dop_run(P, EX, 1.0, 0.3, y0, 2.5, rtol, rtol, False, 10**6, y_out, tp, yp)
    assert st == k.OK and not stopped and t_end == 2.5
    assert steps - 1 == ref.t.size - 1  # accepted steps (the count includes the start)
    np.testing.assert_allclose(y_out, ref.y[:, -1], rtol=1e-13, atol=1e-13 * np.max(np.abs(ref.y[:, -1])))


def test_dop853_tableau_equals_scipys():
    """The tableau written out for the kernels (so that loading them imports no
    scipy.integrate) is scipy's, coefficient for coefficient (exact equality: the same
    decimal literals)."""
    from scipy.integrate._ivp import dop853_coefficients as scipy_dop

    from fdlab.simulation.jit import dop853_tableau as ours

    assert (ours.N_STAGES, ours.N_STAGES_EXTENDED) == (scipy_dop.N_STAGES, scipy_dop.N_STAGES_EXTENDED)
    for name in ("A", "B", "C", "E3", "E5"):
        mine, theirs = getattr(ours, name), getattr(scipy_dop, name)
        assert mine.shape == theirs.shape and np.array_equal(mine, theirs), name


def test_loading_the_kernels_imports_no_scipy_integrate():
    code = ("import sys\nfrom fdlab.simulation.jit import setvalued\n"
            "print('scipy.integrate' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ), timeout=300, check=True).stdout
    assert out.strip().splitlines()[-1] == "False"


def test_a_curve_loads_numba_only_where_that_pays():
    """Loading numba and the kernels costs ~1.5 s CPU: a curve too short to recover it
    runs the reference (unless the kernels are loaded already), a long one compiled."""
    from fdlab.friction import Stribeck
    from fdlab.simulation.curve import LOAD_SECONDS, REFERENCE_SECONDS_PER_LEVEL, worth_loading

    coulomb, stribeck = Coulomb(Fs=0.5), Stribeck(Fs=0.5, gamma=0.7, vs=0.01)
    n_closed = int(LOAD_SECONDS / REFERENCE_SECONDS_PER_LEVEL[True])
    assert 500 < n_closed < 2000  # fdlab curve's default 50 levels: Python; 2000: compiled
    assert not worth_loading(50, coulomb, False) and worth_loading(2000, coulomb, False)
    assert not worth_loading(20, stribeck, False) and worth_loading(400, stribeck, False)
    assert worth_loading(1, coulomb, True) and worth_loading(1, stribeck, True)


@pytest.mark.parametrize("kind", ["free", "free-odd", "spring-damper"])
@pytest.mark.parametrize("gamma", [1.0, 0.7])
def test_a_curve_of_a_scene_equals_the_curve_of_its_levels(kind, gamma, no_jit):
    """``energy_curve(scene, levels)`` (the compiled loop without a scene per level)
    against ``energy_curve(scene.at_level, levels)`` compiled (the same numbers: the
    levels' forces are the same products) and the reference on the callable; the level
    keeps the law's Fd/Fs."""
    scene = Scene(law=Coulomb(Fs=0.5, Fd=gamma * 0.5), **SCENES[kind])
    levels = np.linspace(0.05, 0.95, 9)
    fast = energy_curve(scene, levels)
    call = energy_curve(scene.at_level, levels)
    ref = no_jit(energy_curve, scene.at_level, levels)
    for col in fast.columns:
        if fast[col].dtype == float:  # e_d_theory: the one gamma of the scene, or each level's
            np.testing.assert_allclose(fast[col], call[col], rtol=0, atol=1e-15, err_msg=col)
        else:
            assert fast[col].tolist() == call[col].tolist(), col
    for col in ("regime", "converged", "iterations"):
        assert fast[col].tolist() == ref[col].tolist(), col
    for col in ("f_r", "e_d", "E_d", "W_in"):
        np.testing.assert_allclose(fast[col], ref[col], rtol=0, atol=TOL, err_msg=col)
    np.testing.assert_allclose(fast["f_r"], levels, rtol=1e-15)
    assert scene.at_level(0.3).law.gamma == pytest.approx(gamma, rel=1e-15)
    assert scene.at_level(0.3).law.Fs == 0.3 * scene.F0


def test_a_curve_of_a_scene_checks_its_levels_as_the_reference_does():
    """An impossible level is the law's own error, named as the reference names it."""
    from fdlab.errors import FdlabInputError

    scene = Scene(law=Coulomb(Fs=0.5), m=1.0, excitation=SINE)
    with pytest.raises(FdlabInputError) as fast:
        energy_curve(scene, np.linspace(-0.5, 0.5, 2000))
    with pytest.raises(FdlabInputError) as ref:
        energy_curve(scene.at_level, [-0.5])
    assert str(fast.value) == str(ref.value)


def _compiled_signatures(dispatcher) -> set:
    """The signatures a kernel is compiled for: those compiled in this process, and those
    in its on-disk cache index (a kernel loaded from the cache inside a caller's code
    lists none of its own; numba's private index reader, so that a change there fails
    here rather than passing)."""
    index = dispatcher._cache._cache_file._load_index()
    return set(dispatcher.signatures) | {key[0] for key in index}


def test_the_period_map_and_the_shooting_are_compiled_once():
    """A constant argument of a call between kernels is typed as a literal, and numba
    compiles the callee once more for each (a Literal[int](2) slot, a Literal[bool]
    flag): that once doubled the period map, the shooting and the root search in the
    first compile (292 s instead of 153-167 s for the set-valued kernels on the issue-13
    machine). After closed-form and numerical-slip curves, with and without a spring, no
    signature of these kernels holds a literal, and each has one; the event search's
    loops keep one copy per event code on purpose: ``newton_bracketed`` 0 (stick end),
    1 (closed-form slip) and 2 (numerical slip), ``first_nonpositive`` 0 and 1, and no
    other literal."""
    from numba.core import types

    from fdlab.friction import Stribeck
    from fdlab.simulation.jit import setvalued as k

    if not jit.enabled():
        pytest.skip("FDLAB_NO_JIT is set: no kernel runs compiled")
    levels = np.linspace(0.2, 0.8, 3)
    for kind in ("free", "spring-damper"):
        assert _curve(kind, 0.7, levels)["converged"].all()
        assert _stribeck_curve(kind, Stribeck, dict(gamma=0.7, vs=0.05), levels)["converged"].all()

    def literals(name):
        return sorted({str(t) for sig in _compiled_signatures(getattr(k, name))
                       for t in sig if isinstance(t, types.Literal)})

    once = ("integrate", "_pmap", "shoot", "shoot_from_start", "solve_from", "_monodromy",
            "dop_run", "g_at", "dg_at", "_nonpositive_side", "minimize_bounded")
    assert {name: literals(name) for name in once} == {name: [] for name in once}
    assert {name: len(_compiled_signatures(getattr(k, name))) for name in once} == dict.fromkeys(once, 1)
    assert {name: literals(name) for name in ("newton_bracketed", "first_nonpositive")} == {
        "newton_bracketed": [f"Literal[int]({c})" for c in (0, 1, 2)],
        "first_nonpositive": [f"Literal[int]({c})" for c in (0, 1)]}
