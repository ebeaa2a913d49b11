"""Compare-to-theory plots of a processed campaign (the paper's Figs. 8-12).

Per series and frequency:

* ``ed_<series>_<f>Hz.png``: e_d against f_r, both directions, over the analytical
  Coulomb curve, with error bars from the scatter of the per-period values (+-1 s.d. of
  E_d and F0 propagated through Eqs. 10 and 21); marker shape for increasing /
  decreasing force, colour for stick-slip / continuous sliding, the threshold
  f_r = 0.537 (Eq. 6) in the legend;
* ``time_<series>_<f>Hz.png``: force and acceleration, velocity and displacement of four
  records of the up sweep: deep in stick-slip, the last stick-slip and the first
  continuous record at the threshold, and the record at the maximum of e_d (Fig. 9);
* ``loops_<series>_<f>Hz.png``: the hysteresis loop F_r = F - m a (Eq. 18) against the
  displacement x of every record of the sweep, coloured by F0 (records without a
  displacement channel have no loop);
* ``loops_simulated_<series>_<f>Hz.png`` (only where a scene is given, ``fdlab process
  --scene``): the measured loop of each record of Fig. 9 beside the loop the scene
  simulates at its drive level (:mod:`fdlab.report.simulated`), with both E_d.

Per series, ``ed_<series>_all.png``: all its frequencies, one panel each (Fig. 12); per
frequency, ``ed_all_<f>Hz.png``: all series, one panel each (Figs. 10, 11); for the
campaign, ``calibration.png``: F0 against the drive voltage per frequency, the shaker
calibration (Fig. 8).

Every figure is a :class:`matplotlib.figure.Figure` built by a ``*_figure`` function that
returns it. Speed: ``fdlab process`` draws dozens of figures, and most of their cost was
matplotlib laying them out (``tight_layout`` measures every tick label) and creating
axes and ticks. Here axes have fixed positions (no layout engine), and
:func:`make_all_plots` keeps one figure per layout and redraws only its data artists
(the axes, their ticks and the static theory curve are reused), in a pool of worker
processes when there are enough figures to share.
"""

from __future__ import annotations

import gc
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from fdlab import theory
from fdlab.plots.blit import Blitter
from fdlab.plots.figure import new_figure, save_figure
from fdlab.report.numbers import fmt
from fdlab.runfile.results import read_snippets, sledge_mass

_REGIME_COLOUR = {"stick-slip": "tab:red", "continuous": "tab:blue", "stick": "0.4",
                  "undecided": "tab:olive"}
# up = increasing drive = decreasing f_r (the paper's "decreasing normalised friction force")
_DIRECTION_MARKER = {"up": ("v", "increasing F0 (f_r falling)"),
                     "down": ("^", "decreasing F0 (f_r rising)")}
#: artists with this gid survive :func:`_clear` (the theory curve, the threshold line)
_STATIC = "fdlab-static"
THRESHOLD_LABEL = f"threshold f_r = {theory.THRESHOLD:.3f} (Eq. 6)"


def _hz(f: float) -> str:
    return f"{f:g}".replace(".", "p")


# --------------------------------------------------------------------------- helpers

def _dynamic(fig, artists) -> None:
    """Register ``artists`` as the data of ``fig`` (removed at the next redraw)."""
    fig._fdlab_dynamic.extend(artists)


def _start(fig, kind: str, make) -> object:
    """``fig`` when it is a figure of ``kind`` (its data artists removed), else ``make()``.

    A figure made here carries ``_fdlab_dynamic`` (its data artists, replaced per plot)
    and ``_fdlab_slots`` (texts such as titles that stay and change their string).
    """
    if fig is None or getattr(fig, "_fdlab_kind", "") != kind:
        fig = make()
        fig._fdlab_kind = kind
        fig._fdlab_dynamic = []
        fig._fdlab_slots = getattr(fig, "_fdlab_slots", [])
        return fig
    for a in fig._fdlab_dynamic:
        a.remove()
    fig._fdlab_dynamic = []
    return fig


def _slot(fig, text):
    """Register the Text ``text`` as a slot of ``fig`` (see :func:`_start`)."""
    if not hasattr(fig, "_fdlab_slots"):
        fig._fdlab_slots = []
    fig._fdlab_slots.append(text)
    return text


def _title_slot(fig, ax, fontsize: float):
    """An empty title of ``ax`` as a slot: a plain text at a fixed place above the axes
    (an Axes title moves itself when drawn empty, so it cannot be drawn later alone)."""
    return _slot(fig, ax.text(0.5, 1.015, "", transform=ax.transAxes, ha="center",
                              va="bottom", fontsize=fontsize, clip_on=False))


