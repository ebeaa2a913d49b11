"""fdlab sweep on Dask: a LocalCluster, an existing cluster of subprocesses, a worker
killed mid-sweep. Every map is compared with the serial one, value for value (the same
code on the same machine: identical, not close)."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fdlab import theory
from fdlab.sweep.execute import plan_sweep, run_sweep
from fdlab.sweep.spec import load_sweep
from fdlab.sweep.store import open_map

COMPARED = ("e_d", "E_d", "regime", "stick_fraction", "phase_lag", "floquet_real",
            "floquet_imag", "residual", "iterations", "converged", "reason")


def _serial_map(sweepkit, tmp_path: Path, text: str, points_per_task: int):
    _, out, _ = sweepkit.serial(tmp_path, text, "serial.toml", points_per_task)
    return open_map(out).load()


def _assert_same(ds, ref) -> None:
    assert bool(ds["chunk_done"].all())
    for name in COMPARED:
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)


def test_local_cluster_map_equals_serial_and_the_closed_form(tmp_path, sweepkit):
    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.coulomb)
    spec = load_sweep(sweep)
    out = tmp_path / "m.zarr"
    plan = plan_sweep(spec, out, points_per_task=2)
    served = []

    def dashboard_served(outcome) -> None:  # while the cluster runs: its address is live
        from urllib.request import urlopen

        with urlopen(outcome.dashboard, timeout=60) as page:
            served.append((page.status, b"Dask" in page.read()))

    outcome = run_sweep(spec, out, plan, mode="dask", workers=2, on_start=dashboard_served)
    assert len(outcome.computed) == plan.n_chunks == 7 and not outcome.lost
    assert outcome.dashboard.startswith("http://127.0.0.1:") and served == [(200, True)]
    ds = open_map(out).load()
    _assert_same(ds, _serial_map(sweepkit, tmp_path, sweepkit.coulomb, 2))
    # exact slip phases: e_d to rounding (energy balance held to 1e-8, see test_sweep)
    for j, gamma in enumerate(ds["gamma"].values):
        np.testing.assert_allclose(ds["e_d"].values[:, j],
                                   theory.coulomb_ed(ds["fr"].values, gamma=gamma), atol=1e-9)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, without
    nannies, so that a killed worker stays dead (one cluster for the module: starting
    one costs seconds)."""
    with _cluster(tmp_path_factory.mktemp("cluster"), 2) as running:
        yield running


@contextlib.contextmanager
def _cluster(tmp_path: Path, n_workers: int):
    from distributed import Client

    env = dict(os.environ)  # this checkout first, for the workers to unpickle the tasks
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(sched_file)], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 120
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        workers = [subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1",
             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", f"w{i}"], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(n_workers)]
        procs += workers
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(n_workers, timeout=120)
        yield address, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_cli_on_an_existing_scheduler_with_worker_processes(tmp_path, sweepkit, cluster):
    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.coulomb)
    out = tmp_path / "m.zarr"
    address, _ = cluster
    res = subprocess.run([sys.executable, "-m", "fdlab", "sweep", str(sweep), "-o", str(out),
                          "--scheduler", address, "--points-per-task", "2"], env=sweepkit.env(),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"to run on {address}" in res.stderr
    assert "14 points, 7 chunks computed, 0 were complete; 14 converged" in res.stdout
    _assert_same(open_map(out).load(), _serial_map(sweepkit, tmp_path, sweepkit.coulomb, 2))


def test_a_worker_killed_mid_sweep_costs_only_its_tasks(tmp_path, sweepkit, cluster):
    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.arctan(n=6))
    out = tmp_path / "m.zarr"
    address, workers = cluster
    alive = [w for w in workers if w.poll() is None]
    assert len(alive) == 2
    proc = subprocess.Popen([sys.executable, "-m", "fdlab", "sweep", str(sweep), "-o", str(out),
                             "--scheduler", address, "--points-per-task", "1",
                             "--no-progress"], env=sweepkit.env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if sweepkit.done_markers(out):
            break
        time.sleep(0.01)
    from distributed import Client

    with Client(address, timeout="60s") as client:
        # a worker that is running one of the sweep's tasks now
        pids = client.run(os.getpid)
        busy = [w for w, tasks in client.processing().items()
                if any(str(t).startswith("fdlab-sweep-") for t in tasks)]
        n_done = len(sweepkit.done_markers(out))
        assert proc.poll() is None and n_done < 6 and busy, "the sweep ended before the kill"
        victim = next(w for w in alive if w.pid == pids[busy[0]])
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
    outs, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "6 points, 6 chunks computed, 0 were complete; 6 converged" in outs
    _assert_same(open_map(out).load(), _serial_map(sweepkit, tmp_path, sweepkit.arctan(n=6), 1))


def test_cli_local_cluster_prints_its_dashboard_and_times_out_points(tmp_path, sweepkit):
    # arctan points cost 0.2-0.4 s: none can finish in 0.01 s, on the workers
    from click.testing import CliRunner

    from fdlab.cli import main

    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.arctan(n=2))
    out = tmp_path / "m.zarr"
    res = CliRunner().invoke(main, ["sweep", str(sweep), "-o", str(out), "--workers", "1",
                                    "--points-per-task", "1", "--point-timeout", "0.01",
                                    "--no-progress"])
    err = res.stderr if hasattr(res, "stderr") else res.output
    assert res.exit_code == 2, res.output
    assert re.search(r"^dashboard http://127\.0\.0\.1:\d+/status$", err, re.M), err
    assert "2 points have no converged periodic solution" in err
    ds = open_map(out).load()
    assert bool(ds["chunk_done"].all()) and not ds["converged"].any()
    assert set(map(str, ds["reason"].values)) == {"timeout: no periodic solution within 0.01 s"}


@pytest.mark.parametrize("args, words", [
    (["--serial", "--workers", "2"], "--serial runs in this process"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "give one of them"),
])
def test_contradicting_execution_flags_are_refused(tmp_path, sweepkit, args, words):
    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.coulomb)
    res = subprocess.run([sys.executable, "-m", "fdlab", "sweep", str(sweep), *args], env=sweepkit.env(),
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and words in res.stderr
    assert not (tmp_path / "m.zarr").exists()
