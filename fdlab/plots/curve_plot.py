"""The e_d against f_r figure of simulated curves, over the analytical curve (Figs. 2-6).

One curve: markers by regime on a thin line. Several (``fdlab curve --param eps=1,10,100``):
one line style per value, as the paper's Figs. 3-6 (dotted, dashed, dash-dot, -+-).
The stick-slip threshold drawn, and named in the legend, is that of the analytical curve
the simulation is compared with: Eq. 6 (0.537) for Fs = Fd, ``1/sqrt(1 + pi^2 gamma^2/4)``
for the Coulomb curve with Fd/Fs = gamma (a Stribeck law's), never the 0.537 of Fs = Fd
beside a curve it does not belong to. The legend sits beside the axes, off the peak.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Union

import numpy as np

from fdlab import theory
from fdlab.plots.figure import new_figure, save_figure

if TYPE_CHECKING:
    import pandas as pd

#: a curve table: a DataFrame, or the columns of ``curve_columns`` (``fdlab curve``
#: imports no pandas)
Table = Union["pd.DataFrame", Mapping[str, np.ndarray]]

_MARKERS = {"stick-slip": ("o", "tab:red"), "continuous": ("s", "tab:blue"), "stick": ("x", "0.4")}
#: line styles of several curves, in the order of the paper's Figs. 3-6 captions
_STYLES = ((":", None), ("--", None), ("-.", None), ("-", "+"), (":", "x"), ("--", "o"))


def curve_figure(tables: Sequence[tuple[str, Table]], title: str = "",
                 gamma: float = 1.0):
    """The figure of one or more curve tables (columns f_r, e_d, regime), each with its
    legend label (``""`` for a single curve)."""
    fig = new_figure((8.4, 4.6), 120)
    ax = fig.add_axes((0.085, 0.12, 0.56, 0.78))
    f = np.linspace(0.0, 1.05, 600)
    ax.plot(f, theory.coulomb_ed(f), "k-", lw=1.5, label="Coulomb, analytical (Fs = Fd)")
    if gamma < 1:
        ax.plot(f, theory.coulomb_ed(f, gamma=gamma), "k--", lw=1.2,
                label=f"Coulomb Fd/Fs = {gamma:g}, analytical")
    threshold = theory.stick_slip_threshold(gamma)
    which = "Eq. 6" if gamma == 1 else f"Coulomb, Fd/Fs = {gamma:g}"
    ax.axvline(threshold, color="0.55", lw=0.9, ls=":",
               label=f"threshold f_r = {threshold:.3f} ({which})")
    if len(tables) == 1:
        table = tables[0][1]
        f_r, e_d = np.asarray(table["f_r"], dtype=float), np.asarray(table["e_d"], dtype=float)
        ax.plot(f_r, e_d, "-", color="0.6", lw=0.8, zorder=1)
        for regime, (mk, col) in _MARKERS.items():
            sel = np.asarray(table["regime"] == regime, dtype=bool)
            if sel.any():
                ax.plot(f_r[sel], e_d[sel], mk, ms=4, color=col,
                        mfc="none", label=f"simulated, {regime}")
    else:
        for k, (label, table) in enumerate(tables):
            ls, marker = _STYLES[k % len(_STYLES)]
            ax.plot(table["f_r"], table["e_d"], ls=ls, marker=marker, ms=4, color=f"C{k}",
                    lw=1.3, label=f"simulated, {label}")
    f_max = max((float(np.nanmax(t["f_r"])) for _, t in tables if len(t)), default=1.0)
    e_max = max((float(np.nanmax(t["e_d"])) for _, t in tables
                 if np.isfinite(np.asarray(t["e_d"], dtype=float)).any()), default=0.0)
    ax.set_xlim(0, max(1.05, 1.02 * f_max))
    ax.set_ylim(0, max(1.45, 1.08 * e_max))
    ax.set_xlabel(r"normalised friction force $f_r = F_s / F_0$")
    ax.set_ylabel(r"normalised energy dissipation $e_d = m\omega_0^2 E_d / F_0^2$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def plot_curve(table: Table, path: str | Path, title: str = "", gamma: float = 1.0,
               fmt: str | None = None) -> Path:
    """Write the figure of a curve table (columns f_r, e_d, regime) to ``path`` atomically,
    in the format ``fmt`` (default: from the suffix of ``path``, else PNG)."""
    return save_figure(curve_figure([("", table)], title, gamma), path, fmt)


def plot_curves(tables: Sequence[tuple[str, Table]], path: str | Path, title: str = "",
                gamma: float = 1.0, fmt: str | None = None) -> Path:
    """Several labelled curves in one figure (``curve --param``), written as :func:`plot_curve`."""
    return save_figure(curve_figure(tables, title, gamma), path, fmt)
