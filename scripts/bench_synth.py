"""Benchmark: generating a synthetic campaign against solving its periodic states alone.

Runs in one process, side by side:

* baseline: ``find_periodic_solution`` for every record of the scene (the simulation
  the campaign cannot do without);
* synth: ``generate_campaign`` (simulation + truth + sampling + acquisition + writing).

Prints the time per record of each and their ratio (the generator's overhead).

    python scripts/bench_synth.py [SCENE.toml] [--repeat N]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from fdlab.simulation import find_periodic_solution
from fdlab.synth.generate import SHOOTING_TOL, generate_campaign, plan_campaign
from fdlab.synth.scene_file import load_scene

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default=str(ROOT / "synthetic" / "small.toml"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scene = load_scene(args.scene)
    plan = plan_campaign(scene)
    n = len(plan)
    base, synth = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        for rec in plan:
            find_periodic_solution(scene.rig.scene(rec.drive_v, rec.excitation_hz, rec.law),
                                   tol=SHOOTING_TOL)
        base.append(time.perf_counter() - t0)
        tmp = Path(tempfile.mkdtemp())
        try:
            t0 = time.perf_counter()
            generate_campaign(scene, tmp / "c")
            synth.append(time.perf_counter() - t0)
        finally:
            shutil.rmtree(tmp)
    b, s = min(base), min(synth)
    print(f"scene {Path(args.scene).name}: {n} records, "
          f"{scene.acquisition.frame_length} samples x {len(scene.sensors)} channels")
    print(f"baseline (periodic solutions only): {b:7.2f} s  {1e3 * b / n:7.1f} ms/record")
    print(f"synth (whole campaign):             {s:7.2f} s  {1e3 * s / n:7.1f} ms/record")
    print(f"ratio synth / baseline:             {s / b:7.2f}")


if __name__ == "__main__":
    main()
