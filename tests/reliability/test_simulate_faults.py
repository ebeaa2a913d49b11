"""The simulator never reports a wrong answer as converged, never hangs and never gives a
traceback (issue 10, items 7, 11 and 12, the simulate/curve parts).

Every CLI case checks the exit status 1, one line of error (no traceback) and the name
of what is wrong; the wrong-answer cases also check the number that was wrong.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from click.testing import CliRunner

from fdlab import theory
from fdlab.cli import main
from fdlab.errors import FdlabConvergenceError, FdlabInputError
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb
from fdlab.scene import Scene, build_scene, paper_scene
from fdlab.simulation import budget, find_periodic_solution
from fdlab.simulation.periodic import energy_tolerance


def run(args, expect_error: str | None = None):
    """Run the CLI; with ``expect_error``: exit 1, one line naming it, no traceback."""
    res = CliRunner().invoke(main, args)
    if expect_error is None:
        return res
    out = res.output.strip()
    assert res.exit_code == 1, (res.exit_code, out, res.exception)
    assert "Traceback" not in out and len(out.splitlines()) == 1, out
    assert out.startswith("Error: ") and expect_error in out, out
    return res


# ------------------------------------------------------------------- item 7: wrong answers


def test_weak_spring_is_refused_not_a_wrong_converged_answer():
    # k = 1e-30 gave e_d 3.886 (free mass 1.238) with energy mismatch -2.1, "converged":
    # the closed form's offset F/k was 1e30 times the motion
    run(["simulate", "--k", "1e-30"], "k/(m w0^2)")
    run(["simulate", "--k", "1e-16", "--json"], "k/(m w0^2)")


def test_weakest_allowed_spring_is_the_free_mass_within_its_effect():
    """At the lower end of the spring's range (k/(m w0^2) = 1e-4) the answer is the free
    mass's closed form within 2 k/(m w0^2) relative: the spring's own effect on e_d
    (measured 1.1e-4 at f_r = 0.3, a first-order effect of size k/(m w0^2))."""
    for fr in (0.3, 0.8):
        sol = find_periodic_solution(build_scene({"k": 1e-4}, None, {"law": "coulomb", "fr": fr}))
        assert sol.converged
        assert sol.e_d == pytest.approx(float(theory.coulomb_ed(fr)), rel=2e-4)
        assert abs(sol.energy_mismatch) <= energy_tolerance(sol.scene, 1e-12)


@pytest.mark.parametrize("compiled", [False, True])
def test_energy_check_gates_converged(monkeypatch, compiled):
    """A solution whose energy does not balance is never converged: break the damper's
    energy of the closed-form phases by 1e-6 of the input work and the same scene that
    converges must come back not converged, with the reason. The reference (its energy
    function broken) and the compiled kernel (its result broken) pass the same gate."""
    if not compiled:
        monkeypatch.setenv("FDLAB_NO_JIT", "1")
    else:
        import fdlab.simulation.jit.setvalued  # noqa: F401 - the kernels are used once loaded
    scene = build_scene({"c": 0.1}, None, {"law": "coulomb", "fr": 0.3})
    good = find_periodic_solution(scene)
    assert good.converged and abs(good.energy_mismatch) < 1e-12
    assert good.method == "event-driven (closed-form slip)"
    if compiled:
        from fdlab.simulation.jit import dispatch

        real_solution = dispatch.periodic_solution

        def broken_solution(*args, **kw):
            sol = real_solution(*args, **kw)
            sol.E_damper += 1e-6 * abs(sol.W_in)
            return sol

        monkeypatch.setattr(dispatch, "periodic_solution", broken_solution)
    else:
        import fdlab.simulation.periodic as periodic

        real = periodic._phase_energies

        def broken(scene, phases):
            E, W, C = real(scene, phases)
            return E, W, C + 1e-6 * abs(W)

        monkeypatch.setattr(periodic, "_phase_energies", broken)
    bad = find_periodic_solution(scene)
    assert bad.e_d == pytest.approx(good.e_d, rel=1e-12)  # same motion
    assert not bad.converged
    assert "energy does not balance" in bad.message


def test_energy_tolerance_scales_with_the_integrator():
    closed = paper_scene("coulomb", 0.5)
    numeric = paper_scene("stribeck", 0.5)
    assert energy_tolerance(closed, 1e-4) == 1e-8  # exact but for rounding
    assert energy_tolerance(numeric, 1e-12) == pytest.approx(1e-7)
    assert energy_tolerance(numeric, 1e-4) == 0.1  # never more than a tenth


def test_stiff_spring_events_are_resolved():
    """w_n = 100 w0: the closed form used to step over the spring's velocity reversals on
    the T/64 grid (e_d 6.454e-5, 1 % off, "converged"); the reference is the same scene
    with Stribeck gamma = 1 (the same constant slip force through DOP853, adaptive steps)."""
    kw = {"k": 1e4, "c": 1.0}
    sol = find_periodic_solution(build_scene(kw, None, {"law": "coulomb", "fr": 0.8}))
    ref = find_periodic_solution(build_scene(kw, None, {"law": "stribeck", "fr": 0.8, "gamma": 1.0}))
    assert sol.converged and ref.converged
    # 1e-5 relative: the two agree to 6e-6 (DOP853's error on the stiff oscillation)
    assert sol.e_d == pytest.approx(ref.e_d, rel=1e-5)


@pytest.mark.parametrize("c", [1e3, 1e5])
def test_strong_damper_is_exact(c):
    """c/(m w0) = 1e3 gave NaN (cosh overflow) and its energies were 1e-7 off; the
    quasi-static limit: the mass slides at v = (F - Fd)/c where |F| > Fd, so
    E_d = Fd int |v| dt = (2 Fd F0 / (c w0)) (2 cos t1 - (pi - 2 t1) f_r), t1 = asin f_r,
    to first order in m w0 / c (tolerance 3 m w0 / c, the measured 1.02 m w0 / c)."""
    fr = 0.3
    sol = find_periodic_solution(build_scene({"c": c}, None, {"law": "coulomb", "fr": fr}))
    t1 = np.arcsin(fr)
    E = 2 * fr / c * (2 * np.cos(t1) - (np.pi - 2 * t1) * fr)
    assert sol.converged and np.isfinite(sol.e_d)
    assert sol.E_d == pytest.approx(E, rel=3.0 / c)
    assert abs(sol.energy_mismatch) < 1e-12


@pytest.mark.parametrize("start", ["1e300,1e300", "1e7,0", "0,-1e7", "nan,0", "inf,0"])
def test_absurd_start_is_refused(start):
    # --start 1e300,1e300 gave e_d 0, converged (P(z) - z = 0 exactly in floats)
    run(["simulate", f"--start={start}"], "start")


def test_large_but_sane_start_converges_to_the_closed_form():
    sol = find_periodic_solution(paper_scene("coulomb", 0.5), start=[1e5, 1e5])
    assert sol.converged
    assert sol.e_d == pytest.approx(float(theory.coulomb_ed(0.5)), rel=1e-9)


@pytest.mark.parametrize("text, named", [
    ("[excitaton]\nF0 = 2.0\n", "'excitaton'"),
    ("[excitation]\nF0 = 2.0\nw = 3.0\n", "'w'"),
    ("[scene]\nmass = 2.0\n", "'mass'"),
    ("[friction]\nlaw = \"coulomb\"\nfr = 0.5\nvs = 0.1\n", "vs"),
    ("[friction]\nlaw = \"stribeck\"\nfr = 0.5\nsigma0 = 1.0\n", "sigma0"),
    ("[friction]\nlaw = \"kulomb\"\n", "'kulomb'"),
    ("[friction]\nlaw = [1, 2]\n", "law"),
    ("m = 2.0\n", "'m'"),
    ("scene = 3\n", "scene must be a table"),
    # a rig.toml is not a scene
    ("[rig]\nsledge_mass_kg = 1.32\n\n[channels]\nforce = \"Force\"\n", "'channels', 'rig'"),
    ("[scene]\nk = \"abc\"\n", "k must be a number"),
    ("[scene]\nm = nan\n", "m must be a finite number"),
    ("[friction]\nlaw = \"stribeck\"\nfr = 0.5\nvs = \"fast\"\n", "vs must be a number"),
    ("[excitation]\nsamples = [1, \"x\", 3, 4]\n", "samples[1]"),
    ("[excitation]\ncos = 5\n", "cos must be a list"),
    ("[excitation]\nw0 = 1e300\n", "w0 must lie in"),
    ("[friction]\nfr = 1e300\n", "fr must lie in"),
])
def test_scene_file_errors_name_the_key(tmp_path, text, named):
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    run(["simulate", "--scene", str(path)], named)


def test_binary_scene_file_is_refused(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(bytes(range(256)) * 4)
    run(["simulate", "--scene", str(path)], str(path))


def test_valid_scene_file_still_runs(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("[scene]\nm = 2.0\n[excitation]\nF0 = 2.0\nw0 = 1.0\n"
                    "[friction]\nlaw = \"coulomb\"\nfr = 0.5\n", encoding="utf-8")
    res = run(["simulate", "--scene", str(path), "--json"])
    assert res.exit_code == 0, res.output
    import json

    d = json.loads(res.output)
    assert d["converged"] and d["e_d"] == pytest.approx(float(theory.coulomb_ed(0.5)), rel=1e-9)


# ------------------------------------------------------------------- item 12: bad values


@pytest.mark.parametrize("flag", ["--w0", "--F0", "--c", "--m", "--k"])
@pytest.mark.parametrize("value", ["1e300", "1e-300", "-1", "nan", "inf"])
def test_absurd_scene_values_are_refused(flag, value):
    # --w0/--F0 1e300 overflowed in e_d (OverflowError), 1e-300 divided by zero,
    # --c 1e300 overflowed in the closed form, --c 1e-300 gave a mismatch of 1e287
    name = {"--w0": "w0", "--F0": "F0", "--c": "c", "--m": "m", "--k": "k"}[flag]
    res = run(["simulate", f"{flag}={value}"])
    out = res.output.strip()
    assert res.exit_code == 1 and len(out.splitlines()) == 1 and "Traceback" not in out, out
    assert name in out.split("must")[0], out
    if flag in ("--w0", "--F0", "--m"):  # checked before the scene is built: the flag named
        assert out.startswith(f"Error: command line: {flag} "), out


def test_scene_corners_of_the_ranges_give_the_closed_form():
    """The corners of the mass, force and frequency ranges are the same normalised
    problem: e_d of the paper scene to 1e-9 (the scales reach 1e-31 .. 1e33)."""
    ref = float(theory.coulomb_ed(0.45))
    for m in (1e-9, 1e6):
        for F0 in (1e-9, 1e9):
            for w0 in (2 * np.pi * 1e-6, 2 * np.pi * 1e6):
                sc = Scene(m=m, law=Coulomb(Fs=0.45 * F0), excitation=Excitation.sine(F0, w0))
                sol = find_periodic_solution(sc)
                assert sol.converged, (m, F0, w0)
                assert sol.e_d == pytest.approx(ref, rel=1e-9), (m, F0, w0)


def test_library_scene_checks_types():
    with pytest.raises(FdlabInputError, match="k must be a number"):
        Scene(m=1.0, law=Coulomb(Fs=0.5), excitation=Excitation.sine(1, 1), k="abc")


# ------------------------------------------------------------------- item 11: work budgets


@pytest.mark.parametrize("args, named", [
    (["--law", "viscous", "--eta", "1e-15"], "eta = 1e-15"),
    (["--law", "lugre", "--sigma0", "1e12"], "sigma0 = 1e+12"),
])
def test_stiff_scene_is_refused_within_the_budget(monkeypatch, args, named):
    """The budget is checked with a budget of 2000 evaluations (instead of 1e5) so the
    test takes a second; the default's size is checked on normal scenes elsewhere."""
    monkeypatch.setattr(budget, "MAX_RHS_PER_PERIOD", 2000)
    t = time.perf_counter()
    res = run(["simulate", *args], "too stiff")
    assert named in res.output and "per period" in res.output
    assert time.perf_counter() - t < 30