def _panel_slots(fig, axes, titled, fontsize: float, w: float, h: float):
    """``fig`` with its panel ``axes`` kept, a title slot above each of ``titled`` and a
    figure title slot at the top left (``w`` x ``h`` inches): the frame of Figs. 9 and
    of the simulated loops."""
    fig._fdlab_axes = axes
    fig._fdlab_titles = [_title_slot(fig, ax, fontsize) for ax in titled]
    fig._fdlab_suptitle = _slot(fig, fig.text(0.6 / w, 1 - 0.3 / h, "", fontsize=10,
                                              va="center"))
    return fig


def dynamic_artists(fig) -> list:
    """The artists of ``fig`` that change from one plot to the next, for
    :class:`fdlab.plots.blit.Blitter`: the data (error bars as their lines) and the slots."""
    from matplotlib.container import Container

    out = []
    for a in fig._fdlab_dynamic:
        out.extend(a.get_children() if isinstance(a, Container) else [a])
    return out + list(fig._fdlab_slots)


def _ed_errors(sub: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(f_r, e_d) error bars, +-1 s.d. of the per-period values: e_d ~ E_d / F0^2
    (Eq. 10) and f_r ~ 1 / F0 (Eq. 21, the sweep's friction force fixed)."""
    e_d = sub["e_d"].to_numpy(float)
    f_r = sub["f_r"].to_numpy(float)
    with np.errstate(all="ignore"):
        rel_F0 = np.abs(sub["F0_std_N"].to_numpy(float) / sub["F0_N"].to_numpy(float))
        rel_Ed = np.abs(sub["Ed_std_J"].to_numpy(float) / sub["Ed_J"].to_numpy(float))
        yerr = np.abs(e_d) * np.hypot(rel_Ed, 2 * rel_F0)
        xerr = np.abs(f_r) * rel_F0
    return np.nan_to_num(xerr), np.nan_to_num(yerr)


#: e_d axis range of the e_d against f_r plots: fixed, so that their axes are drawn once
#: (:class:`fdlab.plots.blit.Blitter`); a point above it is drawn at the edge, marked
ED_TOP = 1.6


def _ed_static(ax) -> None:
    """The theory on an e_d against f_r axes: the Coulomb curve (Eq. 7), its optimum
    (Eqs. 8, 9) and the threshold (Eq. 6), all in the legend."""
    f = np.linspace(0.0, 1.1, 500)
    ax.plot(f, theory.coulomb_ed(f), "k-", lw=1.3, label="Coulomb, analytical")
    ax.axvline(theory.THRESHOLD, color="0.45", lw=0.9, ls=":", label=THRESHOLD_LABEL)
    ax.plot([theory.F_OPT], [theory.ED_MAX], "k+", ms=10, mew=1.2, label="theory optimum")
    ax.set_xlim(0, 1.1)
    ax.set_ylim(0, ED_TOP)
    ax.grid(alpha=0.3)


def _ed_legend_handles() -> tuple[list, list]:
    """The legend of the e_d plots, the same for every plot: theory, then marker shape
    for the direction and colour for the regime."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="k", lw=1.3),
               Line2D([], [], color="0.45", lw=0.9, ls=":"),
               Line2D([], [], color="k", marker="+", ms=10, mew=1.2, ls="")]
    labels = ["Coulomb, analytical", THRESHOLD_LABEL, "theory optimum"]
    for marker, dlabel in _DIRECTION_MARKER.values():
        handles.append(Line2D([], [], color="k", marker=marker, ls="", mfc="none", ms=6))
        labels.append(dlabel)
    for regime in ("stick-slip", "continuous", "undecided"):
        colour = _REGIME_COLOUR[regime]
        handles.append(Line2D([], [], color=colour, marker="o", ls="", ms=6,
                              mfc=colour if regime == "stick-slip" else "none"))
        labels.append(regime + (" (filled)" if regime == "stick-slip" else ""))
    return handles, labels


_ERRORBAR_NOTE = "error bars: +-1 s.d. over the periods"


def _points_with_bars(ax, x: np.ndarray, y: np.ndarray, xerr: np.ndarray, yerr: np.ndarray,
                      marker: str, colour: str, face: str) -> list:
    """Markers at (``x``, ``y``) with +-``xerr`` / +-``yerr`` bars, no caps: what
    ``Axes.errorbar`` draws, as two artists (the bars one collection) instead of its
    container of per-direction collections, which cost most of building a plot."""
    from matplotlib.collections import LineCollection

    xy = np.column_stack([x, y])
    dx = np.column_stack([xerr, np.zeros_like(xerr)])
    dy = np.column_stack([np.zeros_like(yerr), yerr])
    segments = np.concatenate([np.stack([xy - dx, xy + dx], axis=1)[xerr > 0],
                               np.stack([xy - dy, xy + dy], axis=1)[yerr > 0]])
    lines = LineCollection(segments, colors=colour, linewidths=0.8, zorder=2)
    ax.add_collection(lines, autolim=False)
    (points,) = ax.plot(x, y, marker, color=colour, ms=6, mfc=face, mew=1.2, ls="",
                        zorder=2.1)
    return [lines, points]


def _ed_data(ax, sub: pd.DataFrame) -> list:
    """The records of ``sub`` on an e_d against f_r axes, with error bars; the artists."""
    out = []
    scaled = sub[np.isfinite(sub["f_r"].astype(float))]
    xerr_all, yerr_all = _ed_errors(scaled)
    direction = scaled["direction"].to_numpy()
    regime = scaled["regime"].to_numpy()
    f_r = scaled["f_r"].to_numpy(float)
    e_d = np.minimum(scaled["e_d"].to_numpy(float), ED_TOP * 0.995)
    for d, (marker, _) in _DIRECTION_MARKER.items():
        for r, colour in _REGIME_COLOUR.items():
            sel = (direction == d) & (regime == r)
            if sel.any():
                out.extend(_points_with_bars(ax, f_r[sel], e_d[sel], xerr_all[sel],
                                             yerr_all[sel], marker, colour,
                                             colour if r == "stick-slip" else "none"))
    unscaled = sub[~np.isfinite(sub["f_r"].astype(float))]
    if len(unscaled):
        dirs = ", ".join(sorted(set(unscaled["direction"])))
        out.append(ax.text(0.98, 0.03, f"not shown: {dirs} sweep without a visible\n"
                           "transition (f_r unscaled)", transform=ax.transAxes, ha="right",
                           va="bottom", fontsize=7, color="0.3"))
    return out


def _legend_handles(axes) -> tuple[list, list]:
    handles: dict[str, object] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    return list(handles.values()), list(handles)


# --------------------------------------------------------------------------- figures

def ed_frequency_figure(sub: pd.DataFrame, title: str, fig=None):
    """e_d against f_r of one series and frequency, both directions (Figs. 10, 11 panel).

    ``fig`` is a figure this function made before: it is redrawn with the new data (its
    axes, ticks, theory and legend kept).
    """
    def make():
        f = new_figure((8.6, 4.4), 120)
        ax = f.add_axes((0.075, 0.12, 0.53, 0.8))
        _ed_static(ax)
        ax.set_xlabel(r"normalised friction force $f_r$ (Eq. 21)")
        ax.set_ylabel(r"normalised energy dissipation $e_d$ (Eq. 10)")
        ax.legend(*_ed_legend_handles(), fontsize=7, loc="upper left",
                  bbox_to_anchor=(1.02, 1.0), borderaxespad=0, title=_ERRORBAR_NOTE,
                  title_fontsize=7)
        f._fdlab_title = _title_slot(f, ax, 10)
        return f

    fig = _start(fig, "ed_frequency", make)
    _dynamic(fig, _ed_data(fig.axes[0], sub))
    fig._fdlab_title.set_text(title)
    return fig


def _grid(n: int) -> tuple[int, int]:
    ncol = 2 if n == 4 else min(3, n)
    return math.ceil(n / ncol), ncol


def ed_panels_figure(panels: Sequence[tuple[str, pd.DataFrame]], title: str, fig=None):
    """One e_d against f_r panel per entry of ``panels`` ((label, records)), sharing the
    axes: Fig. 12 (one series, its frequencies) or Figs. 10/11 (one frequency, its series)."""
    n = len(panels)
    nrow, ncol = _grid(n)

    def make():
        w, h = 4.2 * ncol, 3.3 * nrow + 1.3
        f = new_figure((w, h), 110)
        axes = f.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)
        # fixed margins in inches (no layout engine): title above, legend below
        f.subplots_adjust(left=0.6 / w, right=1 - 0.15 / w, top=1 - 0.55 / h,
                          bottom=1.35 / h, wspace=0.08, hspace=0.25)
        for k, ax in enumerate(axes.flat):
            _ed_static(ax)
            ax.set_visible(k < n)
        for ax in axes[-1]:
            ax.set_xlabel(r"$f_r$")
        for ax in axes[:, 0]:
            ax.set_ylabel(r"$e_d$")
        f.legend(*_ed_legend_handles(), loc="lower center", ncol=4, fontsize=7, frameon=False,
                 title=_ERRORBAR_NOTE, title_fontsize=7)
        f._fdlab_titles = [_title_slot(f, ax, 9) for ax in axes.flat]
        f._fdlab_suptitle = _slot(f, f.suptitle("", fontsize=10))
        return f

    fig = _start(fig, f"ed_panels_{n}", make)
    axes = fig.axes
    for k in range(n):
        label, sub = panels[k]
        _dynamic(fig, _ed_data(axes[k], sub))
        fig._fdlab_titles[k].set_text(f"({chr(97 + k)}) {label}")
    fig._fdlab_suptitle.set_text(title)
    return fig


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


def normalised_signals(sn: dict[str, np.ndarray], F0: float, f_hz: float,
                       mass: float) -> dict[str, np.ndarray]:
    """A snippet in the paper's reference scales: t / T, F / F0, m a / F0, F_r / F0,
    v / v0 and x / x0 with ``v0 = F0 / (m w)`` (section 3.1) and ``x0 = v0 / w``; the area
    of the loop F_r / F0 against x / x0 over one period is then e_d (Eqs. 10, 19)."""
    w = 2 * np.pi * f_hz
    v0 = F0 / (mass * w)
    out = {"t": sn["t"] * f_hz, "force": sn["force"] / F0,
           "inertia": mass * sn["acceleration"] / F0, "friction": sn["friction"] / F0,
           "velocity": sn["velocity"] / v0}
    if "displacement" in sn:
        out["displacement"] = sn["displacement"] / (v0 / w)
    return out


_TIME_ROWS = (  # (row, key, colour, style, label)
    (0, "force", "tab:blue", "-", r"$F/F_0$"),
    (0, "inertia", "tab:orange", "-", r"$m\,a/F_0$"),
    (1, "velocity", "tab:green", "-", r"$v/v_0$"),
    (1, "displacement", "tab:purple", "--", r"$x/x_0$"),
)


def time_records_figure(rows: pd.DataFrame, snippets: dict[str, dict[str, np.ndarray]],
                        title: str, mass: float, fig=None):
    """Force and acceleration, velocity and displacement of a few records (Fig. 9), in
    the reference scales of :func:`normalised_signals` (fixed axes: the same for every
    sweep, so records and sweeps compare at a glance; F0 and the drive in each title)."""
    n = len(rows)

    def make():
        w, h = 3.0 * n + 0.8, 5.0
        f = new_figure((w, h), 110)
        axes = f.subplots(2, n, sharex=True, sharey="row", squeeze=False)
        f.subplots_adjust(left=0.65 / w, right=1 - 0.15 / w, top=1 - 0.95 / h,
                          bottom=0.55 / h, wspace=0.1, hspace=0.12)
        for ax in axes.flat:
            ax.grid(alpha=0.3)
            ax.axhline(0, color="0.6", lw=0.6)
            ax.tick_params(labelsize=7, pad=2)
        axes[0, 0].set_xlim(0, 2)
        axes[0, 0].set_xticks([0, 0.5, 1, 1.5, 2], ["0", "0.5", "1", "1.5", "2"])
        axes[0, 0].set_ylim(-2.1, 2.1)
        axes[1, 0].set_ylim(-1.25, 1.25)
        axes[0, 0].set_ylabel(r"force $F/F_0$, inertia $m\,a/F_0$", fontsize=8)
        axes[1, 0].set_ylabel(r"velocity $v/v_0$, displacement $x/x_0$", fontsize=8)
        for ax in axes[1]:
            ax.set_xlabel(r"time $t/T$ from block start", fontsize=8)
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color=c, ls=ls) for _, _, c, ls, _ in _TIME_ROWS]
        f.legend(handles, [lab for *_, lab in _TIME_ROWS], loc="upper right", ncol=4,
                 fontsize=8, frameon=False, bbox_to_anchor=(1 - 0.1 / w, 1 - 0.05 / h))
        return _panel_slots(f, axes, axes[0], 8, w, h)

    fig = _start(fig, f"time_{n}", make)
    axes = fig._fdlab_axes
    for k, (_, row) in enumerate(rows.iterrows()):
        sn = normalised_signals(snippets[row["file"]], float(row["F0_N"]),
                                float(row["excitation_hz"]), mass)
        for r, key, colour, ls, _ in _TIME_ROWS:
            if key in sn:
                _dynamic(fig, axes[r, k].plot(sn["t"], sn[key], color=colour, ls=ls, lw=0.9))
        fig._fdlab_titles[k].set_text(
            f"({chr(97 + k)}) {fmt(row['drive_v'], 'drive_v', True)}: {row['regime']}\n"
            f"F0 = {fmt(row['F0_N'], 'F0_N', True)}, "
            f"stick {fmt(row['stick_fraction'], 'stick_fraction', True)}")
    fig._fdlab_suptitle.set_text(title)
    return fig


def loops_figure(sub: pd.DataFrame, snippets: dict[str, dict[str, np.ndarray]], title: str,
                 mass: float, fig=None):
    """Hysteresis loops F_r / F0 against x / x0 (Eq. 18, :func:`normalised_signals`), one
    per record of ``sub``, coloured by its f_r: the area of a loop over one period is
    its e_d (Eqs. 10, 19)."""
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    norm = Normalize(0.0, 1.0)
    cmap = colormaps["viridis"]

    def make():
        f = new_figure((6.4, 4.8), 110)
        ax = f.add_axes((0.13, 0.11, 0.68, 0.79))
        cax = f.add_axes((0.84, 0.11, 0.03, 0.79))
        ax.set_xlim(-1.25, 1.25)
        ax.set_ylim(-1.15, 1.15)
        ax.set_xlabel(r"displacement $x/x_0$, $x_0 = F_0/(m\,\omega^2)$")
        ax.set_ylabel(r"friction force $F_r/F_0 = (F - m\,a)/F_0$")
        ax.grid(alpha=0.3)
        from matplotlib.cm import ScalarMappable

        cb = f.colorbar(ScalarMappable(norm, cmap), cax=cax)
        cb.set_label(r"$f_r$ of the record (Eq. 21; direct where unscaled)")
        f._fdlab_title = _title_slot(f, ax, 10)
        return f

    fig = _start(fig, "loops", make)
    ax = fig.axes[0]
    rows = sub[sub["status"] == "ok"].sort_values("F0_N")
    segs, values, missing = [], [], 0
    for _, row in rows.iterrows():
        sn = snippets.get(row["file"])
        if sn is None or "displacement" not in sn:
            missing += 1
            continue
        ns = normalised_signals(sn, float(row["F0_N"]), float(row["excitation_hz"]), mass)
        segs.append(np.column_stack((ns["displacement"] - np.mean(ns["displacement"]),
                                     ns["friction"])))
        fr = float(row["f_r"])
        values.append(fr if math.isfinite(fr) else float(row.get("f_r_direct", math.nan)))
    if segs:
        lc = LineCollection(segs, cmap=cmap, norm=norm, linewidths=0.8)
        lc.set_array(np.asarray(values))
        ax.add_collection(lc)
        _dynamic(fig, [lc])
    if missing:
        _dynamic(fig, [ax.text(0.02, 0.02, f"{missing} record(s) without displacement: no loop",
                               transform=ax.transAxes, fontsize=7, color="0.3")])
    fig._fdlab_title.set_text(title)
    return fig


def loops_simulated_figure(rows: pd.DataFrame, snippets: dict[str, dict[str, np.ndarray]],
                           simulated: dict, title: str, mass: float, fig=None):
    """Measured against simulated hysteresis loops of a few records, one panel each: the
    measured F_r / F0 against x / x0 (Eq. 18, :func:`normalised_signals`) and the loop
    the scene simulates at the record's drive level and frequency
    (:func:`fdlab.report.simulated.simulated_loop`, ``simulated[file]``, None where there
    is none), both in the measured record's F0 and x0, so that a model that is off shows
    as loops of another size; each title gives both E_d (the loops' areas, Eq. 19)."""
    n = len(rows)

    def make():
        w, h = 2.9 * n + 0.8, 3.9
        f = new_figure((w, h), 110)
        axes = f.subplots(1, n, sharex=True, sharey=True, squeeze=False)[0]
        f.subplots_adjust(left=0.65 / w, right=1 - 0.15 / w, top=1 - 1.25 / h,
                          bottom=0.55 / h, wspace=0.1)
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7, pad=2)
            ax.set_xlabel(r"displacement $x/x_0$", fontsize=8)
        axes[0].set_xlim(-1.25, 1.25)
        axes[0].set_ylim(-1.15, 1.15)
        axes[0].set_ylabel(r"friction force $F_r/F_0 = (F - m\,a)/F_0$", fontsize=8)
        from matplotlib.lines import Line2D

        f.legend([Line2D([], [], color="tab:blue", lw=1.2),
                  Line2D([], [], color="k", ls="--", lw=1.0)],
                 ["measured", "simulated (scene, at the record's drive level)"],
                 loc="upper left", ncol=2, fontsize=8, frameon=False,
                 bbox_to_anchor=(0.55 / w, 1 - 0.4 / h))
        return _panel_slots(f, axes, axes, 7.5, w, h)

    fig = _start(fig, f"loops_simulated_{n}", make)
    axes = fig._fdlab_axes
    for k, (_, row) in enumerate(rows.iterrows()):
        F0, f_hz = float(row["F0_N"]), float(row["excitation_hz"])
        sn = normalised_signals(snippets[row["file"]], F0, f_hz, mass)
        ax = axes[k]
        if "displacement" in sn:
            _dynamic(fig, ax.plot(sn["displacement"] - np.mean(sn["displacement"]),
                                  sn["friction"], color="tab:blue", lw=1.2))
        sim = simulated.get(row["file"])
        text = f"({chr(97 + k)}) {fmt(row['drive_v'], 'drive_v', True)}: {row['regime']}\n" \
               f"E_d {fmt(row['Ed_J'], 'Ed_J', True)} measured"
        if sim is not None:
            x0 = F0 / (mass * (2 * math.pi * f_hz) ** 2)
            xs = np.append(sim.displacement, sim.displacement[:1]) / x0  # closed loop
            fs = np.append(sim.friction, sim.friction[:1]) / F0
            _dynamic(fig, ax.plot(xs, fs, color="k", ls="--", lw=1.0))
            text += f"\n{fmt(sim.Ed_J, 'Ed_J', True)} simulated " \
                    f"({fmt(100 * (sim.Ed_J / float(row['Ed_J']) - 1), 'error_pct', True)})"
        else:
            text += "\nno simulated loop (no periodic solution)"
        if "displacement" not in sn:
            _dynamic(fig, [ax.text(0.5, 0.5, "no displacement channel: no measured loop",
                                   transform=ax.transAxes, ha="center", fontsize=7)])
        fig._fdlab_titles[k].set_text(text)
    fig._fdlab_suptitle.set_text(title)
    return fig


def calibration_figure(table: pd.DataFrame, fig=None):
    """F0 against the drive voltage, one panel per frequency, one colour per series,
    error bars +-1 s.d. of the per-period F0: the shaker calibration (Fig. 8)."""
    from matplotlib import colormaps

    ok = table[table["status"] == "ok"]
    freqs = sorted(ok["excitation_hz"].unique())
    nrow, ncol = _grid(max(1, len(freqs)))
    w, h = 4.0 * ncol, 3.1 * nrow + 1.0
    fig = new_figure((w, h), 110)
    fig._fdlab_kind, fig._fdlab_dynamic = "calibration", []
    axes = fig.subplots(nrow, ncol, squeeze=False)
    fig.subplots_adjust(left=0.65 / w, right=1 - 0.15 / w, top=1 - 0.55 / h,
                        bottom=1.1 / h, wspace=0.3, hspace=0.45)
    series = sorted(ok["series"].astype(str).unique())
    colours = colormaps["tab10"]
    for k, ax in enumerate(axes.flat):
        if k >= len(freqs):
            ax.set_visible(False)
            continue
        f = freqs[k]
        sf = ok[ok["excitation_hz"] == f]
        for j, s in enumerate(series):
            for d, (marker, dlabel) in _DIRECTION_MARKER.items():
                sel = sf[(sf["series"].astype(str) == s) & (sf["direction"] == d)].sort_values("drive_v")
                if len(sel):
                    ax.errorbar(sel["drive_v"], sel["F0_N"], yerr=sel["F0_std_N"].fillna(0),
                                fmt=marker + "-", color=colours(j % 10), ms=4, lw=0.7,
                                mfc="none" if d == "down" else colours(j % 10),
                                elinewidth=0.8, label=f"series {s}, {dlabel.split(' (')[0]}")
        ax.set_title(f"({chr(97 + k)}) {f:g} Hz", fontsize=9)
        ax.set_xlabel("drive voltage amplitude (V)", fontsize=8)
        ax.set_ylabel("F0 (N, Eq. 20)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle("Force amplitude against drive voltage: the shaker calibration (cf. Fig. 8); "
                 "error bars +-1 s.d. over the periods", fontsize=10)
    handles, labels = _legend_handles([a for a in axes.flat if a.get_visible()])
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7, frameon=False)
    return fig


# --------------------------------------------------------------------------- all plots

@dataclass(frozen=True)
class PlotJob:
    """One plot of :func:`make_all_plots`: its kind, file stem and selection."""

    kind: str  # ed | time | loops | loops_simulated | series | frequency | calibration
    stem: str
    title: str
    series: str | None = None
    excitation_hz: float | None = None


def plan_plots(table: pd.DataFrame, simulated_series: Sequence[str] = ()) -> list[PlotJob]:
    """The plots of a processed campaign, in the order they are listed (module doc);
    the simulated loops for the series in ``simulated_series`` (those of the scene)."""
    ok = table[table["status"] == "ok"]
    jobs: list[PlotJob] = []
    for series, st in ok.groupby("series", sort=True):
        for f in sorted(st["excitation_hz"].unique()):
            s = str(series)
            jobs.append(PlotJob("ed", f"ed_{s}_{_hz(f)}Hz", f"Series {s}, {f:g} Hz", s, f))
            jobs.append(PlotJob("time", f"time_{s}_{_hz(f)}Hz",
                                f"Series {s}, {f:g} Hz: measured signals (cf. Fig. 9)", s, f))
            jobs.append(PlotJob("loops", f"loops_{s}_{_hz(f)}Hz",
                                f"Series {s}, {f:g} Hz: hysteresis loops of every record", s, f))
            if s in simulated_series:
                jobs.append(PlotJob("loops_simulated", f"loops_simulated_{s}_{_hz(f)}Hz",
                                    f"Series {s}, {f:g} Hz: measured and simulated loops", s, f))
        jobs.append(PlotJob("series", f"ed_{series}_all",
                            f"Series {series}: normalised energy dissipation against normalised "
                            "friction force (cf. Fig. 12)", str(series)))
    n_series = ok["series"].nunique()
    for f in sorted(ok["excitation_hz"].unique()):
        if n_series > 1:
            jobs.append(PlotJob("frequency", f"ed_all_{_hz(f)}Hz",
                                f"{f:g} Hz: all series (cf. Figs. 10, 11)", None, f))
    if len(ok):
        jobs.append(PlotJob("calibration", "calibration", "F0 against drive voltage (Fig. 8)"))
    return jobs


class _Drawer:
    """Draws :class:`PlotJob` s of one table, keeping one figure (and its rendered
    static part, :class:`fdlab.plots.blit.Blitter`) per layout to reuse."""

    def __init__(self, table: pd.DataFrame, results_h5: Path, folder: Path, pdf: bool,
                 scene=None) -> None:
        self.ok = table[table["status"] == "ok"]
        self.scene = scene
        self.results_h5 = results_h5
        self.folder = folder
        self.pdf = pdf
        self.blitters: dict[str, Blitter] = {}
        self._snippets: dict | None = None
        self._mass: float | None = None

    def snippets(self) -> dict:
        if self._snippets is None:
            self._snippets = read_snippets(self.results_h5)
        return self._snippets

    def mass(self) -> float:
        if self._mass is None:
            self._mass = sledge_mass(self.results_h5)
        return self._mass

    def _previous(self, key: str):
        b = self.blitters.get(key)
        return None if b is None else b.fig

    def figure(self, job: PlotJob):
        """(layout key or None, figure) of ``job``; (None, None) when it has nothing."""
        ok = self.ok
        if job.kind in ("ed", "time", "loops", "loops_simulated"):
            sf = ok[(ok["series"].astype(str) == job.series) & (ok["excitation_hz"] == job.excitation_hz)]
            up = sf[sf["direction"] == "up"]
        if job.kind == "ed":
            return "ed", ed_frequency_figure(sf, job.title, self._previous("ed"))
        if job.kind in ("time", "loops_simulated"):
            sn = self.snippets()
            names = [n for n in choose_time_records(up if len(up) else sf) if n in sn]
            if not names:
                return None, None
            rows = sf.set_index("file").loc[names].reset_index()
            if job.kind == "loops_simulated":
                return self._simulated(job, rows, sn)
            key = f"time_{len(names)}"
            return key, time_records_figure(rows, sn, job.title, self.mass(), self._previous(key))
        if job.kind == "loops":
            return "loops", loops_figure(up if len(up) else sf, self.snippets(), job.title,
                                         self.mass(), self._previous("loops"))
        if job.kind in ("series", "frequency"):
            if job.kind == "series":
                st = ok[ok["series"].astype(str) == job.series]
                panels = [(f"{f:g} Hz", st[st["excitation_hz"] == f])
                          for f in sorted(st["excitation_hz"].unique())]
            else:
                st = ok[ok["excitation_hz"] == job.excitation_hz]
                panels = [(f"series {s}", st[st["series"] == s])
                          for s in sorted(st["series"].unique(), key=str)]
            key = f"panels_{len(panels)}"
            return key, ed_panels_figure(panels, job.title, self._previous(key))
        if job.kind == "calibration":
            return None, calibration_figure(ok)
        raise ValueError(f"unknown plot kind {job.kind!r}")

    def _simulated(self, job: PlotJob, rows: pd.DataFrame, snippets: dict):
        """The measured-against-simulated loops of the Fig. 9 records of ``job``."""
        from fdlab.report.simulated import simulated_loop

        sims = {r["file"]: simulated_loop(self.scene, r["series"], float(r["excitation_hz"]),
                                          float(r["drive_v"]))
                for _, r in rows.iterrows()}
        key = f"loops_simulated_{len(rows)}"
        return key, loops_simulated_figure(rows, snippets, sims, job.title, self.mass(),
                                           self._previous(key))

    def draw(self, job: PlotJob) -> list[Path]:
        key, fig = self.figure(job)
        if fig is None:
            return []
        path = self.folder / f"{job.stem}.png"
        if key is None:
            out = [save_figure(fig, path)]
        else:
            blit = self.blitters.get(key)
            if blit is None or blit.fig is not fig:
                blit = self.blitters[key] = Blitter(fig)
            out = [blit.save(path, dynamic_artists(fig))]
        if self.pdf:
            out.append(save_figure(fig, path.with_suffix(".pdf")))
        return out


#: below this many plots the worker pool is not worth its start (~0.1 s per worker)
POOL_MIN_PLOTS = 12
_worker: _Drawer | None = None


_drawn = None  # the worker's queue: one item per plot drawn, for the parent's progress


def _init_worker(drawn, table, results_h5, folder, pdf, scene) -> None:
    global _worker, _drawn
    _worker = _Drawer(table, results_h5, folder, pdf, scene)
    _drawn = drawn


def _draw_in_worker(jobs: list[PlotJob]) -> list[list[Path]]:
    out = []
    for job in jobs:
        out.append(_worker.draw(job))
        _drawn.put(1)
    return out


def _draw_shares(shares: list[list[PlotJob]], total: int,
                 progress: Callable[[int, int], None] | None, drawer_args: tuple
                 ) -> list[list[list[Path]]]:
    """The files of each share's plots, each share drawn by its own worker process.

    One pool of ``len(shares)`` processes, one task per share: with the fork start
    method the pool forks all its workers at once, before its own threads start (two
    pools would fork the second's worker beside the first's threads, which can
    deadlock the child). The workers report each plot on a queue, so that progress
    comes plot by plot; a worker's error is raised here.
    """
    import multiprocessing
    import queue
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = multiprocessing.get_context("fork")
    drawn = ctx.Queue()
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    def report(block: bool) -> None:
        while done < total:
            try:
                drawn.get(timeout=0.1) if block else drawn.get_nowait()
            except queue.Empty:
                return
            tick()
            block = False

    try:
        # the collector of a forked worker would write to every object it inherited,
        # and so copy the parent's whole heap page by page: freeze those objects first
        gc.freeze()
        with ProcessPoolExecutor(len(shares), mp_context=ctx, initializer=_init_worker,
                                 initargs=(drawn, *drawer_args)) as pool:
            futures = [pool.submit(_draw_in_worker, share) for share in shares]
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, timeout=0.0, return_when=FIRST_COMPLETED)
                for fut in finished:
                    fut.result()  # a worker's error, raised now
                report(block=bool(pending))
            out = [fut.result() for fut in futures]
    finally:
        gc.unfreeze()
    while done < total:  # the last items may still be in a worker's queue buffer
        tick()
    drawn.close()
    return out


