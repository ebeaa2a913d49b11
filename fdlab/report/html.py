"""``report.html``: the threshold report of a processed run as one self-contained page.

Everything is in the one file: the figures are embedded as base64 PNG (``data:`` URIs),
the style sheet is inline, there is no script and no reference to any other file or to
the network, so the page can be mailed, archived or opened offline. Content, in order:

* the provenance: fdlab version, the input run file and its SHA-256, the command, the
  date, the processing parameters;
* the threshold table: per sweep the bracket, F0|threshold (with its interval where the
  summary has one), the Eq. 21 and the direct friction force, the measured e_d maximum
  and optimum f_r against theory (Eqs. 6, 8, 9, 21);
* per series and frequency: the plots (Figs. 9-11 and the hysteresis loops, measured and,
  where a scene was given, simulated), then per
  sweep the method and the evidence records near the threshold;
* the campaign plots (Fig. 12 per series, Figs. 10/11 composites per frequency, Fig. 8);
* the records that were rejected or left undecided, with their reasons, and the drop log.

Numbers are printed with :func:`fdlab.report.numbers.fmt` (one precision per quantity,
the same as ``threshold.md``). Rendered with jinja2 from ``fdlab/data/report/report.html.j2``
(package data) with autoescaping on, so a file name or a label with ``<`` or ``&`` in it
cannot break the page.
"""

from __future__ import annotations

import base64
import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

from fdlab.processing.status import STATUS_CODES, UNDECIDED_REASONS, status_code
from fdlab.report.numbers import fmt, fmt_range

#: the template, package data
TEMPLATE = Path(__file__).resolve().parents[1] / "data" / "report" / "report.html.j2"

#: plot file stem -> (group, caption). ``{s}`` series, ``{f}`` frequency. Stems are those
#: of :mod:`fdlab.plots.process_plots`; a PNG of another name is shown under "Other plots".
_PLOT_NAMES = (  # first match wins: ed_all_13Hz is the composite, not series "all"
    (re.compile(r"^ed_all_(?P<f>[0-9p]+)Hz$"), "frequency",
     "All series at one frequency (cf. Figs. 10, 11)"),
    (re.compile(r"^ed_(?P<s>.+)_(?P<f>[0-9p]+)Hz$"), "sweep",
     "e_d against f_r, both directions, over the analytical Coulomb curve (cf. Figs. 10, 11)"),
    (re.compile(r"^time_(?P<s>.+)_(?P<f>[0-9p]+)Hz$"), "sweep",
     "Measured signals of four records of the up sweep, in the reference scales F0, "
     "v0 = F0/(m w), x0 = v0/w and the period T (cf. Fig. 9)"),
    (re.compile(r"^loops_simulated_(?P<s>.+)_(?P<f>[0-9p]+)Hz$"), "sweep",
     "Measured hysteresis loops (solid) of the four records of Fig. 9 against the loops the "
     "given scene simulates at their drive levels (dashed), both in the record's F0 and x0; "
     "the titles give both loop areas E_d (Eq. 19)"),
    (re.compile(r"^loops_(?P<s>.+)_(?P<f>[0-9p]+)Hz$"), "sweep",
     "Hysteresis loops F_r/F0 against x/x0 of every record of the up sweep (Eq. 18); "
     "the area of a loop is its e_d"),
    (re.compile(r"^ed_(?P<s>.+)_all$"), "series",
     "All frequencies of one series (cf. Fig. 12)"),
    (re.compile(r"^calibration(_(?P<s>.+))?$"), "calibration",
     "F0 against the drive voltage: the shaker calibration (cf. Fig. 8)"),
)


def _hz_key(text: str | None) -> float | None:
    return None if text is None else float(text.replace("p", "."))


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def classify_plots(files: Iterable[Path]) -> list[dict]:
    """The PNG plots among ``files`` with their group, series, frequency and caption."""
    out = []
    for p in files:
        p = Path(p)
        if p.suffix.lower() != ".png":
            continue
        entry = {"path": p, "name": p.name, "group": "other", "series": None,
                 "excitation_hz": None, "caption": p.stem}
        for regex, group, caption in _PLOT_NAMES:
            m = regex.match(p.stem)
            if m:
                d = m.groupdict()
                entry.update(group=group, series=d.get("s"), caption=caption,
                             excitation_hz=_hz_key(d.get("f")))
                break
        out.append(entry)
    return out


def _param(key: str, value) -> str:
    """A processing parameter: in its quantity's format where it has one."""
    try:
        return fmt(value, key) if isinstance(value, float) else str(value)
    except KeyError:
        return f"{value:g}" if isinstance(value, float) else str(value)


def _title(sw: dict) -> str:
    return f"series {sw['series']}, {fmt(sw['excitation_hz'], 'excitation_hz')} Hz, {sw['direction']}"


