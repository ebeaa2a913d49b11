"""Plots of ``process --mode loop``: the force-displacement loops of each record and E_d
against the amplitude. Each function returns a :class:`matplotlib.figure.Figure`;
:func:`make_loop_plots` (what the CLI passes as ``extra``) saves them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fdlab.plots.figure import new_figure, save_figure
from fdlab.processing.status import OK


def loops_figure(snippets: dict[str, dict[str, np.ndarray]], records: list[dict],
                 columns: int = 3) -> Figure:
    """Force against displacement of every processed record, one panel each (mm, N): the
    steady cycles in colour over all cycles in grey."""
    names = [r["file"] for r in records if r["file"] in snippets]
    rows = max(1, -(-len(names) // columns))
    w, h = 3.2 * columns, 2.6 * rows + 0.4
    fig = new_figure((w, h), 100)
    # fixed margins in inches, no layout engine (tight_layout measured every tick label
    # of every panel: seconds for a campaign of a hundred records)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    fig.subplots_adjust(left=0.6 / w, right=1 - 0.15 / w, top=1 - 0.75 / h,
                        bottom=0.5 / h, wspace=0.32, hspace=0.45)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    by_file = {r["file"]: r for r in records}
    for k, name in enumerate(names):
        ax = axes[k]
        s, r = snippets[name], by_file[name]
        x_mm, force = s["displacement"] * 1e3, s["force"]
        ax.plot(x_mm, force, lw=0.5, color="0.7")  # every cycle, ramps included
        ax.plot(np.where(s["steady"], x_mm, np.nan), force, lw=0.9,
                color="C0" if r["status"] == OK and not r["flag"] else "C3")
        ed = r.get("Ed_J")
        ax.set_title(f"{name}" + (f"\nE_d {ed:.4g} J" if ed == ed and ed is not None else ""),
                     fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if k % columns == 0:
            ax.set_ylabel("force [N]", fontsize=8)
        if k >= len(names) - columns:
            ax.set_xlabel("displacement [mm]", fontsize=8)
    fig.suptitle("force-displacement loops: steady cycles in colour (red: rejected or "
                 "flagged), the cycles left out in grey", fontsize=9, y=1 - 0.2 / h)
    return fig


def ed_amplitude_figure(records: list[dict]) -> Figure:
    """E_d per cycle (mean and standard deviation over the steady cycles) against the
    amplitude, one marker per series and frequency."""
    fig = new_figure((5.5, 4.0), 100)
    ax = fig.add_subplot(1, 1, 1)
    ok = [r for r in records if r["status"] == OK]
    groups: dict[tuple, list[dict]] = {}
    for r in ok:
        groups.setdefault((r["series"], r["excitation_hz"]), []).append(r)
    for (series, f), rs in sorted(groups.items()):
        rs = sorted(rs, key=lambda r: r["X_m"])
        ax.errorbar([r["X_m"] * 1e3 for r in rs], [r["Ed_J"] for r in rs],
                    yerr=[r["Ed_std_J"] for r in rs], marker="o", ms=4, capsize=2,
                    label=f"{series} {f:g} Hz")
    flagged = [r for r in ok if r["flag"]]
    if flagged:
        ax.plot([r["X_m"] * 1e3 for r in flagged], [r["Ed_J"] for r in flagged], "x",
                color="C3", ms=8, label="flagged (scatter)")
    ax.set_xlabel("amplitude X [mm]")
    ax.set_ylabel("E_d per cycle [J]")
    ax.grid(alpha=0.3)
    if groups:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def make_loop_plots(out_dir: Path, result, pdf: bool = False) -> list[Path]:
    """Save the loop figures of a :class:`fdlab.processing.loop_run.LoopRunResult` into
    ``out_dir/plots``."""
    plots = Path(out_dir) / "plots"
    plots.mkdir(exist_ok=True)
    files = []
    for name, fig in (("loops", loops_figure(result.snippets, result.records)),
                      ("Ed_vs_amplitude", ed_amplitude_figure(result.records))):
        for fmt in ("png", "pdf") if pdf else ("png",):
            files.append(save_figure(fig, plots / f"{name}.{fmt}"))
    return files
