"""Energy dissipation against friction force: the curves of Figs. 2-6."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from fdlab import theory
from fdlab.simulation.periodic import find_periodic_solution

if TYPE_CHECKING:
    from fdlab.scene import Scene

#: Columns of the curve table, in order.
CURVE_COLUMNS = (
    "f_r", "e_d", "e_d_theory", "regime", "stick_fraction", "E_d", "W_in", "energy_mismatch",
    "phase_lag_rad", "converged", "residual", "iterations", "floquet_max", "method",
)


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:COUNT`` (inclusive, like numpy.linspace) -> array of values."""
    from fdlab.errors import FdlabInputError

    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise FdlabInputError(f"--fr {text!r}: expected START:STOP:COUNT, e.g. 0.01:0.99:50") from None
    if count < 1 or not (np.isfinite(start) and np.isfinite(stop)) or min(start, stop) < 0:
        raise FdlabInputError(f"--fr {text!r}: need COUNT >= 1 and finite START, STOP >= 0")
    return np.linspace(start, stop, count)


def theory_gamma(law) -> float:
    """gamma of the Coulomb curve to compare a law with (Fd/Fs for laws that have it)."""
    return float(getattr(law, "gamma", 1.0) or 1.0)


def energy_curve(
    scene_at: Callable[[float], Scene],
    fr_values: Iterable[float],
    progress: Callable[[int], None] | None = None,
    **solver_options,
) -> pd.DataFrame:
    """e_d against f_r: one periodic solution per friction level.

    Parameters
    ----------
    scene_at : callable
        ``scene_at(f_r) -> Scene``, the scene at a normalised (static) friction force.
    fr_values : iterable of float
        The friction levels.
    progress : callable, optional
        Called with 1 after each level (for a progress bar).
    **solver_options
        Passed to :func:`~fdlab.simulation.find_periodic_solution`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`CURVE_COLUMNS` (``e_d`` is NaN where shooting did not converge,
        see ``converged`` and ``residual``); ``e_d_theory`` is the closed-form Coulomb curve
        (with the law's gamma = Fd/Fs where it has one) for the free mass under a sine;
        NaN where it does not apply (spring/damper or non-sine scenes).
    """
    rows = []
    for fr in fr_values:
        scene = scene_at(float(fr))
        sol = find_periodic_solution(scene, **solver_options)
        if scene.free_mass and scene.excitation.is_sine:
            ed_th = float(theory.coulomb_ed(sol.f_r, gamma=theory_gamma(scene.law)))
        else:
            ed_th = float("nan")
        nan = float("nan")
        rows.append({
            "f_r": sol.f_r, "e_d": sol.e_d if sol.converged else nan, "e_d_theory": ed_th, "regime": sol.regime,
            "stick_fraction": sol.stick_fraction, "E_d": sol.E_d, "W_in": sol.W_in,
            "energy_mismatch": sol.energy_mismatch, "phase_lag_rad": sol.phase_lag,
            "converged": sol.converged, "residual": sol.residual, "iterations": sol.iterations,
            "floquet_max": float(np.max(np.abs(sol.floquet))) if len(sol.floquet) else 0.0,
            "method": sol.method,
        })
        if progress is not None:
            progress(1)
    return pd.DataFrame(rows, columns=list(CURVE_COLUMNS))