def _with_interval(sw: dict, value: str, quantity: str) -> str:
    """``value`` followed by its interval ``[lo, hi]`` where the sweep has one
    (``<value>_lo_N`` / ``<value>_hi_N`` or ``<value>_lo`` / ``<value>_hi``)."""
    base = value[:-2] if value.endswith("_N") else value
    for lo_key, hi_key in ((f"{base}_lo_N", f"{base}_hi_N"), (f"{base}_lo", f"{base}_hi")):
        if lo_key in sw and hi_key in sw:
            return (f"{fmt(sw.get(value), quantity)} "
                    f"[{fmt(sw[lo_key], quantity)}, {fmt(sw[hi_key], quantity)}]")
    return fmt(sw.get(value), quantity)


def threshold_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the threshold table: one row per sweep, every number formatted."""
    header = ["sweep", "status", "records", "bracket drive (V)", "bracket F0 (N)",
              "F0|threshold (N)", "friction, Eq. 21 (N)", "friction, direct (N)",
              "e_d max", "vs 4/pi", "f_r opt", "vs sqrt(2)/pi"]
    rows = []
    for sw in summary["sweeps"]:
        opt = sw.get("optimum") or {}
        rows.append([
            _title(sw), sw["status"], fmt(sw.get("n_records"), "count"),
            fmt_range(sw.get("drive_low"), sw.get("drive_high"), "drive_v"),
            fmt_range(sw.get("F0_low"), sw.get("F0_high"), "F0_N"),
            _with_interval(sw, "F0_threshold", "F0_threshold"),
            _with_interval(sw, "friction_N", "friction_N"),
            fmt(sw.get("friction_N_direct_median"), "friction_N"),
            fmt(opt.get("e_d_max"), "e_d"), fmt(opt.get("e_d_max_error_pct"), "error_pct", True),
            fmt(opt.get("f_r_opt"), "f_r"), fmt(opt.get("f_r_opt_error_pct"), "error_pct", True),
        ])
    return header, rows


_EVIDENCE_COLUMNS = (
    ("file", "file", None), ("drive (V)", "drive_v", "drive_v"), ("F0 (N)", "F0_N", "F0_N"),
    ("side", "side", None), ("regime", "regime", None),
    ("stick fraction (%)", "stick_fraction", "stick_fraction"),
    ("confidence", "confidence", "confidence"),
    ("min accel at crossing / peak", "crossing_accel", "crossing_accel"),
    ("implied friction (N)", "implied_friction_N", "implied_friction_N"),
)


def evidence_table(sw: dict) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the records near a sweep's threshold."""
    header = [h for h, _, _ in _EVIDENCE_COLUMNS]
    rows = [[fmt(e.get(k), q) if q else str(e.get(k, "")) for _, k, q in _EVIDENCE_COLUMNS]
            for e in sw.get("evidence", [])]
    return header, rows


def _sweep_notes(sw: dict) -> list[str]:
    from fdlab.processing.report import FRICTION_GAP_WARN, friction_gap, no_transition_note

    if sw["status"] != "transition":
        return [no_transition_note(sw)]
    notes = [f"Method: {sw.get('method', '')}. Records on the wrong side of the split: "
             f"{sw.get('misclassified', 0)}."]
    gap = friction_gap(sw)
    if gap is not None and abs(gap) > FRICTION_GAP_WARN:
        notes.append(f"Note: the Eq. 21 friction force differs by {gap * 100:+.1f} % from the "
                     "friction read directly from F_r while sliding: a force that is not a "
                     "sine moves the real stick-slip threshold, and every f_r of this sweep "
                     "carries that scale error.")
    opt = sw.get("optimum")
    if opt:
        notes.append(f"Maximum e_d {fmt(opt['e_d_max'], 'e_d')} at f_r {fmt(opt['f_r_opt'], 'f_r')} "
                     f"({opt.get('method', '')}); theory {fmt(opt['e_d_theory'], 'e_d')} at "
                     f"{fmt(opt['f_r_theory'], 'f_r')}. Friction-force phase lag at the maximum "
                     f"{fmt(opt.get('phase_friction_at_max_rad'), 'phase_rad', True)} (theory "
                     f"pi/4 = {fmt(opt.get('phase_theory_rad'), 'phase_rad', True)}).")
    return notes


