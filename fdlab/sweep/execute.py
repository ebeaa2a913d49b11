"""Running a sweep: in process, on a local Dask cluster, or on an existing one.

One task is one block of points (:func:`fdlab.sweep.points.run_block`) of about
``task_seconds`` of work, estimated from a few probe points when the store is created;
the block is also the store's chunk, so the unit of work, of writing and of resuming is
the same. Tasks run on the workers; their results come back to this process, which
alone writes the store, chunk by chunk as they arrive (the workers need no shared file
system). A worker that dies costs its running tasks, which the scheduler reruns on the
others. A rerun of an interrupted sweep computes only the chunks not marked done.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.sweep.points import run_block
from fdlab.sweep.store import (
    ChunkWriter,
    block_of,
    chunk_grid,
    chunk_shape_for,
    create_store,
    read_state,
    remove_partials,
)

log = logging.getLogger("fdlab")

#: Default work per task [s]: long enough that Dask's cost per task (~1-5 ms of
#: scheduler, transfer and client time) is below 1 %, short enough that a killed worker
#: loses little and the progress bar moves.
TASK_SECONDS = 1.0
#: Default time limit of one point [s]: a point still running then is recorded as failed
#: (reason ``timeout: ...``) and the sweep goes on; ~1000 times a typical point's cost.
POINT_TIMEOUT = 120.0


@dataclass
class Plan:
    """What a run of a sweep will do."""

    chunk: tuple[int, ...]
    todo: list[tuple[int, ...]]  # chunk indices still to compute
    n_chunks: int
    n_done_before: int
    created: bool  # the store was (re)created by this run
    probe_s: float = float("nan")  # CPU seconds per point from the probes


@dataclass
class SweepOutcome:
    """What a run did."""

    plan: Plan
    computed: list[tuple[int, ...]] = field(default_factory=list)
    lost: dict = field(default_factory=dict)  # chunk -> why its task failed (not written)
    points: int = 0
    failed_points: int = 0  # points without a converged periodic solution
    task_cpu_s: float = 0.0
    wall_s: float = 0.0
    dashboard: str | None = None


def probe_cost(spec) -> float:
    """CPU seconds per point: the median of the first, middle and last point of the grid
    (after one warm-up point, which pays the first-call costs)."""
    n = spec.n_points
    flat = sorted({0, n // 2, n - 1})
    cost = []
    warm_up(spec)  # the first point pays the imports
    for i in flat:
        index = tuple(int(v) for v in np.unravel_index(i, spec.shape))
        block = tuple((j, j + 1) for j in index)
        cost.append(run_block(spec, block, POINT_TIMEOUT).cpu_s)
    return max(float(np.median(cost)), 1e-6)


def plan_sweep(spec, out: str | Path, *, restart: bool = False, points_per_task: int | None = None,
               task_seconds: float = TASK_SECONDS) -> Plan:
    """Create the store (or check the existing one is this sweep's) and list the work.

    The caller holds the store's :class:`fdlab.atomic.OutputLock`.
    """
    state = None if restart else read_state(out)
    if state is not None and state.digest != spec.digest():
        raise FdlabInputError(f"{out}: holds a different sweep (another scene, axes or solver "
                              "options); pass --restart to replace it, or choose another -o")
    probe = float("nan")
    if state is None:
        if points_per_task is None:
            probe = probe_cost(spec)
            points_per_task = max(1, min(spec.n_points, round(task_seconds / probe)))
        chunk = chunk_shape_for(spec.shape, points_per_task)
        create_store(out, spec, chunk)
        done = np.zeros(chunk_grid(spec.shape, chunk), dtype=bool)
        created = True
    else:
        remove_partials(out)  # of a run killed while writing
        chunk, done, created = state.chunk, state.done, False
        if points_per_task is not None and points_per_task != math.prod(chunk):
            log.warning("%s was made with %d points per task; resuming with those", out,
                        math.prod(chunk))
    todo = [tuple(int(i) for i in cid) for cid in zip(*np.nonzero(~done), strict=True)] \
        if done.ndim else []
    return Plan(chunk, todo, int(done.size), int(done.sum()), created, probe)


#: Dask settings of the local cluster: its periodic work costs CPU by the second, not by
#: the task, and on a shared machine a sweep takes many more seconds than its CPU time.
#: Measured idle with 2 workers (`scripts/bench_sweep.py --idle`): with Dask's defaults
#: the process running the sweep (client, scheduler and the nannies in one event loop)
#: used 7.4 % of a core and each worker 5 %. Off: the workers' statistical profiler
#: (100 samples per second), work stealing (equal tasks, queued on the scheduler) and the
#: active memory manager (no task has dependents to replicate); slower: the event loop's
#: health tick, the system monitor (psutil), the memory monitors, the dashboard's session
#: checks (bokeh, ~50 pages each every 0.5 s by default), the client's scheduler-info.
QUIET_CLUSTER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "5s",
    "distributed.admin.tick.limit": "60s",
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "5s",
    "distributed.scheduler.work-stealing": False,
    "distributed.scheduler.active-memory-manager.start": False,
    "distributed.scheduler.dashboard.bokeh-application.check_unused_sessions_milliseconds": 10000,
    "distributed.scheduler.dashboard.bokeh-application.keep_alive_milliseconds": 10000,
    "distributed.client.scheduler-info-interval": "10s",
}

#: The local cluster's worker processes are forked from this process once it has solved
#: a point (:func:`warm_up`), so they start with the simulator imported and its compiled
#: kernels loaded: the fixed cost of a 2-worker cluster fell from 11.2 to 3.2 CPU-s
#: (Dask's default, spawn, imports everything again in every worker; measured loaded).
LOCAL_CLUSTER = {"distributed.worker.multiprocessing-method": "fork"}

#: Seconds between the workers' heartbeats to a local cluster's scheduler (Dask: 0.5 s
#: up to 10 workers, which was 3 of the 5 ms per second of each idle worker). The
#: scheduler tells each worker the interval in its reply; a dead worker is noticed at
#: once by its closed connection, not by missing heartbeats.
HEARTBEAT_S = 5.0


@contextlib.contextmanager
def _slow_heartbeats() -> Iterator[None]:
    """Dask's scheduler sets the workers' heartbeat interval from a module function with
    no setting; replaced while a local cluster of this process runs, then restored."""
    import distributed.scheduler as scheduler

    default = scheduler.heartbeat_interval
    scheduler.heartbeat_interval = lambda n: max(default(n), HEARTBEAT_S)
    try:
        yield
    finally:
        scheduler.heartbeat_interval = default


def _quiet_scheduler(cluster) -> None:
    """Stop the local scheduler's 4-per-second checks of timeouts that are not set."""
    s = cluster.scheduler
    for name, unset in (("idle-timeout", s.idle_timeout is None),
                        ("no-workers-timeout", getattr(s, "no_workers_timeout", None) is None)):
        pc = s.periodic_callbacks.get(name)
        if pc is not None and unset:
            pc.stop()


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None,
                dashboard: bool = True) -> Iterator:
    """A ``dask.distributed`` client: of a new LocalCluster with ``workers`` processes
    (one thread each, with its dashboard unless ``dashboard`` is False), or of the
    scheduler at ``scheduler``."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            with dask.config.set(QUIET_CLUSTER):  # this client's own ticks
                client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise FdlabInputError(f"--scheduler {scheduler}: cannot connect ({exc}); start the "
                                  "scheduler or check the address") from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set({**QUIET_CLUSTER, **LOCAL_CLUSTER}), _slow_heartbeats(), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                         # any free port (8787 may be taken)
                         dashboard_address=":0" if dashboard else None,
                         silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        _quiet_scheduler(cluster)
        yield client


def run_sweep(spec, out: str | Path, plan: Plan, *, mode: str = "serial",
              workers: int | None = None, scheduler: str | None = None,
              point_timeout: float | None = POINT_TIMEOUT, dashboard: bool = True,
              on_start: Callable[[SweepOutcome], None] | None = None,
              on_block: Callable[[int], None] | None = None) -> SweepOutcome:
    """Compute the chunks ``plan.todo`` of ``spec`` and write them into the store ``out``.

    Parameters
    ----------
    mode : {"serial", "dask"}
        In process, or on Dask (a LocalCluster of ``workers``, or ``scheduler``).
    point_timeout : float, optional
        Seconds one point may take (None or 0: no limit); see :mod:`fdlab.sweep.deadline`.
    dashboard : bool
        Start the LocalCluster's dashboard (it needs bokeh).
    on_start : callable, optional
        Called once the workers are up (with the outcome so far: the dashboard address).
    on_block : callable, optional
        Called with the number of points of each block written.

    Returns
    -------
    SweepOutcome
        A task that fails (its worker died more often than the scheduler allows) is in
        ``lost``; its chunk stays not done, and a rerun computes it.
    """
    outcome = SweepOutcome(plan)
    writer = ChunkWriter(out, spec)
    t0 = time.perf_counter()

    def written(result) -> None:
        cid = writer.write(result)
        outcome.computed.append(cid)
        n = int(result.arrays["converged"].size)
        outcome.points += n
        outcome.failed_points += int(n - result.arrays["converged"].sum())
        outcome.task_cpu_s += result.cpu_s
        if on_block is not None:
            on_block(n)

    blocks = [block_of(cid, plan.chunk, spec.shape) for cid in plan.todo]
    try:
        if mode == "serial":
            load_kernels(spec)
            if on_start is not None:
                on_start(outcome)
            for block in blocks:
                written(run_block(spec, block, point_timeout))
        else:
            _run_dask(spec, blocks, plan, outcome, written, workers, scheduler, on_start,
                      point_timeout, dashboard)
    finally:
        outcome.wall_s = time.perf_counter() - t0
        remove_partials(out)  # of a write cut short by an interrupt
    return outcome


def _run_dask(spec, blocks, plan, outcome, written, workers, scheduler, on_start,
              point_timeout, dashboard) -> None:
    from distributed import as_completed

    if not blocks:
        return
    if scheduler is None:
        warm_up(spec, point_timeout)  # before the local workers are forked from this process
    with dask_client(workers, scheduler, dashboard) as client:
        client.run(_prepare_worker, spec, point_timeout)
        outcome.dashboard = _dashboard(client)
        if on_start is not None:
            on_start(outcome)
        tag = spec.digest()[:12]
        keys = [f"fdlab-sweep-{tag}-" + "-".join(map(str, cid)) for cid in plan.todo]
        futures = [client.submit(run_block, spec, block, point_timeout, key=key, retries=2)
                   for block, key in zip(blocks, keys, strict=True)]
        chunk_of = {f.key: cid for f, cid in zip(futures, plan.todo, strict=True)}
        try:
            for future in as_completed(futures):
                try:
                    result = future.result()
                except Exception as exc:  # noqa: BLE001  KilledWorker and the like
                    outcome.lost[chunk_of[future.key]] = f"{type(exc).__name__}: {exc}"
                    continue
                finally:
                    future.release()
                written(result)
        finally:
            client.cancel([f for f in futures if not f.done()])


def _prepare_worker(spec, timeout: float | None = POINT_TIMEOUT) -> None:
    """Import the simulator on a worker and solve one point before its first task
    (seconds on a loaded machine: the imports and loading the compiled kernels from
    numba's cache), so that this is paid once per worker at start-up, not in the first
    task, and the tasks' CPU times are the points' alone. A worker that joins later
    pays it in its first task."""
    warm_up(spec, timeout)


def warm_up(spec, timeout: float | None = POINT_TIMEOUT) -> None:
    """Load the compiled kernels the sweep's points use (:func:`load_kernels`) and solve
    its first point once in this process (imports)."""
    load_kernels(spec)
    run_block(spec, tuple((0, 1) for _ in spec.shape), timeout)


def load_kernels(spec) -> None:
    """Load the compiled kernels of each law of the sweep where its points are worth them.

    A single periodic solution runs compiled only once its law's kernels are loaded in
    the process (:func:`fdlab.simulation.find_periodic_solution`); a sweep's points are
    single solutions, so without this a map ran on the pure-Python reference. Loaded as
    a curve of as many levels would load them
    (:func:`fdlab.simulation.curve.worth_loading`); a smooth law only where its compiled
    integrator is its default (``compiled_default``). Before the local workers are forked
    from this process, so that they inherit them.
    """
    from fdlab.simulation.curve import worth_loading

    law_axis = next((k for k, a in enumerate(spec.axes) if a.is_law), None)
    positions = range(len(spec.axes[law_axis])) if law_axis is not None else [0]
    for k in positions:
        index = tuple(k if j == law_axis else 0 for j in range(len(spec.axes)))
        try:
            law = spec.scene_at(index).law
        except Exception:  # noqa: BLE001  an invalid first point is that point's error
            continue
        kernels = law.compiled()  # None under FDLAB_NO_JIT=1
        if kernels is None or not (law.set_valued or law.compiled_default):
            continue
        if worth_loading(spec.n_points, law, kernels.loaded()):
            kernels.load()


def _dashboard(client) -> str | None:
    """The address of the cluster's dashboard, None when it has none (no bokeh)."""
    with contextlib.suppress(Exception):
        if "dashboard" in client.scheduler_info().get("services", {}):
            return client.dashboard_link
    return None
