"""The frequency response curve figure: amplitude, phase and e_d against frequency,
stable branches solid, unstable dashed, folds marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from fdlab.plots.figure import new_figure, save_figure


def _segments(table: pd.DataFrame):
    """Runs of equal stability, each overlapping its neighbour by one point (no gaps)."""
    ids = table["branch"].to_numpy()
    starts = [0] + [i for i in range(1, len(ids)) if ids[i] != ids[i - 1]]
    for j, a in enumerate(starts):
        b = starts[j + 1] + 1 if j + 1 < len(starts) else len(ids)
        yield table.iloc[a:b], bool(table["stable"].iloc[a])


#: Axis labels and units of the scene parameters a response follows.
PARAMETER_LABELS = {
    "w0": (r"excitation frequency $\omega_0$ [rad/s]", "rad/s"),
    "fr": (r"normalised friction force $f_r = F_s/F_0$", ""),
    "k": ("spring k [N/m]", "N/m"),
    "c": ("damper c [N s/m]", "N s/m"),
    "m": ("mass m [kg]", "kg"),
    "F0": ("force amplitude F0 [N] (friction forces fixed)", "N"),
}


def axis_label(parameter: str, law) -> tuple[str, str]:
    """``(axis label, unit)`` of a followed parameter: a scene parameter's, or a friction
    law parameter's from its declaration (:meth:`~fdlab.friction.FrictionLaw.accepted`)."""
    if parameter in PARAMETER_LABELS:
        return PARAMETER_LABELS[parameter]
    decl = type(law).accepted().get(parameter)
    unit = decl.unit if decl is not None else ""
    what = f"{law.name} friction: {decl.help}" if decl is not None and decl.help else f"{law.name} friction"
    return f"{parameter}" + (f" [{unit}]" if unit else "") + f" ({what})", unit


def plot_response(table: pd.DataFrame, path: str | Path, parameter: str = "w0",
                  title: str = "", reference: pd.DataFrame | None = None,
                  fmt: str | None = None, xlabel: str | None = None) -> Path:
    """Write the response figure of a branch table (:func:`fdlab.simulation.continuation.
    branch_table`) to ``path`` atomically, against its first column ``parameter``
    (``xlabel``: the axis label, default :data:`PARAMETER_LABELS` or the name).
    ``reference`` (columns ``parameter`` and ``amplitude`` and/or ``e_d``, NaN where no
    closed form applies) is drawn as a thin black line."""
    fig = new_figure((6.4, 7.2), 120)
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1, 1]})
    labels = {"amplitude": "amplitude X [m]", "phase_rad": "phase lag of x [rad]",
              "e_d": r"$e_d = m\omega_0^2 E_d / F_0^2$"}
    shown = set()
    for seg, stable in _segments(table):
        style = {"color": "tab:blue", "ls": "-"} if stable else {"color": "tab:red", "ls": "--"}
        label = "stable" if stable else "unstable (a Floquet multiplier |mu| > 1)"
        for ax, col in zip(axes, labels, strict=True):
            ax.plot(seg[parameter], seg[col], lw=2.0, label=None if (label in shown or ax is not axes[0]) else label,
                    **style)
        shown.add(label)
    folds = table[table["event"].fillna("").str.contains("fold")]
    if len(folds):
        for ax, col in zip(axes, labels, strict=True):
            ax.plot(folds[parameter], folds[col], "ko", ms=4, mfc="none",
                    label="fold" if ax is axes[0] else None)
    if reference is not None and "amplitude" in reference and reference["amplitude"].notna().any():
        axes[0].plot(reference[parameter], reference["amplitude"], "k:", lw=1.1, zorder=3,
                     label="Den Hartog, exact (continuous sliding)")
    if reference is not None and "e_d" in reference and reference["e_d"].notna().any():
        axes[2].plot(reference[parameter], reference["e_d"], "k:", lw=1.1, zorder=3,
                     label="Coulomb, closed form (Eqs. 5-9)")
        axes[2].legend(fontsize=8, loc="best")
    for ax, col in zip(axes, labels.values(), strict=True):
        ax.set_ylabel(col, fontsize=9)
        ax.grid(alpha=0.3)
    axes[1].set_yticks(np.pi * np.array([0, 0.5, 1.0]), ["0", r"$\pi/2$", r"$\pi$"])
    if xlabel is None:
        xlabel = PARAMETER_LABELS.get(parameter, (parameter, ""))[0]
    axes[-1].set_xlabel(xlabel)
    axes[0].legend(fontsize=8, loc="upper right")
    if title:
        axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, fmt)
