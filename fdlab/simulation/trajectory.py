"""A motion as a sequence of segments: :class:`Segment` and :class:`Trajectory`.

After scipy's ``DenseOutput`` / ``OdeSolution``: a :class:`Segment` is the motion on one
interval ``[t_start, t_end]`` and knows its state, friction force, energies (Eq. 7) and
variational exponent there; a :class:`Trajectory` is the segments of one period (or of
half a period and its half-wave mirror) and samples the motion anywhere in it.

One implementation each:

* :class:`Stick` (here): the mass at rest, exact;
* closed-form slip (:class:`fdlab.simulation.phases.ClosedFormSlip`: the free mass and
  the linear mass-spring-damper with a constant slip force);
* numerical slip (:class:`fdlab.simulation.phases.NumericSlip`: DOP853);
* dense output of a smooth law (:class:`DenseSegment`, here: solve_ivp's interpolant);
* the half-wave mirror (:class:`Trajectory` with ``mirror``: ``x(t + T/2) = mirror - x(t)``,
  ``v(t + T/2) = -v(t)``).
"""

from __future__ import annotations

import bisect
import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from fdlab.harmonics import upward_indices
from fdlab.simulation.quadrature import integrate_on

if TYPE_CHECKING:
    from fdlab.scene import Scene


#: Samples per solver step where a smooth law's velocity crossings are bracketed
#: (:meth:`DenseSegment.velocity_crossings`): with the 800-900 steps per period of arctan
#: eps = 1e3 at rtol 1e-10, about 7000 per period, near the 8192 per period the phase
#: lag was read from before.
CROSSING_SAMPLES_PER_STEP = 8


class Segment:
    """The motion on ``[t_start, t_end]`` (after scipy's ``DenseOutput``).

    Attributes
    ----------
    kind : str
        ``"stick"``, ``"slip"`` or ``"dense"`` (a smooth law's solver output).
    t_start, t_end : float
        Time span [s].
    direction : int
        Sign of the velocity during slip (+1 or -1), 0 otherwise.
    piece : float
        Longest quadrature piece of an analytic segment (:attr:`smooth_pieces`).
    transient : float
        Time constant of a fast decay from the segment start (``m / c`` of a strong
        damper): the pieces are then also cut at ``t_start + transient 2^j``, so the
        quadrature resolves the decay (0: none).
    breakpoints : numpy.ndarray or None
        Instants that cut the span into smooth pieces (None: cut by ``piece``).
    """

    kind: ClassVar[str] = "slip"
    #: whether :attr:`t_start` and :attr:`direction` are exact events of the motion (the
    #: velocity's zero crossings are then read from them, not from samples)
    exact_events: ClassVar[bool] = True
    t_start: float = 0.0
    t_end: float = math.inf
    direction: int = 0
    piece: float = math.inf
    transient: float = 0.0
    breakpoints: np.ndarray | None = None

    # ----------------------------------------------------------------- state
    def __call__(self, t):
        """``(x, v)`` at the instants ``t`` (arrays)."""
        raise NotImplementedError

    def velocity(self, t):
        """v at the instants ``t``."""
        return self(t)[1]

    @property
    def state(self) -> Segment:
        """The segment itself: ``phase.state(t) -> (x, v)`` (the former Phase API)."""
        return self

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def ended(self, t_end: float, piece: float = math.inf, transient: float = 0.0) -> Segment:
        """The segment ended at ``t_end``, with its quadrature pieces (returns itself)."""
        self.t_end, self.piece, self.transient = float(t_end), piece, transient
        return self

    @property
    def smooth_pieces(self) -> np.ndarray:
        """Breakpoints of the smooth pieces of the segment (for quadrature)."""
        if self.breakpoints is not None:
            return self.breakpoints
        n = max(1, math.ceil(self.duration / self.piece)) if math.isfinite(self.piece) else 1
        pieces = self.t_start + (self.t_end - self.t_start) / n * np.arange(n + 1)
        pieces[-1] = self.t_end
        if 0.0 < self.transient < pieces[1] - pieces[0]:
            # a decay much faster than the pieces: cut geometrically from the start
            k = math.ceil(math.log2((pieces[1] - pieces[0]) / self.transient))
            graded = self.t_start + self.transient * 2.0 ** np.arange(k)
            pieces = np.union1d(pieces, graded[graded < pieces[1]])
        return pieces

    # ----------------------------------------------------------------- physics
    def sample(self, scene: Scene, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, v, F_r)`` at the instants ``t`` of the segment; slip: ``F_r`` is the
        law's slip force against the motion."""
        x, v = self(t)
        return x, v, self.direction * scene.law.slip_force(np.abs(v)) + 0.0 * v

    def energies(self, scene: Scene) -> tuple[float, float, float]:
        """Friction energy, input work and damper energy over the segment (Eq. 7), by
        Gauss-Legendre quadrature on :attr:`smooth_pieces`."""
        law, exc, c = scene.law, scene.excitation, scene.damping
        pieces = self.smooth_pieces
        e = integrate_on(lambda t: self.direction * law.slip_force(np.abs(self(t)[1])) * self(t)[1],
                         pieces)
        w = integrate_on(lambda t: exc.force(t) * self.velocity(t), pieces)
        cc = integrate_on(lambda t: c * self(t)[1] ** 2, pieces) if c else 0.0
        return e, w, cc

    def variational_exponent(self, scene: Scene) -> float | None:
        """``int (c + dF_slip/d|v|) dt`` over the segment (the factor ``exp(-./m)`` of
        the monodromy); None where the segment resets the state (stick)."""
        raise NotImplementedError

    def stuck_time(self, scene: Scene) -> float:
        """Time at rest within the segment."""
        return 0.0


