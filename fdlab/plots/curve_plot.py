"""The e_d against f_r figure of a simulated curve, over the analytical curve (Figs. 2-6)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from fdlab import theory
from fdlab.plots.figure import new_figure, save_figure

_MARKERS = {"stick-slip": ("o", "tab:red"), "continuous": ("s", "tab:blue"), "stick": ("x", "0.4")}


def plot_curve(table: pd.DataFrame, path: str | Path, title: str = "", gamma: float = 1.0,
               fmt: str | None = None) -> Path:
    """Write the figure of a curve table (columns f_r, e_d, regime) to ``path`` atomically,
    in the format ``fmt`` (default: from the suffix of ``path``, else PNG)."""
    fig = new_figure((6.4, 4.4), 120)
    ax = fig.subplots()
    f = np.linspace(0.0, 1.05, 600)
    ax.plot(f, theory.coulomb_ed(f), "k-", lw=1.5, label="Coulomb, analytical")
    if gamma < 1:
        ax.plot(f, theory.coulomb_ed(f, gamma=gamma), "k--", lw=1.2,
                label=f"Coulomb Fd/Fs = {gamma:g}, analytical")
    ax.plot(table["f_r"], table["e_d"], "-", color="0.6", lw=0.8, zorder=1)
    for regime, (mk, col) in _MARKERS.items():
        sel = table["regime"] == regime
        if sel.any():
            ax.plot(table.loc[sel, "f_r"], table.loc[sel, "e_d"], mk, ms=4, color=col,
                    mfc="none", label=f"simulated, {regime}")
    ax.axvline(theory.THRESHOLD, color="0.75", lw=0.8, ls=":")
    ax.annotate("threshold 0.537", (theory.THRESHOLD, 0.05), fontsize=8, color="0.4",
                rotation=90, ha="right")
    ax.set_xlabel(r"normalised friction force $f_r = F_s / F_0$")
    ax.set_ylabel(r"normalised energy dissipation $e_d = m\omega_0^2 E_d / F_0^2$")
    ax.set_xlim(0, max(1.05, float(np.nanmax(table["f_r"])) * 1.02 if len(table) else 1.05))
    ax.set_ylim(0, max(1.45, float(np.nanmax(table["e_d"])) * 1.08 if len(table) else 1.45))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, fmt)
