"""``run.h5`` in, tables and threshold report out (sections 4.2 and 5).

The run file is streamed: one record is read, processed (:mod:`fdlab.processing.record`)
and released before the next, so memory stays bounded by one record plus one row per
record. A short snippet of each processed record (two periods, offsets removed) goes
straight into the results file for the time plots. Then, per sweep (series, frequency,
direction), the threshold is found and Eq. 21 scales f_r; e_d follows from Eq. 10.

Outputs in ``out_dir`` (default ``<run>.results/`` beside the run file), written as one
set into a temporary folder and swapped in when complete (:mod:`fdlab.atomic`):
``records.csv``, ``results.h5`` (the same table, the thresholds, the snippets and the
provenance: fdlab version, parameters, input SHA-256), ``threshold.json``,
``threshold.md``; the plots are :mod:`fdlab.plots.process_plots` (``fdlab process``
draws them into the same output set through ``process_run(..., extra=...)``).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from fdlab import __version__
from fdlab.atomic import atomic_path, output_folder, write_text_atomic
from fdlab.campaign import REQUIRED_ROLES
from fdlab.checks import nonfinite_samples
from fdlab.errors import FdlabInputError
from fdlab.jsontext import dump
from fdlab.normalise import normalised_energy, normalised_friction
from fdlab.processing.outdir import default_out_dir  # noqa: F401  (re-exported)
from fdlab.processing.plausibility import apply_checks
from fdlab.processing.record import ProcessParams, process_batch
from fdlab.processing.status import OK, Drop, status_counts
from fdlab.processing.stickslip import REGIMES
from fdlab.processing.threshold import (
    direct_friction,
    find_threshold,
    optimum_entry,
    scaled_friction,
)
from fdlab.record import Record
from fdlab.runfile import open_run
from fdlab.runfile.h5cache import bound_metadata_cache
from fdlab.runfile.results import SnippetWriter, write_drop_log, write_results_table
from fdlab.theory import THRESHOLD

#: the columns of records.csv, in order (more may follow)
COLUMNS = (
    "file", "series", "excitation_hz", "direction", "drive_v", "sequence",
    "F0_N", "F0_std_N", "Ed_J", "Ed_std_J", "e_d", "f_r", "f_r_lo", "f_r_hi", "f_r_scaling",
    "f_r_direct",
    "regime", "stick_fraction", "regime_confidence", "crossing_accel",
    "stick_fraction_se", "stick_estimate", "regime_reason",
    "phase_rad", "phase_friction_rad", "friction_N_direct",
    "force_offset_N", "accel_offset_m_s2", "velocity_offset_m_s", "drift_m_s",
    "n_blocks", "n_periods", "samples_per_period", "status",
)
SWEEP_KEYS = ("series", "excitation_hz", "direction")


@dataclass
class ProcessResult:
    """What :func:`process_run` produced."""

    out_dir: Path
    records: pd.DataFrame
    summary: dict
    #: every rejected record and dropped block, in the order it happened
    drop_log: list[Drop] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)


def file_sha256(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file, read in 1 MiB chunks into one reused buffer (no new bytes
    object per chunk: ~15 % less CPU than ``read()`` on a file in the page cache)."""
    h = hashlib.sha256()
    buf = bytearray(chunk)
    view = memoryview(buf)
    with open(path, "rb", buffering=0) as fh:
        while n := fh.readinto(buf):
            h.update(view[:n])
    return h.hexdigest()


def _flag_reason(rec: Record) -> Drop | None:
    """Why a record with overload or clipping on a channel the quantities use is rejected
    (the displacement enters no quantity: a flag there does not reject the record)."""
    bad = [r for r in REQUIRED_ROLES if rec.overload.get(r) or rec.clipped.get(r)]
    if not bad:
        return None
    return Drop(rec.file, "overload/clipping", "on " + ", ".join(sorted(set(bad)))
                + " (process with keep_flagged to use it anyway)")


def _nonfinite_reason(rec: Record) -> Drop | None:
    """Why a record with NaN or Inf samples is rejected (ingest refuses such files, so a
    run file that has them was written or edited by something else)."""
    for role in ("force", "acceleration", "velocity", "displacement"):
        x = getattr(rec, role)
        found = None if x is None else nonfinite_samples(x)
        if found is not None:
            return Drop(rec.file, "nonfinite_samples", qualifier=role,
                        detail=f"{found[0]} NaN/Inf sample(s); the first at index {found[1]} "
                               "(fdlab ingest refuses these; check how the run file was made)")
    return None


