"""How well the simulated loops match the processed records (the README's numbers).

    python scripts/simulated_loops_accuracy.py RESULTS_DIR SCENE.toml

RESULTS_DIR is what ``fdlab process`` wrote (its ``records.csv``), SCENE.toml the scene
file of ``fdlab synth`` the campaign was made from. For every processed record the loop
is simulated at its drive level (:func:`fdlab.report.simulated.simulated_loop`) and its
area and force amplitude are compared with the record's ``Ed_J`` and ``F0_N``; prints
the median and largest relative differences and the CPU time of the simulations.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from fdlab.report.simulated import load_loop_scene, simulated_loop


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("scene", type=Path)
    args = ap.parse_args()
    scene = load_loop_scene(args.scene)
    table = pd.read_csv(args.results / "records.csv")
    ok = table[table["status"] == "ok"]
    started = time.process_time()
    d_ed, d_f0, missing = [], [], 0
    for _, r in ok.iterrows():
        loop = simulated_loop(scene, str(r["series"]), float(r["excitation_hz"]),
                              float(r["drive_v"]))
        if loop is None:
            missing += 1
            continue
        d_ed.append(abs(loop.Ed_J / r["Ed_J"] - 1))
        d_f0.append(abs(loop.F0_N / r["F0_N"] - 1))
    cpu = time.process_time() - started
    d_ed, d_f0 = np.asarray(d_ed), np.asarray(d_f0)
    print(f"{len(d_ed)} records ({missing} without a simulated loop): |E_d sim / E_d - 1| "
          f"median {100 * np.median(d_ed):.3f} %, max {100 * d_ed.max():.3f} %; "
          f"|F0 sim / F0 - 1| median {100 * np.median(d_f0):.3f} %, max {100 * d_f0.max():.3f} %; "
          f"{cpu:.1f} s CPU ({1e3 * cpu / max(1, len(d_ed)):.0f} ms per loop)")


if __name__ == "__main__":
    main()