class Stick(Segment):
    """The mass at rest at ``x`` from ``t_start`` to ``t_end`` (exact)."""

    kind: ClassVar[str] = "stick"

    def __init__(self, t_start: float, t_end: float, x: float):
        self.t_start, self.t_end, self.x = t_start, t_end, x

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.full(t.shape, self.x), np.zeros(t.shape)

    def sample(self, scene, t):
        """At rest the friction force balances the applied force ``F(t) - k x`` (Eq. 1)."""
        x, v = self(t)
        return x, v, scene.excitation.force(t) - scene.stiffness * x

    def energies(self, scene):
        return 0.0, 0.0, 0.0

    def variational_exponent(self, scene):
        return None

    def stuck_time(self, scene):
        return self.duration


class DenseSegment(Segment):
    """A smooth law's motion from solve_ivp's dense output (``OdeSolution``) over
    ``[t_start, t_end]``, states ``[x, v, z...]`` (the first ``n`` of the solver's).

    ``energies`` are the energy states the solver integrated beside the motion
    (``[E_friction, W_input, E_damper]`` at the end of ``y_end``).
    """

    kind: ClassVar[str] = "dense"
    exact_events: ClassVar[bool] = False

    def __init__(self, t_start: float, t_end: float, solution, n: int, y_end=None):
        self.t_start, self.t_end, self.solution, self.n = t_start, t_end, solution, n
        self.y_end = y_end

    def states(self, t) -> np.ndarray:
        """``[x, v, z...]`` at the instants ``t`` (shape ``(n, len(t))``)."""
        return self.solution(t)[: self.n]

    def __call__(self, t):
        y = self.states(np.asarray(t, dtype=float))
        return y[0], y[1]

    def sample(self, scene, t):
        from fdlab.simulation import smooth

        t = np.asarray(t, dtype=float)
        y = self.solution(t.ravel())
        x, v = y[0].reshape(t.shape), y[1].reshape(t.shape)
        z = y[2 : self.n].reshape((self.n - 2, *t.shape))
        return x, v, smooth.friction_force(scene, t, x, v, z)

    def energies(self, scene):
        e, w, cc = self.y_end[-3], self.y_end[-2], self.y_end[-1]
        return e, w, cc

    def variational_exponent(self, scene):
        return None  # the smooth laws' monodromy is taken by finite differences

    def velocity_crossings(self, per_step: int = CROSSING_SAMPLES_PER_STEP
                           ) -> tuple[list[float], list[float]]:
        """Instants in ``[t_start, t_end]`` where the velocity passes from ``<= 0`` to
        ``> 0`` (upward) and from ``>= 0`` to ``< 0`` (downward).

        Each of the solver's steps is sampled at ``per_step`` points (the dense output is
        a polynomial per step, so this resolves two crossings a fraction of a step
        apart), and each sign change is refined on the dense output (:meth:`_refine`),
        not interpolated linearly between samples (an error of second order in their
        spacing: 3e-6 rad of phase lag at 8192 samples per period on arctan). The
        compiled Radau's dense output does the same compiled
        (:meth:`fdlab.simulation.jit.dense.RadauDense.velocity_crossings`)."""
        tol = 1e-13 * max(self.t_end - self.t_start, abs(self.t_end))
        compiled = getattr(self.solution, "velocity_crossings", None)
        if compiled is not None:
            return compiled(self.t_start, self.t_end, per_step, tol)
        ts = np.asarray(getattr(self.solution, "ts", (self.t_start, self.t_end)), dtype=float)
        ts = np.unique(np.clip(ts, self.t_start, self.t_end))
        if ts.size < 2:
            ts = np.array([self.t_start, self.t_end])
        frac = np.arange(per_step) / per_step
        grid = np.append((ts[:-1, None] + np.diff(ts)[:, None] * frac).ravel(), ts[-1])
        v = self.solution(grid)[1]
        up, down = upward_indices(v), upward_indices(-v)
        i = np.concatenate([up, down])  # refined together: one dense call per iteration
        roots = self._refine(grid[i], grid[i + 1], v[i], v[i + 1], tol)
        return roots[: up.size], roots[up.size:]

    def _refine(self, a, b, fa, fb, tol: float) -> list[float]:
        """Roots of the velocity in the brackets ``[a, b]`` (``fa <= 0 < fb`` or
        ``fa >= 0 > fb``), all brackets at once: regula falsi with the Illinois
        modification, until no root moves by more than 1e-13 of the segment. The
        brackets are a fraction of a solver step, where the velocity is nearly straight,
        so each iteration gains several digits (3-4 iterations)."""
        a, b, fa, fb = (np.array(x, dtype=float) for x in (a, b, fa, fb))
        if a.size == 0:
            return []

        def secant(a, b, fa, fb):
            c = np.where(fb != fa, a - fa * (b - a) / np.where(fb != fa, fb - fa, 1.0), a)
            return np.clip(np.where(np.isfinite(c), c, 0.5 * (a + b)), a, b)

        c = secant(a, b, fa, fb)
        side = np.zeros(a.shape, dtype=np.int8)
        for _ in range(40):
            fc = self.solution(c)[1]
            same = np.sign(fc) == np.sign(fa)  # the root lies in [c, b]
            a, fa = np.where(same, c, a), np.where(same, fc, fa)
            b, fb = np.where(same, b, c), np.where(same, fb, fc)
            # Illinois: halve the value at the end that stayed twice in a row
            fb = np.where(same & (side == 1), 0.5 * fb, fb)
            fa = np.where(~same & (side == -1), 0.5 * fa, fa)
            side = np.where(same, 1, -1).astype(np.int8)
            new = np.where(fc == 0, c, secant(a, b, fa, fb))
            done = np.max(np.abs(new - c)) <= tol
            c = new
            if done:
                break
        return c.tolist()

    def stuck_time(self, scene):
        """The paper's criterion (section 4.2) on 8192 samples: ``|v|`` below the law's
        stick velocity while ``|a| <= STICK_A F0 / m``."""
        from fdlab.friction.base import STICK_A
        from fdlab.simulation import smooth

        t = self.t_start + (np.arange(8192) + 0.5) * self.duration / 8192
        # the acceleration only where the velocity is slow enough (a few samples in
        # continuous sliding): the states, the force and the friction law at 8192
        # samples cost more than the velocity alone, and each sample's value is the same
        # either way (the compiled Radau's dense output walks the sorted samples)
        # (another dense output, scipy's, is evaluated once at all samples: at a subset
        # its rounding can differ in the last bit)
        speed = getattr(self.solution, "velocity_sorted", None)
        y = None if speed is not None else self.solution(t)
        v = speed(t) if y is None else y[1]
        slow = np.flatnonzero(np.abs(v) <= scene.law.stick_velocity(scene))
        if slow.size == 0:
            return 0.0
        t = t[slow]
        y = self.solution(t) if y is None else y[:, slow]
        x, v = y[0], y[1]
        fr = smooth.friction_force(scene, t, x, v, y[2 : self.n])
        a = (scene.excitation.force(t) - scene.damping * v - scene.stiffness * x - fr) / scene.m
        return np.count_nonzero(np.abs(a) <= STICK_A * scene.F0 / scene.m) / 8192 * self.duration


