"""Energy dissipation against friction force: the curves of Figs. 2-6."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np

from fdlab import theory
from fdlab.simulation.periodic import find_periodic_solution

if TYPE_CHECKING:
    import pandas as pd

    from fdlab.scene import Scene

#: Columns of the curve table, in order.
CURVE_COLUMNS = (
    "f_r", "e_d", "e_d_theory", "regime", "stick_fraction", "E_d", "W_in", "energy_mismatch",
    "phase_lag_rad", "converged", "residual", "iterations", "floquet_max", "method",
)


#: Most friction levels of one curve: 1e5 levels take hours (tens of ms each); a finer
#: curve is several runs over parts of the range.
MAX_LEVELS = 100_000


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:COUNT`` (inclusive, like numpy.linspace) -> array of values.

    START and STOP are normalised friction forces (the range of ``friction_ratio`` in
    :data:`fdlab.checks.PHYSICAL_RANGES`), COUNT a whole number from 1 to
    :data:`MAX_LEVELS`; checked before any work.
    """
    from fdlab.checks import require_physical, require_start_stop_count
    from fdlab.errors import FdlabInputError

    where = f"--fr {text!r}"
    try:
        start, stop, count = require_start_stop_count(text, where, "0.01:0.99:50", MAX_LEVELS)
    except FdlabInputError as exc:
        if "COUNT must" not in str(exc):  # only a COUNT beyond the limit gets the hint
            raise
        raise FdlabInputError(f"{exc}; split a finer curve into several runs over parts of "
                              "the range") from None
    start = require_physical("friction_ratio", start, where, "START")
    stop = require_physical("friction_ratio", stop, where, "STOP")
    return np.linspace(start, stop, count)


def theory_gamma(law) -> float:
    """gamma of the Coulomb curve to compare a law with (Fd/Fs for laws that have it)."""
    return float(getattr(law, "gamma", 1.0) or 1.0)


def extrapolated_state(levels: list[float], states: list[np.ndarray], fr: float) -> np.ndarray:
    """The state at ``fr`` on the polynomial through the given levels' states (Lagrange;
    degree ``len(levels) - 1``, at most 2 is used by :func:`energy_curve`)."""
    out = np.zeros_like(np.asarray(states[0], dtype=float))
    for i, (fi, si) in enumerate(zip(levels, states, strict=True)):
        w = 1.0
        for j, fj in enumerate(levels):
            if j != i:
                w *= (fr - fj) / (fi - fj)
        out = out + w * np.asarray(si, dtype=float)
    return out


