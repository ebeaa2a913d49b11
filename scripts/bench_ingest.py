"""Benchmark: ``fdlab ingest`` (library call) against ``scipy.io.loadmat`` alone.

Generates a campaign of N records (default 200 records of 8192 samples x 4 channels,
MAT Level 5) in a temporary folder with fdlab's SigLab writer, then times, in this
one process and interleaved, (a) ``scipy.io.loadmat(path)`` of every file and (b)
``fdlab.ingest.ingest`` of the folder into run.h5. Prints both, per record, and the
ratio (target: ingest <= 2x loadmat). Each is timed ``--repeat`` times, interleaved;
the best is used (the machine may be shared: the best run is the least disturbed).
The CPU-time ratio is printed too: both run single-threaded in this process, so it
does not depend on the load of a shared machine.

A breakdown times the parts of ingest on the same files, each alone, so that what
cannot be removed is visible: reading and hashing the bytes, ``loadmat`` of the bytes
(what the reader calls), the whole reader, the HDF5 floor (one group and four float64
datasets per record with the writer's low-level calls, no attributes), the writer's
attributes alone, and the schema check of the file's description.

    python scripts/bench_ingest.py [--records 200] [--samples 8192] [--repeat 5]
"""

from __future__ import annotations

import argparse
import hashlib
import io
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import scipy.io
from h5py import h5d, h5g, h5s, h5t

from fdlab.campaign import assign_roles, open_campaign
from fdlab.ingest import ingest
from fdlab.io import read_record
from fdlab.io.siglab_write import ChannelSpec, write_vos
from fdlab.runfile import describe
from fdlab.runfile.validate import fast_validator, schema_problems
from fdlab.runfile.writer import RecordEntry, _channel_attrs, _record_attrs, _set_attrs
from fdlab.units import ROLES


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


class Bench:
    """The timed steps, each over all files of the campaign."""

    def __init__(self, camp: Path, tmp: Path) -> None:
        self.camp, self.tmp = camp, tmp
        self.files = sorted(camp.glob("*.vos"))
        self.out = tmp / "run.h5"
        c = open_campaign(camp)
        self.entries = []
        for row in c.present:
            rec = read_record(camp / row.file)
            self.entries.append(RecordEntry(rec, row, assign_roles(rec, c.rig)))

    def loadmat(self) -> None:
        for p in self.files:
            scipy.io.loadmat(p)

    def ingest(self) -> None:
        report = ingest(self.camp, self.out)
        assert report.ok and report.n_records == len(self.files), report.refused

    def read_and_hash(self) -> None:
        for p in self.files:
            hashlib.sha256(p.read_bytes()).hexdigest()

    def loadmat_bytes(self) -> None:
        for p in self.files:
            scipy.io.loadmat(io.BytesIO(p.read_bytes()), chars_as_strings=True,
                             squeeze_me=False)

    def reader(self) -> None:
        for p in self.files:
            read_record(p)

    def hdf5_floor(self) -> None:
        data = self.entries[0].roles["force"].data
        space = h5s.create_simple(data.shape)
        with h5py.File(self.tmp / "floor.h5", "w") as f:
            recs = f.create_group("records", track_order=True)
            for p in self.files:
                g = h5g.create(recs.id, p.name.encode())
                for role in ROLES:
                    h5d.create(g, role.encode(), h5t.IEEE_F64LE, space).write(
                        h5s.ALL, h5s.ALL, data)

    def attributes(self) -> None:
        space = h5s.create_simple((1,))
        with h5py.File(self.tmp / "attrs.h5", "w") as f:
            for e in self.entries:
                g = h5g.create(f.id, e.row.file.encode())
                _set_attrs(g, _record_attrs(e))
                for role, ch in e.roles.items():
                    _set_attrs(h5d.create(g, role.encode(), h5t.IEEE_F64LE, space),
                               _channel_attrs(ch))

    def schema_check(self) -> None:
        with h5py.File(self.out, "r") as f:
            description = describe(f)
        t = time.perf_counter()
        assert schema_problems(description, fast=True) == []
        self.t_schema = time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=200)
    ap.add_argument("--samples", type=int, default=8192)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n = args.records
    with tempfile.TemporaryDirectory() as tmp:
        camp = Path(tmp) / "campaign"
        camp.mkdir()
        make_campaign(camp, n, args.samples)
        b = Bench(camp, Path(tmp))
        steps = {"loadmat": b.loadmat, "ingest": b.ingest, "read+sha256": b.read_and_hash,
                 "loadmat(bytes)": b.loadmat_bytes, "reader": b.reader,
                 "hdf5 floor": b.hdf5_floor, "attributes": b.attributes}
        b.loadmat()  # warm the page cache and imports for all
        b.ingest()
        best = dict.fromkeys(steps, float("inf"))
        cpu = dict.fromkeys(steps, float("inf"))
        for _ in range(args.repeat):
            for name, fn in steps.items():
                t, c = time.perf_counter(), time.process_time()
                fn()
                best[name] = min(best[name], time.perf_counter() - t)
                cpu[name] = min(cpu[name], time.process_time() - c)
        b.schema_check()
        mb = sum(p.stat().st_size for p in b.files) / 1e6
        bl, bi = best["loadmat"], best["ingest"]
        print(f"{n} records x {args.samples} samples x 4 channels, {mb:.1f} MB; "
              f"best of {args.repeat}")
        print(f"scipy.io.loadmat alone : {bl:.3f} s  ({1e3 * bl / n:.3f} ms/record)")
        print(f"fdlab ingest           : {bi:.3f} s  ({1e3 * bi / n:.3f} ms/record)")
        print(f"ratio ingest/loadmat   : {bi / bl:.2f}  (target <= 2)")
        # both run single-threaded in this process: their CPU-time ratio does not depend
        # on what else the machine is doing, the wall-time ratio (the target) may
        print(f"same, CPU time         : {cpu['ingest'] / cpu['loadmat']:.2f}  "
              f"(loadmat {1e3 * cpu['loadmat'] / n:.3f}, ingest {1e3 * cpu['ingest'] / n:.3f} "
              "ms/record)")
        quick = "jsonschema_rs" if fast_validator() is not None else "jsonschema"
        print("breakdown (each part alone, relative to loadmat):")
        rows = [
            ("read bytes + SHA-256", "read+sha256"),
            ("loadmat(BytesIO), as the reader calls it", "loadmat(bytes)"),
            ("fdlab reader (all of the above + checks)", "reader"),
            ("HDF5 floor: group + 4 datasets, no attrs", "hdf5 floor"),
            ("writer's attributes alone", "attributes"),
        ]
        cl = cpu["loadmat"]
        for what, key in rows:
            t, c = best[key], cpu[key]
            print(f"  {what:<42}: {1e3 * t / n:7.3f} ms/record  ratio {t / bl:5.2f}   "
                  f"CPU {1e3 * c / n:7.3f} ms/record  ratio {c / cl:5.2f}")
        print(f"  {f'schema check ({quick}), once':<42}: {1e3 * b.t_schema / n:7.3f} ms/record  "
              f"ratio {b.t_schema / bl:5.2f}")


if __name__ == "__main__":
    main()
