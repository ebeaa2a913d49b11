"""Write a synthetic SigLab campaign: records, ``rig.toml``, ``manifest.csv``, ``truth.csv``.

For every planned record (series, frequency, drive level, direction) the generator
solves the rig's steady periodic state (:mod:`fdlab.synth.shaker`), samples it at the
analyzer's instants with a random trigger phase, passes it through the sensors and the
16-bit converter (:mod:`fdlab.synth.acquisition`) and writes it with the writers of
:mod:`fdlab.io.siglab_write` (``.vos`` MAT Level 5 in SigLab's version-2 layout, or the
flat version 1 with ``[campaign] mat_version = 1``; MAT Level 4; the ``.txt`` export). The
ground truth of each record (:mod:`fdlab.synth.truth`) goes to ``truth.csv``, which
fdlab's processing never reads, and the provenance to ``synth.json``.

The folder is built under a temporary name beside the target and renamed when
complete, so an interrupted run leaves no partial campaign. Random numbers come from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))`` for record ``i``: the
same scene and seed give byte-identical files, and a record's noise does not depend
on the other records.
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import io
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdlab import __version__
from fdlab.atomic import output_folder, write_text_atomic
from fdlab.campaign import MANIFEST_COLUMNS, MANIFEST_FILE, RIG_FILE
from fdlab.errors import FdlabConvergenceError, FdlabInputError
from fdlab.friction import FrictionLaw
from fdlab.io.siglab_write import write_txt, write_vos
from fdlab.simulation import find_periodic_solution
from fdlab.synth.acquisition import acquire
from fdlab.synth.scene_file import SynthScene
from fdlab.synth.truth import DENSE, period_grid, record_truth

TRUTH_FILE = "truth.csv"
PROVENANCE_FILE = "synth.json"
#: the writer named in the marker of a synth campaign folder (fdlab.atomic.MARKER)
WRITER = "fdlab synth"

#: Shooting tolerance on |P(z) - z| relative to v0: 1e-10 of v0 is far below anything a
#: record resolves (a 16-bit step is 3e-5 of the range).
SHOOTING_TOL = 1e-10

TRUTH_COLUMNS = MANIFEST_COLUMNS + (
    "format", "law", "Fs_N", "Fd_N", "coil_force_N", "F0_N", "E_d_J", "E_eq19_J",
    "E_shaker_J", "W_in_J", "e_d", "f_r", "regime", "stick_fraction", "stick_definition", "trigger_time_s",
    "overload", "clipped_channels", "converged", "residual",
)


@dataclass(frozen=True)
class PlannedRecord:
    """One record of the campaign, before it is simulated."""

    index: int          # position in the whole campaign (0-based), seeds its noise
    series: str
    law: FrictionLaw
    excitation_hz: float
    drive_v: float
    direction: str
    sequence: int       # acquisition order within the series (1-based)
    file: str
    format: str         # "vos5", "vos4" or "txt"
    acquired: _dt.datetime


def _format_number(x: float) -> str:
    """Shortest text that reads back to the same float (deterministic CSV cells)."""
    return repr(float(x))


def _file_stem(series: str, f: float, sequence: int) -> str:
    freq = f"{f:g}".replace(".", "p")
    return f"{series}{freq}_{sequence:03d}"


def plan_campaign(scene: SynthScene) -> list[PlannedRecord]:
    """All records in acquisition order: series, then frequencies, then the sweep."""
    plan: list[PlannedRecord] = []
    for series in scene.series:
        sequence = 0
        for f in series.frequencies:
            for drive_v, direction in scene.sweep.sequence(series.law.static_force, f, scene.rig):
                sequence += 1
                index = len(plan)
                if scene.txt_every and sequence % scene.txt_every == 0:
                    fmt = "txt"
                else:
                    n_vos = sequence - (sequence // scene.txt_every if scene.txt_every else 0)
                    fmt = "vos4" if scene.mat4_every and n_vos % scene.mat4_every == 0 else "vos5"
                stem = _file_stem(series.name, f, sequence)
                plan.append(PlannedRecord(
                    index=index, series=series.name, law=series.law, excitation_hz=f,
                    drive_v=drive_v, direction=direction, sequence=sequence,
                    file=stem + (".txt" if fmt == "txt" else ".vos"), format=fmt,
                    acquired=scene.start + _dt.timedelta(seconds=index * scene.record_interval_s),
                ))
    return plan


def record_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of record ``index`` of a campaign with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def solve_record(scene: SynthScene, rec: PlannedRecord):
    """The steady periodic state of one record; FdlabConvergenceError when not found."""
    sol = find_periodic_solution(scene.rig.scene(rec.drive_v, rec.excitation_hz, rec.law),
                                 tol=SHOOTING_TOL)
    if not sol.converged:
        raise FdlabConvergenceError(
            f"{rec.file}: no periodic solution at {rec.excitation_hz:g} Hz, {rec.drive_v:g} V "
            f"(residual {sol.residual:.3g} after {sol.iterations} iterations)")
    return sol


def clean_signals(scene: SynthScene, sol, t: np.ndarray) -> dict[str, np.ndarray]:
    """Noise-free SI signals of the four sensors at the instants ``t``.

    The LDV displacement is measured from an arbitrary origin: the period mean of ``x``
    is removed (the sensor's offset and drift are added by the acquisition).
    """
    state = sol.sample(t)
    x_mean = float(np.mean(sol.sample(period_grid(sol.period, DENSE))["x"]))
    return {
        "force": scene.rig.force_cell(state),
        "acceleration": state["a"],
        "velocity": state["v"],
        "displacement": state["x"] - x_mean,
    }


def _stamp_mat5_header(path: Path, when: _dt.datetime) -> None:
    """Put the acquisition time into the 116-byte text header of a MAT Level 5 file.

    ``scipy.io.savemat`` writes the wall-clock time there, which would make two runs of
    the same scene differ; the header is free text (MAT-file format, section 1-6), so the
    record's own acquisition time is written instead. To be dropped once
    :func:`fdlab.io.siglab_write.save_mat` takes the header time itself.
    """
    text = f"MATLAB 5.0 MAT-file, Platform: SigLab, Created on: {when:%a %b %d %H:%M:%S %Y}"
    with open(path, "r+b") as fh:
        if not fh.read(19) == b"MATLAB 5.0 MAT-file":  # pragma: no cover - scipy's own header
            raise RuntimeError(f"{path}: not a MAT Level 5 header")
        fh.seek(0)
        fh.write(text.encode("ascii").ljust(116, b" "))


def acquire_record(scene: SynthScene, rec: PlannedRecord, sol, seed: int):
    """The acquired channels of one record (random trigger phase, sensors, 16-bit
    converter), the sample instants and the trigger time, as :func:`render_record`
    writes them."""
    rng = record_rng(seed, rec.index)
    acq = scene.acquisition
    trigger = float(rng.uniform(0.0, sol.period))  # random phase of the trigger
    t = trigger + acq.tvec()
    return acquire(clean_signals(scene, sol, t), t, scene.sensors, acq.mains_hz, rng), t, trigger


def render_record(scene: SynthScene, rec: PlannedRecord, sol, seed: int, folder: Path) -> dict:
    """Sample, acquire and write one record into ``folder``; return its truth row."""
    acq = scene.acquisition
    channels, t, trigger = acquire_record(scene, rec, sol, seed)
    specs = [c.sensor.channel_spec(c.volts, c.overload) for c in channels]
    path = folder / rec.file
    if rec.format == "txt":
        write_txt(path, specs, acq.sample_rate, acq.trig_delay, created=rec.acquired,
                  source_name=f"C:\\data\\{Path(rec.file).stem}.vos")
    else:
        level = 5 if rec.format == "vos5" else 4
        write_vos(path, specs, acq.sample_rate, acq.trig_delay, level=level,
                  version=scene.mat_version if level == 5 else 1, system_clk=acq.system_clock,
                  acquired=rec.acquired, out_function="sine1", out_f1=rec.excitation_hz)
        if rec.format == "vos5":
            _stamp_mat5_header(path, rec.acquired)
    row = {
        "file": rec.file, "series": rec.series, "excitation_hz": rec.excitation_hz,
        "drive_v": rec.drive_v, "direction": rec.direction, "sequence": rec.sequence,
        "format": rec.format,
    }
    row.update(record_truth(sol, scene.rig, rec.law, rec.excitation_hz, rec.drive_v))
    row["trigger_time_s"] = trigger
    row["overload"] = any(c.overload for c in channels)
    row["clipped_channels"] = ";".join(c.sensor.role for c in channels if c.overload)
    return row


def rig_toml_text(scene: SynthScene, seed: int) -> str:
    """The campaign's ``rig.toml`` (the campaign format's rig file), written with tomli-w
    so that any channel label (quotes, backslashes) is quoted correctly."""
    import tomli_w

    doc: dict = {"rig": {"sledge_mass_kg": float(scene.rig.sledge_mass)},
                 "channels": {s.role: s.label for s in scene.sensors}}
    eu_off = [s for s in scene.sensors if not s.eu_on]
    if eu_off:
        doc["sensitivity"] = {s.role: {"value": float(s.sensitivity), "unit": s.unit}
                              for s in eu_off}
    header = (f"# Synthetic campaign {scene.name!r} written by fdlab {__version__} "
              f"(fdlab synth, seed {seed}); ground truth in {TRUTH_FILE}.\n")
    return header + tomli_w.dumps(doc)


def _csv_text(rows: list[dict], columns: tuple[str, ...]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        cells = []
        for col in columns:
            value = row[col]
            if isinstance(value, bool):
                cells.append("true" if value else "false")
            elif isinstance(value, float):
                cells.append(_format_number(value))
            else:
                cells.append(str(value))
        writer.writerow(cells)
    return buf.getvalue()


def _provenance(scene: SynthScene, seed: int, n_records: int) -> str:
    try:
        data = scene.path.read_bytes()
    except OSError:
        data = b""
    doc = {
        "generator": f"fdlab {__version__}: fdlab.synth.generate_campaign",
        "scene_file": scene.path.name,
        "scene_sha256": hashlib.sha256(data).hexdigest(),
        "scene_text": data.decode("utf-8", errors="replace"),
        "seed": seed,
        "records": n_records,
        "note": f"{TRUTH_FILE} is the ground truth; fdlab's processing does not read it",
    }
    return json.dumps(doc, indent=2, sort_keys=True) + "\n"


@dataclass(frozen=True)
class CampaignSummary:
    """What :func:`generate_campaign` wrote."""

    folder: Path
    records: int
    vos: int
    txt: int
    overloaded: int
    seconds: float


def generate_campaign(
    scene: SynthScene,
    out_dir: str | os.PathLike,
    seed: int | None = None,
    *,
    overwrite: bool = False,
    progress: Callable[[PlannedRecord], None] | None = None,
) -> CampaignSummary:
    """Generate the campaign of ``scene`` into the folder ``out_dir``, atomically.

    Parameters
    ----------
    scene : SynthScene
        From :func:`fdlab.synth.scene_file.load_scene`.
    out_dir : path
        The campaign folder to create. An existing non-empty folder is refused unless
        ``overwrite`` (then it is replaced as a whole once the new one is complete).
    seed : int, optional
        Overrides the scene's ``[campaign] seed``.
    progress : callable, optional
        Called with each record once it is written.
    """
    import time

    started = time.perf_counter()
    seed = scene.seed if seed is None else int(seed)
    if seed < 0:
        raise FdlabInputError(f"seed = {seed}: give an integer >= 0")
    out = Path(out_dir)
    plan = plan_campaign(scene)
    # the campaign is written into a temporary folder and swapped in whole; an existing
    # folder is replaced only with ``overwrite`` and only when fdlab synth wrote it
    with output_folder(out, WRITER, inputs=[scene.path], flag="--overwrite",
                       overwrite=overwrite) as tmp:
        rows = []
        for rec in plan:
            sol = solve_record(scene, rec)
            rows.append(render_record(scene, rec, sol, seed, tmp))
            if progress is not None:
                progress(rec)
        write_text_atomic(tmp / RIG_FILE, rig_toml_text(scene, seed))
        write_text_atomic(tmp / MANIFEST_FILE, _csv_text(rows, MANIFEST_COLUMNS))
        write_text_atomic(tmp / TRUTH_FILE, _csv_text(rows, TRUTH_COLUMNS))
        write_text_atomic(tmp / PROVENANCE_FILE, _provenance(scene, seed, len(rows)))
    n_txt = sum(r["format"] == "txt" for r in rows)
    return CampaignSummary(folder=out, records=len(rows), vos=len(rows) - n_txt, txt=n_txt,
                           overloaded=sum(bool(r["overload"]) for r in rows),
                           seconds=time.perf_counter() - started)


__all__ = [
    "CampaignSummary", "PlannedRecord", "acquire_record", "generate_campaign", "plan_campaign",
    "record_rng",
    "render_record", "rig_toml_text", "solve_record",
]
