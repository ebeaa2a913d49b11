"""fdlab sweep faults: a point that hangs (the per-point time limit), and the store after
an interrupted or killed write (Zarr's temporaries)."""

from __future__ import annotations

import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from fdlab import theory
from fdlab.sweep.deadline import PointTimeout, deadline
from fdlab.sweep.execute import plan_sweep, run_sweep
from fdlab.sweep.spec import load_sweep
from fdlab.sweep.store import open_map, read_state

THREE = '[friction]\nlaw = "coulomb"\n[sweep]\nfr = [0.2, 0.5, 0.8]\n'


def test_a_point_that_hangs_is_recorded_as_timeout_and_the_sweep_goes_on(tmp_path, monkeypatch):
    import fdlab.simulation as simulation

    real = simulation.find_periodic_solution

    def hangs_at_half(scene, **kw):
        if abs(scene.f_r - 0.5) < 1e-12:
            while True:  # a point that never finishes
                pass
        return real(scene, **kw)

    monkeypatch.setattr(simulation, "find_periodic_solution", hangs_at_half)
    sweep = tmp_path / "s.toml"
    sweep.write_text(THREE)
    spec = load_sweep(sweep)
    out = tmp_path / "s.zarr"
    t0 = time.perf_counter()
    outcome = run_sweep(spec, out, plan_sweep(spec, out, points_per_task=3), point_timeout=0.5)
    # the hanging point costs its limit, not the sweep (generous bound: loaded machine)
    assert time.perf_counter() - t0 < 60
    ds = open_map(out).load()
    assert bool(ds["chunk_done"].all()) and outcome.failed_points == 1
    assert list(ds["converged"].values) == [True, False, True]
    assert str(ds["reason"].values[1]) == "timeout: no periodic solution within 0.5 s"
    assert np.isnan(ds["e_d"].values[1])
    # the points around it are the closed form (exact slip phases: rounding)
    np.testing.assert_allclose(ds["e_d"].values[[0, 2]], theory.coulomb_ed([0.2, 0.8]), atol=1e-9)


def test_a_deadline_reached_as_its_block_ends_never_raises_after_it():
    # blocks from a tenth of the deadline to ten times it, so that the timer races the
    # block's end in many of them and fires inside the longer ones whatever the machine's
    # load (with blocks of the deadline's own length only, a clean-clone run with both
    # cores busy saw no timer fire in 300: the watchdog thread waits for the GIL, which
    # the busy block gives up only every switch interval); a short switch interval makes
    # the watchdog's turn come sooner, so the race happens near the block's end
    import sys

    fired = 0
    previous = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        for length in np.geomspace(5e-5, 5e-3, 300):
            try:
                with deadline(0.0005):
                    t = time.perf_counter()
                    while time.perf_counter() - t < length:
                        pass
            except PointTimeout:
                fired += 1
        try:
            time.sleep(0.1)  # an exception not withdrawn would be delivered here
            late = False
        except PointTimeout:
            late = True
    finally:
        sys.setswitchinterval(previous)
    assert not late
    assert fired > 0  # the race was run: some timers fired inside their blocks


def test_no_time_limit_arms_nothing_and_a_limit_is_disarmed_at_the_end():
    from fdlab.sweep import deadline as module

    for limit in (None, 0):
        with deadline(limit):
            assert not module._watchdog.armed
    with deadline(60):
        assert len(module._watchdog.armed) == 1
    assert not module._watchdog.armed


def _stop_after(n: int):
    written = []

    def on_block(k):
        written.append(k)
        if len(written) == n:
            raise KeyboardInterrupt  # as Ctrl-C between two chunks

    return on_block


def test_stray_zarr_temporaries_are_removed_and_the_store_stays_readable(tmp_path, sweepkit):
    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.coulomb)
    spec = load_sweep(sweep)
    out = tmp_path / "m.zarr"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, plan_sweep(spec, out, points_per_task=2), on_block=_stop_after(3))
    assert read_state(out).n_done == 3
    # what a kill in the middle of a write leaves: Zarr's LocalStore writes a chunk to
    # <chunk>.<hex>.partial and renames it over the chunk; the kill comes before the rename
    chunk = next(p for p in (out / "e_d").rglob("*") if p.is_file() and p.name != "zarr.json")
    strays = [chunk.with_suffix(f".{uuid.uuid4().hex}.partial"),
              out / "chunk_done" / f"zarr.json.{uuid.uuid4().hex}.partial"]
    for stray in strays:
        stray.write_bytes(chunk.read_bytes()[:7])
    ds = open_map(out).load()  # readable with them
    assert int(ds["chunk_done"].sum()) == 3 and int(ds["converged"].sum()) == 6

    plan = plan_sweep(spec, out, points_per_task=2)  # the resume removes them first
    assert plan.n_done_before == 3
    assert not list(out.rglob("*.partial"))
    run_sweep(spec, out, plan)
    assert not list(out.rglob("*.partial"))
    _, fresh, _ = sweepkit.serial(tmp_path, sweepkit.coulomb, "fresh.toml", points_per_task=2)
    a, b = open_map(out).load(), open_map(fresh).load()
    for name in ("e_d", "regime", "converged", "residual", "floquet_real", "reason"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_an_interrupted_run_removes_the_temporaries_it_left(tmp_path, sweepkit, monkeypatch):
    # the interrupt comes while a write's temporary exists (Zarr removes it on an
    # error, not on KeyboardInterrupt): the run's end removes it
    from fdlab.sweep import store

    sweep = tmp_path / "m.toml"
    sweep.write_text(sweepkit.coulomb)
    spec = load_sweep(sweep)
    out = tmp_path / "m.zarr"
    plan = plan_sweep(spec, out, points_per_task=2)
    real = store._set_all
    calls = []

    def cut_short(writes):
        calls.append(1)
        if len(calls) == 2:
            arr, region, values = writes[0]
            (out / arr.path / f"c.{uuid.uuid4().hex}.partial").write_bytes(b"half a chunk")
            raise KeyboardInterrupt
        real(writes)

    monkeypatch.setattr(store, "_set_all", cut_short)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, plan)
    assert not list(Path(out).rglob("*.partial"))
    assert read_state(out).n_done == 1
    open_map(out).load()
