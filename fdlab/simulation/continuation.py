"""Pseudo-arclength continuation of periodic solutions in a scene parameter.

A periodic solution is a fixed point of the period map, ``R(z, p) = P(z; p) - z = 0``
(the shooting residual of :mod:`fdlab.simulation.shooting`), with ``z`` the state at
t = 0 on :func:`~fdlab.simulation.periodic.shooting_indices` and ``p`` any scene
parameter (:func:`scene_family`: ``w0``, ``k``, ``c``, ``m``, ``F0``, ``fr`` or a
parameter of the friction law). The solutions form curves in ``(z, p)``; where such a
curve turns back in ``p`` (a fold), natural continuation in ``p`` fails, while
continuation in the arclength ``s`` passes it (Keller's pseudo-arclength method):

* **predictor**: a step ``ds`` along the unit tangent ``t`` of the curve, the null vector
  of ``J = [dR/dz, dR/dp] = [M - I, dR/dp]`` (``M``: the monodromy matrix), found from
  ``[J; t_prev^T] t = [0; 1]`` so that it keeps its orientation through folds;
* **corrector**: chord Newton (the Jacobian of the predicted point throughout, a fresh
  one at the converged point) on ``R(z, p) = 0`` and ``t . (u - u_pred) = 0`` (the
  hyperplane through the predicted point, normal to the tangent; ``p = p_stop`` for the
  last point), with ``M`` from the period map or by finite differences and ``dR/dp`` by
  finite differences; converged when the
  shooting residual ``max |P(z) - z| / scale`` meets the tolerance of
  :func:`~fdlab.simulation.periodic.find_periodic_solution`;
* **step control**: a step is refused and halved when Newton needs more than
  :data:`MAX_NEWTON` iterations, its residual grows, the integrator fails, or the tangent
  turns by more than :data:`MAX_TURN` rad (a curve resolved that coarsely could jump to
  another branch) or the corrector moved the point by more than :data:`MAX_CORRECTION`
  steps (both are skipped on steps below :data:`CORNER_FRACTION` of ``max_dp``: a
  change of the stick/slip pattern is a kink of the branch); an accepted step grows by
  1.6 when the (chord) corrector converged in up to 4 iterations and shrinks after 7
  or more; ``|dp|`` per step is capped (``max_dp``);
* **stability**: the Floquet multipliers, the eigenvalues of the monodromy matrix of the
  converged point; stable where all lie inside the unit circle. A fold is marked where
  ``dp/ds`` changes sign, a stability change by how the leading multiplier left the
  unit circle (+1: fold or branch point, -1: period doubling, complex: Neimark-Sacker).

With a half-wave-symmetric excitation, solutions with ``z(t + T/2) = -z(t)`` are fixed
points of the half-period map ``G(z) = -P_{T/2}(z)`` (:func:`fdlab.simulation.periodic.
find_periodic_solution` uses the same), at half the cost; the multipliers of ``P = G o G``
are the squares of ``G``'s, so stability is judged as on the full period (a symmetry-
breaking branch point, ``G``'s multiplier -1, shows as ``P``'s +1).

Variables are scaled for the arclength: the state by the largest ``|z_i|`` met so far
(at least the scene's :func:`~fdlab.simulation.smooth.state_scales`, and the static
deflection ``F0/k`` with a spring), the parameter by the length of the range.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fdlab.checks import require_choice, require_int, require_range
from fdlab.errors import FdlabConvergenceError, FdlabInputError
from fdlab.simulation.budget import TooStiffError
from fdlab.simulation.periodic import (
    fd_step_of,
    find_periodic_solution,
    period_map,
    shooting_indices,
    solver_settings,
)
from fdlab.simulation.smooth import state_scales

if TYPE_CHECKING:
    import pandas as pd

    from fdlab.scene import Scene
    from fdlab.simulation.periodic import PeriodicSolution

#: Newton iterations of the corrector at most; more refuse the step (it is halved).
MAX_NEWTON = 12
#: Largest turn of the tangent between two points [rad]; a larger one refuses the step.
MAX_TURN = 0.35
#: Largest distance of the corrected point from the predicted one, in steps.
MAX_CORRECTION = 0.3
#: Steps below this fraction of ``max_dp`` (scaled) are taken at a corner of the branch
#: without the two checks above: where the stick/slip pattern changes, the branch has a
#: kink that no step length resolves.
CORNER_FRACTION = 1e-3
#: Most points of one continuation run.
MAX_POINTS = 20_000
#: Scene parameters :func:`scene_family` varies (besides the friction law's parameters).
SCENE_PARAMETERS = ("w0", "k", "c", "m", "F0", "fr")


# --------------------------------------------------------------------------- families


def law_parameters(scene: Scene) -> tuple[str, ...]:
    """The friction law's own parameters (its dataclass fields, SI units; Coulomb's
    ``gamma`` = Fd/Fs besides ``Fs`` and ``Fd``)."""
    names = tuple(f.name for f in dataclasses.fields(scene.law))
    return names + ("gamma",) if scene.law.name == "coulomb" and "gamma" not in names else names


def scene_family(scene: Scene, name: str) -> Callable[[float], Scene]:
    """``p -> Scene``: ``scene`` with one parameter set to ``p``.

    Parameters
    ----------
    scene : Scene
        The scene whose other parameters stay fixed.
    name : str
        ``w0`` (excitation frequency [rad/s], the force's coefficients kept), ``k``,
        ``c``, ``m``, ``F0`` (the force scaled to amplitude ``p`` [N]; friction forces
        stay in N), ``fr`` (the normalised static friction force Fs/F0, Eq. 2; Coulomb
        keeps Fd/Fs, other laws their other parameters), or a parameter of the law
        (:func:`law_parameters`, e.g. ``gamma``, ``vs``; Coulomb's ``gamma`` sets
        ``Fd = gamma Fs``).

    Returns
    -------
    callable
        ``scene_at(p)``; a value outside the scene's ranges raises
        :class:`~fdlab.errors.FdlabInputError` there.
    """
    allowed = SCENE_PARAMETERS + tuple(n for n in law_parameters(scene) if n not in SCENE_PARAMETERS)
    require_choice(name, "continuation", "parameter", allowed)
    if name in ("k", "c") and getattr(scene, name) is None:
        raise FdlabInputError(f"continuation: the scene has no {name}; give one (> 0) to "
                              f"continue in {name}")
    if name == "w0":
        return lambda p: dataclasses.replace(scene, excitation=dataclasses.replace(scene.excitation, w0=float(p)))
    if name in ("k", "c", "m"):
        return lambda p: dataclasses.replace(scene, **{name: float(p)})
    if name == "F0":
        exc = scene.excitation

        def with_force(p: float) -> Scene:
            f = require_range(float(p), "continuation in F0", "F0", 0.0, None, "N",
                              low_open=True) / exc.amplitude
            new = type(exc)(w0=exc.w0, a0=exc.a0 * f, cos=exc.cos * f, sin=exc.sin * f)
            return dataclasses.replace(scene, excitation=new)
        return with_force
    law = scene.law
    if name == "fr":
        return scene.at_level
    if name == "gamma" and law.name == "coulomb":
        return lambda p: scene.with_law(dataclasses.replace(law, Fd=float(p) * law.Fs))
    return lambda p: scene.with_law(dataclasses.replace(law, **{name: float(p)}))


# --------------------------------------------------------------------------- results


@dataclass
class BranchPoint:
    """One periodic solution on a continued branch.

    Attributes
    ----------
    p : float
        Parameter value.
    state : numpy.ndarray
        Full state ``(x, v[, z])`` at t = 0.
    floquet : numpy.ndarray
        Floquet multipliers of the full period (the neutral position multiplier 1 of a
        scene without spring left out).
    s : float
        Arclength from the first point (scaled variables).
    dp_ds : float
        Parameter component of the unit tangent (its sign changes at a fold).
    iterations : int
        Newton iterations of the corrector.
    residual : float
        Shooting residual ``max |P(z) - z| / scale`` at the point.
    event : str
        ``"start"``, ``"end"`` (at ``p_stop``), ``"left the range"`` (back at
        ``p_start``), ``"fold"``, a stability change, or ``""`` (comma-separated).
    """

    p: float
    state: np.ndarray
    floquet: np.ndarray
    s: float
    dp_ds: float
    iterations: int
    residual: float
    event: str = ""

    @property
    def floquet_max(self) -> float:
        """Largest modulus of the Floquet multipliers (0 for none)."""
        return float(np.max(np.abs(self.floquet))) if self.floquet.size else 0.0

    @property
    def stable(self) -> bool:
        """All Floquet multipliers inside the unit circle."""
        return self.floquet_max < 1.0


@dataclass
class Branch:
    """A continued branch of periodic solutions: the points in order of arclength."""

    parameter: str
    points: list[BranchPoint] = field(default_factory=list)
    #: why the continuation stopped ("reached p = ...", or what failed)
    stop_reason: str = ""
    #: the solver settings used (``rtol``, ``method``, ``tol``)
    settings: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """True when the branch reached the end of the parameter range."""
        return bool(self.points) and self.points[-1].event == "end"

    @property
    def folds(self) -> list[BranchPoint]:
        return [pt for pt in self.points if "fold" in pt.event.split(", ")]


# --------------------------------------------------------------------------- continuation


class _Residual:
    """``R(z, p)`` and its Jacobian, on the (half-)period map of ``scene_at(p)``."""

    def __init__(self, scene_at, base, rtol, method, half, idx):
        self.scene_at, self.base, self.rtol, self.method = scene_at, base, rtol, method
        self.half, self.idx = half, idx

    def map_at(self, p: float):
        scene = self.scene_at(p)
        t_end = 0.5 * scene.period if self.half else scene.period
        return scene, period_map(scene, self.rtol, self.method, self.base, t_end,
                                 -1.0 if self.half else 1.0, keep=False)

    def evaluate(self, z: np.ndarray, p: float, p_step: float | None, known=None):
        """``(R, dR/dz, dR/dp, M, scale)`` at ``(z, p)``, finite differences where needed;
        without ``p_step`` only ``(R, None, None, None, scale)``. ``known``: the
        ``(scene, pmap, P(z))`` of an earlier call at the same point."""
        if known is None:
            scene, pmap = self.map_at(p)
            Pz, M, _ = pmap(z)
        else:
            scene, pmap, Pz = known
            M = None
        if not np.all(np.isfinite(Pz)):
            raise FdlabConvergenceError(f"period map not finite at p = {p:g}")
        scale = state_scales(scene)[self.idx]
        self.last = (scene, pmap, Pz)
        if p_step is None:
            return Pz - z, None, None, None, scale
        if M is None:
            h = fd_step_of(scene, self.rtol)
            M = np.empty((len(z), len(z)))
            for j in range(len(z)):
                zp = z.copy()
                zp[j] += h * scale[j]
                M[:, j] = (pmap(zp)[0] - Pz) / (h * scale[j])
        _, pmap_p = self.map_at(p + p_step)
        dRdp = (pmap_p(z)[0] - Pz) / p_step
        return Pz - z, M - np.eye(len(z)), dRdp, M, scale


def _multipliers(M: np.ndarray, half: bool) -> np.ndarray:
    full = M @ M if half else M
    return full[0].copy() if full.shape == (1, 1) else np.linalg.eigvals(full)


def _stability_event(before: BranchPoint, after: BranchPoint) -> str:
    """How the leading multiplier crossed the unit circle between two points."""
    outside = after if not after.stable else before
    mu = outside.floquet[np.argmax(np.abs(outside.floquet))]
    if abs(complex(mu).imag) > 1e-6 * abs(mu):
        kind = "Neimark-Sacker (complex pair)"
    elif complex(mu).real > 0:
        kind = "mu = +1"
    else:
        kind = "period doubling (mu = -1)"
    return ("loses" if before.stable else "gains") + f" stability: {kind}"


def continue_periodic(
    scene_at: Callable[[float], Scene],
    p_start: float,
    p_stop: float,
    parameter: str = "p",
    start: np.ndarray | None = None,
    step: float | None = None,
    max_dp: float | None = None,
    min_step: float = 1e-7,
    max_step: float = 0.1,
    max_points: int = MAX_POINTS,
    tol: float = 1e-12,
    rtol: float | None = None,
    method: str | None = None,
    use_symmetry: bool = True,
    progress: Callable[[float], None] | None = None,
) -> Branch:
    """Follow a branch of periodic solutions from ``p_start`` towards ``p_stop``.

    Predictor, corrector, step control and stability as in the module docstring.

    Parameters
    ----------
    scene_at : callable
        ``p -> Scene`` (e.g. :func:`scene_family`).
    p_start, p_stop : float
        The parameter range; the branch starts at ``p_start`` and ends where it leaves
        the range (landing exactly on ``p_stop``, or on ``p_start`` when it turns back).
    parameter : str
        The parameter's name (for the table and the messages).
    start : array_like, optional
        Start state ``(x, v[, z])`` at t = 0 of the first solution (picks one where
        several exist; default at rest, as :func:`find_periodic_solution`).
    step : float, optional
        First arclength step (scaled variables; default ``max_dp`` over the range).
    max_dp : float, optional
        Largest parameter change per step (default a 100th of the range).
    min_step, max_step : float
        Smallest arclength step before the continuation gives up, and the largest
        (scaled variables: 0.1 is a tenth of the range or of the largest state).
    max_points : int
        Most points.
    tol, rtol, method
        As :func:`find_periodic_solution` (tolerances of the shooting residual and of
        the integrator, the smooth laws' solver).
    use_symmetry : bool
        Use the half-period map where the excitation and the first solution are
        half-wave symmetric.
    progress : callable, optional
        Called with the fraction of the range covered (0 .. 1) after each point.

    Returns
    -------
    Branch
        The points; ``stop_reason`` says why it ended (a branch cut short by a failing
        step keeps the points found before).
    """
    p_start = float(p_start)
    p_stop = float(p_stop)
    if not (math.isfinite(p_start) and math.isfinite(p_stop)) or p_start == p_stop:
        raise FdlabInputError(f"continuation in {parameter}: give two different finite ends of the range, "
                              f"got {p_start:g} and {p_stop:g}")
    max_points = require_int(max_points, f"continuation in {parameter}", "max_points", 2, MAX_POINTS)
    span = abs(p_stop - p_start)
    direction = 1.0 if p_stop > p_start else -1.0
    lo, hi = min(p_start, p_stop), max(p_start, p_stop)
    max_dp = span / 100 if max_dp is None else require_range(
        max_dp, f"continuation in {parameter}", "max_dp", 0.0, None, low_open=True)
    scene0 = scene_at(p_start)
    rtol, method, tol_eff = solver_settings(scene0, tol, rtol, method)
    sol0 = find_periodic_solution(scene0, start=start, tol=tol, rtol=rtol, method=method,
                                  use_symmetry=use_symmetry)
    if not sol0.converged:
        raise FdlabConvergenceError(f"continuation in {parameter}: no periodic solution at the start "
                                    f"{parameter} = {p_start:g} ({sol0.message})")
    idx = shooting_indices(scene0)
    base = np.asarray(sol0.state0, dtype=float)
    half = bool(use_symmetry and scene0.excitation.half_wave_symmetric
                and _is_half_wave(scene_at, p_start, base, idx, rtol, method, tol_eff))
    tol_newton = 0.5 * tol_eff if half else tol_eff
    fres = _Residual(scene_at, base, rtol, method, half, idx)
    branch = Branch(parameter, settings={"rtol": rtol, "method": method, "tol": tol_eff,
                                         "half_period": half})

    # scaling of the arclength: the parameter by the range, the state by its largest size
    p_scale = span
    zscale = state_scales(scene0)[idx].copy()
    if scene0.k is not None:
        static = scene0.F0 / scene0.k
        zscale = np.maximum(zscale, np.array([static, static * math.sqrt(scene0.k / scene0.m)])[idx])

    def fd_p(p):
        return 1e-7 * max(abs(p), span)

    z = base[idx].copy()
    p = p_start
    R, Jz, Jp, M, scale = fres.evaluate(z, p, fd_p(p))
    res = float(np.max(np.abs(R) / scale))
    zscale = np.maximum(zscale, np.abs(z))
    t = _tangent(Jz, Jp, zscale, p_scale, None, direction)
    branch.points.append(BranchPoint(p, _full(base, idx, z), _multipliers(M, half), 0.0,
                                     float(t[-1]), 0, res, "start"))
    ds = max_dp / p_scale if step is None else float(step)
    corner_step = max(min_step, CORNER_FRACTION * max_dp / p_scale)
    ds_max = require_range(max_step, f"continuation in {parameter}", "max_step", 0.0, None,
                           low_open=True)
    s = 0.0
    overshoot = None
    while len(branch.points) < max_points:
        # cap the parameter change of the step
        if abs(t[-1]) * ds * p_scale > max_dp:
            ds = max_dp / (abs(t[-1]) * p_scale)
        y0 = np.concatenate([z / zscale, [p / p_scale]])
        y_pred = y0 + ds * t
        p_pred = y_pred[-1] * p_scale
        landing = None
        if p_pred > hi or p_pred < lo or overshoot is not None:
            landing = overshoot if overshoot is not None else (hi if p_pred > hi else lo)
        try:
            out = _correct(fres, y_pred, t, zscale, p_scale, tol_newton, fd_p, landing)
        except TooStiffError as exc:  # a shorter step is as stiff: stop here
            branch.stop_reason = f"at {parameter} = {p:.6g}: {exc}"
            break
        except (FdlabConvergenceError, FdlabInputError) as exc:
            out = None
            why = str(exc)
        else:
            why = "Newton did not converge"
        overshoot = None
        if out is not None and landing is None and not lo <= out[1] <= hi:
            # the corrector left the range: the same step again, landing on its end
            overshoot = hi if out[1] > hi else lo
            continue
        if out is not None:
            z_new, p_new, it, res, Jz, Jp, M = out
            t_new = _tangent(Jz, Jp, zscale, p_scale, t, direction)
            turn = math.acos(max(-1.0, min(1.0, float(np.dot(t, t_new)))))
            y_new = np.concatenate([z_new / zscale, [p_new / p_scale]])
            moved = float(np.linalg.norm(y_new - y_pred))
            if ds > corner_step and (turn > MAX_TURN or moved > MAX_CORRECTION * ds):
                # not resolved: a step that short is a corner (a stick/slip pattern
                # changing: the period map is only piecewise smooth) and is taken
                out = None
                why = (f"the tangent turned by {turn:.2f} rad" if turn > MAX_TURN else
                       f"the corrector moved {moved / ds:.2f} steps from the prediction")
        if out is None:
            ds *= 0.5
            if ds < min_step:
                branch.stop_reason = (f"step below {min_step:g} at {parameter} = {p:.6g}: {why}")
                break
            continue
        dy = np.concatenate([(z_new - z) / zscale, [(p_new - p) / p_scale]])
        s += float(np.linalg.norm(dy))
        z, p = z_new, p_new
        zscale = np.maximum(zscale, np.abs(z))
        pt = BranchPoint(p, _full(base, idx, z), _multipliers(M, half), s, float(t_new[-1]), it, res)
        prev = branch.points[-1]
        events = []
        if np.sign(pt.dp_ds) != np.sign(prev.dp_ds) and prev.dp_ds != 0:
            events.append("fold")
        if pt.stable != prev.stable:
            events.append(_stability_event(prev, pt))
        at_stop = landing is not None and landing == (hi if direction > 0 else lo)
        if landing is not None:
            events.append("end" if at_stop else "left the range")
        pt.event = ", ".join(events)
        branch.points.append(pt)
        t = t_new
        if progress is not None:
            progress(min(1.0, abs(p - p_start) / span))
        if landing is not None:
            branch.stop_reason = (f"reached {parameter} = {p:.6g}" if at_stop else
                                  f"the branch turned back and left the range at {parameter} = {p:.6g}")
            break
        ds = min(ds_max, ds * (1.6 if it <= 4 else 1.2 if it == 5 else 1.0 if it == 6 else 0.6))
    else:
        branch.stop_reason = f"{max_points} points reached at {parameter} = {p:.6g}"
    return branch


def _full(base: np.ndarray, idx: np.ndarray, z: np.ndarray) -> np.ndarray:
    y = base.copy()
    y[idx] = z
    return y


def _is_half_wave(scene_at, p, base, idx, rtol, method, tol) -> bool:
    """Whether the solution at ``p`` is a fixed point of ``-P_{T/2}`` (half-wave symmetric)."""
    scene = scene_at(p)
    gmap = period_map(scene, rtol, method, base, 0.5 * scene.period, -1.0, keep=False)
    g = gmap(base[idx])[0]
    return bool(np.max(np.abs(g - base[idx]) / state_scales(scene)[idx]) <= max(tol, 1e-9))


def _tangent(Jz, Jp, zscale, p_scale, t_prev, direction) -> np.ndarray:
    """Unit tangent in scaled variables, oriented along ``t_prev`` (first: along ``direction``)."""
    n = len(zscale)
    J = np.hstack([Jz * zscale[None, :], (Jp * p_scale)[:, None]]) / zscale[:, None]
    if t_prev is None:
        # the null vector of J (the smallest right singular vector)
        t = np.linalg.svd(J)[2][-1]
        if t[-1] * direction < 0 or (t[-1] == 0 and t[0] < 0):
            t = -t
        return t / np.linalg.norm(t)
    A = np.vstack([J, t_prev[None, :]])
    rhs = np.zeros(n + 1)
    rhs[-1] = 1.0
    try:
        t = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        t = np.linalg.svd(J)[2][-1]
        if np.dot(t, t_prev) < 0:
            t = -t
    return t / np.linalg.norm(t)


def _correct(fres, y_pred, t, zscale, p_scale, tol, fd_p, landing):
    """Chord Newton on ``R = 0`` with the arclength hyperplane (or ``p = landing``): the
    Jacobian of the predicted point for every iteration (the steps are short, so it
    converges nearly as fast as Newton at a third of the period maps), a fresh one at
    the converged point (the next tangent and the Floquet multipliers)."""
    n = len(zscale)
    y = y_pred.copy()
    last = math.inf
    A = None
    for it in range(MAX_NEWTON + 1):
        z, p = y[:n] * zscale, y[-1] * p_scale
        if landing is not None:
            p = landing
            y[-1] = p / p_scale
        if A is None:
            R, Jz, Jp, M, scale = fres.evaluate(z, p, fd_p(p))
        else:
            R, _, _, _, scale = fres.evaluate(z, p, None)
        res = float(np.max(np.abs(R) / scale))
        if not math.isfinite(res) or (it > 1 and res > 2 * last):
            return None
        if res <= tol:
            if A is not None:
                R, Jz, Jp, M, scale = fres.evaluate(z, p, fd_p(p), known=fres.last)
            return z, p, it, res, Jz, Jp, M
        if it == MAX_NEWTON:
            return None
        last = res
        if A is None:
            J = np.hstack([Jz * zscale[None, :], (Jp * p_scale)[:, None]]) / zscale[:, None]
            row = t if landing is None else np.eye(n + 1)[-1]
            A = np.vstack([J, row[None, :]])
        g = float(np.dot(t, y - y_pred)) if landing is None else 0.0
        b = np.concatenate([R / zscale, [g]])
        try:
            dy = np.linalg.solve(A, -b)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(dy)):
            return None
        y = y + dy
    return None


# --------------------------------------------------------------------------- tables


#: Columns of a branch table after the parameter column, in order.
BRANCH_COLUMNS = (
    "amplitude", "e_d", "E_d", "phase_rad", "stable", "branch", "event", "floquet_max",
    "regime", "stick_fraction", "energy_mismatch", "converged", "residual", "iterations",
    "arclength", "x_t0", "v_t0",
)

#: Samples per period for the amplitude search and the first harmonics of the table.
TABLE_SAMPLES = 4096


def branch_table(branch: Branch, scene_at: Callable[[float], Scene]) -> pd.DataFrame:
    """The points of a branch as a table: response amplitude, e_d, phase and stability.

    Each point is finished as :func:`find_periodic_solution` started on it (it lands on
    the point: Newton is local), which gives its energies, regime and samples.

    Columns: the parameter, then :data:`BRANCH_COLUMNS`: ``amplitude`` (half of max - min
    of x over a period [m]), ``e_d`` (Eq. 10, with the point's w0) and ``E_d`` (Eq. 7 [J]),
    ``phase_rad`` (lag of the displacement's fundamental behind the force's, in
    (-pi, pi]), ``stable`` (Floquet multipliers inside the unit circle), ``branch`` (a
    number that changes with the stability), ``event`` (start, end, fold, stability
    change), ``floquet_max``, ``regime`` and ``stick_fraction``, the energy balance, the
    shooting residual and Newton iterations, the arclength and the state at t = 0.
    """
    import pandas as pd

    rows = []
    branch_id = 0
    prev_stable = None
    settings = branch.settings
    for pt in branch.points:
        if prev_stable is not None and pt.stable != prev_stable:
            branch_id += 1
        prev_stable = pt.stable
        scene = scene_at(pt.p)
        sol = find_periodic_solution(scene, start=pt.state, guess=pt.state, tol=settings["tol"],
                                     rtol=settings["rtol"], method=settings["method"])
        same = sol.converged and bool(np.allclose(sol.state0, pt.state, rtol=1e-6,
                                                  atol=1e-6 * float(np.max(np.abs(pt.state)) + scene.v0 / scene.w0)))
        amp, phase = response_measures(sol) if same else (math.nan, math.nan)
        nan = math.nan
        rows.append({
            branch.parameter: pt.p, "amplitude": amp, "e_d": sol.e_d if same else nan,
            "E_d": sol.E_d if same else nan, "phase_rad": phase, "stable": pt.stable,
            "branch": branch_id, "event": pt.event, "floquet_max": pt.floquet_max,
            "regime": sol.regime if same else "", "stick_fraction": sol.stick_fraction if same else nan,
            "energy_mismatch": sol.energy_mismatch if same else nan, "converged": same,
            "residual": pt.residual, "iterations": pt.iterations, "arclength": pt.s,
            "x_t0": float(pt.state[0]), "v_t0": float(pt.state[1]),
        })
    return pd.DataFrame(rows, columns=[branch.parameter, *BRANCH_COLUMNS])


def response_measures(sol: PeriodicSolution) -> tuple[float, float]:
    """``(amplitude, phase)`` of a periodic solution.

    The amplitude is half of ``max x - min x`` over a period: the extremes are bracketed
    on :data:`TABLE_SAMPLES` samples and refined by a bounded scalar search on
    :meth:`PeriodicSolution.sample` (to ~1e-12 of the motion). The phase is the lag of
    the displacement's fundamental harmonic behind the force's [rad], from the same
    samples (a periodic trapezoid rule: its error falls like the Fourier coefficients
    of x, ``N^-3`` for a kink in the acceleration).
    """
    from scipy.optimize import minimize_scalar

    T = sol.period
    n = TABLE_SAMPLES
    t = np.arange(n) * T / n
    smp = sol.sample(t)
    x = smp["x"] - (t / T) * sol.drift  # a free mass drifts: its oscillation only
    h = T / n

    def extreme(i, sign):
        def f(tt):
            return -sign * float(sol.sample(np.array([tt]))["x"][0] - (tt / T) * sol.drift)
        r = minimize_scalar(f, bounds=(t[i] - h, t[i] + h), method="bounded",
                            options={"xatol": 1e-13 * T})
        return max(sign * x[i], -float(r.fun)) * sign

    top = extreme(int(np.argmax(x)), 1.0)
    bottom = extreme(int(np.argmin(x)), -1.0)
    amp = 0.5 * (top - bottom)
    w = 2 * np.pi / T
    e = np.exp(-1j * w * t)
    X1 = np.mean(x * e)
    F1 = np.mean(smp["force"] * e)
    lag = float(np.angle(F1) - np.angle(X1))
    lag = (lag + np.pi) % (2 * np.pi) - np.pi
    return float(amp), float(lag if lag != -np.pi else np.pi)


def parameter_response(
    scene: Scene,
    parameter: str,
    p_start: float,
    p_stop: float,
    count: int = 200,
    progress: Callable[[float], None] | None = None,
    **options,
) -> tuple[Branch, pd.DataFrame]:
    """The response curve of a scene along one parameter (:func:`scene_family`).

    Parameters
    ----------
    scene : Scene
        The scene (``parameter`` is replaced).
    parameter : str
        A name of :func:`scene_family` (``w0``, ``fr``, ``k``, ``c``, ``m``, ``F0`` or a
        parameter of the law).
    p_start, p_stop : float
        The range, from the first value to the last.
    count : int
        Resolution: a step changes the parameter by at most ``|p_stop - p_start| /
        (count - 1)`` (shorter where the response changes fast, so the curve has at
        least ``count`` points).
    progress : callable, optional
        As :func:`continue_periodic`.
    **options
        Passed to :func:`continue_periodic` (``tol``, ``rtol``, ``method``, ``start``, ...).

    Returns
    -------
    (Branch, pandas.DataFrame)
        The branch and its :func:`branch_table` (first column ``parameter``).
    """
    count = require_int(count, f"response in {parameter}", "COUNT", 2, MAX_POINTS)
    scene_at = scene_family(scene, parameter)
    options.setdefault("max_dp", abs(p_stop - p_start) / (count - 1))
    options.setdefault("max_points", min(MAX_POINTS, 20 * count + 100))
    branch = continue_periodic(scene_at, p_start, p_stop, parameter=parameter, progress=progress,
                               **options)
    return branch, branch_table(branch, scene_at)


def frequency_response(scene: Scene, w_start: float, w_stop: float, count: int = 200,
                       **options) -> tuple[Branch, pd.DataFrame]:
    """The frequency response curve: :func:`parameter_response` in the excitation's
    ``w0`` from ``w_start`` to ``w_stop`` [rad/s] (first column ``w0``); ``options``
    (``progress``, ``tol``, ...) as there."""
    return parameter_response(scene, "w0", w_start, w_stop, count, **options)


__all__ = [
    "BRANCH_COLUMNS", "Branch", "BranchPoint", "branch_table", "continue_periodic",
    "frequency_response", "law_parameters", "parameter_response", "response_measures",
    "scene_family",
]
