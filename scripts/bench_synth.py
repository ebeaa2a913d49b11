"""Benchmark: generating a synthetic campaign against solving its periodic states alone.

Two figures, CPU time (the machine may be shared), best of ``--repeat``:

1. kernel, in this process: ``generate_campaign`` (simulation + truth + sampling +
   acquisition + writing) against the baseline, ``find_periodic_solution`` for every
   record of the scene (the simulation the campaign cannot do without);
2. whole command: ``python -m fdlab synth SCENE -o DIR`` as a user runs it, start to
   exit, against the baseline as a whole script (``--baseline-only``).

The ratios are the generator's overhead over the simulation it needs.

    python scripts/bench_synth.py [SCENE.toml] [--repeat N] [--save]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import benchkit

from fdlab.simulation import find_periodic_solution
from fdlab.synth.generate import SHOOTING_TOL, generate_campaign, plan_campaign
from fdlab.synth.scene_file import load_scene

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default=str(ROOT / "synthetic" / "small.toml"))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--save", action="store_true",
                        help="write the README row to docs/benchmarks/synth.json")
    parser.add_argument("--baseline-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    scene = load_scene(args.scene)
    plan = plan_campaign(scene)
    n = len(plan)

    def solve_all() -> None:
        for rec in plan:
            find_periodic_solution(scene.rig.scene(rec.drive_v, rec.excitation_hz, rec.law),
                                   tol=SHOOTING_TOL)

    if args.baseline_only:
        solve_all()
        return
    base, synth = [], []
    for _ in range(args.repeat):
        t0 = time.process_time()
        solve_all()
        base.append(time.process_time() - t0)
        tmp = Path(tempfile.mkdtemp())
        try:
            t0 = time.process_time()
            generate_campaign(scene, tmp / "c")
            synth.append(time.process_time() - t0)
        finally:
            shutil.rmtree(tmp)
    tmp = Path(tempfile.mkdtemp())
    try:
        base_cmd = [sys.executable, str(Path(__file__).resolve()), args.scene, "--baseline-only"]

        def synth_cmd(k: int) -> list[str]:
            return benchkit.fdlab_command("synth", args.scene, "-o", str(tmp / f"c{k}"))

        benchkit.run_command(base_cmd), benchkit.run_command(synth_cmd(0))  # warm: caches
        wb = benchkit.best_of(args.repeat, lambda: benchkit.run_command(base_cmd).cpu_s)
        runs = iter(range(1, args.repeat + 1))
        ws = benchkit.best_of(args.repeat, lambda: benchkit.run_command(synth_cmd(next(runs))).cpu_s)
    finally:
        shutil.rmtree(tmp)
    b, s = min(base), min(synth)
    print(f"scene {Path(args.scene).name}: {n} records, "
          f"{scene.acquisition.frame_length} samples x {len(scene.sensors)} channels; "
          f"CPU seconds, best of {args.repeat}")
    k = benchkit.print_pair("kernel:", s, b, f"generate_campaign {1e3 * s / n:.1f} ms/record "
                            f"against the periodic solutions alone {1e3 * b / n:.1f} ms/record")
    w = benchkit.print_pair("whole command:", ws, wb,
                            "fdlab synth against the solutions as a script, start to exit")
    if args.save:
        benchkit.save_rows("synth", f"python scripts/bench_synth.py {Path(args.scene).name} --save", [{
            "benchmark": f"synth, scene {Path(args.scene).name} ({n} records)",
            "baseline": f"`find_periodic_solution` for every record: {1e3 * b / n:.1f} ms/record; "
                        f"as a script, start to exit: {wb:.2f} s",
            "fdlab": f"`generate_campaign` {1e3 * s / n:.1f} ms/record; `fdlab synth` start to "
                     f"exit {ws:.2f} s",
            "ratio": f"kernel {k:.2f}x; whole command {w:.2f}x",
            "target": "the generator's overhead small against the simulation it needs"}])

if __name__ == "__main__":
    main()