def process_run(
    run_path: str | os.PathLike,
    out_dir: str | os.PathLike | None = None,
    params: ProcessParams | None = None,
    *,
    extra: Callable[[Path, ProcessResult], list[Path]] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ProcessResult:
    """Process a run file into ``out_dir`` (see the module docstring).

    Parameters
    ----------
    run_path : path
        ``run.h5`` written by ``fdlab ingest``.
    out_dir : path, optional
        Output folder; default :func:`default_out_dir`.
    params : ProcessParams
        Processing parameters.
    extra : callable, optional
        More outputs of the same set: called as ``extra(folder, result)`` once the tables
        and the report are written, it writes its files into ``folder`` (the temporary
        folder that is swapped in as ``out_dir``) and returns them. ``fdlab process``
        passes the plots (:func:`fdlab.plots.process_plots.make_all_plots`) this way; the
        library itself writes none.
    progress : callable, optional
        Called as ``progress(done, total)`` after each record.
    """
    params = ProcessParams() if params is None else params
    run_path = Path(run_path)
    if not run_path.is_file():
        raise FdlabInputError(f"{run_path}: no such run file; give the run.h5 that "
                              "`fdlab ingest` wrote")
    if params.periods_per_block < 1:
        raise FdlabInputError(f"--periods-per-block {params.periods_per_block}: give a "
                              "whole number >= 1")
    out = Path(out_dir) if out_dir is not None else default_out_dir(run_path)
    # the whole output set is written into a temporary folder beside ``out`` and swapped
    # in when complete (fdlab.atomic.output_folder): ``out`` always holds one complete
    # set, a second process writing it is refused, and the input is never replaced
    with output_folder(out, WRITER, inputs=[run_path]) as tmp:
        result = _write_outputs(run_path, tmp, params, extra, progress)
    result.files = [out / p.relative_to(tmp) for p in result.files]
    result.out_dir = out
    return result


#: the writer named in the marker of a process output folder (fdlab.atomic.MARKER)
WRITER = "fdlab process"


def _write_outputs(run_path: Path, out: Path, params: ProcessParams, extra,
                   progress) -> ProcessResult:
    """Process ``run_path`` and write every output into the (temporary) folder ``out``."""
    # the input's SHA-256 before the records, in this thread: hashed in a second thread
    # beside the processing it hid ~0.2 ms/record of wall time when a core was free, but
    # cost 0.05-0.15 ms/record more CPU (the two contend for cache and memory bandwidth)
    # and no wall time was saved while the other core was busy
    sha = file_sha256(run_path)
    table, summary, drop_log = _process_records(run_path, out, params, sha, progress)
    files = [out / "results.h5"]
    files.append(_write_csv(out / "records.csv", table))
    files.append(_write_json(out / "threshold.json", summary))
    from fdlab.processing.report import render_markdown

    files.append(write_text_atomic(out / "threshold.md", render_markdown(summary)))
    result = ProcessResult(out, table, summary, drop_log, files)
    if extra is not None:
        files.extend(extra(out, result))
    return result


#: records processed together (:func:`fdlab.processing.record.process_batch`): enough to
#: share the per-call cost of the regime detection, few enough to bound the memory
#: (16 records of 8192 x 4 float64 samples: 4 MB)
BATCH_RECORDS = 16
#: result rows are kept as dicts only this many at a time, then as a table: the memory
#: of a long campaign then grows by ~0.5 KB per record (a dict row costs ~3 KB; 256 dicts
#: are under 1 MB, and a table of 256 rows has a few KB of fixed cost)
TABLE_CHUNK_ROWS = 256
#: snippet rows buffered before they are written to results.h5 (SnippetWriter)
SNIPPET_FLUSH_ROWS = 1 << 16


def _process_records(run_path: Path, out: Path, params: ProcessParams, sha: str,
                     progress) -> tuple[pd.DataFrame, dict, list[Drop]]:
    """Stream the records through process_batch; write results.h5; the table and summary."""
    rows: list[dict] = []  # the newest rows, as dicts (up to TABLE_CHUNK_ROWS)
    chunks: list[pd.DataFrame] = []  # the older rows, as tables (~0.5 KB per row, not ~3)
    n_rows = 0
    drop_log: list[Drop] = []
    with open_run(run_path) as run, atomic_path(out / "results.h5") as tmp_h5:
        mass = run.campaign.sledge_mass_kg
        total = len(run)
        with h5py.File(tmp_h5, "w") as h5:
            bound_metadata_cache(h5)
            snippets = SnippetWriter(h5.create_group("snippets"), SNIPPET_FLUSH_ROWS)
            # a record to process, or the row and drop-log entry of one rejected as read
            batch: list[Record | tuple[dict, Drop]] = []

            def flush() -> None:
                nonlocal n_rows
                todo = [w for w in batch if isinstance(w, Record)]
                # an absurd record (samples of 1e308) overflows on its way to a status
                # of nonfinite: no RuntimeWarning on the terminal for it
                with np.errstate(all="ignore"):
                    done = iter(process_batch(todo, mass, params))
                for work in batch:
                    if isinstance(work, Record):
                        res = next(done)
                        rows.append(res.row)
                        drop_log.extend(res.drops)
                        if res.snippet is not None:
                            with np.errstate(all="ignore"):  # float32 of 1e300: inf
                                snippets.add(work.name, res.snippet)
                    else:
                        rows.append(work[0])
                        drop_log.append(work[1])
                    n_rows += 1
                    if progress is not None:
                        progress(n_rows, total)
                batch.clear()
                if len(rows) >= TABLE_CHUNK_ROWS:
                    chunks.append(_row_table(rows))
                    rows.clear()

            for rec in run.iter_records():
                drop = _nonfinite_reason(rec)
                if drop is None and not params.keep_flagged:
                    drop = _flag_reason(rec)
                batch.append(rec if drop is None else ({**rec.meta, "status": drop.reason}, drop))
                if len(batch) >= BATCH_RECORDS:
                    flush()
            flush()
            with np.errstate(all="ignore"):  # float32 of 1e300: inf (a rejected record)
                snippets.close()
            table = _row_table(rows)
            if chunks:
                table = pd.concat([*chunks, table], ignore_index=True)
            table = _finish_table(table, mass)
            drop_log.extend(apply_checks(table, mass))
            summary = _summarise(table, mass, run_path, sha, params, drop_log)
            write_results_table(h5, table, summary)
            write_drop_log(h5, drop_log)
    return table, summary, drop_log


def _row_table(rows: list[dict]) -> pd.DataFrame:
    """The rows (dicts; a key a row lacks is NaN there) as a table, built column by column.

    ``pd.DataFrame(rows)`` of dicts goes through one object array of every value, which
    its text columns keep as views: the table would hold a pointer and a float object
    for every cell, ~1.1 KB per row instead of ~0.4. Each repeated text value (series,
    direction, status, regime) becomes one string object: decoded from the run file per
    record, each would cost ~55 bytes per row.
    """
    pool: dict[str, str] = {}

    def shared(value):
        return pool.setdefault(value, value) if isinstance(value, str) else value

    keys = dict.fromkeys(key for row in rows for key in row)
    return pd.DataFrame({key: [shared(row.get(key, math.nan)) for row in rows]
                         for key in keys})


def _finish_table(table: pd.DataFrame, mass: float) -> pd.DataFrame:
    """Add e_d (Eq. 10), f_r (Eq. 21) per sweep and the direct f_r; order the columns."""
    for col in COLUMNS:
        if col not in table:
            table[col] = math.nan if col not in ("regime", "status", "f_r_scaling", "regime_reason") else ""
    ok = table["status"] == OK
    w = 2 * np.pi * table["excitation_hz"].astype(float)
    with np.errstate(all="ignore"):  # F0 = 0 (a dead force channel): rejected by apply_checks
        table["e_d"] = np.where(ok, normalised_energy(table["Ed_J"].to_numpy(float), mass,
                                                      w.to_numpy(), table["F0_N"].to_numpy(float)),
                                np.nan)
        table["f_r_direct"] = np.where(ok, normalised_friction(
            table["friction_N_direct"].to_numpy(float), table["F0_N"].to_numpy(float)), np.nan)
    table["f_r"] = np.nan
    table["f_r_scaling"] = ""
    return table[list(COLUMNS) + [c for c in table.columns if c not in COLUMNS]]


def _sweeps(table: pd.DataFrame):
    """(series/frequency/direction, row positions in ``table``) of each sweep of the
    accepted records, in sorted order (``groupby(sort=True)``), rows in table order."""
    ok = np.flatnonzero((table["status"] == OK).to_numpy())
    groups = table.iloc[ok].groupby(list(SWEEP_KEYS), sort=True).indices
    for key in sorted(groups):
        yield dict(zip(SWEEP_KEYS, key, strict=True)), ok[groups[key]]


def _summarise(table: pd.DataFrame, mass: float, run_path: Path, sha: str,
               params: ProcessParams, drop_log) -> dict:
    """Thresholds and optima per sweep; fills f_r and f_r_scaling in ``table``."""
    sweeps = []
    # f_r and its scaling filled in per sweep, written to the table once (a .loc
    # assignment per sweep costs ~0.5 ms); the columns as arrays (a DataFrame column
    # lookup per sweep and column costs ~30 us)
    f_r_all = table["f_r"].to_numpy(dtype=float, copy=True)
    f_r_lo_all = np.full(len(table), np.nan)
    f_r_hi_all = np.full(len(table), np.nan)
    scaling_all = table["f_r_scaling"].to_numpy(dtype=object, copy=True)
    col = {c: table[c].to_numpy() for c in (
        "F0_N", "regime", "stick_fraction", "regime_confidence", "drive_v", "file",
        "crossing_accel", "e_d", "phase_friction_rad", "friction_N_direct",
        "stick_fraction_se", "stick_estimate")}
    for key, rows in _sweeps(table):
        sub = {c: v[rows] for c, v in col.items()}
        th = find_threshold(sub["F0_N"], sub["regime"], sub["stick_fraction"],
                            sub["regime_confidence"], sub["drive_v"], sub["file"],
                            sub["crossing_accel"], stick_se=sub["stick_fraction_se"],
                            stick_estimate=sub["stick_estimate"])
        f_r = scaled_friction(sub["F0_N"], th)
        f_r_all[rows] = f_r
        if th.scaled:
            F0 = sub["F0_N"].astype(float)
            f_r_lo_all[rows] = th.friction_lo_N / F0
            f_r_hi_all[rows] = th.friction_hi_N / F0
        scaling_all[rows] = "threshold" if th.scaled else "unscaled"
        entry = {**key, "n_records": int(len(rows)), **th.to_dict()}
        if th.scaled:
            entry["optimum"] = optimum_entry(f_r, sub["e_d"], sub["phase_friction_rad"], th)
        entry.update(direct_friction(sub["friction_N_direct"]))
        sweeps.append(entry)
    table["f_r"] = f_r_all
    table["f_r_lo"] = f_r_lo_all
    table["f_r_hi"] = f_r_hi_all
    table["f_r_scaling"] = scaling_all
    n_ok = int((table["status"] == OK).sum())
    return {
        "fdlab_version": __version__,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "input": {"path": str(run_path), "sha256": sha},
        "parameters": {**params.to_dict(), "threshold_fr": THRESHOLD, "sledge_mass_kg": mass},
        "n_records": int(len(table)),
        "n_ok": n_ok,
        "n_rejected": int(len(table) - n_ok),
        "status_counts": status_counts(table["status"]),
        "regimes": {r: int((table["regime"] == r).sum()) for r in REGIMES},
        "drop_log": [d.to_dict() for d in drop_log],
        "undecided_records": [{"file": str(f), "reason": str(r)} for f, r in zip(
            table.loc[table["regime"] == "undecided", "file"],
            table.loc[table["regime"] == "undecided", "regime_reason"], strict=True)],
        "sweeps": sweeps,
    }


#: rows formatted at a time by ``to_csv`` (pandas' default, 100000 / columns, is ~2500
#: rows of this table: a transient of ~7 MB at the end of a long campaign)
CSV_CHUNK_ROWS = 512


def _write_csv(path: Path, table: pd.DataFrame) -> Path:
    with atomic_path(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.9g", chunksize=CSV_CHUNK_ROWS)
    return path


def _write_json(path: Path, summary: dict) -> Path:
    """``threshold.json``, written piece by piece: the text of a 20,000-record campaign's
    summary is ~9 MB, which ``dumps(...) + "\\n"`` held twice at the peak of memory."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fp:
        dump(summary, fp, indent=2)
        fp.write("\n")
    return path
