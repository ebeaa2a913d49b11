"""Benchmark of ``[solver] continuation``: a sweep's lines solved point by point (each from
rest) against by continuation along the last axis (:mod:`fdlab.sweep.along`).

    PYTHONPATH=$PWD python scripts/bench_sweep_continuation.py [--count 21] [--repeat 2] [--jit]
        [--maps coulomb,stribeck] [--no-whole]

For each map below (a spring-mass-damper, k = 1, c = 0.05, over f_r x w0 with ``--count``
frequencies per line), every line along w0 is one block of
:func:`fdlab.sweep.points.run_block` (the unit of a task; the store is left out: it costs
the same either way), once without and once with ``continuation = "w0"``, alternating,
``--repeat`` times each; the CPU time of the blocks (their thread's) is summed and the
smallest total of the repeats kept (on a loaded machine the spread is 10-20 %).
Printed per map: CPU seconds per point of both, their ratio, the Newton iterations, and
the largest difference of e_d between the two maps (the shooting tolerance). With
``--jit`` the compiled kernels are loaded first, so that the points of the set-valued
laws are shot by them (:func:`fdlab.simulation.find_periodic_solution` uses them once
loaded), the continued starts as well. It also times the whole command a user
waits for (``--no-whole``: not), ``fdlab sweep --serial`` from start to exit, both ways.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

MAPS = {
    "coulomb": '[friction]\nlaw = "coulomb"\n',
    "stribeck": '[friction]\nlaw = "stribeck"\ngamma = 0.4\nvs = 0.5\n',
    "tanh": '[friction]\nlaw = "tanh"\neta = 1e-3\n',
}


def _text(friction: str, count: int) -> str:
    return (f'[scene]\nk = 1.0\nc = 0.05\n{friction}[sweep]\nfr = [0.3, 0.9]\n'
            f'w0 = "1.4:2.4:{count}"\n')


def _spec(friction: str, count: int, folder: Path):
    from fdlab.sweep.spec import load_sweep

    path = folder / "bench.toml"
    path.write_text(_text(friction, count))
    return load_sweep(path)


def _whole(friction: str, count: int, folder: Path) -> dict[str, float]:
    """``fdlab sweep --serial`` start to exit, point by point and continued: CPU of the
    command (:func:`benchkit.run_command`)."""
    import benchkit

    out = {}
    for key, extra in (("points", ""), ("along", '[solver]\ncontinuation = "w0"\n')):
        path = folder / f"whole_{key}.toml"
        path.write_text(_text(friction, count) + extra)
        out[key] = benchkit.run_command(benchkit.fdlab_command(
            "sweep", str(path), "-o", str(folder / f"whole_{key}.zarr"), "--serial",
            "--restart", "--no-progress")).cpu_s
    return out


def _run(spec) -> tuple[float, dict]:
    from fdlab.sweep.points import run_block

    cpu, e_d, its = 0.0, [], 0
    n = spec.shape[1]
    for i in range(spec.shape[0]):
        res = run_block(spec, ((i, i + 1), (0, n)))
        cpu += res.cpu_s
        e_d.append(res.arrays["e_d"])
        its += int(res.arrays["iterations"].sum())
    return cpu, {"e_d": np.concatenate(e_d, axis=None), "iterations": its}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=21, help="frequencies per line")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--jit", action="store_true", help="load the compiled kernels first")
    ap.add_argument("--maps", default=",".join(MAPS), help="comma-separated names of MAPS")
    ap.add_argument("--no-whole", dest="whole", action="store_false",
                    help="skip the whole command (fdlab sweep --serial, both ways)")
    args = ap.parse_args()
    from fdlab.simulation import find_periodic_solution

    if args.jit:
        import fdlab.simulation.jit.setvalued  # noqa: F401

    with tempfile.TemporaryDirectory() as tmp:
        for name in args.maps.split(","):
            friction = MAPS[name]
            points = _spec(friction, args.count, Path(tmp))
            along = dataclasses.replace(points, solver=dict(points.solver, continuation="w0"))
            find_periodic_solution(points.scene_at((0, 0)))  # the first call's imports
            best = {"points": np.inf, "along": np.inf}
            out = {}
            for _ in range(args.repeat):
                for key, spec in (("points", points), ("along", along)):
                    cpu, out[key] = _run(spec)
                    best[key] = min(best[key], cpu)
            n = points.n_points
            diff = float(np.nanmax(np.abs(out["along"]["e_d"] - out["points"]["e_d"])))
            print(f"{name}: {n} points ({points.shape[0]} lines of {points.shape[1]}); CPU per point "
                  f"{best['points'] / n * 1e3:.1f} ms point by point, {best['along'] / n * 1e3:.1f} ms "
                  f"continued (ratio {best['along'] / best['points']:.2f}); Newton iterations "
                  f"{out['points']['iterations']} -> {out['along']['iterations']}; "
                  f"max |e_d difference| {diff:.1e}", flush=True)
            if args.whole:
                w = _whole(friction, args.count, Path(tmp))
                print(f"{name}, whole command (`fdlab sweep --serial` start to exit, CPU): "
                      f"{w['points']:.2f} s point by point, {w['along']:.2f} s continued "
                      f"(ratio {w['along'] / w['points']:.2f})", flush=True)


if __name__ == "__main__":
    main()
