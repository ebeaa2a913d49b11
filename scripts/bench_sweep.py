"""Benchmark of ``fdlab sweep``: a Stribeck map, serial against a local Dask cluster.

    PYTHONPATH=$PWD python scripts/bench_sweep.py --points 10000 --workers 2

Runs, in this process (the code path of the CLI without click):

1. a one-point serial sweep (pays the imports, so that no later run does);
2. the map serially: its probe points size the tasks (about ``--task-seconds``);
3. a one-point sweep on a new LocalCluster of ``--workers``: the fixed cost of the
   cluster (start, worker imports, the first task, shutdown);
4. the same map on a new LocalCluster, with the tasks of run 2.

CPU time is counted for every process: this one (``RUSAGE_SELF``: the client, which
also writes the store) and the cluster's (``RUSAGE_CHILDREN``: the nanny and worker
processes, counted once they are reaped at the cluster's close). Wall times are shown
too, but on a shared machine only the CPU times mean something. The two maps must be
identical (checked).

Printed: throughput in points per CPU-second of all processes; the overhead of the
Dask path against serial, per point and per task, with and without the fixed cost of
the cluster; the client's CPU per task (the serial part that bounds how many workers one
client can feed).
"""

from __future__ import annotations

import argparse
import math
import resource
import shutil
import tempfile
import time
from pathlib import Path


def _cpu() -> tuple[float, float]:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def _sweep_text(n_fr: int, n_gamma: int) -> str:
    gamma = f'"0.5:1.0:{n_gamma}"' if n_gamma > 1 else "[0.7]"
    return (f'[friction]\nlaw = "stribeck"\nvs = 0.01\n\n[sweep]\n'
            f'fr = "0.05:0.95:{n_fr}"\ngamma = {gamma}\n')


def _run(folder: Path, name: str, text: str, mode: str, workers: int,
         points_per_task: int | None, task_seconds: float) -> dict:
    from fdlab.sweep.execute import plan_sweep, run_sweep
    from fdlab.sweep.spec import load_sweep

    path = folder / f"{name}.toml"
    path.write_text(text)
    spec = load_sweep(path)
    out = folder / f"{name}.zarr"
    self0, kids0 = _cpu()
    wall0 = time.perf_counter()
    plan = plan_sweep(spec, out, points_per_task=points_per_task, task_seconds=task_seconds)
    outcome = run_sweep(spec, out, plan, mode=mode, workers=workers)
    wall = time.perf_counter() - wall0
    self1, kids1 = _cpu()
    assert not outcome.lost and len(outcome.computed) == plan.n_chunks
    return {"spec": spec, "out": out, "plan": plan, "outcome": outcome, "wall": wall,
            "self": self1 - self0, "kids": kids1 - kids0, "tasks": plan.n_chunks,
            "task_cpu": outcome.task_cpu_s, "points": spec.n_points,
            "per_task": math.prod(plan.chunk)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=10_000, help="points of the map (default 10000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--task-seconds", type=float, default=1.0)
    ap.add_argument("--keep", type=Path, default=None, help="keep the stores in this folder")
    args = ap.parse_args()

    import numpy as np

    from fdlab.sweep.store import open_map

    n_fr = max(1, math.ceil(math.sqrt(args.points)))
    n_gamma = max(1, math.ceil(args.points / n_fr))
    text = _sweep_text(n_fr, n_gamma)
    one = _sweep_text(1, 1).replace('"0.05:0.95:1"', "[0.45]")
    folder = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        _run(folder, "warmup", one, "serial", 1, 1, args.task_seconds)
        ser = _run(folder, "serial", text, "serial", 1, None, args.task_seconds)
        fixed = _run(folder, "fixed", one, "dask", args.workers, 1, args.task_seconds)
        dsk = _run(folder, "dask", text, "dask", args.workers, ser["per_task"], args.task_seconds)
        a, b = open_map(ser["out"]).load(), open_map(dsk["out"]).load()
        for name in ("e_d", "regime", "converged", "residual"):
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
        if args.keep:
            args.keep.mkdir(parents=True, exist_ok=True)
            for r in (ser, dsk):
                shutil.copytree(r["out"], args.keep / r["out"].name, dirs_exist_ok=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    n, tasks = ser["points"], ser["tasks"]
    cpu_ser = ser["self"]
    cpu_dsk = dsk["self"] + dsk["kids"]
    cpu_fixed = fixed["self"] + fixed["kids"]
    converged = int(a["converged"].sum())
    print(f"map: Stribeck (vs = 0.01), fr x gamma = {n_fr} x {n_gamma} = {n} points "
          f"({converged} converged), {tasks} tasks of {ser['per_task']} points "
          f"(~{ser['task_cpu'] / tasks:.3f} CPU s each)")
    print(f"serial        : {cpu_ser:9.2f} CPU s ({ser['task_cpu']:.2f} in the tasks), "
          f"wall {ser['wall']:.1f} s; {n / cpu_ser:.2f} points per CPU-second")
    print(f"dask, {args.workers} workers: {cpu_dsk:9.2f} CPU s (client {dsk['self']:.2f}, "
          f"cluster {dsk['kids']:.2f}; {dsk['task_cpu']:.2f} in the tasks), wall "
          f"{dsk['wall']:.1f} s; {n / cpu_dsk:.2f} points per CPU-second")
    print(f"cluster fixed : {cpu_fixed:9.2f} CPU s (start, imports, one task, close), wall "
          f"{fixed['wall']:.1f} s")
    over = cpu_dsk - cpu_ser
    marg = over - cpu_fixed
    print(f"overhead of dask against serial: {over / n * 1e3:.3f} ms per point "
          f"({100 * over / cpu_ser:.1f} %) with the cluster's fixed cost; "
          f"{marg / n * 1e3:.3f} ms per point = {marg / tasks * 1e3:.1f} ms per task "
          f"({100 * marg / cpu_ser:.1f} %) without it")
    client = dsk["self"] - fixed["self"]
    ser_write = cpu_ser - ser["task_cpu"]
    print(f"client CPU per task (results received, written): {client / tasks * 1e3:.1f} ms; "
          f"serial, per task outside the points (writing the store): {ser_write / tasks * 1e3:.1f} ms")
    print(f"task CPU on the workers against serial: {dsk['task_cpu'] / ser['task_cpu']:.3f}")


if __name__ == "__main__":
    main()