class Trajectory:
    """The segments of one period ``[0, T)`` (after scipy's ``OdeSolution``).

    With ``mirror`` the segments cover ``[0, T/2)`` of a half-wave-symmetric motion and
    the second half is ``x(t + T/2) = mirror - x(t)``, ``v(t + T/2) = -v(t)``,
    ``F_r(t + T/2) = -F_r(t)``; its energies and stick time are those of the first half.
    """

    def __init__(self, segments: list[Segment], period: float, mirror: float | None = None):
        self.segments = list(segments)
        self.period = float(period)
        self.mirror = mirror
        self._starts = np.array([s.t_start for s in self.segments])

    @property
    def copies(self) -> int:
        """How many times the segments repeat over a period (2 with the mirror)."""
        return 1 if self.mirror is None else 2

    def __call__(self, scene: Scene, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, v, F_r)`` at instants ``tau`` in ``[0, T)``."""
        if self.mirror is None:
            return self._sample(scene, tau)
        second = tau >= 0.5 * self.period
        x, v, fr = self._sample(scene, np.where(second, tau - 0.5 * self.period, tau))
        return (np.where(second, self.mirror - x, x), np.where(second, -v, v),
                np.where(second, -fr, fr))

    def _sample(self, scene, tau):
        idx = np.clip(np.searchsorted(self._starts, tau, side="right") - 1, 0, len(self._starts) - 1)
        x = np.empty(tau.shape)
        v = np.empty(tau.shape)
        fr = np.empty(tau.shape)
        for i in np.unique(idx):
            sel = idx == i
            x[sel], v[sel], fr[sel] = self.segments[i].sample(scene, tau[sel])
        return x, v, fr

    def energies(self, scene: Scene) -> tuple[float, float, float]:
        """Friction energy, input work and damper energy over the period (Eq. 7)."""
        E, W, C = segment_energies(scene, self.segments)
        return self.copies * E, self.copies * W, self.copies * C

    def stick_fraction(self, scene: Scene) -> float:
        """Fraction of the period spent at rest."""
        frac = sum(s.stuck_time(scene) for s in self.segments) / self.period
        return frac if self.copies == 1 else self.copies * frac

    def velocity_upward_crossings(self) -> list[float] | None:
        """Instants in ``[0, T)`` where the velocity turns positive: exact from the events
        (the starts of the upward slips that follow, cyclically, a stick or a downward
        slip), or, for a smooth law's dense output, its velocity's upward zero crossings
        (:meth:`DenseSegment.velocity_crossings`; with the mirror, the second half's are
        the first half's downward ones). None for any other mix of segments."""
        if self.segments and all(isinstance(s, DenseSegment) for s in self.segments):
            up: list[float] = []
            down: list[float] = []
            for s in self.segments:
                u, d = s.velocity_crossings()
                up += u
                down += d
            if self.mirror is not None:
                up += [t + 0.5 * self.period for t in down]
            return sorted({t % self.period for t in up})
        if not all(s.exact_events for s in self.segments):
            return None
        phases = [(s.t_start, s.kind, s.direction) for s in self.segments]
        if self.mirror is not None:
            phases += [(t + 0.5 * self.period, kind, -d) for t, kind, d in phases]
        return sorted(t for i, (t, kind, d) in enumerate(phases)
                      if kind == "slip" and d == 1 and phases[i - 1][2] != 1)


def segment_energies(scene: Scene, segments: list[Segment]) -> tuple[float, float, float]:
    """Friction energy, input work and damper energy summed over ``segments``."""
    E = W = C = 0.0
    for s in segments:
        if s.duration <= 0:
            continue
        e, w, cc = s.energies(scene)
        E, W, C = E + e, W + w, C + cc
    return E, W, C


def lag_to_next(tv: list[float], tf, period: float) -> list[float]:
    """Lag from each instant of ``tf`` to the next (cyclic) instant of the sorted ``tv``."""
    tv = tv + [t + period for t in tv]
    return [(tv[bisect.bisect_left(tv, t)] - t) % period for t in tf]


__all__ = ["DenseSegment", "Segment", "Stick", "Trajectory", "lag_to_next", "segment_energies"]
