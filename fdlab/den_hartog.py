"""Den Hartog's exact steady state of the forced oscillator with Coulomb and viscous friction.

The system is ``m x'' + c x' + k x = F0 sin(w t) - Fd sgn(x')`` (Fig. 1a of the paper with
Coulomb friction, Fs = Fd). Den Hartog (1931, "Forced vibrations with combined Coulomb
and viscous friction", Trans. ASME 53, APM-53-9) solved it exactly for the motion that
slides all the time and reverses twice per period without sticking ("two stops per
cycle"), half-wave symmetric: ``x(t + T/2) = -x(t)``. This module re-derives that
solution; it is exact (no harmonic balance, no equivalent linearisation), up to the
rounding of the formulas below.

Derivation. Put t = 0 at a reversal from downward to upward motion, ``x(0) = -X``,
``x'(0) = 0``, and let the force be ``F0 sin(w t + phi)`` there. On ``0 < t < T/2`` the
mass moves up, so ``m x'' + c x' + k x = F0 sin(w t + phi) - Fd``: a linear equation,
``x = Xl sin(w t + phi - psi) - Fd/k + h(t)`` with the linear response
``Xl = F0 / sqrt((k - m w^2)^2 + (c w)^2)``, ``psi = atan2(c w, k - m w^2)``, and ``h`` a free
motion, ``(h, h')(t) = Phi(t) (h0, h0')`` with the transition matrix ``Phi`` of
``m h'' + c h' + k h = 0``. Half-wave symmetry, ``(x, x')(T/2) = -(x, x')(0)``, with
``Xl sin`` changing sign over T/2, leaves ``(Phi(T/2) + I) (h0, h0') = (2 Fd/k, 0)``:
``h0`` follows without ``phi``. The reversal ``x'(0) = 0`` gives
``cos(phi - psi) = -h0' / (w Xl)`` and the amplitude is
``X = Fd/k - h0 - Xl sin(phi - psi)``, with ``sin(phi - psi) = -sqrt(1 - cos^2)`` (the
root where t = 0 is a minimum of x).

Without viscous damping (c = 0), with ``r = w / w_n``, ``w_n = sqrt(k/m)``,
``f = Fd / F0``: ``h0 = Fd/k``, ``h0' = (Fd/k) w_n sin(pi/r) / (1 + cos(pi/r))``, and

    X / (F0/k) = sqrt( 1 / (1 - r^2)^2 - (f U)^2 ),   U = sin(pi/r) / (r (1 + cos(pi/r))),

Den Hartog's closed form as the textbooks give it (e.g. Den Hartog, Mechanical
Vibrations, 4th ed., section 8.4): :func:`amplitude_undamped`.

The solution holds where its assumption does: the velocity keeps its sign between the
reversals, and at a reversal the applied force exceeds the friction force
(``|F0 sin(phi) + k X| > Fd``: otherwise the mass sticks there). :func:`steady_state`
checks both and returns NaN where either fails (the motion then has stick phases).
The energy dissipated per period by friction is ``E_d = 4 Fd X`` (the mass slides 4X).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Samples of the half period on which the velocity's sign is checked.
CHECK_SAMPLES = 2000


@dataclass(frozen=True)
class DenHartogState:
    """The steady state at one frequency (NaN fields where the motion sticks)."""

    #: amplitude X [m] (x runs from -X to X)
    amplitude: float
    #: phase of the force at the lowest point of x: force ``F0 sin(w t + phi)``, x(0) = -X
    phi: float
    #: energy dissipated by friction per period, 4 Fd X [J]
    E_d: float
    #: lag of the displacement's fundamental harmonic behind the force's [rad]
    phase_lag: float
    #: whether the continuous-sliding assumption holds at this frequency
    valid: bool


def _transition(m: float, c: float, k: float, t) -> np.ndarray:
    """``Phi(t)`` of ``m h'' + c h' + k h = 0`` (underdamped), in closed form; for an
    array ``t`` the matrices are stacked along the last axis."""
    wn = math.sqrt(k / m)
    zeta = c / (2.0 * math.sqrt(k * m))
    wd = wn * math.sqrt(1.0 - zeta**2)
    a = zeta * wn
    t = np.asarray(t, dtype=float)
    e = np.exp(-a * t)
    cs, sn = np.cos(wd * t), np.sin(wd * t)
    return e * np.array([[cs + a / wd * sn, sn / wd],
                         [-(wn**2) / wd * sn, cs - a / wd * sn]])


def steady_state(w: float, m: float, k: float, c: float, F0: float, Fd: float) -> DenHartogState:
    """Den Hartog's exact continuous-sliding steady state at radian frequency ``w``.

    Parameters
    ----------
    w : float
        Excitation frequency [rad/s].
    m, k, c : float
        Mass [kg], spring [N/m] (> 0), viscous damper [N s/m] (underdamped:
        ``c < 2 sqrt(k m)``).
    F0, Fd : float
        Force amplitude and Coulomb friction force [N].

    Returns
    -------
    DenHartogState
        NaN fields and ``valid = False`` where no continuous-sliding solution exists.
    """
    if not (k > 0 and m > 0 and 0 <= c < 2 * math.sqrt(k * m)):
        raise ValueError("need m > 0, k > 0 and 0 <= c < 2 sqrt(k m)")
    nan = DenHartogState(math.nan, math.nan, math.nan, math.nan, False)
    T = 2 * math.pi / w
    Xl = F0 / math.hypot(k - m * w * w, c * w)
    psi = math.atan2(c * w, k - m * w * w)
    A = _transition(m, c, k, 0.5 * T) + np.eye(2)
    try:
        h0, hv0 = np.linalg.solve(A, np.array([2 * Fd / k, 0.0]))
    except np.linalg.LinAlgError:
        return nan
    cos_a = -hv0 / (w * Xl)
    if not abs(cos_a) <= 1.0:
        return nan
    sin_a = -math.sqrt(1.0 - cos_a**2)
    a = math.atan2(sin_a, cos_a)
    phi = a + psi
    X = Fd / k - h0 - Xl * sin_a
    # the assumption: x' > 0 inside (0, T/2), and no stick at the reversal
    t = np.linspace(0.0, 0.5 * T, CHECK_SAMPLES + 1)[1:-1]
    v = _velocity(t, m, c, k, w, Xl, a, h0, hv0)
    breaks = F0 * math.sin(phi) + k * X > Fd
    if not (np.all(v > 0) and breaks and X > 0):
        return nan
    lag = _fundamental_lag(m, c, k, w, Xl, a, h0, hv0, phi, Fd)
    return DenHartogState(float(X), float(phi), float(4 * Fd * X), lag, True)


def _free(t, m, c, k, h0, hv0):
    """The free motion ``(h, h')(t)`` from ``(h0, h0')``."""
    P = _transition(m, c, k, t)
    return P[0, 0] * h0 + P[0, 1] * hv0, P[1, 0] * h0 + P[1, 1] * hv0


def _displacement(t, m, c, k, w, Xl, a, h0, hv0, Fd):
    return Xl * np.sin(w * t + a) - Fd / k + _free(t, m, c, k, h0, hv0)[0]


def _velocity(t, m, c, k, w, Xl, a, h0, hv0):
    return Xl * w * np.cos(w * t + a) + _free(t, m, c, k, h0, hv0)[1]


def _fundamental_lag(m, c, k, w, Xl, a, h0, hv0, phi, Fd) -> float:
    """Lag of x's fundamental behind the force's: Gauss-Legendre on the smooth half
    period (64 nodes: exact to rounding for these analytic integrands)."""
    T = 2 * math.pi / w
    nodes, weights = np.polynomial.legendre.leggauss(64)
    t = 0.25 * T * (nodes + 1.0)
    wt = 0.25 * T * weights
    x = _displacement(t, m, c, k, w, Xl, a, h0, hv0, Fd)
    # by half-wave symmetry the full-period coefficient is twice the half-period one
    X1 = (4.0 / T) * np.sum(wt * x * np.exp(-1j * w * t))
    F1 = -1j * np.exp(1j * phi)  # F0 sin(w t + phi) = Re(F1 e^{i w t}) with F0 = 1
    lag = float(np.angle(F1) - np.angle(X1))
    return (lag + math.pi) % (2 * math.pi) - math.pi


def amplitude_undamped(r: float | np.ndarray, f: float) -> np.ndarray | float:
    """Den Hartog's closed form without viscous damping: ``X / (F0/k)`` at ``r = w/w_n``
    with ``f = Fd/F0`` (NaN where the square root's argument is negative; the sliding
    conditions are not checked here, see :func:`steady_state`)."""
    r = np.asarray(r, dtype=float)
    U = np.sin(np.pi / r) / (r * (1.0 + np.cos(np.pi / r)))
    arg = 1.0 / (1.0 - r**2) ** 2 - (f * U) ** 2
    with np.errstate(invalid="ignore"):
        out = np.where(arg >= 0, np.sqrt(np.abs(arg)), np.nan)
    return out if out.ndim else float(out)


__all__ = ["DenHartogState", "amplitude_undamped", "steady_state"]
