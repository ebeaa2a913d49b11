"""Compare-to-theory plots of a processed campaign (the paper's Figs. 9-12).

* ``ed_<series>_<f>Hz.png``: e_d against f_r of one series and frequency, over the
  analytical Coulomb curve; marker shape for increasing / decreasing force, colour for
  stick-slip / continuous sliding (Figs. 10, 11);
* ``ed_<series>_all.png``: all frequencies of a series, one panel each (Fig. 12);
* ``time_<series>_<f>Hz.png``: force and acceleration, velocity and displacement of four
  records of the up sweep: deep in stick-slip, the last stick-slip and the first
  continuous record at the threshold, and the record at the maximum of e_d (Fig. 9).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from fdlab import theory
from fdlab.plots.figure import new_figure, save_figure
from fdlab.runfile.results import read_snippet

_REGIME_COLOUR = {"stick-slip": "tab:red", "continuous": "tab:blue", "stick": "0.4"}
# up = increasing drive = decreasing f_r (the paper's "decreasing normalised friction force")
_DIRECTION_MARKER = {"up": ("v", "increasing F0 (f_r falling)"),
                     "down": ("^", "decreasing F0 (f_r rising)")}


def _save(fig, path: Path, pdf: bool) -> list[Path]:
    return [save_figure(fig, p) for p in [path] + ([path.with_suffix(".pdf")] if pdf else [])]


def _hz(f: float) -> str:
    return f"{f:g}".replace(".", "p")


def _ed_axes(ax, sub: pd.DataFrame, legend: bool = True) -> None:
    f = np.linspace(0.0, 1.1, 500)
    ax.plot(f, theory.coulomb_ed(f), "k-", lw=1.3, label="Coulomb, analytical")
    ax.axvline(theory.THRESHOLD, color="0.7", lw=0.8, ls=":")
    ax.plot([theory.F_OPT], [theory.ED_MAX], "k+", ms=10, mew=1.2, label="theory optimum")
    scaled = sub[np.isfinite(sub["f_r"].astype(float))]
    for direction, (marker, dlabel) in _DIRECTION_MARKER.items():
        for regime, colour in _REGIME_COLOUR.items():
            sel = scaled[(scaled["direction"] == direction) & (scaled["regime"] == regime)]
            if len(sel):
                ax.plot(sel["f_r"], sel["e_d"], marker, color=colour, ms=6,
                        mfc=colour if regime == "stick-slip" else "none", mew=1.2,
                        label=f"{dlabel}, {regime}")
    unscaled = sub[~np.isfinite(sub["f_r"].astype(float))]
    if len(unscaled):
        dirs = ", ".join(sorted(set(unscaled["direction"])))
        ax.text(0.98, 0.03, f"not shown: {dirs} sweep without a visible\ntransition (f_r unscaled)",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.3")
    ax.set_xlim(0, 1.1)
    top = float(np.nanmax(scaled["e_d"])) if len(scaled) else 0.0
    ax.set_ylim(0, max(1.5, 1.08 * top))
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


def plot_ed_frequency(sub: pd.DataFrame, path: Path, title: str, pdf: bool = False) -> list[Path]:
    """e_d against f_r of one series and frequency, both directions (Figs. 10, 11)."""
    fig = new_figure((8.6, 4.4), 120)
    ax = fig.subplots()
    _ed_axes(ax, sub)
    ax.set_xlabel(r"normalised friction force $f_r$ (Eq. 21)")
    ax.set_ylabel(r"normalised energy dissipation $e_d$ (Eq. 10)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, pdf)


def plot_ed_series(series_table: pd.DataFrame, path: Path, series: str, pdf: bool = False) -> list[Path]:
    """All frequencies of one series, one panel each (Fig. 12)."""
    freqs = sorted(series_table["excitation_hz"].unique())
    ncol = min(3, len(freqs))
    nrow = math.ceil(len(freqs) / ncol)
    fig = new_figure((4.2 * ncol, 3.4 * nrow), 110)
    axes = fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)
    for k, (ax, f) in enumerate(zip(axes.flat, freqs, strict=False)):
        _ed_axes(ax, series_table[series_table["excitation_hz"] == f], legend=False)
        ax.set_title(f"({chr(97 + k)}) {f:g} Hz", fontsize=9)
    for ax in list(axes.flat)[len(freqs):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(r"$f_r$")
    for ax in axes[:, 0]:
        ax.set_ylabel(r"$e_d$")
    fig.suptitle(f"Series {series}: normalised energy dissipation against normalised friction force",
                 fontsize=10)
    handles, labels = {}, {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
            labels[lab] = lab
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.legend(list(handles.values()), list(labels), loc="lower center", ncol=3, fontsize=7,
               frameon=False)
    return _save(fig, path, pdf)


def choose_time_records(sweep: pd.DataFrame) -> list[str]:
    """Up to four records of a sweep for Fig. 9, in increasing drive order (see module doc)."""
    s = sweep[sweep["status"] == "ok"].sort_values("F0_N")
    if s.empty:
        return []
    picks = [s["file"].iloc[0]]
    ss = s[s["regime"] != "continuous"]
    cs = s[s["regime"] == "continuous"]
    if len(ss):
        picks.append(ss["file"].iloc[-1])
    if len(cs):
        picks.append(cs["file"].iloc[0])
        picks.append(cs.loc[cs["e_d"].idxmax(), "file"])
    out = []
    for p in picks:
        if p not in out:
            out.append(p)
    return out


def plot_time_records(rows: pd.DataFrame, snippets: dict[str, dict[str, np.ndarray]], path: Path,
                      title: str, pdf: bool = False) -> list[Path]:
    """Force and acceleration, velocity and displacement of a few records (Fig. 9)."""
    n = len(rows)
    fig = new_figure((3.3 * n, 5.2), 110)
    axes = fig.subplots(2, n, squeeze=False)
    for k, (_, row) in enumerate(rows.iterrows()):
        sn = snippets[row["file"]]
        t = sn["t"]
        top, bottom = axes[0, k], axes[1, k]
        top.plot(t, sn["force"], color="tab:blue", lw=1.0)
        top.set_ylabel("force (N)", color="tab:blue", fontsize=8)
        acc = top.twinx()
        acc.plot(t, sn["acceleration"], color="tab:orange", lw=0.9)
        acc.set_ylabel("acceleration (m/s$^2$)", color="tab:orange", fontsize=8)
        acc.tick_params(labelsize=7)
        bottom.plot(t, 1e3 * sn["velocity"], color="tab:green", lw=1.0)
        bottom.axhline(0, color="0.6", lw=0.6)
        bottom.set_ylabel("velocity (mm/s)", color="tab:green", fontsize=8)
        if "displacement" in sn:
            disp = bottom.twinx()
            disp.plot(t, 1e3 * sn["displacement"], color="tab:purple", lw=0.9, ls="--")
            disp.set_ylabel("displacement (mm)", color="tab:purple", fontsize=8)
            disp.tick_params(labelsize=7)
        bottom.set_xlabel("time from block start (s)", fontsize=8)
        top.set_title(f"({chr(97 + k)}) {row['drive_v']:g} V: {row['regime']}\n"
                      f"F0 = {row['F0_N']:.3g} N, stick {100 * row['stick_fraction']:.0f} %",
                      fontsize=8)
        for ax in (top, bottom):
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, pdf)


def make_all_plots(out_dir: Path, table: pd.DataFrame, results_h5: Path,
                   pdf: bool = False) -> list[Path]:
    """All plots of a processed campaign into ``out_dir/plots``; returns the files.

    ``table`` is the records table (``ProcessResult.records`` or
    :func:`fdlab.runfile.results.read_results_table`), ``results_h5`` the results file
    holding the snippets of the time plots.
    """
    plots = Path(out_dir) / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    ok = table[table["status"] == "ok"]
    for series, st in ok.groupby("series", sort=True):
        for f, sf in st.groupby("excitation_hz", sort=True):
            files += plot_ed_frequency(sf, plots / f"ed_{series}_{_hz(f)}Hz.png",
                                       f"Series {series}, {f:g} Hz", pdf)
            up = sf[sf["direction"] == "up"]
            names = choose_time_records(up if len(up) else sf)
            snippets = {n: read_snippet(results_h5, n) for n in names}
            names = [n for n in names if snippets[n] is not None]
            if names:
                rows = sf.set_index("file").loc[names].reset_index()
                files += plot_time_records(rows, snippets, plots / f"time_{series}_{_hz(f)}Hz.png",
                                           f"Series {series}, {f:g} Hz: measured signals (cf. Fig. 9)",
                                           pdf)
        files += plot_ed_series(st, plots / f"ed_{series}_all.png", str(series), pdf)
    return files
