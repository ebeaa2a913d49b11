"""Benchmark: ``fdlab process`` against plain h5py reading the same datasets.

Writes a run file of N records (default 1000 records of 8192 samples x 4 channels) with
fdlab's run-file writer (:func:`fdlab.runfile.write_run`), from the closed-form Coulomb
motion of the free mass (``fdlab.theory.coulomb_velocity``) with noise: 4 series x 5
frequencies x up/down sweeps. Then, in this one process and interleaved, it times

(a) plain h5py: open the file and read every record's force, acceleration, velocity and
    displacement datasets;
(b) :func:`fdlab.processing.pipeline.process_run` without plots (tables, threshold
    report, results.h5 with snippets; the input's SHA-256 included);
(c) the same with the plots (reported, not part of the target; ``--plots``).

Each is run ``--repeat`` times, interleaved, and the best wall and CPU
(``time.process_time``) time is kept; the ratios (b)/(a) are printed for both (target
<= 3; on a shared machine the CPU ratio is the steadier one). A breakdown of (b) follows,
timed the same way: the raw data read through h5py's low-level API (what any reader must
pay), fdlab's run-file reader, the SHA-256 of the input, and the per-record processing
(:func:`fdlab.processing.record.process_batch`, timed around each call on batches of
``BATCH_RECORDS`` records as the pipeline makes them). Peak memory of (b) is measured in
a fresh subprocess (VmHWM and tracemalloc's peak; target < 500 MB), next to the peak RSS
of a subprocess that only imports the pipeline.

    python scripts/bench_process.py [--records 1000] [--samples 8192] [--repeat 3] [--plots]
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


def raw_read(path: Path) -> int:
    """The same datasets through h5py's low-level API into preallocated arrays."""
    from h5py import h5d, h5g, h5s

    n = 0
    with h5py.File(path, "r") as h5:
        gid = h5["records"].id
        for name in h5["records"]:
            g = h5g.open(gid, name.encode())
            for role in ROLE_LABELS:
                d = h5d.open(g, role.encode())
                out = np.empty(d.shape, dtype=d.dtype)
                d.read(h5s.ALL, h5s.ALL, out)
                n += out.size
    return n


def fdlab_read(path: Path) -> int:
    from fdlab.runfile import open_run

    with open_run(path) as run:
        return sum(rec.n_samples for rec in run.iter_records())


def sha256(path: Path) -> str:
    from fdlab.processing.pipeline import file_sha256

    return file_sha256(path)


def process_batches_only(path: Path) -> tuple[float, float]:
    """(wall, CPU) seconds spent inside process_batch over the whole run, in batches of
    the pipeline's size."""
    from fdlab.processing.pipeline import BATCH_RECORDS
    from fdlab.processing.record import process_batch
    from fdlab.runfile import open_run

    wall = cpu = 0.0
    with open_run(path) as run:
        mass = run.campaign.sledge_mass_kg
        batch = []
        for last, rec in _flag_last(run.iter_records()):
            batch.append(rec)
            if len(batch) == BATCH_RECORDS or last:
                t, c = time.perf_counter(), time.process_time()
                process_batch(batch, mass)
                wall += time.perf_counter() - t
                cpu += time.process_time() - c
                batch = []
    return wall, cpu


def _flag_last(it):
    """(is_last, item) for each item of an iterator."""
    it = iter(it)
    try:
        prev = next(it)
    except StopIteration:
        return
    for item in it:
        yield False, prev
        prev = item
    yield True, prev


def process(path: Path, out: Path, plots: bool) -> None:
    from fdlab.plots.process_plots import make_all_plots
    from fdlab.processing.pipeline import process_run

    def draw(folder: Path, result) -> list[Path]:  # what `fdlab process` draws
        return make_all_plots(folder, result.records, folder / "results.h5")

    process_run(path, out, extra=draw if plots else None)


def timed(fn, *args) -> tuple[float, float]:
    """(wall, CPU) seconds of one call."""
    t, c = time.perf_counter(), time.process_time()
    fn(*args)
    return time.perf_counter() - t, time.process_time() - c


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
    ap.add_argument("--plots", action="store_true", help="also time one run with the plots")
    args = ap.parse_args()
    import fdlab.processing.pipeline  # noqa: F401  (imports are not part of the timing)

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run.h5"
        t = time.perf_counter()
        make_run(run, args.records, args.samples)
        print(f"wrote {run.stat().st_size / 1e6:.0f} MB run file, {args.records} records x "
              f"{args.samples} samples x 4 channels, in {time.perf_counter() - t:.1f} s")
        cases = {
            "h5py read": lambda: timed(plain_read, run),
            "process": lambda: timed(process, run, Path(tmp) / "out", False),
            "  raw read (h5py low-level)": lambda: timed(raw_read, run),
            "  fdlab run-file reader": lambda: timed(fdlab_read, run),
            "  SHA-256 of the input": lambda: timed(sha256, run),
            "  process_batch only": lambda: process_batches_only(run),
        }
        process(run, Path(tmp) / "warm", plots=False)  # caches, lazy imports
        best = {k: (np.inf, np.inf) for k in cases}
        for _ in range(args.repeat):
            for k, fn in cases.items():
                w, c = fn()
                best[k] = (min(best[k][0], w), min(best[k][1], c))
        n = args.records
        print(f"best of {args.repeat}, interleaved:          wall      CPU   (per record)")
        for k, (w, c) in best.items():
            print(f"{k:>30}: {w:7.2f} s {c:7.2f} s   ({1e3 * w / n:.2f} / {1e3 * c / n:.2f} ms)")
        (rw, rc), (pw, pc) = best["h5py read"], best["process"]
        print(f"ratio process / h5py read: wall {pw / rw:.2f}, CPU {pc / rc:.2f}  (target <= 3)")
        rest_c = pc - sum(best[k][1] for k in list(cases)[3:])
        print(f"  rest of process (tables, threshold report, results.h5, CSV): "
              f"{rest_c:.2f} s CPU ({1e3 * rest_c / n:.2f} ms per record)")
        if args.plots:
            w, _ = timed(process, run, Path(tmp) / "out_plots", True)
            print(f"process with plots: {w:.2f} s (plots not part of the target)")
        base, _ = peak_memory_mb("from fdlab.processing.pipeline import process_run")
        peak, traced = peak_memory_mb(
            f"from fdlab.processing.pipeline import process_run\n"
            f"process_run({str(run)!r}, {str(Path(tmp) / 'out_mem')!r})")
        print(f"peak RSS of process: {peak:.0f} MB (imports alone: {base:.0f} MB; "
              f"peak traced allocations {traced:.0f} MB; target < 500 MB)")


if __name__ == "__main__":
    main()
