"""Benchmark of ``fdlab sweep``: a Stribeck map, serial against a local Dask cluster.

    PYTHONPATH=$PWD python scripts/bench_sweep.py --points 10000 --workers 2
    # or the parts one after another, each saved, then reported together:
    PYTHONPATH=$PWD python scripts/bench_sweep.py --points 10000 --mode serial --save ser.json --keep K
    PYTHONPATH=$PWD python scripts/bench_sweep.py --points 10000 --mode pair --save pair.json --keep K
    PYTHONPATH=$PWD python scripts/bench_sweep.py --points 10000 --mode dask --save dsk.json --keep K
    PYTHONPATH=$PWD python scripts/bench_sweep.py --compare ser.json dsk.json pair.json --keep K

Runs, in this process (the code path of the CLI without click):

1. a one-point serial sweep (pays the imports, so that no later run does);
2. ``serial``: the map in this process;
3. ``dask``: (a) the fixed cost of a cluster: a one-point sweep on a new LocalCluster of
   ``--workers`` (start, worker imports and warm-up point, the task, shutdown);
   (b) the idle cost of a cluster by the second: a cluster started and left idle for
   ``--idle`` seconds, the CPU of this process and of each worker per second of wall
   time (psutil); (c) the map on a new LocalCluster.

CPU time is counted for every process: this one (``RUSAGE_SELF``: the client, which also
holds the scheduler and the nannies and writes the store) and the cluster's
(``RUSAGE_CHILDREN``: the worker processes, counted once they are reaped at the cluster's
close). Wall times are shown too; on a shared machine only the CPU times mean something.

``--mode pair`` (and ``both``) adds the baseline of a user who has two cores and no Dask:
the same map cut in two halves along ``fr``, run at the same time in two serial processes
(this script's ``--half``). Both cores then run the points under the same contention as
the two Dask workers (shared cache and memory bandwidth, a lower clock with both cores
busy), so the Dask path's overhead against the pair is what Dask itself adds; against the
one serial process it also carries the cost of using the second core at all.

``--whole N`` (default: the map's ``--points``; 0: off) times the whole commands a user waits for on an N-point map of the same
kind: ``python -m fdlab sweep MAP.toml -o MAP.zarr --serial`` and ``--workers W``, each
from process start to exit (imports, the store, the cluster's start and close, the
progress bar), CPU of the command and every process it started; the line printed is
their ratio beside the kernel figures above.

The overhead of the Dask path against serial is split into: the fixed cost (3a); the
cost by the second (3b's rate times the map's wall time); the rest, per task; and the
points' own CPU on the workers against serial (the same points, computed under
different contention). Both maps are checked identical when both stores are at hand.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import shutil
import tempfile
import time
from pathlib import Path

#: Points per task: ~1 CPU-s of this Stribeck map (0.045 CPU-s per point when measured),
#: fixed so that the serial and the Dask runs have the same tasks when run apart.
POINTS_PER_TASK = 22


def _cpu() -> tuple[float, float]:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def _grid(points: int) -> tuple[int, int]:
    n_fr = max(1, math.ceil(math.sqrt(points)))
    return n_fr, max(1, math.ceil(points / n_fr))


def _sweep_text(n_fr: int, n_gamma: int, half: int | None = None) -> str:
    """The sweep file of the map; ``half`` 0 or 1: the first or second half of its ``fr``
    values (the same values, written out), for the two-process baseline."""
    gamma = f'"0.5:1.0:{n_gamma}"' if n_gamma > 1 else "[0.7]"
    fr = f'"0.05:0.95:{n_fr}"' if n_fr > 1 else "[0.45]"
    if half is not None and n_fr > 1:
        import numpy as np

        values = np.linspace(0.05, 0.95, n_fr)
        part = values[: n_fr // 2] if half == 0 else values[n_fr // 2:]
        fr = "[" + ", ".join(repr(float(v)) for v in part) + "]"
    return (f'[friction]\nlaw = "stribeck"\nvs = 0.01\n\n[sweep]\n'
            f'fr = {fr}\ngamma = {gamma}\n')


def _run(folder: Path, name: str, text: str, mode: str, workers: int,
         points_per_task: int) -> dict:
    from fdlab.sweep.execute import plan_sweep, run_sweep
    from fdlab.sweep.spec import load_sweep

    path = folder / f"{name}.toml"
    path.write_text(text)
    spec = load_sweep(path)
    out = folder / f"{name}.zarr"
    shutil.rmtree(out, ignore_errors=True)
    self0, kids0 = _cpu()
    wall0 = time.perf_counter()
    plan = plan_sweep(spec, out, points_per_task=points_per_task)
    outcome = run_sweep(spec, out, plan, mode=mode, workers=workers)
    wall = time.perf_counter() - wall0
    self1, kids1 = _cpu()
    assert not outcome.lost and len(outcome.computed) == plan.n_chunks
    return {"out": str(out), "wall": wall, "self": self1 - self0, "kids": kids1 - kids0,
            "tasks": plan.n_chunks, "task_cpu": outcome.task_cpu_s, "points": spec.n_points,
            "per_task": math.prod(plan.chunk), "dashboard": outcome.dashboard}


def _idle(workers: int, seconds: float, spec_text: str, folder: Path) -> dict:
    """CPU per second of wall time of an idle prepared cluster: this process, each worker."""
    import psutil

    from fdlab.sweep.execute import _prepare_worker, dask_client
    from fdlab.sweep.spec import load_sweep

    path = folder / "idle.toml"
    path.write_text(spec_text)
    spec = load_sweep(path)
    with dask_client(workers) as client:
        client.run(_prepare_worker, spec)
        time.sleep(1.0)
        me = psutil.Process()
        pids = set(client.run(lambda: __import__("os").getpid()).values())
        kids = [psutil.Process(p) for p in pids]

        def cpu(p):
            t = p.cpu_times()
            return t.user + t.system

        a0, k0, w0 = cpu(me), [cpu(k) for k in kids], time.perf_counter()
        time.sleep(seconds)
        a1, k1, w1 = cpu(me), [cpu(k) for k in kids], time.perf_counter()
    wall = w1 - w0
    return {"client_per_s": (a1 - a0) / wall,
            "workers_per_s": [(y - x) / wall for x, y in zip(k0, k1, strict=True)],
            "seconds": wall}


def serial_part(args, folder: Path) -> dict:
    n_fr, n_gamma = _grid(args.points)
    _run(folder, "warmup", _sweep_text(1, 1), "serial", 1, 1)
    ser = _run(folder, "serial", _sweep_text(n_fr, n_gamma), "serial", 1, args.points_per_task)
    return {"serial": ser, "grid": [n_fr, n_gamma]}


def half_part(args, folder: Path) -> dict:
    """One half of the map in this process (a child of :func:`pair_part`)."""
    n_fr, n_gamma = _grid(args.points)
    _run(folder, "warmup", _sweep_text(1, 1), "serial", 1, 1)
    return _run(folder, f"half{args.half}", _sweep_text(n_fr, n_gamma, args.half), "serial", 1,
                args.points_per_task)


def pair_part(args, folder: Path) -> dict:
    """The two halves at the same time, each in its own serial process (this script with
    ``--half``); their CPU as each measured it around its half (imports and warm-up point
    excluded, as for the serial run)."""
    import subprocess
    import sys

    procs, outs = [], []
    for half in (0, 1):
        out = folder / f"half{half}.json"
        outs.append(out)
        procs.append(subprocess.Popen(
            [sys.executable, __file__, "--points", str(args.points), "--points-per-task",
             str(args.points_per_task), "--half", str(half), "--save", str(out),
             "--keep", str(folder)], stdout=subprocess.DEVNULL))
    wall0 = time.perf_counter()
    for proc in procs:
        if proc.wait() != 0:
            raise SystemExit(f"a half of the pair baseline failed (exit {proc.returncode})")
    halves = [json.loads(o.read_text()) for o in outs]
    return {"pair": {"self": sum(h["self"] for h in halves),
                     "task_cpu": sum(h["task_cpu"] for h in halves),
                     "points": sum(h["points"] for h in halves),
                     "tasks": sum(h["tasks"] for h in halves),
                     "wall": time.perf_counter() - wall0, "halves": halves}}


def dask_part(args, folder: Path) -> dict:
    n_fr, n_gamma = _grid(args.points)
    one = _sweep_text(1, 1)
    _run(folder, "warmup", one, "serial", 1, 1)
    fixed = _run(folder, "fixed", one, "dask", args.workers, 1)
    idle = _idle(args.workers, args.idle, one, folder)
    dsk = _run(folder, "dask", _sweep_text(n_fr, n_gamma), "dask", args.workers,
               args.points_per_task)
    return {"fixed": fixed, "idle": idle, "dask": dsk, "grid": [n_fr, n_gamma],
            "workers": args.workers}


def whole_part(args, folder: Path) -> dict:
    """``fdlab sweep`` start to exit, ``--serial`` and ``--workers``, on a ``--whole``-point
    map: CPU of the command and its children (:func:`benchkit.run_command`)."""
    import benchkit

    n_fr, n_gamma = _grid(args.whole)
    path = folder / "whole.toml"
    path.write_text(_sweep_text(n_fr, n_gamma))
    out = {}
    for name, flags in (("serial", ["--serial"]), ("dask", ["--workers", str(args.workers)])):
        store = folder / f"whole_{name}.zarr"
        shutil.rmtree(store, ignore_errors=True)
        run = benchkit.run_command(benchkit.fdlab_command(
            "sweep", str(path), "-o", str(store), "--points-per-task",
            str(args.points_per_task), "--no-progress", *flags))
        out[name] = {"cpu": run.cpu_s, "wall": run.wall_s, "store": str(store)}
    out["points"] = n_fr * n_gamma
    return {"whole": out}


def report_whole(res: dict) -> None:
    w = res["whole"]
    ser, dsk = w["serial"], w["dask"]
    print(f"whole command, {w['points']} points (`fdlab sweep` start to exit, CPU of all its "
          f"processes): --serial {ser['cpu']:.2f} s (wall {ser['wall']:.1f} s), --workers "
          f"{res.get('workers', 2)} {dsk['cpu']:.2f} s (wall {dsk['wall']:.1f} s): "
          f"{100 * (dsk['cpu'] / ser['cpu'] - 1):+.1f} % CPU; "
          f"{w['points'] / ser['cpu']:.2f} and {w['points'] / dsk['cpu']:.2f} points per CPU-second")
    compare_maps(ser["store"], dsk["store"])


def report(res: dict) -> None:
    ser, dsk, fixed, idle = res["serial"], res["dask"], res["fixed"], res["idle"]
    n, tasks = ser["points"], ser["tasks"]
    assert (dsk["points"], dsk["tasks"]) == (n, tasks), "the two runs are not the same map"
    n_fr, n_gamma = res["grid"]
    cpu_ser = ser["self"]
    cpu_dsk = dsk["self"] + dsk["kids"]
    cpu_fixed = fixed["self"] + fixed["kids"]
    rate = idle["client_per_s"] + sum(idle["workers_per_s"])
    print(f"map: Stribeck (vs = 0.01), fr x gamma = {n_fr} x {n_gamma} = {n} points, "
          f"{tasks} tasks of {ser['per_task']} points (~{ser['task_cpu'] / tasks:.3f} CPU s each)")
    print(f"serial         : {cpu_ser:9.2f} CPU s ({ser['task_cpu']:.2f} in the points), wall "
          f"{ser['wall']:.1f} s; {n / cpu_ser:.2f} points per CPU-second")
    print(f"dask, {res['workers']} workers: {cpu_dsk:9.2f} CPU s (this process {dsk['self']:.2f}, "
          f"workers {dsk['kids']:.2f}; {dsk['task_cpu']:.2f} in the points), wall "
          f"{dsk['wall']:.1f} s; {n / cpu_dsk:.2f} points per CPU-second")
    print(f"cluster fixed  : {cpu_fixed:9.2f} CPU s (start, imports, warm-up, one task, close; "
          f"wall {fixed['wall']:.1f} s)")
    print(f"cluster idle   : {rate * 1e3:9.2f} ms CPU per s of wall (this process "
          f"{idle['client_per_s'] * 1e3:.2f}, workers "
          f"{', '.join(f'{w * 1e3:.2f}' for w in idle['workers_per_s'])}; over "
          f"{idle['seconds']:.0f} s)")
    over = cpu_dsk - cpu_ser
    marg = over - cpu_fixed
    by_second = rate * dsk["wall"]
    points_extra = dsk["task_cpu"] - ser["task_cpu"]
    per_task = marg - by_second - points_extra
    print(f"overhead against serial: {over:.2f} CPU s = {over / n * 1e3:.3f} ms per point "
          f"({100 * over / cpu_ser:.1f} %) with the fixed cost; without it {marg:.2f} CPU s = "
          f"{marg / n * 1e3:.3f} ms per point = {marg / tasks * 1e3:.1f} ms per task "
          f"({100 * marg / cpu_ser:.1f} %)")
    print(f"  of which by the second (idle rate x {dsk['wall']:.0f} s wall): {by_second:.2f} CPU s "
          f"({100 * by_second / cpu_ser:.1f} %)")
    print(f"  the points' own CPU on the workers against serial: {points_extra:+.2f} CPU s "
          f"(ratio {dsk['task_cpu'] / ser['task_cpu']:.4f})")
    print(f"  the rest, per task (transfer, scheduling, results received): {per_task:.2f} CPU s "
          f"= {per_task / tasks * 1e3:.1f} ms per task ({100 * per_task / cpu_ser:.1f} %)")
    if "pair" in res:
        pair = res["pair"]
        assert pair["points"] == n, "the two halves are not the map"
        cpu_pair = pair["self"]
        over_pair = cpu_dsk - cpu_pair
        print(f"two serial halves at once: {cpu_pair:9.2f} CPU s ({pair['task_cpu']:.2f} in the "
              f"points, {pair['tasks']} tasks), wall {pair['wall']:.1f} s; "
              f"{n / cpu_pair:.2f} points per CPU-second")
        print(f"  the points' own CPU, two at once against one alone: ratio "
              f"{pair['task_cpu'] / ser['task_cpu']:.4f} (the cost of the second core busy)")
        print(f"overhead of the Dask path against the two serial halves (equal contention): "
              f"{over_pair:.2f} CPU s = {over_pair / n * 1e3:.3f} ms per point "
              f"({100 * over_pair / cpu_pair:.1f} %) with the fixed cost; without it "
              f"{over_pair - cpu_fixed:.2f} CPU s ({100 * (over_pair - cpu_fixed) / cpu_pair:.1f} %)"
              f"; the points' own CPU ratio dask/pair {dsk['task_cpu'] / pair['task_cpu']:.4f}")
    ser_write = cpu_ser - ser["task_cpu"]
    client_task = dsk["self"] - idle["client_per_s"] * dsk["wall"] - fixed["self"]
    print(f"this process per task (receive, write the store; without its per-second cost): "
          f"{client_task / tasks * 1e3:.1f} ms; serial outside the points (writing the store): "
          f"{ser_write / tasks * 1e3:.1f} ms per task")


def compare_maps(a: str, b: str) -> None:
    import numpy as np

    from fdlab.sweep.store import open_map

    x, y = open_map(a).load(), open_map(b).load()
    for name in ("e_d", "regime", "converged", "residual", "floquet_real"):
        np.testing.assert_array_equal(x[name].values, y[name].values, err_msg=name)
    print(f"maps identical ({int(x['converged'].sum())} of {x['converged'].size} converged)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=10_000, help="points of the map (default 10000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--points-per-task", type=int, default=POINTS_PER_TASK)
    ap.add_argument("--idle", type=float, default=30.0, help="seconds of the idle measurement")
    ap.add_argument("--mode", choices=("both", "serial", "pair", "dask", "whole"), default="both",
                    help="both: serial, pair and dask in turn; whole: only --whole")
    ap.add_argument("--half", type=int, choices=(0, 1), default=None, help=argparse.SUPPRESS)
    ap.add_argument("--whole", type=int, default=None, metavar="N",
                    help="the whole commands (fdlab sweep --serial / --workers) on an N-point "
                         "map (default: --points; 0: not run)")
    ap.add_argument("--save", type=Path, default=None, help="write the measurements as JSON")
    ap.add_argument("--compare", type=Path, nargs="+", metavar="JSON", default=None,
                    help="report from saved JSON files (serial, dask, optionally pair) "
                         "instead of running")
    ap.add_argument("--keep", type=Path, default=None, help="keep the stores in this folder")
    args = ap.parse_args()
    if args.whole is None and args.half is None and args.mode in ("both", "whole"):
        args.whole = args.points

    if args.compare:
        res = {k: v for path in args.compare for k, v in json.loads(path.read_text()).items()}
        if "serial" in res and "dask" in res:
            report(res)
            compare_maps(res["serial"]["out"], res["dask"]["out"])
        if "whole" in res:
            report_whole(res)
        return
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=f"bench_sweep_{args.mode}_", dir=args.keep))
    try:
        res = {}
        if args.half is not None:
            res = half_part(args, folder)
            args.save.write_text(json.dumps(res, indent=1))
            return
        if args.mode in ("both", "serial"):
            res.update(serial_part(args, folder))
        if args.mode in ("both", "pair"):
            res.update(pair_part(args, folder))
        if args.mode in ("both", "dask"):
            res.update(dask_part(args, folder))
        if args.whole:
            res.update(whole_part(args, folder))
        if args.save:
            args.save.write_text(json.dumps(res, indent=1))
        if args.mode == "both":
            report(res)
            compare_maps(res["serial"]["out"], res["dask"]["out"])
        elif args.mode != "whole":
            print(json.dumps(res, indent=1))
        if args.whole:
            report_whole(res)
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