def test_stiff_stribeck_is_refused_within_the_budget(monkeypatch):
    """DOP853's slip phases of v_s = 1e-7 v0 take about 80 steps each: a budget of 50 must
    refuse them (the default, 20000, is checked by the normal scenes below)."""
    monkeypatch.setattr(budget, "MAX_STEPS_PER_PERIOD", 50)
    with pytest.raises(FdlabConvergenceError, match="too stiff: stribeck with vs = 1e-07"):
        find_periodic_solution(paper_scene("stribeck", 0.5, vs=1e-7))


def test_stribeck_step_underflow_is_one_line_on_stderr_too():
    # v_s = 1e-12 v0: DOP853's step size underflows (return code -3); scipy's warnings
    # used to add lines on stderr
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "fdlab", "simulate", "--law", "stribeck",
                           "--vs", "1e-12"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    assert len(lines) == 1 and "too stiff: stribeck with vs = 1e-12" in lines[0], lines


def test_normal_scenes_stay_within_the_budget(monkeypatch):
    """The paper's laws at their defaults take a small part of the budget: with budgets
    ten times below the defaults they still converge."""
    monkeypatch.setattr(budget, "MAX_RHS_PER_PERIOD", budget.MAX_RHS_PER_PERIOD // 10)
    monkeypatch.setattr(budget, "MAX_STEPS_PER_PERIOD", budget.MAX_STEPS_PER_PERIOD // 10)
    for law in ("viscous", "arctan", "switch", "lugre", "stribeck", "stribeck-viscous"):
        sol = find_periodic_solution(paper_scene(law, 0.45))
        assert sol.converged, law


@pytest.mark.parametrize("spec, named", [
    ("0.1:0.9:5000000", "COUNT"),
    ("0.1:0.9:1e9", "START:STOP:COUNT"),
    ("0.1:0.9:0", "COUNT"),
    ("0.1:nan:5", "STOP"),
    ("-1:0.5:5", "START"),
    ("0.1:1e300:5", "STOP"),
])
def test_curve_counts_are_bounded_before_any_work(tmp_path, monkeypatch, spec, named):
    import fdlab.simulation.curve as curve

    def no_work(*args, **kwargs):
        raise AssertionError("a level was simulated before the range was checked")

    monkeypatch.setattr(curve, "find_periodic_solution", no_work)
    run(["curve", "--fr", spec, "-o", str(tmp_path / "c.csv"), "--no-progress"], named)
    assert not (tmp_path / "c.csv").exists()


@pytest.mark.parametrize("law", ["coulomb", "stribeck", "arctan"])
@pytest.mark.parametrize("rtol", ["0", "-1", "nan", "1e-300", "1"])
def test_absurd_rtol_is_refused(law, rtol):
    run(["simulate", "--law", law, f"--rtol={rtol}"], "rtol")


@pytest.mark.parametrize("args", [["--law", "lugre", "--sigma0", "1e300"],
                                  ["--law", "viscous", "--eta", "1e-300"]])
def test_overflowing_law_parameter_is_one_line(args):
    # sigma0 = 1e300 gave "ValueError: array must not contain infs or NaNs"; eta = 1e-300
    # added LSODA's warnings on stderr (checked in a subprocess, where they would show)
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "fdlab", "simulate", *args],
                          capture_output=True, text=True, timeout=300)
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1, lines
    assert lines[0].startswith("Error: ") and ("too stiff" in lines[0] or "LSODA" in lines[0]), lines
