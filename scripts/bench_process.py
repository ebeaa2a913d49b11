"""Benchmark: ``fdlab process`` against plain h5py reading the same datasets.

Writes a run file of N records (default 1000 records of 8192 samples x 4 channels) with
fdlab's run-file writer (:func:`fdlab.runfile.write_run`), from the closed-form Coulomb
motion of the free mass (``fdlab.theory.coulomb_velocity``) with noise: 4 series x 5
frequencies x up/down sweeps. Then, in this one process and interleaved, it times

(a) plain h5py: open the file and read every record's force, acceleration, velocity and
    displacement datasets;
(b) :func:`fdlab.processing.pipeline.process_run` without plots (tables, threshold
    report, results.h5 with snippets; the input's SHA-256 included);
(c) the same with the plots (reported, not part of the target).

and prints the times and the ratio (b)/(a) (target <= 3). Peak memory of (b) is
measured in a fresh subprocess (VmHWM and tracemalloc's peak; target < 500 MB), next
to the peak RSS of a subprocess that only imports the pipeline.

    python scripts/bench_process.py [--records 1000] [--samples 8192] [--repeat 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from fdlab import theory
from fdlab.campaign import ManifestRow
from fdlab.record import Channel, Record
from fdlab.runfile import CampaignMeta, RecordEntry, write_run

ROLE_LABELS = {"force": ("Force", "N"), "acceleration": ("Accel", "m/s^2"),
               "velocity": ("LDV vel", "m/s"), "displacement": ("LDV disp", "m")}


def entries(n_records: int, n_samples: int, fs: float, mass: float):
    """Yield RecordEntry objects one at a time (bounded memory while writing)."""
    rng = np.random.default_rng(7)
    freqs = (13.0, 14.0, 15.0, 16.0, 17.0)
    per_sweep = max(2, n_records // (4 * len(freqs) * 2))
    t = np.arange(n_samples) / fs - 64 / fs
    i = 0
    while i < n_records:
        for series, friction in zip("ABCD", (0.5, 0.6, 0.7, 0.8), strict=True):
            for f in freqs:
                w = 2 * np.pi * f
                F0s = friction / np.linspace(0.9, 0.25, per_sweep)
                for direction, levels in (("up", F0s), ("down", F0s[::-1])):
                    for F0 in levels:
                        if i >= n_records:
                            return
                        tau = w * t + rng.uniform(0, 2 * np.pi)
                        fr = friction / F0
                        v = F0 / (mass * w) * theory.coulomb_velocity(tau, fr)
                        force = F0 * np.sin(tau)
                        a = np.where(v != 0, (force - friction * np.sign(v)) / mass, 0.0)
                        x = np.cumsum(v) / fs
                        data = {"force": force, "acceleration": a, "velocity": v, "displacement": x}
                        chans = []
                        for k, (role, y) in enumerate(data.items()):
                            label, unit = ROLE_LABELS[role]
                            peak = float(np.max(np.abs(y))) or 1.0
                            y = y + 0.003 * peak * rng.standard_normal(n_samples)
                            chans.append(Channel(label, k + 1, y, role, unit, True, 1.0, 1.0,
                                                 10.0, False))
                        name = f"{series}{int(f)}_{i + 1:05d}.vos"
                        rec = Record(Path(name), "vos", fs, -64, tuple(chans), "0" * 64)
                        row = ManifestRow(name, series, f, round(0.05 + 0.002 * (F0 / friction), 4),
                                          direction, i + 1, i, i + 2)
                        yield RecordEntry(rec, row, dict(zip(data, chans, strict=True)))
                        i += 1


def make_run(path: Path, n_records: int, n_samples: int, fs: float = 2560.0, mass: float = 1.32) -> None:
    meta = CampaignMeta(source_folder="bench", sledge_mass_kg=mass,
                        roles={r: lab for r, (lab, _) in ROLE_LABELS.items()},
                        rig_toml="[rig]\nsledge_mass_kg = 1.32\n", manifest_csv="")
    write_run(path, meta, entries(n_records, n_samples, fs, mass))


def plain_read(path: Path) -> int:
    n = 0
    with h5py.File(path, "r") as h5:
        recs = h5["records"]
        for name in recs:
            g = recs[name]
            for role in ROLE_LABELS:
                n += g[role][()].size
    return n


def process(path: Path, out: Path, plots: bool) -> None:
    from fdlab.processing.pipeline import process_run

    process_run(path, out, plots=plots)


# VmHWM (peak resident set of this process image) rather than getrusage's ru_maxrss,
# which Linux carries over across exec from the forking parent (this large process).
_MEM = """
import tracemalloc
tracemalloc.start()
{body}
peak_py = tracemalloc.get_traced_memory()[1] / 2**20
hwm = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0].split()[1]
print(int(hwm) / 1024, peak_py)
"""


def peak_memory_mb(body: str) -> tuple[float, float]:
    """(peak RSS, peak of memory traced by tracemalloc) of a fresh interpreter, MB."""
    out = subprocess.run([sys.executable, "-c", _MEM.format(body=body)], check=True,
                         capture_output=True, text=True)
    rss, traced = out.stdout.strip().splitlines()[-1].split()
    return float(rss), float(traced)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=1000)
    ap.add_argument("--samples", type=int, default=8192)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run.h5"
        t = time.perf_counter()
        make_run(run, args.records, args.samples)
        print(f"wrote {run.stat().st_size / 1e6:.0f} MB run file, {args.records} records x "
              f"{args.samples} samples x 4 channels, in {time.perf_counter() - t:.1f} s")
        best = {"h5py read": np.inf, "process": np.inf}
        for _ in range(args.repeat):
            t = time.perf_counter()
            plain_read(run)
            best["h5py read"] = min(best["h5py read"], time.perf_counter() - t)
            t = time.perf_counter()
            process(run, Path(tmp) / "out", plots=False)
            best["process"] = min(best["process"], time.perf_counter() - t)
        t = time.perf_counter()
        process(run, Path(tmp) / "out_plots", plots=True)
        with_plots = time.perf_counter() - t
        for k, v in best.items():
            print(f"{k:>10}: {v:7.2f} s  ({1e3 * v / args.records:.2f} ms per record)")
        print(f"process with plots: {with_plots:.2f} s (plots not part of the target)")
        print(f"ratio process / h5py read: {best['process'] / best['h5py read']:.2f}  (target <= 3)")
        base, _ = peak_memory_mb("from fdlab.processing.pipeline import process_run")
        peak, traced = peak_memory_mb(
            f"from fdlab.processing.pipeline import process_run\n"
            f"process_run({str(run)!r}, {str(Path(tmp) / 'out_mem')!r}, plots=False)")
        print(f"peak RSS of process: {peak:.0f} MB (imports alone: {base:.0f} MB; "
              f"peak traced allocations {traced:.0f} MB; target < 500 MB)")


if __name__ == "__main__":
    main()
