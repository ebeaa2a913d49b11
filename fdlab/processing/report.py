"""The threshold detection report: ``threshold.md`` and the console summary.

Both are rendered from the summary dictionary that :func:`fdlab.processing.pipeline.
process_run` writes as ``threshold.json``, so ``fdlab report OUTDIR`` reprints them
without reprocessing.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from fdlab.errors import FdlabInputError
from fdlab.jsontext import nan_for_null
from fdlab.processing.status import STATUS_CODES, UNDECIDED_REASONS
from fdlab.report.numbers import fmt, fmt_range


def load_summary(out_dir: str | os.PathLike) -> dict:
    """Read ``threshold.json`` of a processed folder (``null`` numbers back as NaN)."""
    path = Path(out_dir) / "threshold.json"
    if not path.is_file():
        raise FdlabInputError(f"{path}: not found; give a folder written by `fdlab process`")
    try:
        summary = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise FdlabInputError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise FdlabInputError(f"{path}: not UTF-8 text (byte {exc.start}); not a threshold "
                              "summary written by `fdlab process`; run `fdlab process` again"
                              ) from None
    except json.JSONDecodeError as exc:
        raise FdlabInputError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno}); "
                              "run `fdlab process` again") from None
    except RecursionError:
        raise FdlabInputError(f"{path}: nested too deeply to be a threshold summary; run "
                              "`fdlab process` again") from None
    missing = [k for k in SUMMARY_KEYS if not isinstance(summary, dict) or k not in summary]
    if missing:
        raise FdlabInputError(f"{path}: not a threshold summary written by `fdlab process` "
                              f"(missing {', '.join(missing)}); run `fdlab process` again")
    return nan_for_null(summary)


def report_text(out_dir: str | os.PathLike, markdown: bool = False) -> str:
    """What ``fdlab report`` prints: the summary lines, or the whole ``threshold.md``.

    A ``threshold.json`` that parses but whose content is not what ``fdlab process``
    writes (a field missing or of the wrong type) is an :class:`FdlabInputError` naming
    the file, not a traceback.
    """
    summary = load_summary(out_dir)
    try:
        if markdown:
            return render_markdown(summary)
        return "\n".join(summary_lines(summary)) + "\n"
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        what = f"field {exc.args[0]!r} missing" if isinstance(exc, KeyError) else str(exc)
        raise FdlabInputError(f"{Path(out_dir) / 'threshold.json'}: not a threshold summary "
                              f"written by this fdlab ({what[:120]}); run `fdlab process` "
                              "again") from None


#: keys every threshold.json has (written by fdlab.processing.pipeline)
SUMMARY_KEYS = ("n_records", "n_ok", "n_rejected", "sweeps")


#: relative gap between the Eq. 21 and the directly read friction force above which the
#: report warns (the directly read force is accurate to ~0.1 % on synthetic campaigns)
FRICTION_GAP_WARN = 0.02


def no_transition_note(sw: dict) -> str:
    """What a sweep without a transition means for its f_r, naming the undecided records
    that took no side (a status "all continuous" counts only the decided ones)."""
    text = (f"{sw['status']}: no transition is visible in this sweep (cf. the paper's "
            "Fig. 10d), so its f_r is left unscaled (NaN in records.csv, f_r_scaling = "
            "unscaled); f_r_direct gives the directly read friction force over F0 as a "
            "cross-check.")
    undecided = sw.get("undecided") or []
    if undecided:
        text += (f" {len(undecided)} undecided record{'s' if len(undecided) > 1 else ''} "
                 f"took no side ({', '.join(undecided)}): the transition may lie among them.")
    return text


def friction_gap(sw: dict) -> float | None:
    """``friction_N / friction_N_direct_median - 1`` of a sweep, or None if either is missing."""
    a, b = sw.get("friction_N"), sw.get("friction_N_direct_median")
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return None
    return a / b - 1.0


def _pct(x) -> str:
    return fmt(x, "error_pct", unit=True)


def _interval(sw: dict, lo: str, hi: str, quantity: str) -> str:
    """``lo - hi`` of a sweep's interval in the quantity's format, or ``-`` where the
    summary has none (a threshold.json of an older fdlab)."""
    a, b = sw.get(lo), sw.get(hi)
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
        return "-"
    return fmt_range(a, b, quantity)


def _in_words(sw: dict, lo: str, hi: str, quantity: str) -> str:
    """`` (interval lo - hi N)`` for a summary line, ``""`` without an interval."""
    text = _interval(sw, lo, hi, quantity)
    return "" if text == "-" else f" (interval {text} N)"


def _title(sw: dict) -> str:
    return f"series {sw['series']}, {sw['excitation_hz']:g} Hz, {sw['direction']}"


def _rejected_codes(summary: dict) -> str:
    """`` (no_signal 2, undersampled 1)``: the rejected records by status code."""
    counts = {k: v for k, v in summary.get("status_counts", {}).items() if k != "ok"}
    return " (" + ", ".join(f"{k or 'unknown'} {v}" for k, v in counts.items()) + ")" if counts else ""


def status_table(summary: dict) -> list[str]:
    """Markdown lines: each status code present with its count and its meaning
    (:data:`fdlab.processing.status.STATUS_CODES`)."""
    counts = summary.get("status_counts", {})
    if not counts:
        return []
    out = ["| status | records | meaning |", "|---|---|---|"]
    out += [f"| {k or '(unknown)'} | {v} | {STATUS_CODES.get(k, 'not a status of this fdlab')} |"
            for k, v in counts.items()]
    return out


def summary_lines(summary: dict) -> list[str]:
    """A few lines per sweep for the terminal."""
    lines = [
        f"{summary['n_records']} records: {summary['n_ok']} processed, "
        f"{summary['n_rejected']} rejected{_rejected_codes(summary)}; regimes "
        + ", ".join(f"{k} {v}" for k, v in summary["regimes"].items()),
    ]
    for sw in summary["sweeps"]:
        head = f"{_title(sw)}: "
        if sw["status"] != "transition":
            lines.append(head + sw["status"] + " - f_r left unscaled")
            continue
        line = (head + f"threshold between {fmt(sw['drive_low'], 'drive_v')} and "
                f"{fmt(sw['drive_high'], 'drive_v')} V "
                f"(F0 {fmt_range(sw['F0_low'], sw['F0_high'], 'F0_N')} N), "
                f"F0|thr = {fmt(sw['F0_threshold'], 'F0_N')} N"
                f"{_in_words(sw, 'F0_threshold_lo_N', 'F0_threshold_hi_N', 'F0_N')}, "
                f"friction {fmt(sw['friction_N'], 'friction_N')} N"
                f"{_in_words(sw, 'friction_lo_N', 'friction_hi_N', 'friction_N')} "
                f"(direct {fmt(sw['friction_N_direct_median'], 'friction_N')} N)")
        opt = sw.get("optimum")
        if opt:
            line += (f"; e_d max {fmt(opt['e_d_max'], 'e_d')} ({_pct(opt['e_d_max_error_pct'])} vs 4/pi)"
                     f" at f_r {fmt(opt['f_r_opt'], 'f_r')} ({_pct(opt['f_r_opt_error_pct'])} vs sqrt(2)/pi)")
        lines.append(line)
    return lines


def render_markdown(summary: dict) -> str:
    """The full threshold report in Markdown."""
    p = summary["parameters"]
    out = [
        "# Threshold detection report",
        "",
        f"Input `{summary['input']['path']}` (SHA-256 `{summary['input']['sha256']}`), "
        f"fdlab {summary['fdlab_version']}, {summary['created_utc']}.",
        f"Sledge mass {p['sledge_mass_kg']:g} kg; {p['periods_per_block']} periods per block; "
        f"f_r|threshold = {fmt(p['threshold_fr'], 'threshold_fr')} (Eq. 6).",
        "",
        *summary_lines(summary)[:1],
        "",
        "Per sweep: the bracketing drive levels, F0|threshold (the drive level where the "
        "stick fraction reaches 0; each sweep's method says whether it is interpolated or "
        "extrapolated) with its interval, the friction force f_r|threshold x F0|threshold "
        "(Eq. 21) with the interval that follows, beside the friction force read directly "
        "from F_r while sliding, and the measured maximum of e_d against theory (Eqs. 8, 9).",
        "",
        "| sweep | status | bracket drive (V) | bracket F0 (N) | F0\\|thr (N) | F0\\|thr interval (N) "
        "| friction (N) | friction interval (N) | direct friction (N) | e_d max | vs 4/pi "
        "| f_r opt | vs sqrt(2)/pi |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for sw in summary["sweeps"]:
        opt = sw.get("optimum") or {}
        out.append(
            f"| {_title(sw)} | {sw['status']} | {fmt_range(sw['drive_low'], sw['drive_high'], 'drive_v')} "
            f"| {fmt_range(sw['F0_low'], sw['F0_high'], 'F0_N')} | {fmt(sw['F0_threshold'], 'F0_N')} "
            f"| {_interval(sw, 'F0_threshold_lo_N', 'F0_threshold_hi_N', 'F0_N')} "
            f"| {fmt(sw['friction_N'], 'friction_N')} "
            f"| {_interval(sw, 'friction_lo_N', 'friction_hi_N', 'friction_N')} "
            f"| {fmt(sw['friction_N_direct_median'], 'friction_N')} "
            f"| {fmt(opt.get('e_d_max'), 'e_d')} | {_pct(opt.get('e_d_max_error_pct', math.nan))} "
            f"| {fmt(opt.get('f_r_opt'), 'f_r')} | {_pct(opt.get('f_r_opt_error_pct', math.nan))} |"
        )
    for sw in summary["sweeps"]:
        out += ["", f"## {_title(sw)}", ""]
        if sw["status"] != "transition":
            out.append(no_transition_note(sw))
            continue
        out.append(f"Method: {sw['method']}. Records on the wrong side of the split: "
                   f"{sw['misclassified']}.")
        for r in sw.get("relabelled", []):
            out.append(f"- relabelled: {r['file']} (F0 {fmt(r['F0_N'], 'F0_N')} N, {r['regime']}) "
                       f"taken as {r['as']}: {r['reason']}.")
        if sw.get("undecided"):
            out.append("Undecided records (no side taken): " + ", ".join(sw["undecided"]) + ".")
        gap = friction_gap(sw)
        if gap is not None and abs(gap) > FRICTION_GAP_WARN:
            out.append(f"**Note:** the Eq. 21 friction force ({fmt(sw['friction_N'], 'friction_N')} N) differs by "
                       f"{gap * 100:+.1f} % from the friction read directly from F_r while sliding "
                       f"({fmt(sw['friction_N_direct_median'], 'friction_N')} N). Eq. 6 holds for a sinusoidal force; "
                       "a force that is not a sine (shaker armature, back-EMF) moves the real "
                       "stick-slip threshold, and every f_r of this sweep carries that scale error "
                       "(`f_r_direct` in records.csv is the cross-check).")
        opt = sw.get("optimum")
        if opt:
            out.append(f"Maximum e_d {fmt(opt['e_d_max'], 'e_d')} at f_r {fmt(opt['f_r_opt'], 'f_r')} "
                       f"({opt['method']}); theory {fmt(opt['e_d_theory'], 'e_d')} at "
                       f"{fmt(opt['f_r_theory'], 'f_r')}. Friction-force phase lag at the optimum "
                       f"{fmt(opt['phase_friction_at_max_rad'], 'phase_rad')} rad "
                       f"(theory pi/4 = {fmt(opt['phase_theory_rad'], 'phase_rad')}).")
        out += ["", "Evidence near the threshold:", "",
                "| file | drive (V) | F0 (N) | side | regime | stick fraction (%) | s.e. (%) "
                "| confidence | min accel at crossing / peak | implied friction (N) | used |",
                "|---|---|---|---|---|---|---|---|---|---|---|"]
        for e in sw["evidence"]:
            out.append(f"| {e['file']} | {fmt(e['drive_v'], 'drive_v')} | {fmt(e['F0_N'], 'F0_N')} "
                       f"| {e['side']} | {e['regime']} | {fmt(e['stick_fraction'], 'stick_fraction')} "
                       f"| {fmt(e.get('stick_fraction_se'), 'stick_fraction_se')} "
                       f"| {fmt(e['confidence'], 'confidence')} "
                       f"| {fmt(e['crossing_accel'], 'crossing_accel')} "
                       f"| {fmt(e['implied_friction_N'], 'implied_friction_N')} "
                       f"| {'yes' if e.get('used') else 'no'} |")
    drops = summary.get("drop_log", [])
    out += ["", "## Record status", "", *(status_table(summary) or ["No status recorded."])]
    undecided = summary.get("undecided_records", [])
    if undecided:
        out += ["", "## Undecided regimes", "",
                "Processed (status ok) but neither stick-slip nor continuous: they take no side "
                "in their sweep's threshold.", "", "| file | reason |", "|---|---|"]
        out += [f"| {u['file']} | {u['reason']} |" for u in undecided]
        out += ["", *(f"- `{code}`: {text}" for code, text in UNDECIDED_REASONS.items())]
    out += ["", "## Drop log", ""]
    out += [f"- {d['file']}: {d['reason']}" for d in drops] or ["Nothing was dropped."]
    return "\n".join(out) + "\n"
