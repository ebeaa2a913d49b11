"""Motion phases of the event-driven integrator: stick, and slip in a fixed direction.

Each phase is a :class:`~fdlab.simulation.trajectory.Segment`: it knows its time span,
the state ``(x, v)`` at any instant inside it, its energies and its variational exponent.
Slip phases use the closed form where one exists (:class:`ClosedFormSlip`: constant slip
force; the free mass or the linear mass-spring-damper of Fig. 1 are then piecewise linear
ODEs) and DOP853 with dense output otherwise (:class:`NumericSlip`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.excitation import Excitation
from fdlab.simulation import budget
from fdlab.simulation.quadrature import integrate_on
from fdlab.simulation.roots import first_nonpositive, newton_bracketed
from fdlab.simulation.trajectory import Segment, Stick


def stick_phase(t0: float, t1: float, x: float) -> Stick:
    """The mass at rest at ``x`` from ``t0`` to ``t1``."""
    return Stick(t0, t1, x)


def Phase(kind: str, t_start: float, t_end: float, direction: int, state: Segment,  # noqa: N802
          piece: float = math.inf, transient: float = 0.0) -> Segment:
    """The former phase record, kept for callers that build phases (a slip segment
    ``state`` ended at ``t_end``; a stick is :func:`stick_phase`)."""
    if kind != "slip":
        raise ValueError("Phase(kind='stick', ...) is stick_phase(t0, t1, x)")
    state.direction = direction
    return state.ended(t_end, piece, transient)


# --------------------------------------------------------------------------- closed form


class ClosedFormSlip(Segment):
    """A slip with a constant slip force ``force = s Fd`` in closed form (the common
    part of :class:`FreeMassSlip` and :class:`LinearSlip`): its friction energy is
    ``Fd`` times the distance slid (exact), the input work and the damper's energy are
    integrated by Gauss-Legendre on the analytic pieces, its variational exponent is
    ``c`` times its duration."""

    t0: float
    x0: float
    force: float

    def _start(self, t0: float, force: float) -> None:
        self.t_start, self.t_end = t0, math.inf
        self.direction = 1 if force > 0 else -1

    def state_at(self, t: float) -> tuple[float, float]:
        raise NotImplementedError

    def energies(self, scene):
        exc, c = scene.excitation, scene.damping
        pieces = self.smooth_pieces
        e = float(scene.law.slip_force_at(0.0)) * abs(self.state_at(self.t_end)[0] - self.x0)
        w = integrate_on(lambda t: exc.force(t) * self.velocity(t), pieces)
        cc = integrate_on(lambda t: c * self(t)[1] ** 2, pieces) if c else 0.0
        return e, w, cc

    def variational_exponent(self, scene):
        return scene.damping * self.duration


class FreeMassSlip(ClosedFormSlip):
    """Free mass sliding with a constant friction force ``s Fd`` (Eq. 14, slip phase).

    ``v(t) = v0 + (int F - s Fd tau) / m`` and ``x(t) = x0 + v0 tau + (iint F - s Fd tau^2/2)/m``
    with the integrals of the excitation written without cancellation near ``t0``.
    """

    def __init__(self, exc: Excitation, m: float, t0: float, x0: float, v0: float, force: float):
        self.exc, self.m, self.t0, self.x0, self.v0, self.force = exc, m, t0, x0, v0, force
        self._start(t0, force)

    def energies(self, scene):
        """Friction energy ``Fd |x(t1) - x0|`` and the input work in closed form (no
        damper): with ``I = int F`` and ``J = int I`` over the phase (``tau = t1 - t0``),
        ``v = v0 + (I(t) - force (t - t0)) / m`` gives
        ``int F v dt = v0 I + I^2 / (2 m) - force (tau I - J) / m`` (``int F I = I^2 / 2``,
        ``int F (t - t0) = tau I - J``). The Gauss-Legendre quadrature of the other slips
        agrees to rounding (``tests/test_simulation_coulomb.py``); this is 12 times fewer
        sines per phase."""
        t1, tau = self.t_end, self.t_end - self.t0
        I1 = self.exc.integral_at(self.t0, t1)
        J1 = self.exc.double_integral_at(self.t0, t1)
        m = self.m
        e = float(scene.law.slip_force_at(0.0)) * abs(self.state_at(t1)[0] - self.x0)
        w = self.v0 * I1 + I1 * I1 / (2.0 * m) - self.force * (tau * I1 - J1) / m
        return e, w, 0.0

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


class LinearSlip(ClosedFormSlip):
    """Mass-spring-damper sliding with a constant friction force ``s Fd`` (closed form).

    ``m x'' + c x' + k x = F(t) - s Fd``: a periodic particular solution (one complex
    amplitude per harmonic) plus the homogeneous solution ``expm(A tau) (z0 - z_p(t0))``
    with the 2x2 matrix exponential written out.
    """

    def __init__(self, exc: Excitation, m: float, k: float, c: float, t0: float,
                 x0: float, v0: float, force: float):
        self.exc, self.t0, self.m, self.force, self.x0 = exc, t0, m, force, x0
        self._start(t0, force)
        self.kk, self.cc = k / m, c / m
        om = exc.harmonic_frequencies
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
            if np.max(np.abs(q * np.asarray(tau)), initial=0.0) >= 1.0:
                return self._expm_overdamped(np.asarray(tau, dtype=float), q)
            ch, shq = np.cosh(q * tau), np.sinh(q * tau) / q
        elif self.q2 < 0:
            w = np.sqrt(-self.q2)
            ch, shq = np.cos(w * tau), np.sin(w * tau) / w
        else:
            ch, shq = np.ones_like(tau), tau
        em = np.exp(self.mu * tau)
        mu = self.mu
        return (em * (ch - mu * shq), em * shq, em * (-self.kk * shq), em * (ch + mu * shq))

    def _expm_overdamped(self, tau, q):
        """``expm(A tau)`` of an overdamped phase from the two real roots
        ``r1 = mu + q = -kk / (q - mu)`` (written without cancellation) and ``r2 = mu - q``
        of ``r^2 + cc r + kk``: ``e12 = (e^{r1 tau} - e^{r2 tau}) / (2q)``,
        ``e11 = (r1 e^{r2 tau} - r2 e^{r1 tau}) / (2q)``, ``e22 = (r1 e^{r1 tau} - r2 e^{r2 tau}) / (2q)``.
        ``cosh(q tau)`` alone would overflow (c/m of 1e3 w0 over a period) where
        ``e^{mu tau}`` underflows; where ``q tau < 1`` the cosh form is kept (no
        cancellation in ``e12`` there)."""
        mu = self.mu
        r1, r2 = -self.kk / (q - mu), mu - q
        a, b = np.exp(r1 * tau), np.exp(r2 * tau)
        e12 = (a - b) / (2.0 * q)
        e11 = (r1 * b - r2 * a) / (2.0 * q)
        e22 = (r1 * a - r2 * b) / (2.0 * q)
        small = np.abs(q * tau) < 1.0
        if np.any(small):
            em = np.exp(mu * tau[small])
            ch, shq = np.cosh(q * tau[small]), np.sinh(q * tau[small]) / q
            e11[small] = em * (ch - mu * shq)
            e12[small] = em * shq
            e22[small] = em * (ch + mu * shq)
        return e11, e12, -self.kk * e12, e22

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


def closed_form_slip(scene, t0: float, x0: float, v0: float, direction: int) -> ClosedFormSlip | None:
    """The closed-form slip from ``t0`` (open-ended: :meth:`Segment.ended` ends it) for a
    constant slip force, or None if there is none."""
    law = scene.law
    if not law.constant_slip:
        return None
    force = direction * float(law.slip_force_at(0.0))
    if scene.free_mass:
        traj = FreeMassSlip(scene.excitation, scene.m, t0, x0, v0, force)
    else:
        traj = LinearSlip(scene.excitation, scene.m, scene.stiffness, scene.damping, t0, x0, v0,
                          force)
    traj.direction = direction
    return traj


# --------------------------------------------------------------------------- numerical


def _slip_rhs(law, exc, m: float, k: float, c: float, s: float, X: float, V: float, E: float):
    """Right-hand side of a numerical slip phase in plain floats (it dominates the cost).

    Scaled state ``[x/X, v/V, E_friction/E, W_input/E, E_damper/E, exponent]`` (the
    Fortran DOP853 takes one absolute tolerance, so every component is O(1)). Past the
    crossing (``s v < 0``, only inside the step that brackets it) the slip force is
    continued with its value at rest.
    """
    visc = law.viscous
    force_at = exc.force_at
    if exc.is_sine:
        F0, w = float(exc.sin[0]), float(exc.w0)

        def force_at(t):  # noqa: F811 - the one-harmonic fast path
            return F0 * math.sin(w * t)

    exponential = law.exponential_slip
    if exponential is not None:
        # the slip force Fd + dF exp(-speed/vs) + d speed (Stribeck with delta = 1) inline
        Fd, dF, inv_vs = exponential
        f_rest = law.static_force

        def rhs(t, y):
            v = y[1] * V
            F = force_at(t)
            if s * v >= 0:
                speed = v if v >= 0 else -v
                e = dF * math.exp(-speed * inv_vs)
                fr = s * (Fd + e + visc * speed)
                expo = c + visc - e * inv_vs
            else:
                fr = s * f_rest + visc * v
                expo = c + visc - dF * inv_vs
            return [v / X, (F - c * v - k * X * y[0] - fr) / (m * V), fr * v / E, F * v / E,
                    c * v * v / E, expo]

        return rhs
    slip, slip_dv = law.slip_force_at, law.slip_force_dv_at

    def rhs(t, y):
        v = y[1] * V
        speed = v if v >= 0 else -v
        fr = s * slip(speed) if s * v >= 0 else s * slip(0.0) + visc * v
        F = force_at(t)
        return [v / X, (F - c * v - k * X * y[0] - fr) / (m * V), fr * v / E, F * v / E,
                c * v * v / E, c + slip_dv(speed)]

    return rhs


def _hermite_root(g0: float, d0: float, g1: float, d1: float) -> float:
    """Root in (0, 1) of the cubic Hermite interpolant with values ``g0 > 0 >= g1`` and
    derivatives ``d0, d1`` (per unit interval): a start for the exact root search."""
    u = g0 / (g0 - g1)  # secant
    for _ in range(8):
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        p = h00 * g0 + h10 * d0 + h01 * g1 + h11 * d1
        dp = (6 * u**2 - 6 * u) * g0 + (3 * u**2 - 4 * u + 1) * d0 + (6 * u - 6 * u**2) * g1 + (3 * u**2 - 2 * u) * d1
        if dp == 0:
            break
        u_new = u - p / dp
        if not 0.0 < u_new < 1.0:
            break
        if abs(u_new - u) < 1e-15:
            u = u_new
            break
        u = u_new
    return min(max(u, 1e-12), 1 - 1e-12)


class NumericSlip(Segment):
    """A slip phase with a velocity-dependent slip force, integrated by DOP853.

    The phase is integrated once by Hairer's Fortran DOP853 (``scipy.integrate.ode``),
    step by step until ``direction * v`` reaches zero; the crossing is then located by a
    bracketed Newton iteration on re-integrations from the last step. Besides ``x, v``
    the integrator carries the friction energy, the input work, the damper energy and
    ``int (c + dFslip/d|v|) dt`` (the variational exponent of the monodromy), so no
    quadrature of an interpolant is needed. Dense output for sampling is built on
    demand by ``solve_ivp(DOP853, dense_output=True)`` over the phase, at the same
    tolerance.
    """

    def __init__(self, scene, t0: float, x0: float, v0: float, direction: int, rtol: float,
                 max_steps: int = budget.MAX_STEPS_PER_PERIOD):
        self.scene, self.t0, self.x0, self.v0, self.s = scene, t0, x0, v0, float(direction)
        self.t_start, self.direction = t0, direction
        self.rtol = rtol
        #: accepted steps this phase may take (its share of the period's budget)
        self.max_steps = max(int(max_steps), 1)
        self.n_steps = 0
        law, exc = scene.law, scene.excitation
        m, k, c = scene.m, scene.stiffness, scene.damping
        s = self.s
        V = scene.v0
        X, E = V / scene.w0, scene.F0 * V / scene.w0
        self._scale = (X, V, E, E, E, 1.0)
        self.rhs_scaled = _slip_rhs(law, exc, m, k, c, s, X, V, E)
        self.atol = rtol
        self.t_end = t0
        self.y_end = [x0, v0, 0.0, 0.0, 0.0, 0.0]
        self._dense = None

    def _solver(self, t, y):
        from scipy.integrate import ode

        r = ode(self.rhs_scaled).set_integrator("dop853", rtol=self.rtol, atol=self.atol,
                                                nsteps=self.max_steps)
        r.set_initial_value([a / b for a, b in zip(y, self._scale, strict=True)], t)
        return r

    def _unscale(self, yh) -> list:
        return [a * b for a, b in zip(yh, self._scale, strict=True)]

    def _integrate(self, r, t: float) -> list:
        with warnings.catch_warnings():  # scipy warns on stderr; the error says it
            warnings.simplefilter("ignore", UserWarning)
            r.integrate(t)
        code = r.get_return_code()
        if not r.successful() and code in (-2, -3, -4):
            # -2: more than max_steps steps, -3: the step size underflows, -4: stiff
            raise self._too_stiff(None if code == -2 else
                                  "makes DOP853's step size underflow" if code == -3 else
                                  "is stiff for DOP853")
        if not r.successful():
            from fdlab.errors import FdlabConvergenceError

            raise FdlabConvergenceError(
                f"slip phase from t = {self.t0:.6g} s: DOP853 failed before t = {t:.6g} s "
                f"(return code {r.get_return_code()}); the friction law's velocity scale may be "
                f"far below the motion's (v_s / v0 = {self.scene.law.velocity_scale / self.scene.v0:.3g})"
            )
        return self._unscale(r.y)

    def _too_stiff(self, why: str | None = None):
        return budget.too_stiff(self.scene, budget.MAX_STEPS_PER_PERIOD, "DOP853 steps",
                                f"slip phase from t = {self.t0:.6g} s, rtol {self.rtol:g}", why)

    def rhs(self, t: float, y) -> list:
        """Physical time derivative of the physical state."""
        yh = [a / b for a, b in zip(y, self._scale, strict=True)]
        return [a * b for a, b in zip(self.rhs_scaled(t, yh), self._scale, strict=True)]

    def run(self, t_end: float, xtol: float) -> bool:
        """Integrate until the velocity returns to zero (True) or ``t_end`` (False)."""
        s = self.s
        steps: list[tuple[float, list]] = []

        def solout(t, y):
            steps.append((t, y.tolist()))
            if t > self.t0 and s * y[1] <= 0:
                return -1
            if len(steps) > self.max_steps:
                return -1  # out of budget: refused below
            return 0

        r = self._solver(self.t0, self.y_end)
        r.set_solout(solout)
        y_stop = self._integrate(r, t_end)
        self.n_steps = len(steps)
        if len(steps) > self.max_steps:
            raise self._too_stiff()
        t_last, y_last = steps[-1]
        if not (t_last > self.t0 and s * y_last[1] <= 0):
            self.t_end, self.y_end = t_end, y_stop
            return False
        y_last = self._unscale(y_last)
        if len(steps) > 1:
            t_prev, y_prev = steps[-2][0], self._unscale(steps[-2][1])
        else:
            t_prev, y_prev = self.t0, self.y_end
        if t_prev == self.t0:
            t_prev = self._positive_start(t_last)
            if t_prev is None:  # no motion away from v = 0 at all
                self.t_end, self.y_end = self.t0, list(self.y_end)
                return True
            y_prev = self._state_from(self.t0, self.y_end, t_prev)
        cache = {}

        def g_at(t):
            y = self._state_from(t_prev, y_prev, t)
            cache[t] = y
            return s * y[1]

        def dg_at(t):
            y = cache.get(t) or self._state_from(t_prev, y_prev, t)
            return s * self.rhs(t, y)[1]

        h = t_last - t_prev
        start = _hermite_root(s * y_prev[1], s * self.rhs(t_prev, y_prev)[1] * h,
                              s * y_last[1], s * self.rhs(t_last, y_last)[1] * h)
        tc = newton_bracketed(g_at, dg_at, t_prev, t_last, xtol, start=t_prev + h * start)
        yc = cache.get(tc) or self._state_from(t_prev, y_prev, tc)
        self.t_end, self.y_end = tc, list(yc)
        self.y_end[1] = 0.0
        return True

    def _positive_start(self, hi: float) -> float | None:
        for k in range(1, 60):
            t = self.t0 + (hi - self.t0) * 2.0**-k
            if t <= self.t0:
                return None
            if self.s * self._state_from(self.t0, self.y_end_start, t)[1] > 0:
                return t
        return None

    @property
    def y_end_start(self):
        return [self.x0, self.v0, 0.0, 0.0, 0.0, 0.0]

    def _state_from(self, t_a: float, y_a, t_b: float) -> list:
        if t_b == t_a:
            return list(y_a)
        return self._integrate(self._solver(t_a, y_a), t_b)

    def energies(self, scene=None) -> tuple[float, float, float]:
        """Friction energy, input work and damper energy over the phase (integrated)."""
        return self.y_end[2], self.y_end[3], self.y_end[4]

    def variational_exponent(self, scene=None) -> float:
        """``int (c + dFslip/d|v|) dt`` over the phase (integrated)."""
        return self.y_end[5]

    def __call__(self, t):
        if self._dense is None:
            from scipy.integrate import solve_ivp

            if self.t_end > self.t0:
                sol = solve_ivp(self.rhs, (self.t0, self.t_end), self.y_end_start, method="DOP853",
                                rtol=self.rtol, atol=self.rtol * np.array(self._scale), dense_output=True)
                self._dense = sol.sol
            else:
                self._dense = lambda tt: np.array(self.y_end_start)[:, None] * np.ones(np.size(tt))
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = self._dense(np.clip(t, self.t0, self.t_end))
        v = y[1]
        if self.s * v.min(initial=0.0) < 0 or self.s * v.max(initial=0.0) < 0:
            v = self.s * np.maximum(self.s * v, 0.0)  # no spurious sign change from interpolation
        return y[0], v

    def velocity(self, t):
        return self(t)[1]


def slip_until_rest(scene, t0: float, x0: float, v0: float, direction: int, t_end: float,
                    rtol: float, grid_step: float, xtol: float,
                    steps_left: list[int] | None = None):
    """One slip phase from ``t0`` until the velocity returns to zero or ``t_end``.

    ``steps_left`` (a one-element list) is the DOP853 step budget left to the numerical
    slip phases of this integration; the phase's steps are taken off it.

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
        # quadrature pieces of T/4 per harmonic: 12 Gauss-Legendre nodes integrate the
        # analytic integrands there to rounding ((pi/2)^24 / 24! ~ 1e-19)
        # a damper stronger than the pieces (c/m above 1/piece) decays within the first
        transient = scene.m / scene.damping if scene.damping else 0.0
        return traj.ended(t1, 16 * grid_step, transient), x1, (0.0 if stop else v1), stop
    left = budget.MAX_STEPS_PER_PERIOD if steps_left is None else steps_left[0]
    if left <= 0:
        raise budget.too_stiff(scene, budget.MAX_STEPS_PER_PERIOD, "DOP853 steps",
                               f"slip phases up to t = {t0:.6g} s, rtol {rtol:g}")
    traj = NumericSlip(scene, t0, x0, v0, direction, rtol, max_steps=left)
    stop = traj.run(t_end, xtol)
    if steps_left is not None:
        steps_left[0] -= traj.n_steps
    traj.piece = 16 * grid_step
    return traj, float(traj.y_end[0]), (0.0 if stop else float(traj.y_end[1])), stop
