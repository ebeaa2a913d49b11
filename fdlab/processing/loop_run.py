"""``fdlab process --mode loop``: a run file's force-displacement loops into an output set.

Every record is cut into cycles and gives its loop quantities
(:func:`fdlab.processing.loop.process_loop`); the output folder gets ``loops.csv`` (one
row per record), ``cycles.csv`` (one row per cycle, with the reason of each cycle left
out) and ``loop.md`` (the report: the quantities per record, the status codes and
reasons present, and the statement that the threshold machinery does not apply). The
plots (``extra``, from the CLI) are drawn from :attr:`LoopRunResult.snippets`.

The damper force is the load cell's ``F``; when the campaign gives a mass (``[rig]
sledge_mass_kg``) and the record an acceleration, ``F - m a`` (Eq. 18: the inertia of
the mass between the load cell and the damper taken off).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fdlab.atomic import output_folder, write_text_atomic
from fdlab.campaign import MODE_ROLES
from fdlab.checks import nonfinite_samples
from fdlab.errors import FdlabInputError
from fdlab.processing.loop import MIN_CYCLES, SCATTER_BOUND, STEADY_RTOL, process_loop
from fdlab.processing.status import (
    LOOP_CYCLE_REASONS,
    OK,
    STATUS_CODES,
    rejected,
    status_code,
)

#: the writer named in the output folder's marker: the same command as the free-mass mode
WRITER = "fdlab process"
#: points per record kept for the loop plots
SNIPPET_POINTS = 4000

LOOP_COLUMNS = ("file", "series", "excitation_hz", "direction", "drive_v", "sequence",
                "status", "flag", "n_cycles", "n_used", "X_m", "X_std_m", "F_amp_N",
                "F_amp_std_N", "Ed_J", "Ed_std_J", "Ed_spread", "friction_N",
                "friction_std_N", "k_sec_N_m", "k_sec_std_N_m", "zeta_eq", "zeta_eq_std")
CYCLE_COLUMNS = ("file", "cycle", "t_start_s", "used", "reason", "X_m", "F_amp_N", "Ed_J",
                 "friction_N", "k_sec_N_m", "zeta_eq")

NOT_APPLICABLE = (
    "The threshold machinery of the free-mass mode (F0 by Eq. 20, the threshold "
    "F0|threshold, f_r by Eq. 21 and e_d by Eq. 10) does not apply to a displacement-"
    "driven damper: it is not computed, and no such number is reported here.")


@dataclass
class LoopRunResult:
    """What :func:`process_loop_run` produced."""

    out_dir: Path
    records: list[dict]
    cycles: list[dict]
    snippets: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    @property
    def n_ok(self) -> int:
        return sum(r["status"] == OK for r in self.records)


def _reject_reason(rec, keep_flagged: bool) -> str | None:
    for role in ("force", "acceleration", "velocity", "displacement"):
        x = getattr(rec, role)
        found = None if x is None else nonfinite_samples(x)
        if found is not None:
            return rejected("nonfinite_samples", role, f"{found[0]} NaN/Inf sample(s)")
    if rec.displacement is None:
        return rejected("no_signal", "displacement", "the record has no displacement "
                        "channel (map one in rig.toml [channels])")
    bad = [r for r in MODE_ROLES["loop"] if rec.overload.get(r) or rec.clipped.get(r)]
    if bad and not keep_flagged:
        return rejected("overload/clipping", detail="on " + ", ".join(bad)
                        + " (process with --keep-flagged to use it anyway)")
    return None


def _snippet(force: np.ndarray, disp: np.ndarray, rec, cycles) -> dict[str, np.ndarray]:
    """Every ``step``-th sample of the loop, with ``steady``: in a cycle that is used."""
    step = max(1, force.size // SNIPPET_POINTS)
    t = rec.t0 + np.arange(0, force.size, step) / rec.sample_rate
    steady = np.zeros(t.size, dtype=bool)
    period = 1.0 / rec.excitation_hz
    for c in cycles:
        if c.used:
            steady |= (t >= c.t_start) & (t <= c.t_start + period)
    return {"force": force[::step].copy(), "displacement": disp[::step].copy(),
            "steady": steady}


def process_loop_records(records, mass: float, keep_flagged: bool = False,
                         progress: Callable[[int, int], None] | None = None,
                         total: int = 0) -> LoopRunResult:
    """The loop results of records (:class:`fdlab.record.Record`), one at a time."""
    rows, cycle_rows, snippets = [], [], {}
    for done, rec in enumerate(records, start=1):
        meta = rec.meta
        reason = _reject_reason(rec, keep_flagged)
        if reason is None:
            force = rec.force
            if mass > 0 and rec.acceleration is not None:
                force = rec.force - mass * rec.acceleration  # Eq. 18
            res = process_loop(force, rec.displacement, rec.velocity, rec.sample_rate,
                               rec.excitation_hz, rec.t0)
            rows.append({**meta, "status": res.status, "flag": res.flag, **res.values})
            for c in res.cycles:
                cycle_rows.append({"file": meta["file"], "cycle": c.index,
                                   "t_start_s": c.t_start, "used": int(c.used),
                                   "reason": c.reason, "X_m": c.amplitude_m,
                                   "F_amp_N": c.force_amp_N, "Ed_J": c.Ed_J,
                                   "friction_N": c.friction_N, "k_sec_N_m": c.k_sec_N_m,
                                   "zeta_eq": c.zeta_eq})
            snippets[meta["file"]] = _snippet(force, rec.displacement, rec, res.cycles)
        else:
            rows.append({**meta, "status": reason, "flag": ""})
        if progress is not None:
            progress(done, total)
    return LoopRunResult(Path(), rows, cycle_rows, snippets)


def _csv(path: Path, rows: list[dict], columns: tuple[str, ...]) -> Path:
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in r.items()})
    return write_text_atomic(path, buf.getvalue())


def _g(v, fmt: str = ".4g") -> str:
    return format(v, fmt) if isinstance(v, float | int) and v == v else ""


def render_loop_markdown(result: LoopRunResult, run_path: Path) -> str:
    """The loop report (``loop.md``)."""
    lines = ["# Force-displacement loops", "", f"Run file: `{run_path}` (mode loop).", "",
             NOT_APPLICABLE, "",
             f"Per record: the means over its steady cycles (amplitude within "
             f"{STEADY_RTOL:.0%} of its largest; at least {MIN_CYCLES}); E_d is the loop area "
             "(closed integral of F dx over each exact period), the friction force half the "
             "loop height at zero velocity, k_sec the secant stiffness, zeta_eq = E_d / "
             "(4 pi k_sec X^2 / 2). A record whose steady cycles' E_d spread (relative "
             f"standard deviation) exceeds {SCATTER_BOUND:.0%} is flagged.", "",
             "| file | status | cycles used | X [m] | E_d [J] | spread | friction [N] | "
             "k_sec [N/m] | zeta_eq | flag |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result.records:
        used = f"{r['n_used']} of {r['n_cycles']}" if "n_used" in r else ""
        lines.append(f"| {r['file']} | {r['status']} | {used} | {_g(r.get('X_m'))} | "
                     f"{_g(r.get('Ed_J'))} | {_g(r.get('Ed_spread'), '.2%')} | "
                     f"{_g(r.get('friction_N'))} | {_g(r.get('k_sec_N_m'))} | "
                     f"{_g(r.get('zeta_eq'))} | {r['flag']} |")
    codes = {status_code(r["status"]) for r in result.records}
    lines += ["", "## Status codes present", ""]
    lines += [f"- `{c}`: {STATUS_CODES[c]}" for c in STATUS_CODES if c in codes]
    reasons: dict[str, int] = {}
    for c in result.cycles:
        if c["reason"]:
            code = c["reason"].split(":", 1)[0]
            reasons[code] = reasons.get(code, 0) + 1
    if reasons:
        lines += ["", "## Cycles left out (cycles.csv)", ""]
        lines += [f"- `{c}` ({reasons[c]}): {LOOP_CYCLE_REASONS[c]}"
                  for c in LOOP_CYCLE_REASONS if c in reasons]
    return "\n".join(lines) + "\n"


def process_loop_run(run_path: str | os.PathLike, out_dir: str | os.PathLike | None = None,
                     *, keep_flagged: bool = False,
                     extra: Callable[[Path, LoopRunResult], list[Path]] | None = None,
                     progress: Callable[[int, int], None] | None = None) -> LoopRunResult:
    """Process a run file in loop mode into ``out_dir`` (default: beside it, as the
    free-mass mode: :func:`fdlab.processing.outdir.default_out_dir`).

    Raises
    ------
    FdlabInputError
        No such run file, a damaged one, or one whose campaign maps no displacement.
    """
    from fdlab.processing.outdir import default_out_dir
    from fdlab.runfile import open_run

    run_path = Path(run_path)
    if not run_path.is_file():
        raise FdlabInputError(f"{run_path}: no such run file; give the run.h5 that "
                              "`fdlab ingest` wrote")
    out = Path(out_dir) if out_dir is not None else default_out_dir(run_path)
    with open_run(run_path) as run:
        if "displacement" not in run.campaign.roles:
            raise FdlabInputError(
                f"{run_path}: /campaign: no displacement channel (rig.toml [channels] maps "
                "none): loop mode needs force and displacement; process it without --mode "
                "loop")
        with output_folder(out, WRITER, inputs=[run_path]) as tmp:
            result = process_loop_records(run.iter_records(), run.campaign.sledge_mass_kg,
                                          keep_flagged, progress, len(run))
            result.out_dir = tmp
            files = [_csv(tmp / "loops.csv", result.records, LOOP_COLUMNS),
                     _csv(tmp / "cycles.csv", result.cycles, CYCLE_COLUMNS),
                     write_text_atomic(tmp / "loop.md", render_loop_markdown(result,
                                                                             run_path))]
            if extra is not None:
                files.extend(extra(tmp, result))
    result.files = [out / p.relative_to(tmp) for p in files]
    result.out_dir = out
    return result


def summary_lines(result: LoopRunResult) -> list[str]:
    """What ``fdlab process --mode loop`` prints."""
    out = [f"loop mode: {len(result.records)} records, {result.n_ok} ok; the threshold "
           "machinery (F0|threshold, f_r, e_d) does not apply"]
    for r in result.records:
        if r["status"] == OK:
            out.append(f"  {r['file']}: X {r['X_m']:.4g} m, E_d {r['Ed_J']:.5g} J "
                       f"({r['n_used']} of {r['n_cycles']} cycles), friction "
                       f"{r['friction_N']:.4g} N{'; ' + r['flag'] if r['flag'] else ''}")
        else:
            out.append(f"  {r['file']}: {r['status']}")
    return out
