"""Closed-form theory of the free mass with Coulomb friction (section 2 of the paper).

The scene is the free mass of Fig. 1(b), ``m a = F0 sin(w0 t) - F_r``, with Coulomb
friction (Eq. 1), optionally with a static force ``Fs`` above the dynamic force
``Fd = gamma Fs``. Everything here is normalised (Eqs. 2 and 10): time ``tau = w0 t``,
velocity in units of ``v0 = F0 / (m w0)``, force in units of ``F0``, energy in units of
``F0^2 / (m w0^2)``; so without loss of generality ``m = w0 = F0 = 1`` and

    dv/dtau = sin(tau) - f_d sgn(v)      while sliding, with ``f_d = gamma f``,
    v = 0                                while ``|sin(tau)| <= f`` (stick),

where ``f = Fs / F0`` is the normalised *static* friction force, the abscissa of Figs. 2
and 4. Only the stable periodic solutions are described; they are symmetric,
``v(tau + pi) = -v(tau)``.

Continuous sliding
    The velocity changes sign at ``tau = a`` and ``a + pi`` without stopping. The
    half-period condition ``v(a + pi) = 0`` gives ``cos a = pi f_d / 2`` and, for
    ``a < tau < a + pi``, ``v = cos a - cos tau - f_d (tau - a)``, whose integral is
    ``2 sin a``; hence ``e_d = 2 f_d * 2 sin a = 4 f_d sqrt(1 - pi^2 f_d^2 / 4)``. The
    mass keeps sliding through ``v = 0`` only if the force there exceeds the static
    force, ``sin a > f``.

Stick-slip
    The mass sticks until the force reaches ``f`` at ``tau1 = arcsin f`` (break-away),
    slides with ``v = cos tau1 - cos tau - f_d (tau - tau1)`` until ``v(tau2) = 0``, and
    sticks again until ``tau1 + pi``, where the same happens with the opposite sign. This
    needs ``tau2 <= tau1 + pi``, i.e. ``v(tau1 + pi) = 2 cos tau1 - pi f_d <= 0``; then
    ``tau2`` lies in ``[pi - arcsin f_d, pi + tau1]``, where ``|sin tau2| <= f`` so the mass
    does stick. The distance slid is
    ``Dx = (tau2 - tau1) cos tau1 - (sin tau2 - sin tau1) - f_d (tau2 - tau1)^2 / 2``
    and ``e_d = 2 f_d Dx``.

Which branch exists
    With ``sin tau1 = f`` and ``cos a = pi f_d / 2`` both conditions compare ``a`` with
    ``tau1``: continuous sliding needs ``a > tau1`` and stick-slip ``a <= tau1``. They are
    complementary, so for every ``gamma`` in ``(0, 1]`` and ``0 <= f < 1`` exactly one
    symmetric periodic solution exists; the switch is at
    ``f* = 1 / sqrt(1 + pi^2 gamma^2 / 4)`` (:func:`stick_slip_threshold`; Eq. 6 for
    ``gamma = 1``), where both give the same motion (``a = tau1``, ``tau2 = tau1 + pi``),
    so ``e_d`` is continuous there. There is therefore *no* hysteresis between the two
    symmetric branches and no gap where neither exists. For ``f >= 1`` the force never
    exceeds the static force and the mass sticks for ever (Eq. 3), ``e_d = 0``.
    ``branch="from-rest"`` (the default, the paper's "analytical" curve) is the solution
    reached by the mass started at rest; since only one periodic solution exists it is
    simply that one. Asking for a branch where it does not exist returns NaN there.

For ``gamma = 1`` the optimum is ``f_r|max = sqrt(2) / pi`` (Eq. 8) with
``e_d|max = 4 / pi`` (Eq. 9), in the continuous-sliding region. For ``gamma < 1`` the
continuous branch is the Coulomb curve of ``f_d = gamma f``, so the same maximum
``4 / pi`` is reached at ``f = sqrt(2) / (pi gamma)`` as long as that point lies below
``f*``, i.e. for ``gamma >= 2 / pi = 0.6366`` (the "Fd >= 0.64 Fs" of the paper's
introduction); for smaller ``gamma`` the stick-slip branch, which falls with ``f``, caps the curve and
the optimum is the switch point ``f*`` itself (:func:`coulomb_optimum`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fdlab.errors import FdlabInputError

#: Normalised friction force at the transition from stick-slip to continuous sliding
#: (Eq. 6): ``1 / sqrt(1 + pi^2 / 4) = 0.537029...``.
THRESHOLD: float = 1.0 / np.sqrt(1.0 + np.pi**2 / 4.0)
#: Normalised optimum friction force (Eq. 8): ``sqrt(2) / pi = 0.450158...``.
F_OPT: float = np.sqrt(2.0) / np.pi
#: Maximum normalised energy dissipation (Eq. 9, normalised by Eq. 10): ``4 / pi = 1.273240...``.
ED_MAX: float = 4.0 / np.pi
#: Phase lag of the velocity (and of the friction force) behind the excitation at the
#: optimum (Eq. 8): ``pi / 4``.
PHASE_OPT: float = np.pi / 4.0

REGIMES = ("stick", "stick-slip", "continuous")
BRANCHES = ("from-rest", "stick-slip", "continuous")

# Root of v(tau2) = 0 to machine precision: brentq's own floor is xtol + 4 eps |tau2|.
_XTOL = 1e-15
_RTOL = 4.0 * np.finfo(float).eps


@dataclass(frozen=True)
class CoulombPeriodic:
    """The periodic solution of the normalised free mass, one entry per friction level.

    Attributes
    ----------
    f : numpy.ndarray
        Normalised static friction force ``Fs / F0`` (Eq. 2).
    gamma : float
        ``Fd / Fs``.
    regime : numpy.ndarray of str
        ``"stick"``, ``"stick-slip"`` or ``"continuous"`` (Eqs. 3-5); ``""`` where the
        requested branch does not exist.
    e_d : numpy.ndarray
        Normalised energy dissipated per period (Eq. 10); NaN where the requested branch
        does not exist.
    stick_fraction : numpy.ndarray
        Fraction of the period spent at rest: 1 in stick, 0 in continuous sliding,
        ``(pi - (tau2 - tau1)) / pi`` in stick-slip.
    phase_shift : numpy.ndarray
        Continuous sliding: the lag ``a = arccos(pi f_d / 2)`` [rad] of the velocity's zero
        crossings (and so of the friction force's reversals and of its fundamental) behind
        those of the excitation force; ``pi / 4`` at the optimum (Eq. 8). NaN in the other
        regimes, where the velocity is not a phase-shifted sliding motion.
    tau_start, tau_stop : numpy.ndarray
        Start and end ``w0 t`` of the positive slip phase: ``(a, a + pi)`` in continuous
        sliding, ``(tau1, tau2)`` in stick-slip, NaN in stick. The negative slip phase is
        the same shifted by ``pi``.
    """

    f: np.ndarray
    gamma: float
    regime: np.ndarray
    e_d: np.ndarray
    stick_fraction: np.ndarray
    phase_shift: np.ndarray
    tau_start: np.ndarray
    tau_stop: np.ndarray


def _check(f: ArrayLike, gamma: float, branch: str = "from-rest") -> np.ndarray:
    f_arr = np.asarray(f, dtype=float)
    if not np.all(np.isfinite(f_arr)) or np.any(f_arr < 0):
        raise FdlabInputError(
            f"theory: normalised friction force f = {f!r} must be finite and >= 0")
    if not (np.isfinite(gamma) and 0 < gamma <= 1):
        raise FdlabInputError(
            f"theory: gamma = Fd/Fs = {gamma!r} must lie in (0, 1]; use gamma = 1 for Fs = Fd")
    if branch not in BRANCHES:
        raise FdlabInputError(
            f"theory: branch {branch!r} is not known; allowed values are {', '.join(BRANCHES)}")
    return f_arr


def stick_slip_threshold(gamma: float = 1.0) -> float:
    """Static friction level above which the mass sticks in every half period.

    ``f* = 1 / sqrt(1 + pi^2 gamma^2 / 4)``; for ``gamma = 1`` this is Eq. 6.

    Parameters
    ----------
    gamma : float
        ``Fd / Fs`` in ``(0, 1]``.

    Returns
    -------
    float
        ``f*``: continuous sliding for ``f < f*``, stick-slip for ``f* <= f < 1``.
    """
    _check(0.0, gamma)
    return float(1.0 / np.sqrt(1.0 + (np.pi * gamma) ** 2 / 4.0))


def _slip_velocity(tau: np.ndarray | float, tau1: float, fd: float) -> np.ndarray | float:
    """Velocity of a slip that starts from rest at ``tau1``: ``cos tau1 - cos tau - fd (tau - tau1)``."""
    return np.cos(tau1) - np.cos(tau) - fd * (tau - tau1)


def _stick_slip_stops(f: np.ndarray, fd: np.ndarray) -> np.ndarray:
    """Ends ``tau2`` of the slips that start at ``tau1 = arcsin f`` (needs ``f*`` <= f < 1).

    The velocity rises while ``sin tau > fd`` and falls on ``(pi - arcsin fd, 2 pi + arcsin fd)``,
    so there it has a single zero; this bracket stays away from the (double, for
    ``fd = f``) zero at ``tau1`` itself. On the bracket, inside ``[pi / 2, 3 pi / 2]``,
    the velocity is concave (``v'' = cos tau``) and falls from its maximum at ``lo``:
    Newton's method from ``hi``, where ``v < 0``, approaches the zero from the right and
    never leaves the bracket (a step that would is bisected, as a guard). All levels at
    once, to brentq's floor ``xtol + 4 eps |tau2|`` (vectorised: one Python loop per
    curve, not per level): 11 steps on the paper's levels where bisection took 52.
    """
    tau1 = np.arcsin(f)
    lo, hi = np.pi - np.arcsin(fd), np.pi + tau1
    v_lo, v_hi = _slip_velocity(lo, tau1, fd), _slip_velocity(hi, tau1, fd)
    # v(lo) <= 0 only at f -> 1, gamma = 1, where v(lo) ~ (lo - tau1)^3 underflows the
    # rounding of its terms; e_d there is below 1e-15 and insensitive to tau2 (dE/dtau2 =
    # 2 fd v = 0). v(hi) >= 0 exactly at f*: the slip lasts the whole half period.
    out = np.where(v_lo <= 0.0, lo, np.where(v_hi >= 0.0, hi, np.nan))
    todo = np.isnan(out)
    idx = np.flatnonzero(todo)  # the levels still iterating
    a, b, t1, d = lo[idx], hi[idx], tau1[idx], fd[idx]  # v(a) > 0 > v(b)
    t = b.copy()
    last = np.full(t.shape, np.inf)  # the previous step's length
    for _ in range(200):
        with np.errstate(divide="ignore", invalid="ignore"):
            new = t - _slip_velocity(t, t1, d) / (np.sin(t) - d)  # v' = sin tau - fd
        new = np.where((new > a) & (new <= b), new, 0.5 * (a + t))
        step = np.abs(new - t)
        # converged, or the steps stopped shrinking: v's rounding (near the double zero
        # of f -> 1, steps of a few ulp that jump back and forth) sets the floor there
        done = (step <= _XTOL + _RTOL * np.abs(new)) | (step >= last)
        out[idx[done]] = new[done]
        if done.all():
            break
        keep = ~done
        idx, a, b, t1, d, t, last = idx[keep], a[keep], b[keep], t1[keep], d[keep], new[keep], step[keep]
    else:
        out[idx] = t
    return out


def coulomb_periodic(f: ArrayLike, gamma: float = 1.0, branch: str = "from-rest") -> CoulombPeriodic:
    """Closed-form periodic solution of the free mass with Coulomb friction (section 2).

    Parameters
    ----------
    f : array_like
        Normalised static friction force ``f_r = Fs / F0`` (Eq. 2), >= 0.
    gamma : float, optional
        ``Fd / Fs`` in ``(0, 1]``; 1 (default) is classical Coulomb friction (Eq. 1).
    branch : {"from-rest", "stick-slip", "continuous"}
        Which symmetric periodic solution. ``"from-rest"`` (default, the analytical curve of
        Figs. 2 and 4) is the one the mass reaches when started at rest; it is the only one
        (see the module docstring), so it is the stick-slip branch for ``f >= f*`` and the
        continuous-sliding branch below. The other two return NaN ``e_d`` where that branch
        does not exist.

    Returns
    -------
    CoulombPeriodic
        Regime (Eqs. 3-5), ``e_d`` (Eq. 10 applied to Eq. 7), stick fraction, phase shift and
        slip interval, each shaped like ``f``.
    """
    f_arr = _check(f, gamma, branch)
    flat = f_arr.ravel()
    n = flat.size
    regime = np.full(n, "", dtype=object)
    e_d, stick, phase, t0, t1 = (np.full(n, np.nan) for _ in range(5))
    f_star = stick_slip_threshold(gamma)
    fd = gamma * flat
    # Eq. 3: the force never exceeds Fs
    sel = flat >= 1.0
    if branch == "from-rest":
        regime[sel], e_d[sel], stick[sel] = "stick", 0.0, 1.0
    # Eq. 5: continuous sliding
    sel = flat < f_star
    if branch in ("from-rest", "continuous") and sel.any():
        a = np.arccos(np.pi * fd[sel] / 2.0)
        regime[sel], stick[sel], phase[sel] = "continuous", 0.0, a
        e_d[sel] = 4.0 * fd[sel] * np.sqrt(1.0 - (np.pi * fd[sel] / 2.0) ** 2)
        t0[sel], t1[sel] = a, a + np.pi
    # Eq. 4: stick-slip
    sel = (flat >= f_star) & (flat < 1.0)
    if branch in ("from-rest", "stick-slip") and sel.any():
        fi, fdi = flat[sel], fd[sel]
        tau1 = np.arcsin(fi)
        tau2 = _stick_slip_stops(fi, fdi)
        dt = tau2 - tau1
        dx = dt * np.cos(tau1) - (np.sin(tau2) - np.sin(tau1)) - fdi * dt**2 / 2.0
        regime[sel], t0[sel], t1[sel] = "stick-slip", tau1, tau2
        e_d[sel] = 2.0 * fdi * np.maximum(dx, 0.0)
        stick[sel] = (np.pi - dt) / np.pi
    shape = f_arr.shape
    return CoulombPeriodic(
        f=f_arr, gamma=float(gamma), regime=regime.reshape(shape), e_d=e_d.reshape(shape),
        stick_fraction=stick.reshape(shape), phase_shift=phase.reshape(shape),
        tau_start=t0.reshape(shape), tau_stop=t1.reshape(shape),
    )


def _scalar_or_array(x: np.ndarray) -> np.ndarray | float | str:
    return x if x.ndim else x.item()


def coulomb_ed(f: ArrayLike, gamma: float = 1.0, branch: str = "from-rest") -> np.ndarray | float:
    """Normalised energy dissipated per period, ``e_d(f_r)`` (Eqs. 7 and 10; Fig. 2, Fig. 4).

    Continuous sliding: ``e_d = 4 gamma f sqrt(1 - pi^2 gamma^2 f^2 / 4)``; stick-slip:
    ``e_d = 2 gamma f Dx`` with the slid distance ``Dx`` of the module docstring; 0 for
    ``f >= 1``. At ``gamma = 1`` the maximum is Eq. 9 at Eq. 8, and the regimes switch at
    Eq. 6.

    Parameters
    ----------
    f, gamma, branch
        As :func:`coulomb_periodic`.

    Returns
    -------
    float or numpy.ndarray
        ``e_d`` shaped like ``f``; NaN where the requested branch does not exist.
    """
    return _scalar_or_array(coulomb_periodic(f, gamma, branch).e_d)


def coulomb_regime(f: ArrayLike, gamma: float = 1.0) -> np.ndarray | str:
    """Regime of the periodic solution (Eqs. 3-5, with the threshold of Eq. 6 at ``gamma = 1``).

    Returns
    -------
    str or numpy.ndarray of str
        ``"stick"`` for ``f >= 1``, ``"stick-slip"`` for ``f* <= f < 1`` and
        ``"continuous"`` below (:func:`stick_slip_threshold`).
    """
    f_arr = _check(f, gamma)
    f_star = stick_slip_threshold(gamma)
    out = np.where(f_arr >= 1.0, "stick", np.where(f_arr >= f_star, "stick-slip", "continuous"))
    return _scalar_or_array(out.astype(object))


def coulomb_stick_fraction(f: ArrayLike, gamma: float = 1.0) -> np.ndarray | float:
    """Fraction of the period during which the mass is at rest (see :class:`CoulombPeriodic`)."""
    return _scalar_or_array(coulomb_periodic(f, gamma).stick_fraction)


def coulomb_phase_shift(f: ArrayLike, gamma: float = 1.0) -> np.ndarray | float:
    """Lag [rad] of the velocity behind the force in continuous sliding; ``pi / 4`` at Eq. 8.

    ``a = arccos(pi gamma f / 2)``; NaN outside continuous sliding.
    """
    return _scalar_or_array(coulomb_periodic(f, gamma).phase_shift)


def coulomb_velocity(tau: ArrayLike, f: float, gamma: float = 1.0) -> np.ndarray:
    """Normalised velocity ``v / v0`` of the periodic solution at ``tau = w0 t``.

    ``tau = 0`` is the phase zero of the excitation ``sin(tau)``. Useful to plot the
    analytical motion and to check a simulation sample by sample.

    Parameters
    ----------
    tau : array_like
        Normalised times (any real values; the solution is ``2 pi``-periodic).
    f : float
        Normalised static friction force (a scalar).
    gamma : float, optional
        ``Fd / Fs``.
    """
    sol = coulomb_periodic(float(f), gamma)
    tau = np.asarray(tau, dtype=float)
    if sol.regime.item() == "stick":
        return np.zeros_like(tau)
    start, stop = float(sol.tau_start), float(sol.tau_stop)
    # fold onto the half period [start, start + pi) and use v(tau + pi) = -v(tau)
    shifted = np.mod(tau - start, 2.0 * np.pi)
    sign = np.where(shifted < np.pi, 1.0, -1.0)
    local = start + np.mod(shifted, np.pi)
    v = _slip_velocity(local, start, gamma * float(f))
    return sign * np.where(local <= stop, v, 0.0)


def coulomb_optimum(gamma: float = 1.0) -> tuple[float, float]:
    """Optimum static friction level and the maximum ``e_d`` for a given ``gamma``.

    The continuous branch is the Coulomb curve of ``f_d = gamma f`` and rises up to
    ``f = sqrt(2) / (pi gamma)``; the stick-slip branch falls with ``f`` (checked on a dense
    grid in the tests for ``gamma`` from 0.2 to 1). So for ``gamma >= 2 / pi`` the optimum
    is Eqs. 8 and 9 with ``f_d = gamma f``: ``f = sqrt(2) / (pi gamma)``, ``e_d = 4 / pi``;
    for smaller ``gamma`` it is the switch point ``f*`` itself (:func:`stick_slip_threshold`),
    where ``e_d = 4 gamma f* sqrt(1 - pi^2 gamma^2 f*^2 / 4)`` falls below ``4 / pi``.

    Returns
    -------
    (float, float)
        ``(f_opt, e_d_max)``.
    """
    _check(0.0, gamma)
    f_opt = min(F_OPT / gamma, stick_slip_threshold(gamma))
    fd = gamma * f_opt
    return float(f_opt), float(4.0 * fd * np.sqrt(1.0 - (np.pi * fd / 2.0) ** 2))
