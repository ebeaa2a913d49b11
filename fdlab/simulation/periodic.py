"""Stable periodic solutions of a scene, their energy balance and regime (sections 2-3).

:func:`find_periodic_solution` is the entry point: single-point shooting (Newton on the
period map, :mod:`fdlab.simulation.shooting`) on top of the event-driven integrator for
set-valued laws or the stiff integrator for smooth laws.

Without a spring (the free mass of Fig. 1b, with or without a damper) the position is
neutral: the period map acts on the velocity (and the LuGre bristle state) only, and the
drift of the position over one period is reported as ``drift``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fdlab.checks import require_physical
from fdlab.errors import FdlabConvergenceError, FdlabInputError
from fdlab.friction.base import SMOOTH_METHODS, STICK_A, STICK_V  # noqa: F401 (re-exported)
from fdlab.harmonics import crossing_lag
from fdlab.normalise import normalised_energy
from fdlab.simulation import event_driven, smooth
from fdlab.simulation.budget import TooStiffError
from fdlab.simulation.shooting import PeriodMap, ShootingResult, shoot
from fdlab.simulation.trajectory import (
    DenseSegment,
    Segment,
    Trajectory,
    lag_to_next,
    segment_energies,
)

if TYPE_CHECKING:
    from fdlab.scene import Scene


@dataclass
class PeriodicSolution:
    """A periodic solution over one period ``[0, T)`` and what follows from it.

    Attributes
    ----------
    scene : Scene
    state0 : numpy.ndarray
        State at t = 0 (``[x, v]`` plus ``z`` for LuGre).
    converged : bool
        Whether shooting met its tolerance.
    residual : float
        ``max |P(z) - z| / scale`` at the returned state.
    iterations : int
        Newton iterations.
    floquet : numpy.ndarray
        Floquet multipliers (eigenvalues of the monodromy matrix of the shot state;
        the neutral position multiplier 1 of the free mass is not included).
    E_d : float
        Energy dissipated by friction per period, Eq. 7 [J].
    W_in : float
        Work of the excitation per period [J].
    E_damper : float
        Energy dissipated by the damper c per period [J].
    drift : float
        Change of the position over one period [m] (free mass: neutral direction).
    regime : str
        ``"stick"``, ``"stick-slip"`` or ``"continuous"``.
    stick_fraction : float
        Fraction of the period spent at rest.
    method : str
        Integrator used.
    alternatives : list of dict
        Other stable periodic solutions found from other starts (Fs > Fd can have two).
    trajectory : Trajectory
        The motion over the period (:class:`~fdlab.simulation.trajectory.Trajectory`:
        the event-driven phases, possibly over half the period and its mirror, or a
        smooth law's dense output); :meth:`sample` reads it.
    """

    scene: Scene
    state0: np.ndarray
    converged: bool
    residual: float
    iterations: int
    floquet: np.ndarray
    E_d: float
    W_in: float
    E_damper: float
    drift: float
    regime: str
    stick_fraction: float
    method: str
    message: str = ""
    alternatives: list = field(default_factory=list)
    trajectory: Trajectory | None = field(default=None, repr=False)

    # --------------------------------------------------------------- derived values
    @property
    def period(self) -> float:
        return self.scene.period

    @property
    def e_d(self) -> float:
        """Normalised energy dissipation, Eq. 10."""
        sc = self.scene
        return float(normalised_energy(self.E_d, sc.m, sc.w0, sc.F0))

    @property
    def f_r(self) -> float:
        """Normalised (static) friction force, Eq. 2."""
        return float(self.scene.f_r)

    @property
    def energy_mismatch(self) -> float:
        """``W_in - E_d - E_damper``, relative to ``max(W_in, F0 v0 T / 1e3)`` (accuracy check)."""
        sc = self.scene
        ref = max(abs(self.W_in), 1e-3 * sc.F0 * sc.v0 * sc.period)
        return float((self.W_in - self.E_d - self.E_damper) / ref)

    @property
    def multiple_solutions(self) -> bool:
        return bool(self.alternatives)

    @property
    def phase_lag(self) -> float:
        """Phase shift from the force's to the velocity's upward zero crossing [rad]
        (the definition of :func:`fdlab.harmonics.crossing_lag`; pi/4 at the Coulomb
        optimum); NaN in stick. Exact from the events for set-valued laws; for smooth
        laws the velocity's upward crossings of the dense output, each refined on it
        (:meth:`~fdlab.simulation.trajectory.DenseSegment.velocity_crossings`). Both
        against the excitation's exact upward zero crossings."""
        if self.regime == "stick":
            return float("nan")
        tv = self.trajectory.velocity_upward_crossings()
        if tv is None:  # no segment kind that knows its crossings: sample the period
            t = np.arange(2 * 8192 + 1) * self.period / 8192
            s = self.sample(t)
            return crossing_lag(t, s["force"], s["v"], self.period)
        # exact to the event location; the force's crossings are the excitation's (refined
        # by Newton); the median of plain floats (numpy's costs more than the rest here)
        tf = self.scene.excitation.upward_zero_crossings
        if not tv or tf.size == 0:
            return float("nan")
        T = self.period
        lags = sorted(lag_to_next(tv, tf, T))  # the median, in plain floats (statistics
        q = len(lags)                          # costs 7 ms of import for this line)
        med = lags[q // 2] if q % 2 else 0.5 * (lags[q // 2 - 1] + lags[q // 2])
        return 2 * math.pi * med / T

    # --------------------------------------------------------------- sampling
    def sample(self, t: ArrayLike) -> dict[str, np.ndarray]:
        """The solution at any instants (periodic extension; t = 0 is excitation phase 0).

        Returns a dict of arrays: ``x`` (with the drift of the free mass added period by
        period), ``v``, ``a``, ``friction`` (F_r), ``force`` (F_ex).
        """
        sc = self.scene
        t = np.asarray(t, dtype=float)
        T = self.period
        n_per = np.floor(t / T)
        tau = t - n_per * T
        tau = np.where(tau >= T, tau - T, tau)
        x, v, fr = self.trajectory(sc, tau)
        F = sc.excitation.force(t)
        a = (F - sc.damping * v - sc.stiffness * x - fr) / sc.m
        return {"x": x + n_per * self.drift, "v": v, "a": a, "friction": fr, "force": F}

    def to_dict(self) -> dict[str, object]:
        """Plain-type summary (the JSON of ``fdlab simulate --json``)."""
        sc = self.scene
        return {
            "e_d": self.e_d, "E_d": self.E_d, "f_r": self.f_r, "regime": self.regime,
            "stick_fraction": self.stick_fraction,
            "floquet": [abs(complex(m)) if abs(complex(m).imag) > 0 else float(np.real(m)) for m in self.floquet],
            "residual": self.residual, "converged": self.converged, "iterations": self.iterations,
            "W_in": self.W_in, "E_damper": self.E_damper, "energy_mismatch": self.energy_mismatch,
            "drift": self.drift, "phase_lag_rad": self.phase_lag, "v0": sc.v0, "F0": sc.F0,
            "period": self.period, "method": self.method, "message": self.message,
            "multiple_solutions": self.multiple_solutions, "alternatives": self.alternatives,
            "state0": [float(s) for s in self.state0], "scene": sc.describe(),
        }


# --------------------------------------------------------------------------- energies


def _phase_energies(scene, phases: list[Segment]):
    """E_d, W_in and damper energy of the phases (each segment's own, Eq. 7)."""
    return segment_energies(scene, phases)


# --------------------------------------------------------------------------- shooting


#: A start state (or guess) lies within this many times the scene's scales
#: F0/(m w0^2), F0/(m w0) (and Fs/sigma0): a steady motion is within a few of them (a
#: lightly damped resonance within 1/zeta, zeta >= 1e-5 / 2 by the damper's range), and
#: beyond 1e6 the period map's residual drowns in the rounding of the start itself
#: (a start at 1e300 would give P(z) - z = 0 exactly: "converged" on nothing).
START_LIMIT = 1e6


def _start_state(scene, start) -> np.ndarray:
    n = 2 + scene.law.n_states
    if start is None:
        return np.zeros(n)
    z = np.zeros(n)
    names = ("x", "v", "z")[:n]
    vals = np.asarray(start, dtype=float).ravel()
    if len(vals) > n or not np.all(np.isfinite(vals)):
        raise FdlabInputError(f"start state: give up to {n} finite values ({', '.join(names)})")
    scales = _scales(scene)
    for name, val, scale, unit in zip(names, vals, scales, ("m", "m/s", "m"), strict=False):
        lim = START_LIMIT * scale
        if abs(val) > lim:
            raise FdlabInputError(
                f"start state: {name} = {val:g} {unit} lies beyond {START_LIMIT:g} times the "
                f"scene's scale ({scale:.3g} {unit}); give a start within +-{lim:.3g} {unit}")
    z[: len(vals)] = vals
    return z


def _frictionless_start(scene) -> np.ndarray:
    """The frictionless free-mass steady state at t = 0 (a start on the sliding branch)."""
    exc = scene.excitation
    v = -float(np.sum(exc.sin / (scene.m * exc.harmonic_numbers * exc.w0)))
    z = np.zeros(2 + scene.law.n_states)
    z[1] = v
    return z


def shooting_indices(scene) -> np.ndarray:
    """The state components shot on: all, or without the position of a scene without
    spring (the position is neutral there)."""
    n = 2 + scene.law.n_states
    return np.arange(1, n) if scene.position_neutral else np.arange(n)


def _scales(scene) -> np.ndarray:
    return smooth.state_scales(scene)


def period_map(scene: Scene, rtol: float, method: str | None, base: np.ndarray | None = None,
               t_end: float | None = None, sign: float = 1.0, keep: bool = True,
               integrate=None) -> PeriodMap:
    """The map ``z -> sign * state(t_end)`` from ``z`` at t = 0, on :func:`shooting_indices`.

    ``base`` is the full state whose other components (the position of a scene without
    spring) stay fixed (default zeros); ``t_end`` defaults to the period. Set-valued laws
    are integrated event-driven (with the analytic ``dv1/dv0`` without spring, else the
    monodromy is left to finite differences: None), smooth laws by ``method``. The payload
    is ``(phases, x1, v1)`` for set-valued laws, None otherwise. ``integrate`` replaces
    :func:`fdlab.simulation.smooth.integrate_smooth` (the compiled integrator of
    :mod:`fdlab.simulation.jit.smoothlaws`).
    """
    idx = shooting_indices(scene)
    full0 = np.zeros(2 + scene.law.n_states) if base is None else np.asarray(base, dtype=float)
    t_end = scene.period if t_end is None else t_end

    def full_from(zr):
        y = full0.copy()
        y[idx] = zr
        return y

    if scene.law.set_valued and scene.position_neutral:
        def pmap(zr):
            y = full_from(zr)
            phases, x1, v1, dv = event_driven.integrate(scene, 0.0, y[0], y[1], t_end, rtol=rtol,
                                                        keep=keep, sensitivity=True)
            M = None if dv is None else np.array([[sign * dv]])
            return sign * np.array([x1, v1])[idx], M, (phases, x1, v1)
    elif scene.law.set_valued:
        def pmap(zr):
            y = full_from(zr)
            phases, x1, v1 = event_driven.integrate(scene, 0.0, y[0], y[1], t_end, rtol=rtol, keep=keep)
            return sign * np.array([x1, v1])[idx], None, (phases, x1, v1)
    else:
        integrate = integrate or smooth.integrate_smooth

        def pmap(zr):
            sol = integrate(scene, 0.0, full_from(zr), t_end, rtol=rtol, method=method)
            return sign * sol.y[:, -1][idx], None, None
    return pmap


def fd_step_of(scene, rtol: float) -> float:
    """Finite-difference step of the monodromy matrix, relative to the state scales:
    1e-7 on the event-driven map (exact to rounding or 1e-12), ``sqrt(rtol)`` (at least
    1e-6) on a smooth law's numerical map."""
    return 1e-7 if scene.law.set_valued else max(1e-6, float(np.sqrt(rtol)))


def _solve_from(scene, start, tol, rtol, method, max_iter, use_symmetry=True, guess=None,
                integrate=None):
    T = scene.period
    full0 = _start_state(scene, start)
    idx = shooting_indices(scene)
    scale = _scales(scene)[idx]
    fd_step = fd_step_of(scene, rtol)

    def full_from(zr):
        y = full0.copy()
        y[idx] = zr
        return y

    z_guess = None if guess is None else _start_state(scene, guess)[idx]
    # a monotone law has one periodic solution: the start does not pick it, so Newton may
    # begin at the guess without the period from the start state
    direct = z_guess is not None and scene.law.monotone

    if use_symmetry and scene.excitation.half_wave_symmetric:
        res = _shoot_half_period(period_map(scene, rtol, method, full0, 0.5 * T, -1.0,
                                            integrate=integrate), full0[idx], scale, tol,
                                 max_iter, fd_step, z_guess, direct)
        if res is not None:
            return res, full_from(res.state)
    res = _shoot_from_start(period_map(scene, rtol, method, full0, T, integrate=integrate), full0[idx], scale, tol, max_iter,
                            fd_step, z_guess, direct)
    return res, full_from(res.state)


def _shoot_from_start(pmap, z0, scale, tol, max_iter, fd_step, z_guess=None, direct=False):
    """Shooting on ``pmap`` for the motion that starts at ``z0``.

    One forward map first: with a stick phase it often lands on the solution at once
    (the free mass at rest at t = 0 is on its stick-slip solution), else its end state
    (or ``z_guess`` where given) starts Newton. With ``direct`` (one periodic solution
    exists) Newton starts at ``z_guess`` without that map.
    """
    if direct:
        return shoot(pmap, z_guess, scale, tol=tol, max_iter=max_iter, fd_step=fd_step)
    first = pmap(z0)
    if np.all(np.isfinite(first[0])) and np.max(np.abs(first[0] - z0) / scale) <= tol:
        return shoot(pmap, z0, scale, tol=tol, max_iter=max_iter, fd_step=fd_step, first=first)
    z1 = first[0] if z_guess is None else z_guess
    return shoot(pmap, z1, scale, tol=tol, max_iter=max_iter, fd_step=fd_step)


def _shoot_half_period(gmap, z0, scale, tol, max_iter, fd_step, z_guess=None, direct=False):
    """Shooting on the half-period map ``G(z) = -P_{T/2}(z)``, at half the cost per step.

    The laws are odd in the velocity (and the bristle state) and the spring in the
    position, so with a half-wave-symmetric excitation (``F(t + T/2) = -F(t)``) the period
    map is ``P = G o G``: a fixed point of ``G`` is a periodic solution with
    ``z(t + T/2) = -z(t)``, the monodromy matrix is ``DG^2`` (the Floquet multipliers are
    the squares of ``G``'s), and ``|P(z) - z| <= (1 + |DG|) |G(z) - z|`` to first order,
    the full-period residual reported. ``G`` is solved to ``tol / 2`` so that it stays
    below ``tol``. Returns None (the caller shoots on the full period) when ``G`` does
    not converge or its fixed point is unstable (a stable solution may then be
    asymmetric). Started as on the full period (:func:`_shoot_from_start`).
    """
    try:
        half = _shoot_from_start(gmap, z0, scale, 0.5 * tol, max_iter, fd_step, z_guess, direct)
    except TooStiffError:
        raise  # the full period is as stiff
    except FdlabConvergenceError:
        return None  # Newton strayed where the integrator fails: the full period decides
    if not half.converged:
        return None
    rho = float(np.max(np.abs(half.floquet))) if half.floquet.size else 0.0
    if rho >= 1.0:
        return None
    return ShootingResult(half.state, True, half.residual * (1.0 + rho), half.iterations,
                          half.monodromy @ half.monodromy,
                          "converged (half-period symmetric shooting)", half.payload, half_period=True)


def _finish(scene, res, y0, rtol, method, tol, integrate=None) -> PeriodicSolution:
    T = scene.period
    if scene.law.set_valued:
        phases, x1, v1 = res.payload
        # half period: the phases cover [0, T/2); z(t + T/2) = -z(t) gives the second half,
        # with x(t + T/2) = x(0) + x(T/2) - x(t): energies and stick time double, no drift
        trajectory = Trajectory(phases, T, mirror=y0[0] + x1 if res.half_period else None)
        drift = 0.0 if res.half_period else x1 - y0[0]
        used = scene.law.method_name
    else:
        integrate = integrate or smooth.integrate_smooth
        sol = integrate(scene, 0.0, y0, T, rtol=rtol, method=method, energies=True, dense=True)
        yend = sol.y[:, -1]
        trajectory = Trajectory([DenseSegment(0.0, T, sol.sol, 2 + scene.law.n_states, yend)], T)
        drift = yend[0] - y0[0]
        used = method
        if res.half_period:
            # the full period integrated here checks the half-period fixed point: a new
            # integration carries its own error (measured: closures of 1e-10 .. 1.5e-5 at
            # rtol 1e-11 .. 1e-6), so it must close to 1e3 rtol; a broken symmetry (a slip
            # stepped over in one half) misses by far more
            idx = shooting_indices(scene)
            closure = float(np.max(np.abs(yend[: len(y0)][idx] - y0[idx]) / _scales(scene)[idx]))
            limit = max(tol, 1e3 * rtol)
            if not closure <= limit:
                res = dataclasses.replace(res, converged=False, residual=closure, message=(
                    f"the half-period solution does not close over the full period "
                    f"({closure:.2g} > {limit:.2g}); try use_symmetry=False or a tighter rtol"))
    E, W, C = (trajectory.copies * e for e in _phase_energies(scene, trajectory.segments))
    frac = trajectory.stick_fraction(scene)
    if frac >= 1 - 1e-12:
        regime = "stick"
    elif frac > 0:
        regime = "stick-slip"
    else:
        regime = "continuous"
    fl = res.floquet
    sol = PeriodicSolution(
        scene=scene, state0=y0, converged=res.converged, residual=res.residual,
        iterations=res.iterations, floquet=fl, E_d=float(E), W_in=float(W), E_damper=float(C),
        drift=float(drift), regime=regime, stick_fraction=float(frac), method=used,
        message=res.message, trajectory=trajectory,
    )
    _check_energy(sol, rtol)
    return sol


#: Energy balance ``|W_in - E_d - E_damper|`` (relative, :attr:`PeriodicSolution.
#: energy_mismatch`) that a converged solution must meet: closed-form slip phases are
#: exact but for rounding (measured at most 3.5e-13 over the extreme-case grid and the
#: spring/damper scenes up to k = 1e4 m w0^2, c = 1e6 m w0), so 1e-8; numerical
#: integration carries an error of order rtol: measured at most 5.0e3 rtol (Stribeck,
#: v_s = 1e-6 v0, DOP853 at 1e-12) and 3.1e3 rtol (switch, eta = 1e-6, BDF at 1e-10)
#: over the extreme-case grid and the regularisation-bias sweeps, at most 53 rtol over
#: the work-precision laws at rtol 1e-4 .. 1e-8 (every method), so 1e5 rtol, at least
#: 1e-8 and at most 0.1 (a tenth of the input work missing is no solution at any rtol).
ENERGY_TOL_EXACT = 1e-8
ENERGY_TOL_PER_RTOL = 1e5
ENERGY_TOL_MAX = 0.1


def energy_tolerance(scene, rtol: float) -> float:
    """The energy mismatch a converged solution of ``scene`` at ``rtol`` may have."""
    if scene.law.set_valued and scene.law.constant_slip:
        return ENERGY_TOL_EXACT
    return min(max(ENERGY_TOL_EXACT, ENERGY_TOL_PER_RTOL * rtol), ENERGY_TOL_MAX)


def _check_energy(sol: PeriodicSolution, rtol: float) -> None:
    """A solution whose energy does not balance, or whose e_d is not finite, is not
    converged, whatever the shooting residual says (a spring too weak for the closed
    form once gave e_d 3.886 for 1.238 with a mismatch of -2.1, "converged")."""
    if not sol.converged:
        return
    tol = energy_tolerance(sol.scene, rtol)
    mismatch = sol.energy_mismatch
    if not math.isfinite(sol.e_d):
        sol.converged = False
        sol.message = f"e_d = {sol.e_d} is not a finite number"
    elif not abs(mismatch) <= tol:
        sol.converged = False
        sol.message = (f"the energy does not balance: W_in - E_d - E_damper = {mismatch:.3g} "
                       f"of the input work, above {tol:.3g} (the integrator's accuracy); the "
                       "scene is outside what the simulator resolves or needs a tighter rtol")


def stick_velocity(scene) -> float:
    """Velocity below which a smooth law may count as sticking (the law's
    :meth:`~fdlab.friction.SmoothLaw.stick_velocity`)."""
    return scene.law.stick_velocity(scene)


def _smooth_stick_fraction(scene, dense) -> float:
    """Stick fraction of a smooth law's motion given by ``dense(t) -> [x, v, z...]`` over
    one period (:meth:`~fdlab.simulation.trajectory.DenseSegment.stuck_time`)."""
    segment = DenseSegment(0.0, scene.period, dense, 2 + scene.law.n_states)
    return segment.stuck_time(scene) / scene.period


def find_periodic_solution(
    scene: Scene,
    start: ArrayLike | None = None,
    tol: float = 1e-12,
    rtol: float | None = None,
    method: str | None = None,
    max_iter: int = 40,
    check_alternatives: bool = False,
    use_symmetry: bool = True,
    guess: ArrayLike | None = None,
) -> PeriodicSolution:
    """The stable periodic solution of a scene by single-point shooting.

    Parameters
    ----------
    scene : Scene
    start : sequence of float, optional
        Initial state ``(x, v[, z])`` at t = 0; default: at rest at x = 0. Where several
        stable periodic solutions exist (Fs > Fd), the start picks one.
    tol : float
        Shooting tolerance on ``|P(z) - z|`` relative to ``v0`` (and ``v0/w0``).
    rtol : float, optional
        Integrator tolerance: numerical slip phases (default 1e-12) or smooth laws
        (the law's :meth:`~fdlab.friction.FrictionLaw.default_rtol` for the method).
    method : str, optional
        Smooth laws only: a ``solve_ivp`` method (default per law,
        :meth:`fdlab.friction.SmoothLaw.default_method`).
    max_iter : int
        Newton iterations at most.
    check_alternatives : bool
        Also shoot from the frictionless sliding state and report a different stable
        solution in ``alternatives``.
    use_symmetry : bool
        With a half-wave-symmetric excitation (no mean, no even harmonic), shoot first on
        the half-period map ``-P_{T/2}`` (half the cost per Newton step); the result is
        checked on the full period, and the full period map is used where that fails.
    guess : sequence of float, optional
        First Newton iterate ``(x, v[, z])`` at t = 0 (e.g. extrapolated from the
        neighbouring levels of a curve). The motion still starts from ``start``: when one
        period from there is already periodic (a stick resets the state) that is the
        answer, and ``guess`` only replaces that period's end state as Newton's start.
        Where several stable solutions exist, Newton may reach a different one from it.
        For a monotone law (one periodic solution, :attr:`FrictionLaw.monotone`) Newton
        starts at ``guess`` directly.

    Returns
    -------
    PeriodicSolution
    """
    rtol, method, tol_eff = solver_settings(scene, tol, rtol, method)

    def solve(start_state, guess_state=None, finish_always=True):
        """(solution, shooting converged); the solution is None where the shooting did
        not converge and ``finish_always`` is False. The compiled kernel where one
        applies (:mod:`fdlab.simulation.jit`), else the reference."""
        kernels = scene.law.compiled()  # None under FDLAB_NO_JIT=1
        if kernels is not None and kernels.loaded() and kernels.applies(scene) and (
                method is None or method == scene.law.compiled_solver):
            full0 = _start_state(scene, start_state)
            g = None if guess_state is None else _start_state(scene, guess_state)
            out = kernels.periodic_solution(scene, full0, g, tol_eff, max_iter, use_symmetry, rtol)
            if out is not None:
                shot = out.converged
                _check_energy(out, rtol)
                return out, shot
        res, y0 = _solve_from(scene, start_state, tol_eff, rtol, method, max_iter, use_symmetry,
                              guess_state)
        if not (finish_always or res.converged):
            return None, False
        return _finish(scene, res, y0, rtol, method, tol_eff), res.converged

    sol, _ = solve(start, guess)
    if check_alternatives:
        alt, shot = solve(_frictionless_start(scene), finish_always=False)
        if shot:
            scale = max(abs(sol.E_d), 1e-12 * scene.F0 * scene.v0 * scene.period)
            if abs(alt.E_d - sol.E_d) > 1e-6 * scale or alt.regime != sol.regime:
                sol.alternatives.append({
                    "start": [float(s) for s in _frictionless_start(scene)], "e_d": alt.e_d,
                    "E_d": alt.E_d, "regime": alt.regime, "stick_fraction": alt.stick_fraction,
                })
    return sol


def solver_settings(scene: Scene, tol: float = 1e-12, rtol: float | None = None,
                    method: str | None = None) -> tuple[float, str | None, float]:
    """``(rtol, method, tol_eff)`` of :func:`find_periodic_solution`: the defaults filled
    in and checked, and the shooting tolerance the integrator allows (the period map is
    only as exact as its integrator)."""
    set_valued = scene.law.set_valued
    if scene.law.static_force == 0 and scene.position_neutral and scene.damping == 0:
        raise FdlabInputError(
            "friction force 0 on a mass without spring or damper: the velocity is neutral "
            "(v = const - F0/(m w0) cos w0 t is periodic for every constant), so there is no "
            "unique periodic solution, and e_d = 0; give fr > 0 or a damper c"
        )
    if set_valued and method is not None:
        raise FdlabInputError(f"method {method!r} applies to smooth laws only; {scene.law.name} is integrated event-driven")
    if method is None and not set_valued:
        method = scene.law.default_method(scene)
    why = None if set_valued else scene.law.refused_solvers.get(method)
    if why:
        others = [m for m in SMOOTH_METHODS if m not in scene.law.refused_solvers]
        raise FdlabInputError(
            f"method {method!r} cannot integrate the {scene.law.name} model: {why}; use "
            f"{scene.law.solver} (the default) or {', '.join(m for m in others if m != scene.law.solver)}"
        )
    if rtol is None:
        rtol = scene.law.default_rtol(method)
    rtol = require_physical("rtol", rtol, "solver options")
    # the period map is only as exact as its integrator: closed-form slip phases are exact
    # to rounding; numerical slip phases (DOP853) and smooth laws (Radau) carry an error
    # of order rtol per step, which sets the floor of the shooting residual
    if set_valued and scene.law.constant_slip:
        tol_eff = tol
    elif set_valued:
        tol_eff = max(tol, 1e3 * rtol)
    else:
        tol_eff = max(tol, 10 * rtol)
    return rtol, method, tol_eff