#: CPU seconds of a plot of each kind and of the first one (its layout's static part),
#: measured on the paper campaign: what :func:`share_plots` balances
_PLOT_COST = {"ed": (0.05, 0.4), "time": (0.17, 0.6), "loops": (0.06, 0.25),
              "loops_simulated": (0.3, 0.6), "series": (0.4, 0.25),
              "frequency": (0.15, 0.25), "calibration": (1.4, 0.0)}


def share_plots(jobs: Sequence[PlotJob], workers: int) -> list[list[PlotJob]]:
    """``jobs`` in ``workers`` shares of whole kinds, of about equal cost (the largest
    kind first to the least loaded share), each in the order of ``jobs``."""
    by_kind: dict[str, list[PlotJob]] = {}
    for job in jobs:
        by_kind.setdefault(job.kind, []).append(job)

    def cost(kind: str) -> float:
        each, first = _PLOT_COST.get(kind, (0.2, 0.4))
        return first + each * len(by_kind[kind])

    workers = max(1, int(workers))
    load = [0.0] * workers
    kinds: list[set[str]] = [set() for _ in range(workers)]
    for kind in sorted(by_kind, key=cost, reverse=True):
        w = load.index(min(load))
        load[w] += cost(kind)
        kinds[w].add(kind)
    shares = [[job for job in jobs if job.kind in ks] for ks in kinds]
    return [s for s in shares if s]