def energy_curve(
    scene_at: Scene | Callable[[float], Scene],
    fr_values: Iterable[float],
    progress: Callable[[int], None] | None = None,
    continuation: bool = True,
    **solver_options,
) -> pd.DataFrame:
    """e_d against f_r: one periodic solution per friction level.

    Parameters
    ----------
    scene_at : Scene or callable
        A scene, whose level force is set to each ``f_r F0`` (:meth:`Scene.at_level`: Fs,
        or Fd for laws without a static force; Coulomb keeps its Fd/Fs), or
        ``scene_at(f_r) -> Scene``, the scene at a normalised (static) friction force.
        The levels of a scene run without a scene per level on the compiled
        constant-slip path.
    fr_values : iterable of float
        The friction levels.
    progress : callable, optional
        Called with the number of levels done (1 after each level; all at once on the
        compiled constant-slip path), for a progress bar.
    continuation : bool
        For laws with one periodic solution (:attr:`FrictionLaw.monotone`: Coulomb with
        Fs = Fd, viscous stick, arctan), start Newton from the state extrapolated
        (quadratically) from the preceding continuous-sliding levels; each level still
        starts at rest and must meet the same residual, so only the number of Newton
        steps changes. Other laws can have several stable solutions, and every level is
        then shot from rest alone.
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
    import pandas as pd

    cols = curve_columns(scene_at, fr_values, progress, continuation, **solver_options)
    return pd.DataFrame(cols, columns=list(CURVE_COLUMNS))


def curve_columns(
    scene_at: Scene | Callable[[float], Scene],
    fr_values: Iterable[float],
    progress: Callable[[int], None] | None = None,
    continuation: bool = True,
    **solver_options,
) -> dict[str, np.ndarray]:
    """The columns of :func:`energy_curve` as numpy arrays (float; ``regime`` and
    ``method`` of dtype object, ``converged`` bool, ``iterations`` int), without pandas:
    what ``fdlab curve`` writes. Parameters as :func:`energy_curve`."""
    from fdlab.scene import Scene

    if isinstance(scene_at, Scene):
        fr = np.array(fr_values, dtype=float).ravel()
        cols = _family_columns(scene_at, fr, continuation, solver_options)
        if cols is not None:
            if progress is not None and fr.size:
                progress(fr.size)
            return cols
        scene_at, fr_values = scene_at.at_level, fr
    fr_list = [float(fr) for fr in fr_values]
    scenes = [scene_at(fr) for fr in fr_list]
    cols = _compiled_columns(scenes, fr_list, continuation, solver_options)
    if cols is not None:
        if progress is not None and fr_list:
            progress(len(fr_list))
    else:
        cols = _reference_columns(scenes, fr_list, progress, continuation, solver_options)
    return _with_theory(cols, scenes)


def _with_theory(cols: dict, scenes: list[Scene]) -> dict[str, np.ndarray]:
    """The columns in :data:`CURVE_COLUMNS` order, with the closed-form Coulomb curve
    ``e_d_theory`` (Eq. 10 with Eqs. 5-9, NaN where it does not apply)."""
    sine: dict[int, bool] = {}  # is_sine per excitation object (the levels share one)
    theory_at = []
    for sc in scenes:
        key = id(sc.excitation)
        if key not in sine:
            sine[key] = sc.excitation.is_sine
        theory_at.append(_theory_gamma(sc, sine[key]))
    cols["e_d_theory"] = np.full(len(scenes), np.nan)
    f_r = np.asarray(cols["f_r"], dtype=float)
    for gamma in {g for g in theory_at if g is not None}:
        sel = np.array([g == gamma for g in theory_at])
        cols["e_d_theory"][sel] = np.atleast_1d(theory.coulomb_ed(f_r[sel], gamma=gamma))
    return {name: cols[name] for name in CURVE_COLUMNS}


def _theory_gamma(scene: Scene, is_sine: bool) -> float | None:
    """gamma of the closed-form Coulomb curve a level is compared with, or None where
    the closed form does not apply (a spring, a damper, or not a sine)."""
    return theory_gamma(scene.law) if scene.free_mass and is_sine else None


#: dtypes of the columns that are not float
_DTYPES = {"regime": object, "method": object, "converged": bool, "iterations": int}


def _reference_columns(scenes, fr_list, progress, continuation, solver_options) -> dict:
    """The columns by one :func:`find_periodic_solution` per level (the reference path)."""
    cols: dict[str, list] = {name: [] for name in CURVE_COLUMNS if name != "e_d_theory"}
    run_f: list[float] = []  # the preceding run of converged continuous-sliding levels
    run_z: list[np.ndarray] = []
    for fr, scene in zip(fr_list, scenes, strict=True):
        guess = None
        use = continuation and scene.law.monotone and "start" not in solver_options
        if use and run_f and fr not in run_f:
            guess = extrapolated_state(run_f[-3:], run_z[-3:], fr)
        sol = find_periodic_solution(scene, guess=guess, **solver_options)
        if sol.converged and sol.regime == "continuous":
            run_f.append(fr)
            run_z.append(sol.state0)
        else:
            run_f, run_z = [], []
        row = {
            "f_r": sol.f_r, "e_d": sol.e_d if sol.converged else float("nan"),
            "regime": sol.regime,
            "stick_fraction": sol.stick_fraction, "E_d": sol.E_d, "W_in": sol.W_in,
            "energy_mismatch": sol.energy_mismatch, "phase_lag_rad": sol.phase_lag,
            "converged": sol.converged, "residual": sol.residual, "iterations": sol.iterations,
            "floquet_max": float(np.max(np.abs(sol.floquet))) if len(sol.floquet) else 0.0,
            "method": sol.method,
        }
        for name in cols:
            cols[name].append(row[name])
        if progress is not None:
            progress(1)
    return {name: np.array(values, dtype=_DTYPES.get(name, float)) for name, values in cols.items()}


#: CPU seconds to load numba and the cached kernels (import ~0.6 s, target set-up and
#: cache load ~0.8 s, measured on the loaded 2-core machine of issue 13), and the
#: reference's seconds per level there (closed-form slip: 2000 free-mass Coulomb levels
#: in 1.7-1.8 s once their input work was in closed form, 2.7 s before; with a spring or
#: a damper a level takes longer, its input work by quadrature;
#: numerical slip: the Fig. 4a Stribeck levels, 4-40 ms; "smooth": the smooth laws with
#: compiled kernels, arctan 78-120 ms and LuGre 180-510 ms per level in issue 13)
LOAD_SECONDS = 1.5
REFERENCE_SECONDS_PER_LEVEL = {True: 0.9e-3, False: 1e-2, "smooth": 8e-2}


def worth_loading(n_levels: int, law, loaded: bool) -> bool:
    """Whether a curve of ``n_levels`` levels of ``law`` runs compiled: always once the
    kernels are loaded in this process; otherwise only when the reference would take
    longer than loading them (about 1670 closed-form levels, 150 numerical ones), so a
    short curve (``fdlab curve`` of 50 Coulomb levels: 0.09 s) does not pay numba."""
    key = bool(law.constant_slip) if law.set_valued else "smooth"
    return loaded or n_levels * REFERENCE_SECONDS_PER_LEVEL[key] > LOAD_SECONDS


#: Solver options the compiled curve loop takes (others go through the reference).
_COMPILED_OPTIONS = {"tol", "rtol", "max_iter", "use_symmetry"}


def _compiled_kernels(law, n_levels: int, options: dict):
    """The compiled kernels a curve of ``n_levels`` levels of ``law`` runs on, or None
    (the reference): none applies, ``FDLAB_NO_JIT=1``, options it does not take, or too
    few levels to pay for loading numba. A smooth law's kernels are loaded here when they
    pay (its levels then run one by one, each on the compiled integrator: about 19 levels
    take longer in Python than loading it), and None is returned."""
    if not n_levels or set(options) - _COMPILED_OPTIONS:
        return None
    kernels = law.compiled()  # None under FDLAB_NO_JIT=1
    if kernels is None or not worth_loading(n_levels, law, kernels.loaded()):
        return None
    if not law.set_valued:
        if law.compiled_default:
            kernels.load()
        return None
    return kernels


def _shooting_settings(law, options: dict) -> tuple:
    """(tol, max_iter, use_symmetry, rtol) of the compiled loop, as
    :func:`find_periodic_solution` sets them."""
    from fdlab.checks import require_physical

    rtol = require_physical("rtol", options.get("rtol", law.default_rtol()), "solver options")
    tol = options.get("tol", 1e-12)
    # the shooting tolerance of find_periodic_solution: numerical slip phases set its floor
    tol_eff = tol if law.constant_slip else max(tol, 1e3 * rtol)
    return tol_eff, options.get("max_iter", 40), options.get("use_symmetry", True), rtol


def _compiled_columns(scenes, fr_list, continuation, options) -> dict | None:
    """The table's columns from the compiled constant-slip loop
    (:func:`fdlab.simulation.jit.dispatch.curve_rows`), or None where it does not apply."""
    kernels = _compiled_kernels(scenes[0].law, len(scenes), options) if scenes else None
    if kernels is None:
        return None
    if not all(s.law.set_valued and not (
            s.law.static_force == 0 and s.position_neutral and s.damping == 0) for s in scenes):
        return None  # (a zero friction force on a free mass is the reference's error)
    return kernels.curve_rows(scenes, np.asarray(fr_list), continuation,
                              *_shooting_settings(scenes[0].law, options))


def _family_columns(scene: Scene, fr: np.ndarray, continuation: bool,
                    options: dict) -> dict | None:
    """The whole table of the levels ``scene.at_level(f_r)`` from the compiled loop,
    without a scene per level (:func:`fdlab.simulation.jit.dispatch.family_rows`), or
    None where that does not apply (the caller then runs the levels one scene each)."""
    law = scene.law
    if not (fr.size and law.set_valued and law.constant_slip and hasattr(law, "level_forces")):
        return None
    kernels = _compiled_kernels(law, fr.size, options)
    if kernels is None:
        return None
    # every level's law is valid where the lowest and the highest are (the checks are
    # ranges of the level force; the other parameters do not change): built and checked
    # here, as the reference builds them, and their errors are its errors
    lowest, highest = scene.at_level(float(fr.min())), scene.at_level(float(fr.max()))
    if not np.all(np.isfinite(fr)) or min(lowest.law.static_force, highest.law.static_force) == 0:
        return None  # (a zero friction force: the reference's error)
    cols = kernels.family_rows(scene, fr, continuation, *_shooting_settings(law, options))
    if cols is None:
        return None
    gamma = _theory_gamma(lowest, scene.excitation.is_sine)  # one gamma for all levels
    cols["e_d_theory"] = (np.full(fr.size, np.nan) if gamma is None
                          else np.atleast_1d(theory.coulomb_ed(cols["f_r"], gamma=gamma)))
    return {name: cols[name] for name in CURVE_COLUMNS}
