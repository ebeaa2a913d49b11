"""fdlab sweep: the sweep file, the map against independent values, the store, resume.

The cluster tests (a LocalCluster, a scheduler and workers as subprocesses, a worker
killed mid-sweep) are in tests/test_sweep_dask.py.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fdlab import theory
from fdlab.errors import FdlabInputError
from fdlab.scene import build_scene
from fdlab.simulation import find_periodic_solution
from fdlab.sweep.execute import plan_sweep, run_sweep
from fdlab.sweep.points import REGIMES
from fdlab.sweep.spec import load_sweep
from fdlab.sweep.store import block_of, chunk_shape_for, open_map, read_state


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _fdlab(env: dict, *args):
    return subprocess.run([sys.executable, "-m", "fdlab", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=300)


# --------------------------------------------------------------------------- the file

def test_axes_lists_linear_and_log_ranges(tmp_path):
    spec = load_sweep(_write(tmp_path, """
[friction]
law = "stribeck"
[sweep]
fr = "0.1:0.9:5"
vs = "log:1e-3:1e-1:3"
gamma = [0.5, 0.7]
law = ["coulomb", "stribeck"]
"""))
    assert spec.dims == ("fr", "vs", "gamma", "law")
    assert spec.shape == (5, 3, 2, 2)
    np.testing.assert_allclose(spec.axes[0].values, [0.1, 0.3, 0.5, 0.7, 0.9], rtol=0, atol=1e-15)
    np.testing.assert_allclose(spec.axes[1].values, [1e-3, 1e-2, 1e-1], rtol=1e-14)
    # several laws: Coulomb does not take vs, which is left out at its points; gamma is
    # Fd/Fs for both
    scene, exc, fric = spec.tables_at((2, 1, 0, 0))
    assert fric == {"law": "coulomb", "fr": 0.5, "gamma": 0.5}
    scene, exc, fric = spec.tables_at((2, 1, 0, 1))
    assert fric == {"law": "stribeck", "fr": 0.5, "vs": 0.01, "gamma": 0.5}


@pytest.mark.parametrize("sweep, words", [
    ('fr = "0.1:0.9"', "s.toml [sweep] fr: '0.1:0.9': expected"),
    ('fr = 0.5', "put a fixed value in [scene], [excitation] or [friction]"),
    ('fr = "0.1:0.9:0"', "COUNT must lie in [1, 100000]"),
    ('vs = "log:0:1:3"', "START of a log range must lie in (0"),
    ('frr = [0.1]', "unknown key 'frr'"),
    ('law = ["coulomb", "coulumb"]', "each law allowed values are"),
    ('fr = [0.1, 0.1]', "repeats a value"),
    ('fr = [0.1, -0.2]', "fr must lie in [0, 1e+06]"),
    ('vs = [0.01]', "no law of the sweep (coulomb) takes vs"),
    ('fr = "0.1:0.9:1000"\ngamma = "0.1:1:1001"', "more than the 1000000 of one map"),
    ('k = [1.0]\nwn_ratio = [1.0]', "k and wn_ratio both set the spring"),
])
def test_bad_sweep_files_are_one_line_errors_naming_file_and_key(tmp_path, sweep, words):
    path = _write(tmp_path, f'[friction]\nlaw = "coulomb"\n\n[sweep]\n{sweep}\n')
    with pytest.raises(FdlabInputError) as err:
        load_sweep(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)) and words in msg, msg


def test_cli_error_is_one_line_and_status_1(tmp_path, sweepkit):
    path = _write(tmp_path, '[friction]\nlaw = "coulomb"\n[sweep]\nfr = "a:b:c"\n')
    res = _fdlab(sweepkit.env(), "sweep", path, "--serial")
    assert res.returncode == 1
    assert res.stderr.strip().count("\n") == 0 and "s.toml [sweep] fr" in res.stderr
    res = _fdlab(sweepkit.env(), "sweep", path, "-o", tmp_path / "m.nc")
    assert res.returncode == 1 and "Zarr store" in res.stderr and "to_netcdf" in res.stderr


def test_blocks_tile_the_grid():
    shape = (7, 5, 3)
    for points in (1, 4, 15, 16, 200):
        chunk = chunk_shape_for(shape, points)
        assert math.prod(chunk) <= max(points, 1)
        grid = [math.ceil(n / c) for n, c in zip(shape, chunk, strict=True)]
        seen = np.zeros(shape, int)
        for cid in np.ndindex(*grid):
            seen[tuple(slice(a, b) for a, b in block_of(cid, chunk, shape))] += 1
        assert (seen == 1).all()


# --------------------------------------------------------------------------- the map

def test_coulomb_map_matches_the_closed_form(tmp_path, sweepkit):
    spec, out, outcome = sweepkit.serial(tmp_path, sweepkit.coulomb)
    ds = open_map(out).load()
    assert ds["e_d"].dims == ("fr", "gamma")
    assert bool(ds["chunk_done"].all()) and bool(ds["converged"].all())
    fr = ds["fr"].values
    for j, gamma in enumerate(ds["gamma"].values):
        # closed-form slip phases are exact to rounding: the energy balance holds to 1e-8
        # (ENERGY_TOL_EXACT), measured e_d errors are ~1e-15; 1e-9 leaves room
        np.testing.assert_allclose(ds["e_d"].values[:, j], theory.coulomb_ed(fr, gamma=gamma),
                                   rtol=0, atol=1e-9)
        regimes = [REGIMES[c] for c in ds["regime"].values[:, j]]
        assert regimes == list(theory.coulomb_regime(fr, gamma=gamma))
        np.testing.assert_allclose(ds["stick_fraction"].values[:, j],
                                   theory.coulomb_stick_fraction(fr, gamma=gamma), atol=1e-9)
    # E_d in J: e_d = m w0^2 E_d / F0^2 with m = w0 = F0 = 1
    np.testing.assert_allclose(ds["E_d"].values, ds["e_d"].values, rtol=1e-15)
    # stable: the free mass's one multiplier below 1 in magnitude (stick-slip: 0)
    mult = np.hypot(ds["floquet_real"].values, ds["floquet_imag"].values)
    assert (np.nanmax(mult, axis=-1) < 1).all()
    assert (ds["reason"].values == "").all()
    assert ds.attrs["fdlab_version"] and len(ds.attrs["sweep_digest"]) == 64
    assert '"law": "coulomb"' in ds.attrs["scene"]
    assert outcome.points == spec.n_points and outcome.failed_points == 0


def test_spring_damper_points_equal_single_point_shooting(tmp_path, sweepkit):
    # an independent construction of every point: the scene built by hand, shot alone
    spec, out, _ = sweepkit.serial(tmp_path, """
