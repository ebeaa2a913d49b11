"""Benchmark: ``fdlab ingest`` (library call) against ``scipy.io.loadmat`` alone.

Generates a campaign of N records (default 200 records of 8192 samples x 4 channels,
MAT Level 5) in a temporary folder with fdlab's SigLab writer, then times, in this
one process and interleaved, (a) ``scipy.io.loadmat`` of every file and (b)
``fdlab.ingest.ingest`` of the folder into run.h5. Prints both and the ratio
(target: ingest <= 2x loadmat). Each is timed ``--repeat`` times; the best is used.

    python scripts/bench_ingest.py [--records 200] [--samples 8192] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import scipy.io

from fdlab.ingest import ingest
from fdlab.io import read_record
from fdlab.io.siglab_write import ChannelSpec, write_vos


def make_campaign(folder: Path, n_records: int, n_samples: int, fs: float = 2560.0) -> None:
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
        name = f"B{i + 1:04d}.vos"
        write_vos(folder / name, ch, fs, -64, out_f1=f)
        rows.append(f"{name},B,{f:g},{0.05 + 0.001 * i:.3f},up,{i + 1}")
    (folder / "manifest.csv").write_text("\n".join(rows) + "\n")
    (folder / "rig.toml").write_text(
        '[rig]\nsledge_mass_kg = 1.32\n[channels]\nforce = "Force"\nacceleration = "Accel"\n'
        'velocity = "LDV vel"\ndisplacement = "LDV disp"\n'
    )


def time_loadmat(folder: Path) -> float:
    files = sorted(folder.glob("*.vos"))
    t = time.perf_counter()
    for p in files:
        scipy.io.loadmat(p)
    return time.perf_counter() - t


def time_ingest(folder: Path, out: Path) -> float:
    t = time.perf_counter()
    report = ingest(folder, out)
    elapsed = time.perf_counter() - t
    assert report.ok and report.n_records == len(list(folder.glob("*.vos"))), report.refused
    return elapsed


def time_reader(folder: Path) -> float:
    """fdlab's reader alone (checks, SHA-256, SI conversion, clipping search)."""
    files = sorted(folder.glob("*.vos"))
    t = time.perf_counter()
    for p in files:
        read_record(p)
    return time.perf_counter() - t


def time_hdf5_floor(folder: Path, out: Path) -> float:
    """HDF5 alone: one group and four float64 datasets per record, no attributes."""
    files = sorted(folder.glob("*.vos"))
    data = np.zeros(scipy.io.loadmat(files[0])["TimeDat"].shape[0])
    t = time.perf_counter()
    with h5py.File(out, "w") as f:
        for p in files:
            g = f.create_group(p.name)
            for role in ("force", "acceleration", "velocity", "displacement"):
                g.create_dataset(role, data=data)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=200)
    ap.add_argument("--samples", type=int, default=8192)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        camp = Path(tmp) / "campaign"
        camp.mkdir()
        make_campaign(camp, args.records, args.samples)
        out = Path(tmp) / "run.h5"
        time_loadmat(camp)  # warm the page cache and imports for both
        t_load, t_ingest, t_read, t_h5 = [], [], [], []
        for _ in range(args.repeat):
            t_load.append(time_loadmat(camp))
            t_ingest.append(time_ingest(camp, out))
            t_read.append(time_reader(camp))
            t_h5.append(time_hdf5_floor(camp, Path(tmp) / "floor.h5"))
        mb = sum(p.stat().st_size for p in camp.glob("*.vos")) / 1e6
        bl, bi = min(t_load), min(t_ingest)
        print(f"{args.records} records x {args.samples} samples x 4 channels, {mb:.1f} MB")
        print(f"scipy.io.loadmat alone : {bl:.3f} s  ({1e3 * bl / args.records:.2f} ms/record)")
        print(f"fdlab ingest           : {bi:.3f} s  ({1e3 * bi / args.records:.2f} ms/record)")
        print(f"ratio ingest/loadmat   : {bi / bl:.2f}  (target <= 2)")
        print("breakdown, each also relative to loadmat:")
        for what, t in (("fdlab reader alone", min(t_read)),
                         ("HDF5 group + 4 datasets, no attributes", min(t_h5))):
            print(f"  {what:<40}: {t:.3f} s  ratio {t / bl:.2f}")


if __name__ == "__main__":
    main()