def plot_workers(n_plots: int) -> int:
    """Worker processes for ``n_plots`` plots: ``FDLAB_PLOT_WORKERS`` if set, else one per
    core the process may use, at most 2, and 1 below :data:`POOL_MIN_PLOTS` plots."""
    env = os.environ.get("FDLAB_PLOT_WORKERS", "").strip()
    if env.isdigit() and int(env) >= 1:
        return int(env)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return 1 if n_plots < POOL_MIN_PLOTS else max(1, min(2, cores))


def make_all_plots(out_dir: Path, table: pd.DataFrame, results_h5: Path, pdf: bool = False,
                   progress: Callable[[int, int], None] | None = None,
                   workers: int | None = None, scene=None) -> list[Path]:
    """All plots of a processed campaign into ``out_dir/plots``; returns the files.

    ``table`` is the records table (``ProcessResult.records`` or
    :func:`fdlab.runfile.results.read_results_table`), ``results_h5`` the results file
    holding the snippets of the time plots and loops. ``progress(done, total)`` is called
    after each plot. ``workers`` processes draw them (default :func:`plot_workers`); each
    takes whole runs of plots of one kind, so that its figures are reused. ``scene`` (a
    :class:`fdlab.synth.scene_file.SynthScene`, :func:`fdlab.report.simulated.load_loop_scene`)
    adds the simulated loops of the series it names.
    """
    folder = Path(out_dir) / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    jobs = plan_plots(table, [s.name for s in scene.series] if scene is not None else ())
    total = len(jobs)
    workers = plot_workers(total) if workers is None else max(1, int(workers))
    results: dict[PlotJob, list[Path]] = {}
    if workers == 1:
        drawer = _Drawer(table, Path(results_h5), folder, pdf, scene)
        for k, job in enumerate(jobs):
            results[job] = drawer.draw(job)
            if progress is not None:
                progress(k + 1, total)
    else:
        shares = share_plots(jobs, workers)
        for share, drawn in zip(shares, _draw_shares(shares, total, progress, (
                table, Path(results_h5), folder, pdf, scene)), strict=True):
            results.update(zip(share, drawn, strict=True))
    return [p for job in jobs for p in results[job]]