[scene]
c = 0.1
[friction]
law = "coulomb"
gamma = 0.7
[sweep]
wn_ratio = [0.5, 2.0]
fr = [0.3, 0.9]
""")
    ds = open_map(out).load()
    for i, wn in enumerate([0.5, 2.0]):
        for j, fr in enumerate([0.3, 0.9]):
            scene = build_scene({"c": 0.1, "k": wn**2}, {},
                                {"law": "coulomb", "gamma": 0.7, "fr": fr})
            sol = find_periodic_solution(scene)
            assert ds["e_d"].values[i, j] == sol.e_d  # same computation: identical
            assert REGIMES[ds["regime"].values[i, j]] == sol.regime
            mult = ds["floquet_real"].values[i, j] + 1j * ds["floquet_imag"].values[i, j]
            np.testing.assert_array_equal(np.sort_complex(mult), np.sort_complex(sol.floquet))
    assert ds.sizes["multiplier"] == 2


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, sweepkit):
    # f_r = 0 on a free mass without damper has no unique periodic solution: refused
    spec, out, outcome = sweepkit.serial(tmp_path, '[friction]\nlaw = "coulomb"\n[sweep]\nfr = [0.0, 0.2, 0.5]\n',
                                 points_per_task=2)
    ds = open_map(out).load()
    assert list(ds["converged"].values) == [False, True, True]
    assert "friction force 0 on a mass without spring or damper" in str(ds["reason"].values[0])
    assert np.isnan(ds["e_d"].values[0]) and ds["regime"].values[0] == 0
    np.testing.assert_allclose(ds["e_d"].values[1:], theory.coulomb_ed([0.2, 0.5]), atol=1e-9)
    assert bool(ds["chunk_done"].all()) and outcome.failed_points == 1


# --------------------------------------------------------------------------- resume

def test_interrupted_sweep_resumes_with_only_the_missing_chunks(tmp_path, sweepkit):
    sweep = _write(tmp_path, sweepkit.coulomb)
    spec = load_sweep(sweep)
    out = tmp_path / "m.zarr"
    plan = plan_sweep(spec, out, points_per_task=2)
    assert plan.n_chunks == 7 and plan.created

    written = []

    def stop_after_three(n):
        written.append(n)
        if len(written) == 3:
            raise KeyboardInterrupt  # as Ctrl-C between two chunks

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, plan, on_block=stop_after_three)
    state = read_state(out)
    assert state.n_done == 3
    partial = open_map(out).load()  # readable, the rest at its fill values
    assert int(partial["converged"].sum()) == 6 and np.isnan(partial["e_d"].values).sum() == 8
    before = {tuple(int(i) for i in cid) for cid in zip(*np.nonzero(state.done), strict=True)}

    plan2 = plan_sweep(spec, out, points_per_task=2)
    assert not plan2.created and plan2.n_done_before == 3
    outcome = run_sweep(spec, out, plan2)
    assert len(outcome.computed) == 4 and not before & set(outcome.computed)
    ds = open_map(out).load()
    fresh_spec, fresh, _ = sweepkit.serial(tmp_path, sweepkit.coulomb, "fresh.toml", points_per_task=2)
    ref = open_map(fresh).load()
    for name in ("e_d", "regime", "converged", "residual", "floquet_real"):
        np.testing.assert_array_equal(ds[name].values, ref[name].values)


def test_a_different_sweep_is_not_resumed_and_restart_begins_anew(tmp_path, sweepkit):
    spec, out, _ = sweepkit.serial(tmp_path, sweepkit.coulomb)
    other = load_sweep(_write(tmp_path, sweepkit.coulomb.replace("0.05:0.95:7", "0.05:0.95:8")))
    with pytest.raises(FdlabInputError, match="holds a different sweep.*--restart"):
        plan_sweep(other, out)
    plan = plan_sweep(other, out, restart=True, points_per_task=4)
    assert plan.created and plan.n_done_before == 0
    assert open_map(out).sizes["fr"] == 8


def test_cli_sigint_then_rerun_computes_only_the_missing_chunks(tmp_path, sweepkit):
    sweep = _write(tmp_path, sweepkit.arctan(n=8))
    out = tmp_path / "s.zarr"
    proc = subprocess.Popen([sys.executable, "-m", "fdlab", "sweep", str(sweep), "--serial",
                             "--points-per-task", "1", "--no-progress"], env=sweepkit.env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(sweepkit.done_markers(out)) >= 2:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "run the same command again" in err
    state = read_state(out)
    assert 2 <= state.n_done < 8
    assert not list(out.rglob("*.partial"))  # no temporary of a write cut short
    done_files = sweepkit.done_markers(out)
    stamps = {p.name: p.stat().st_mtime_ns for p in done_files}

    # the same command again (in this process: the subprocess's imports cost seconds)
    from click.testing import CliRunner

    from fdlab.cli import main

    res = CliRunner().invoke(main, ["sweep", str(sweep), "--serial", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert f"{8 - state.n_done} chunks computed, {state.n_done} were complete" in res.output
    # the chunks complete before were not written again
    assert {p.name: p.stat().st_mtime_ns for p in done_files} == stamps
    ds = open_map(out).load()
    assert bool(ds["converged"].all())
    # against single-point shooting at two of the levels, one before and one after
    for i in (0, 7):
        fr = float(ds["fr"].values[i])
        sol = find_periodic_solution(build_scene(None, None, {"law": "arctan", "eps": 100.0,
                                                              "fr": fr}))
        assert ds["e_d"].values[i] == sol.e_d


def test_plot_sweep_writes_the_figure(tmp_path, sweepkit):
    from click.testing import CliRunner

    from fdlab.cli import main

    spec, out, _ = sweepkit.serial(tmp_path, sweepkit.coulomb)
    res = CliRunner().invoke(main, ["plot-sweep", str(out)])
    assert res.exit_code == 0, res.output
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    res = CliRunner().invoke(main, ["plot-sweep", str(out), "--x", "nope"])
    assert res.exit_code == 1
    assert "'nope' is no axis of the map; its axes are fr, gamma" in res.output


def test_optimum_line_is_the_argmax_per_row():
    from fdlab.plots.sweep_plot import optimum_line

    e = np.array([[0.1, 0.5, 0.2], [np.nan, np.nan, np.nan], [0.3, np.nan, 0.9]])
    assert list(optimum_line(e)) == [1, -1, 2]


def test_the_cli_starts_without_dask_xarray_zarr(sweepkit):
    # they cost seconds to import: only the sweep commands load them
    code = ("import sys, fdlab.cli; print(sorted(m for m in ('dask', 'distributed', 'xarray', "
            "'zarr') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], env=sweepkit.env(), capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stdout + res.stderr


# --------------------------------------------------------------------------- compiled points

_KERNEL_PROBE = """
import sys
from fdlab.sweep.execute import plan_sweep, run_sweep
from fdlab.sweep.spec import load_sweep
spec = load_sweep(sys.argv[1])
run_sweep(spec, sys.argv[2], plan_sweep(spec, sys.argv[2], points_per_task=50), mode="serial")
print("fdlab.simulation.jit.setvalued" in sys.modules)
"""


@pytest.mark.parametrize(("n_fr", "loads"), [(160, True), (4, False)])
def test_a_map_runs_its_points_on_the_compiled_kernels(tmp_path, n_fr, loads):
    # a single periodic solution runs compiled only once the kernels are loaded in the
    # process; the points of a sweep are single solutions, so a map ran on the pure-Python
    # reference until run_sweep loaded them (as a curve of as many levels would: 160
    # Stribeck points take longer in Python than loading them, 4 do not). A fresh
    # process, so that no earlier test has loaded them.
    spec = _write(tmp_path, '[friction]\nlaw = "stribeck"\nvs = 0.1\n\n[sweep]\n'
                            f'fr = "0.3:0.9:{n_fr}"\n')
    res = subprocess.run([sys.executable, "-c", _KERNEL_PROBE, str(spec), str(tmp_path / "m.zarr")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split()[-1] == str(loads)
