"""Benchmark: ``fdlab process`` against plain h5py reading the same datasets, and its
peak memory against the size of the campaign.

Writes run files with fdlab's run-file writer (:func:`fdlab.runfile.write_run`) from the
closed-form Coulomb motion of the free mass (``fdlab.theory.coulomb_velocity``) with
noise: series of 5 frequencies x up/down sweeps of 10 drive levels, as many series as
the size needs (the same mix of records at every size). Then it prints, CPU time
throughout (the machine may be shared), best of ``--repeat``:

1. kernel: :func:`fdlab.processing.process_run` in this process (tables, threshold
   report, results.h5 with snippets, the input's SHA-256; no plots: the library call
   writes none) against a plain h5py read of every record's four datasets, interleaved;
   with a breakdown (h5py's low-level read, fdlab's reader, the SHA-256, the per-record
   processing of :func:`fdlab.processing.record.process_batch`);
2. whole command: ``python -m fdlab process RUN -o OUT`` as a user runs it, plots
   included, start to exit, against the read as a whole script; and the same command
   with ``--no-plots`` (target: plots <= 3x ``--no-plots``);
3. the plots on a campaign: ``fdlab process`` of the paper's synthetic campaign (or
   ``--campaign SCENE``) with its plots against ``--no-plots`` (target <= 3x);
4. with a comma list of sizes (``--records 100,1000,5000,20000``): the peak RSS of the
   whole command ``fdlab process --no-plots`` at each size, and its slope in KB per
   record (least squares; target <= 5 KB per record).

``--save`` writes the README rows (``docs/benchmarks/process*.json``, see
``scripts/benchmark_table.py``); ``--keep DIR`` keeps the run files for another run
(20,000 records of 8192 samples are 5.4 GB).

    python scripts/bench_process.py [--records 1000] [--samples 8192] [--repeat 3]
    python scripts/bench_process.py --records 100,1000,5000,20000 --keep /tmp/bench --save
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import benchkit
import h5py
import numpy as np

from fdlab import theory
from fdlab.campaign import ManifestRow
from fdlab.record import Channel, Record
from fdlab.runfile import CampaignMeta, RecordEntry, write_run

ROOT = Path(__file__).resolve().parents[1]
ROLE_LABELS = {"force": ("Force", "N"), "acceleration": ("Accel", "m/s^2"),
               "velocity": ("LDV vel", "m/s"), "displacement": ("LDV disp", "m")}


#: drive levels per sweep: a larger campaign has more sweeps, not finer ones, so that the
#: mix of records (and so the work and memory per record) is the same at every size
LEVELS_PER_SWEEP = 10


def entries(n_records: int, n_samples: int, fs: float, mass: float):
    """Yield RecordEntry objects one at a time (bounded memory while writing): series of
    5 frequencies x up/down sweeps of LEVELS_PER_SWEEP drive levels, as many series as
    ``n_records`` needs."""
    rng = np.random.default_rng(7)
    freqs = (13.0, 14.0, 15.0, 16.0, 17.0)
    t = np.arange(n_samples) / fs - 64 / fs
    i = 0
    for s in range(n_records):
        series = f"S{s + 1:04d}"
        friction = (0.5, 0.6, 0.7, 0.8)[s % 4]
        for f in freqs:
            w = 2 * np.pi * f
            F0s = friction / np.linspace(0.9, 0.25, LEVELS_PER_SWEEP)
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


def process(path: Path, out: Path) -> None:
    from fdlab.processing import process_run

    process_run(path, out)


def timed(fn, *args) -> tuple[float, float]:
    """(wall, CPU) seconds of one call."""
    t, c = time.perf_counter(), time.process_time()
    fn(*args)
    return time.perf_counter() - t, time.process_time() - c


def baseline_script(path: Path) -> None:
    """The baseline as a whole program (``--baseline-only``): imports, then the read."""
    plain_read(path)


def slope_kb(ns: list[int], peaks_mb: list[float]) -> float:
    """Least-squares slope of peak RSS against the number of records, KB per record."""
    if len(ns) < 2:
        return float("nan")
    return float(np.polyfit(np.asarray(ns, float), np.asarray(peaks_mb) * 1024, 1)[0])


def run_file(folder: Path, n: int, n_samples: int) -> Path:
    """The run file of ``n`` records in ``folder`` (written once, then reused)."""
    path = folder / f"bench_{n}x{n_samples}.h5"
    if not path.exists():
        t = time.process_time()
        make_run(path, n, n_samples)
        print(f"wrote {path.stat().st_size / 1e6:.0f} MB run file, {n} records x {n_samples} "
              f"samples x 4 channels, in {time.process_time() - t:.1f} s CPU", flush=True)
    return path


def timing(run: Path, tmp: Path, n: int, repeat: int) -> dict:
    """The kernel and whole-command figures; returns them for the README row."""
    cases = {
        "h5py read": lambda: timed(plain_read, run),
        "process": lambda: timed(process, run, tmp / "out"),
        "  raw read (h5py low-level)": lambda: timed(raw_read, run),
        "  fdlab run-file reader": lambda: timed(fdlab_read, run),
        "  SHA-256 of the input": lambda: timed(sha256, run),
        "  process_batch only": lambda: process_batches_only(run),
    }
    process(run, tmp / "warm")  # caches, lazy imports
    best = {k: (np.inf, np.inf) for k in cases}
    for _ in range(repeat):
        for k, fn in cases.items():
            w, c = fn()
            best[k] = (min(best[k][0], w), min(best[k][1], c))
    print(f"in process, best of {repeat}, interleaved:   wall      CPU   (per record)")
    for k, (w, c) in best.items():
        print(f"{k:>30}: {w:7.2f} s {c:7.2f} s   ({1e3 * w / n:.2f} / {1e3 * c / n:.2f} ms)")
    rc, pc = best["h5py read"][1], best["process"][1]
    rest_c = pc - sum(best[k][1] for k in list(cases)[3:])
    print(f"  rest of process (tables, threshold report, results.h5, CSV): "
          f"{rest_c:.2f} s CPU ({1e3 * rest_c / n:.2f} ms per record)")

    me = [str(Path(__file__).resolve())]
    base = [sys.executable, *me, "--baseline-only", str(run)]
    with_plots = benchkit.fdlab_command("process", str(run), "-o", str(tmp / "cmd"))
    no_plots = [*with_plots, "--no-plots"]
    for argv in (base, with_plots, no_plots):  # warm-up: bytecode and font caches
        benchkit.run_command(argv)
    wb = benchkit.best_of(repeat, lambda: benchkit.run_command(base).cpu_s)
    wp = benchkit.best_of(repeat, lambda: benchkit.run_command(with_plots).cpu_s)
    wn = benchkit.best_of(repeat, lambda: benchkit.run_command(no_plots).cpu_s)
    print(f"{n} records; CPU seconds, best of {repeat}; target: kernel <= 3x the read")
    k = benchkit.print_pair("kernel:", pc, rc, "process_run against a plain h5py read")
    w = benchkit.print_pair("whole command:", wp, wb,
                            "fdlab process, plots included, against the read as a script")
    q = benchkit.print_pair("  no plots:", wn, wb, "fdlab process --no-plots")
    print(f"  plots: fdlab process {wp:.2f} s against --no-plots {wn:.2f} s: "
          f"{wp / wn:.2f}x (target <= 3x)")
    return {"n": n, "kernel": (pc, rc, k), "whole": (wp, wb, w), "no_plots": (wn, q)}


def campaign_run(folder: Path, scene: Path) -> Path:
    """The run file of the synthetic campaign of ``scene`` in ``folder`` (``fdlab synth``
    then ``fdlab ingest``, as a user makes it; written once, then reused)."""
    run = folder / f"{scene.stem}.h5"
    if not run.exists():
        t = time.time()
        for argv in (("synth", str(scene), "-o", str(folder / scene.stem)),
                     ("ingest", str(folder / scene.stem), "-o", str(run))):
            benchkit.run_command(benchkit.fdlab_command(*argv))
        print(f"made the {scene.stem} campaign's run file in {time.time() - t:.0f} s", flush=True)
    return run


def campaign_plots(run: Path, tmp: Path, repeat: int) -> tuple[float, float]:
    """``fdlab process RUN`` with its plots against ``--no-plots``, whole commands, CPU
    seconds (the plot workers included), best of ``repeat``, interleaved."""
    with_plots = benchkit.fdlab_command("process", str(run), "-o", str(tmp / "plots"), "-q")
    no_plots = [*with_plots, "--no-plots"]
    for argv in (with_plots, no_plots):  # warm-up: bytecode and font caches
        benchkit.run_command(argv)
    wp = wn = np.inf
    for _ in range(repeat):
        wp = min(wp, benchkit.run_command(with_plots).cpu_s)
        wn = min(wn, benchkit.run_command(no_plots).cpu_s)
    print(f"{run.stem} campaign: fdlab process {wp:.2f} s CPU with its plots against "
          f"{wn:.2f} s with --no-plots, best of {repeat}: {wp / wn:.2f}x (target <= 3x)")
    return wp, wn


def memory(folder: Path, tmp: Path, ns: list[int], n_samples: int) -> tuple[list, float]:
    """Peak RSS of the whole command ``fdlab process --no-plots`` at each size."""
    peaks = []
    print("peak RSS of `fdlab process RUN -o OUT --no-plots` (whole process, from wait4):")
    for n in ns:
        run = run_file(folder, n, n_samples)
        r = benchkit.run_command(benchkit.fdlab_command(
            "process", str(run), "-o", str(tmp / f"mem{n}"), "--no-plots"))
        peaks.append(r.peak_rss_mb)
        print(f"  {n:>6} records: {r.peak_rss_mb:7.1f} MB  ({r.cpu_s:.1f} s CPU)", flush=True)
    slope = slope_kb(ns, peaks)
    print(f"slope: {slope:.2f} KB per record (least squares over {ns}; target <= 5)")
    return peaks, slope


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", default="1000",
                    help="records of the run file; a comma list (100,1000,5000,20000) also "
                         "measures peak memory at each size and its slope")
    ap.add_argument("--samples", type=int, default=8192)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=Path, help="folder for the run files, kept for reuse")
    ap.add_argument("--no-timing", action="store_true", help="memory only")
    ap.add_argument("--campaign", type=Path, default=ROOT / "synthetic" / "paper.toml",
                    help="scene of the campaign whose plots are timed against --no-plots "
                         "(default: the paper's; made with fdlab synth and ingest)")
    ap.add_argument("--no-campaign", action="store_true", help="skip the campaign's plots")
    ap.add_argument("--save", action="store_true", help="write docs/benchmarks/process*.json")
    ap.add_argument("--baseline-only", type=Path, metavar="RUN", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.baseline_only:
        baseline_script(args.baseline_only)
        return
    ns = sorted({int(x) for x in args.records.split(",")})
    import fdlab.processing.pipeline  # noqa: F401  (imports are not part of the kernel)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        folder = args.keep or tmp
        folder.mkdir(parents=True, exist_ok=True)
        t = None
        if not args.no_timing:
            t = timing(run_file(folder, ns[0], args.samples), tmp, ns[0], args.repeat)
        plots = None
        if not args.no_timing and not args.no_campaign:
            plots = campaign_plots(campaign_run(folder, args.campaign), tmp, args.repeat)
        peaks, slope = memory(folder, tmp, ns, args.samples) if len(ns) > 1 else ([], None)
    if not args.save:
        return
    cmd = "python scripts/bench_process.py --records " + args.records
    if t is not None:
        (pc, rc, k), (wp, wb, w), (wn, q) = t["kernel"], t["whole"], t["no_plots"]
        benchkit.save_rows("process", cmd, [{
            "benchmark": f"process, {t['n']} records of {args.samples} x 4",
            "baseline": f"plain h5py read of the datasets: {rc:.2f} s in process; as a "
                        f"script, start to exit: {wb:.2f} s",
            "fdlab": f"`process_run` {pc:.2f} s; `fdlab process` start to exit {wp:.2f} s "
                     f"with plots, {wn:.2f} s with `--no-plots`",
            "ratio": f"kernel {k:.2f}x; whole command {w:.2f}x ({q:.2f}x without plots); "
                     f"plots {wp / wn:.2f}x",
            "target": "kernel <= 3x; plots <= 3x `--no-plots`"}])
    if plots is not None:
        wp, wn = plots
        benchkit.save_rows("process_plots", cmd, [{
            "benchmark": f"process with plots, the {args.campaign.stem} campaign",
            "baseline": f"`fdlab process --no-plots`: {wn:.2f} s",
            "fdlab": f"`fdlab process` with its plots: {wp:.2f} s",
            "ratio": f"{wp / wn:.2f}x",
            "target": "<= 3x `--no-plots`"}])
    if slope is not None:
        benchkit.save_rows("process_memory", cmd, [{
            "benchmark": "process, peak memory against campaign size",
            "baseline": "",
            "fdlab": "peak RSS of `fdlab process --no-plots`: " + ", ".join(
                f"{p:.0f} MB at {n}" for n, p in zip(ns, peaks, strict=True)),
            "ratio": f"slope {slope:.1f} KB per record",
            "target": "<= 5 KB per record up to 20,000 records"}])


if __name__ == "__main__":
    main()