def _text(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return str(x)


def rejected_records(records, drop_log: Sequence[dict]) -> list[dict]:
    """Records not ``ok`` or with an undecided regime: file, sweep, drive, status, meaning
    and the drop-log details of that file."""
    if records is None or len(records) == 0:
        return []
    details: dict[str, list[str]] = {}
    for d in drop_log:
        details.setdefault(str(d.get("file")), []).append(str(d.get("reason")))
    out = []
    cols = records.columns
    for row in records.itertuples(index=False):
        r = dict(zip(cols, row, strict=True))
        status = _text(r.get("status"))
        reason = _text(r.get("regime_reason"))
        if status == "ok" and not reason.startswith("undecided"):
            continue
        if status == "ok":
            code = reason.split(":")[1].strip() if ":" in reason else reason
            meaning = UNDECIDED_REASONS.get(code, "")
            what = reason
        else:
            code = status_code(status)
            meaning = STATUS_CODES.get(code, "not a status of this fdlab")
            what = status
        out.append({
            "file": _text(r.get("file")),
            "sweep": f"{_text(r.get('series'))}, {fmt(r.get('excitation_hz'), 'excitation_hz')} Hz, "
                     f"{_text(r.get('direction'))}",
            "drive": fmt(r.get("drive_v"), "drive_v"),
            "status": what, "meaning": meaning,
            "details": "; ".join(d for d in details.get(_text(r.get("file")), []) if d != status),
        })
    return out


def _scene_text(scene) -> str:
    """The provenance line of the simulated loops' scene."""
    if scene is None:
        return "none given (no simulated loops; fdlab process --scene adds them)"
    import hashlib

    try:
        digest = f", SHA-256 {hashlib.sha256(Path(scene.path).read_bytes()).hexdigest()}"
    except OSError:
        digest = ""
    return f"{scene.path}{digest}; series {', '.join(s.name for s in scene.series)}"


def build_context(summary: dict, records=None, plot_files: Iterable[Path] = (),
                  command: str | None = None, scene=None) -> dict:
    """Everything the template shows, as strings, lists and dicts (no numbers left to
    format in the template). ``scene``: the scene of the simulated loops, or None."""
    plots = classify_plots(plot_files)
    for p in plots:
        p["src"] = _data_uri(p["path"])
    groups: dict[tuple, dict] = {}
    for sw in summary["sweeps"]:
        key = (str(sw["series"]), float(sw["excitation_hz"]))
        g = groups.setdefault(key, {
            "id": f"sweep-{key[0]}-{fmt(key[1], 'excitation_hz')}Hz".replace(".", "p"),
            "title": f"Series {key[0]}, {fmt(key[1], 'excitation_hz')} Hz",
            "plots": [], "sweeps": []})
        header, rows = evidence_table(sw)
        g["sweeps"].append({"title": _title(sw), "status": sw["status"], "notes": _sweep_notes(sw),
                            "evidence_header": header, "evidence_rows": rows})
    for p in plots:
        if p["group"] == "sweep":
            key = (p["series"], p["excitation_hz"])
            if key in groups:
                groups[key]["plots"].append(p)
                continue
            p["group"] = "other"
    header, rows = threshold_table(summary)
    p = summary.get("parameters", {})
    inp = summary.get("input", {})
    counts = summary.get("status_counts", {})
    return {
        "title": f"fdlab threshold report: {Path(str(inp.get('path', ''))).name}",
        "provenance": [
            ("fdlab version", str(summary.get("fdlab_version", ""))),
            ("input run file", str(inp.get("path", ""))),
            ("input SHA-256", str(inp.get("sha256", ""))),
            ("command", command or "not recorded (written from Python)"),
            ("scene of the simulated loops", _scene_text(scene)),
            ("processed (UTC)", str(summary.get("created_utc", ""))),
            ("sledge mass", fmt(p.get("sledge_mass_kg"), "sledge_mass_kg", True)),
            ("periods per block", str(p.get("periods_per_block", ""))),
            ("f_r|threshold (Eq. 6)", fmt(p.get("threshold_fr"), "threshold_fr")),
            ("parameters", ", ".join(f"{k} = {_param(k, v)}" for k, v in p.items())),
        ],
        "counts": (f"{summary['n_records']} records: {summary['n_ok']} processed, "
                   f"{summary['n_rejected']} rejected; regimes "
                   + ", ".join(f"{k} {v}" for k, v in summary.get("regimes", {}).items())),
        "status_rows": [(k or "(unknown)", str(v), STATUS_CODES.get(k, "not a status of this fdlab"))
                        for k, v in counts.items()],
        "threshold_header": header, "threshold_rows": rows,
        "groups": [groups[k] for k in sorted(groups)],
        "series_plots": [q for q in plots if q["group"] == "series"],
        "frequency_plots": [q for q in plots if q["group"] == "frequency"],
        "calibration_plots": [q for q in plots if q["group"] == "calibration"],
        "other_plots": [q for q in plots if q["group"] == "other"],
        "n_plots": len(plots),
        "rejected": rejected_records(records, summary.get("drop_log", [])),
        "drop_log": [(str(d.get("file", "")), str(d.get("reason", "")))
                     for d in summary.get("drop_log", [])],
    }


def render_html(summary: dict, records=None, plot_files: Iterable[Path] = (),
                command: str | None = None, scene=None) -> str:
    """The page (see the module docstring) as a string."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE.parent)),
                             autoescape=True, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    return env.get_template(TEMPLATE.name).render(
        **build_context(summary, records, plot_files, command, scene))


def write_report(folder: str | Path, summary: dict, records=None,
                 plot_files: Iterable[Path] = (), command: str | None = None,
                 scene=None) -> Path:
    """Write ``folder/report.html`` atomically (:func:`fdlab.atomic.write_text_atomic`)."""
    from fdlab.atomic import write_text_atomic

    return write_text_atomic(Path(folder) / "report.html",
                             render_html(summary, records, plot_files, command, scene))
