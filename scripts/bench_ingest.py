"""Benchmark: ``fdlab ingest`` against reading the same files and writing their arrays.

The campaign is mixed as the paper's is: 80 % ``.vos`` records of SigLab's version 2
(the ``SLm`` struct) and 20 % SigLab text exports (the exact layout, CRLF), written by
fdlab's SigLab writer into a temporary folder (default 200 records of 8192 samples x 4
channels), with its rig.toml and manifest.csv.

The baseline reads every file without any check (``scipy.io.loadmat`` for a ``.vos``,
``numpy.loadtxt`` for a text export) and writes the arrays to one HDF5 file with h5py,
one dataset per channel. Two figures, both CPU time (the machine may be shared):

1. kernel: ``fdlab.ingest.ingest`` of the folder against the baseline, both in this
   one process, interleaved, ``--repeat`` times; the best of each is compared;
2. whole command: ``python -m fdlab ingest DIR -o run.h5`` as a user runs it, in a
   subprocess from start to exit (imports, campaign checks, progress bar, summary),
   against the baseline as a whole script (``--baseline-only``) in a subprocess too;
   each child's own CPU time from ``os.wait4`` (:func:`benchkit.run_command`), after one
   warm-up run of each (bytecode caches written, as after an install).

Target (issue 11): ingest <= 1.5x the baseline. ``--profile`` prints where ingest's
time goes (cProfile, the 25 largest own times).

    python scripts/bench_ingest.py [--records 200] [--samples 8192] [--repeat 5] [--profile] [--save]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from pathlib import Path

import benchkit
import numpy as np

TXT_EVERY = 5  # every 5th record is a text export: 20 %
TXT_HEADER_LINES = 12  # banner .. column header of SigLab's text export


def make_campaign(folder: Path, n_records: int, n_samples: int, fs: float = 2560.0) -> None:
    """``n_records`` records of 4 channels, every ``TXT_EVERY``-th a text export."""
    from fdlab.io.siglab_write import ChannelSpec, write_txt, write_vos

    rng = np.random.default_rng(1)
    t = np.arange(n_samples) / fs
    rows = ["file,series,excitation_hz,drive_v,direction,sequence"]
    for i in range(n_records):
        f = 13.0 + i % 4
        noise = rng.normal(0, 1e-3, (4, n_samples))
        ch = [
            ChannelSpec("Force", "N", eu_value=10.0, vrng=1.0,
                        volts=0.5 * np.sin(2 * np.pi * f * t) + 0.02 + noise[0]),
            ChannelSpec("Accel", "g", eu_value=1.0, vrng=1.0,
                        volts=0.3 * np.cos(2 * np.pi * f * t) + noise[1]),
            ChannelSpec("LDV vel", "mm/s", eu_value=100.0, vrng=1.0,
                        volts=0.2 * np.sin(2 * np.pi * f * t) + noise[2]),
            ChannelSpec("LDV disp", "um", eu_value=1000.0, vrng=1.0,
                        volts=0.1 * np.sin(2 * np.pi * f * t) + noise[3]),
        ]
        if (i + 1) % TXT_EVERY == 0:
            name = f"B{i + 1:04d}.txt"
            write_txt(folder / name, ch, fs, -64)
        else:
            name = f"B{i + 1:04d}.vos"
            write_vos(folder / name, ch, fs, -64, out_f1=f)
        rows.append(f"{name},B,{f:g},{0.05 + 0.001 * i:.3f},up,{i + 1}")
    (folder / "manifest.csv").write_text("\n".join(rows) + "\n")
    (folder / "rig.toml").write_text(
        '[rig]\nsledge_mass_kg = 1.32\n[channels]\nforce = "Force"\nacceleration = "Accel"\n'
        'velocity = "LDV vel"\ndisplacement = "LDV disp"\n'
    )


def record_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix in (".vos", ".txt"))


def baseline(folder: Path, out: Path) -> None:
    """Read every record with scipy/numpy, write its arrays to one HDF5 file, no checks."""
    import h5py
    import scipy.io

    with h5py.File(out, "w") as h5:
        for p in record_files(folder):
            group = h5.create_group(p.name)
            if p.suffix == ".txt":
                table = np.loadtxt(p, skiprows=TXT_HEADER_LINES)
                for j in range(1, table.shape[1]):
                    group.create_dataset(f"ch{j}", data=table[:, j])
            else:
                mat = scipy.io.loadmat(p, squeeze_me=True, struct_as_record=False)
                for j, entry in enumerate(np.atleast_1d(mat["SLm"].scmeas), 1):
                    data = np.asarray(entry.tdmeas, dtype=float)
                    if data.size:
                        group.create_dataset(f"ch{j}", data=data)


def fdlab_ingest(folder: Path, out: Path) -> None:
    from fdlab.ingest import ingest, plan

    report = ingest(plan(folder), out)
    assert report.ok and report.n_records == len(record_files(folder)), report.refused[:3]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=200)
    ap.add_argument("--samples", type=int, default=8192)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="cProfile one ingest and print it")
    ap.add_argument("--save", action="store_true",
                    help="write the README row to docs/benchmarks/ingest.json")
    ap.add_argument("--baseline-only", nargs=2, metavar=("DIR", "OUT"), type=Path,
                    help=argparse.SUPPRESS)  # the baseline as a whole script (figure 2)
    args = ap.parse_args()
    if args.baseline_only:
        baseline(*args.baseline_only)
        return
    n = args.records
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        camp = tmp / "campaign"
        camp.mkdir()
        make_campaign(camp, n, args.samples)
        files = record_files(camp)
        n_txt = sum(p.suffix == ".txt" for p in files)
        mb = sum(p.stat().st_size for p in files) / 1e6
        steps = {"baseline": lambda: baseline(camp, tmp / "baseline.h5"),
                 "ingest": lambda: fdlab_ingest(camp, tmp / "run.h5")}
        for fn in steps.values():  # warm the page cache and the imports for both
            fn()
        cpu = dict.fromkeys(steps, float("inf"))
        for _ in range(args.repeat):
            for name, fn in steps.items():
                c = time.process_time()
                fn()
                cpu[name] = min(cpu[name], time.process_time() - c)

        # the whole command against the whole baseline script, each a fresh process
        cmd = [sys.executable, "-m", "fdlab", "ingest", str(camp), "-o", str(tmp / "cli.h5"),
               "--no-progress"]
        base_cmd = [sys.executable, str(Path(__file__).resolve()), "--baseline-only",
                    str(camp), str(tmp / "cli_baseline.h5")]
        benchkit.run_command(base_cmd), benchkit.run_command(cmd)  # warm: caches
        whole = {"baseline": float("inf"), "ingest": float("inf")}
        for _ in range(max(1, args.repeat // 2)):
            whole["baseline"] = min(whole["baseline"], benchkit.run_command(base_cmd).cpu_s)
            whole["ingest"] = min(whole["ingest"], benchkit.run_command(cmd).cpu_s)

        print(f"{n} records ({n - n_txt} .vos version 2, {n_txt} text) x {args.samples} "
              f"samples x 4 channels, {mb:.1f} MB; CPU time, best of {args.repeat}")
        b, i = cpu["baseline"], cpu["ingest"]
        wb, wi = whole["baseline"], whole["ingest"]
        k = benchkit.print_pair("kernel:", i, b, f"ingest {1e3 * i / n:.2f} ms/record against "
                                f"loadmat/loadtxt + h5py {1e3 * b / n:.2f} ms/record; "
                                "target <= 1.5x")
        w = benchkit.print_pair("whole command:", wi, wb,
                                "fdlab ingest against the baseline script, start to exit")
        if args.save:
            benchkit.save_rows("ingest", f"python scripts/bench_ingest.py --records {n} --save", [{
                "benchmark": f"ingest, {n} records of {args.samples} x 4: {n - n_txt} `.vos` "
                             f"version 2, {n_txt} text exports",
                "baseline": "the same files read by scipy.io.loadmat / numpy.loadtxt, arrays "
                            f"written by h5py, no checks: {1e3 * b / n:.1f} ms/record; as a "
                            f"script, start to exit: {wb:.2f} s",
                "fdlab": f"`ingest` {1e3 * i / n:.1f} ms/record; `fdlab ingest` start to exit "
                         f"{wi:.2f} s",
                "ratio": f"kernel {k:.2f}x; whole command {w:.2f}x",
                "target": "<= 1.5x (" + ("met" if k <= 1.5 else "not met") + ")"}])

        if args.profile:
            prof = cProfile.Profile()
            prof.runcall(fdlab_ingest, camp, tmp / "profile.h5")
            pstats.Stats(prof).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
