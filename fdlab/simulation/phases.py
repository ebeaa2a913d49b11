"""Motion phases of the event-driven integrator: stick, and slip in a fixed direction.

A phase knows its time span and gives the state ``(x, v)`` at any instant inside it.
Slip phases use the closed form where one exists (constant slip force: the free mass
or the linear mass-spring-damper of Fig. 1 are then piecewise linear ODEs) and DOP853
with dense output otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import DOP853
from scipy.optimize import brentq

from fdlab.errors import FdlabInputError
from fdlab.excitation import Excitation
from fdlab.simulation.roots import RTOL, _positive_probe, first_nonpositive


@dataclass
class Phase:
    """One phase of motion between two events.

    Attributes
    ----------
    kind : str
        ``"stick"`` or ``"slip"``.
    t_start, t_end : float
        Time span [s].
    direction : int
        Sign of the velocity during slip (+1 or -1), 0 during stick.
    state : callable
        ``state(t) -> (x, v)`` for ``t`` in the span (numpy arrays).
    breakpoints : numpy.ndarray
        Sub-intervals on which the state is smooth (for quadrature).
    """

    kind: str
    t_start: float
    t_end: float
    direction: int
    state: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    breakpoints: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


def stick_phase(t0: float, t1: float, x: float) -> Phase:
    """The mass at rest at ``x`` from ``t0`` to ``t1``."""

    def state(t):
        t = np.asarray(t, dtype=float)
        return np.full(t.shape, x), np.zeros(t.shape)

    return Phase("stick", t0, t1, 0, state, np.array([t0, t1]))


# --------------------------------------------------------------------------- closed form


class FreeMassSlip:
    """Free mass sliding with a constant friction force ``s Fd`` (Eq. 14, slip phase).

    ``v(t) = v0 + (int F - s Fd tau) / m`` and ``x(t) = x0 + v0 tau + (iint F - s Fd tau^2/2)/m``
    with the integrals of the excitation written without cancellation near ``t0``.
    """

    def __init__(self, exc: Excitation, m: float, t0: float, x0: float, v0: float, force: float):
        self.exc, self.m, self.t0, self.x0, self.v0, self.force = exc, m, t0, x0, v0, force

    def velocity(self, t):
        """v(t) only (vectorised)."""
        t = np.asarray(t, dtype=float)
        return self.v0 + (self.exc.integral(self.t0, t) - self.force * (t - self.t0)) / self.m

    def velocity_at(self, t: float) -> float:
        return self.v0 + (self.exc.integral_at(self.t0, t) - self.force * (t - self.t0)) / self.m

    def acceleration_at(self, t: float) -> float:
        return (self.exc.force_at(t) - self.force) / self.m

    def state_at(self, t: float) -> tuple[float, float]:
        tau = t - self.t0
        x = self.x0 + self.v0 * tau + (self.exc.double_integral_at(self.t0, t) - 0.5 * self.force * tau * tau) / self.m
        return x, self.velocity_at(t)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        tau = t - self.t0
        v = self.v0 + (self.exc.integral(self.t0, t) - self.force * tau) / self.m
        x = self.x0 + self.v0 * tau + (self.exc.double_integral(self.t0, t) - 0.5 * self.force * tau**2) / self.m
        return x, v


class LinearSlip:
    """Mass-spring-damper sliding with a constant friction force ``s Fd`` (closed form).

    ``m x'' + c x' + k x = F(t) - s Fd``: a periodic particular solution (one complex
    amplitude per harmonic) plus the homogeneous solution ``expm(A tau) (z0 - z_p(t0))``
    with the 2x2 matrix exponential written out.
    """

    def __init__(self, exc: Excitation, m: float, k: float, c: float, t0: float,
                 x0: float, v0: float, force: float):
        self.exc, self.t0, self.m, self.force = exc, t0, m, force
        self.kk, self.cc = k / m, c / m
        om = exc._n * exc.w0
        den = self.kk - om**2 + 1j * om * self.cc
        if np.any(np.abs(den) <= 1e-12 * np.maximum(om**2, self.kk)):
            raise FdlabInputError(
                "scene: undamped resonance (k/m equals the square of a harmonic of w0 and c = 0); "
                "add a damper c > 0 or change k"
            )
        self.X = ((exc.cos - 1j * exc.sin) / m) / den
        self.om = om
        self.f = (exc.a0 - force) / m
        self.mu = -0.5 * self.cc
        self.q2 = self.mu**2 - self.kk
        xp0, vp0 = self._particular(np.array([t0]))
        self.dx0, self.dv0 = x0 - xp0[0], v0 - vp0[0]

    def _particular(self, t):
        e = np.exp(1j * np.multiply.outer(t, self.om))
        x = (e @ self.X).real
        v = (e @ (1j * self.om * self.X)).real
        if self.kk > 0:
            x = x + self.f / self.kk
        elif self.cc > 0:
            v = v + self.f / self.cc
            x = x + self.f / self.cc * t
        return x, v

    def _expm(self, tau):
        if self.q2 > 0:
            q = np.sqrt(self.q2)
            ch, shq = np.cosh(q * tau), np.sinh(q * tau) / q
        elif self.q2 < 0:
            w = np.sqrt(-self.q2)
            ch, shq = np.cos(w * tau), np.sin(w * tau) / w
        else:
            ch, shq = np.ones_like(tau), tau
        em = np.exp(self.mu * tau)
        mu = self.mu
        return (em * (ch - mu * shq), em * shq, em * (-self.kk * shq), em * (ch + mu * shq))

    def velocity(self, t):
        return self(t)[1]

    def state_at(self, t: float) -> tuple[float, float]:
        x, v = self(np.array([t]))
        return float(x[0]), float(v[0])

    def velocity_at(self, t: float) -> float:
        return float(self(np.array([t]))[1][0])

    def acceleration_at(self, t: float) -> float:
        x, v = self(np.array([t]))
        return (self.exc.force_at(t) - self.force - self.m * (self.cc * v[0] + self.kk * x[0])) / self.m

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        xp, vp = self._particular(t)
        e11, e12, e21, e22 = self._expm(t - self.t0)
        return xp + e11 * self.dx0 + e12 * self.dv0, vp + e21 * self.dx0 + e22 * self.dv0


def closed_form_slip(scene, t0: float, x0: float, v0: float, direction: int):
    """The closed-form slip trajectory for a constant slip force, or None if there is none."""
    law = scene.law
    if not getattr(law, "constant_slip", False):
        return None
    force = direction * float(law.slip_force(0.0))
    if scene.free_mass:
        return FreeMassSlip(scene.excitation, scene.m, t0, x0, v0, force)
    return LinearSlip(scene.excitation, scene.m, scene.stiffness, scene.damping, t0, x0, v0, force)


# --------------------------------------------------------------------------- numerical


class _DenseSegments:
    """Piecewise dense output of DOP853 steps."""

    def __init__(self):
        self.t: list[float] = []
        self.interp: list = []

    def add(self, t_lo: float, interp) -> None:
        self.t.append(t_lo)
        self.interp.append(interp)

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1)
        x = np.empty(t.shape)
        v = np.empty(t.shape)
        for i in np.unique(idx):
            sel = idx == i
            y = self.interp[i](t[sel])
            x[sel], v[sel] = y[0], y[1]
        return x, v


def numeric_slip(scene, t0: float, x0: float, v0: float, direction: int, t_end: float,
                 rtol: float, xtol: float):
    """Integrate a slip phase with DOP853 until ``direction * v`` reaches 0 or ``t_end``.

    Returns ``(t_stop, x, v, state_fn, breakpoints, stopped_by_event)``.
    """
    law, m = scene.law, scene.m
    exc = scene.excitation
    k, c = scene.stiffness, scene.damping
    s = float(direction)

    def rhs(t, y):
        x, v = y
        fr = s * law.slip_force(abs(v))
        return np.array([v, (exc.force(t) - c * v - k * x - fr) / m])

    vscale = scene.v0
    atol = np.array([rtol * vscale / scene.w0, rtol * vscale])
    solver = DOP853(rhs, t0, np.array([x0, v0]), t_end, rtol=rtol, atol=atol)
    seg = _DenseSegments()
    bps = [t0]
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise RuntimeError(f"slip integration failed at t = {solver.t}: {msg}")
        dense = solver.dense_output()
        lo, hi = solver.t_old, solver.t
        probes = lo + (hi - lo) * np.array([0.25, 0.5, 0.75, 1.0])
        sv = s * dense(probes)[1]
        bad = np.flatnonzero(sv <= 0)
        if bad.size:
            j = int(bad[0])
            b = float(probes[j])
            if j > 0:
                a = float(probes[j - 1])
            else:
                a = _positive_probe(lambda tt, d=dense: s * d(tt)[1], lo, b) if lo == t0 else lo
            if a is None:
                tc = t0
            elif sv[j] == 0:
                tc = b
            else:
                tc = float(brentq(lambda tt, d=dense: s * d(tt)[1], a, b, xtol=xtol, rtol=RTOL))
            seg.add(lo, dense)
            bps.append(tc)
            xc = float(dense(tc)[0])
            return tc, xc, 0.0, seg, np.array(bps), True
        seg.add(lo, dense)
        bps.append(hi)
    x1, v1 = solver.y
    return t_end, float(x1), float(v1), seg, np.array(bps), False


def slip_until_rest(scene, t0: float, x0: float, v0: float, direction: int, t_end: float,
                    rtol: float, grid_step: float, xtol: float):
    """One slip phase from ``t0`` until the velocity returns to zero or ``t_end``.

    Returns ``(phase, x_end, v_end, stopped_by_event)``.
    """
    traj = closed_form_slip(scene, t0, x0, v0, direction)
    if traj is not None:
        tc = first_nonpositive(lambda t: direction * traj.velocity(t), t0, t_end, grid_step, xtol,
                               g_at=lambda t: direction * traj.velocity_at(t),
                               dg_at=lambda t: direction * traj.acceleration_at(t))
        stop = tc is not None
        t1 = tc if stop else t_end
        x1, v1 = traj.state_at(t1)
        n = max(1, int(np.ceil((t1 - t0) / grid_step / 4)))
        phase = Phase("slip", t0, t1, direction, traj, np.linspace(t0, t1, n + 1))
        return phase, x1, (0.0 if stop else v1), stop
    t1, x1, v1, seg, bps, stop = numeric_slip(scene, t0, x0, v0, direction, t_end, rtol, xtol)
    return Phase("slip", t0, t1, direction, seg, bps), x1, v1, stop
