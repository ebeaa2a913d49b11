"""Periodic excitation forces: a sine, a Fourier series, or samples of one period.

Every excitation is held as a truncated Fourier series
``F(t) = a0 + sum_n [a_n cos(n w0 t) + b_n sin(n w0 t)]``, so that the closed-form slip
phases of the event-driven integrator work for any periodic force (a measured force
record is not a pure sine, section 4.1 of the paper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from fdlab.checks import require_physical
from fdlab.errors import FdlabInputError
from fdlab.harmonics import upward_crossings

#: Most harmonics of an excitation: the event grid has 64 points per harmonic, and a
#: force record is smooth long before that (one period of 2049 samples has 1024).
MAX_HARMONICS = 1024


@dataclass(frozen=True)
class Excitation:
    """A periodic force of fundamental radian frequency ``w0``.

    Build it with :meth:`sine`, :meth:`fourier` or :meth:`from_samples`.

    Attributes
    ----------
    w0 : float
        Fundamental radian frequency [rad/s].
    a0 : float
        Mean force [N].
    cos, sin : numpy.ndarray
        Coefficients a_n, b_n [N] of harmonics n = 1, 2, ...
    """

    w0: float
    a0: float = 0.0
    cos: np.ndarray = field(default_factory=lambda: np.zeros(1))
    sin: np.ndarray = field(default_factory=lambda: np.zeros(1))

    def __post_init__(self) -> None:
        object.__setattr__(self, "w0", require_physical("excitation_rad_s", self.w0, "excitation", "w0"))
        c = np.atleast_1d(np.asarray(self.cos, dtype=float))
        s = np.atleast_1d(np.asarray(self.sin, dtype=float))
        n = max(len(c), len(s))
        if n > MAX_HARMONICS:
            raise FdlabInputError(f"excitation: {n} harmonics, more than the {MAX_HARMONICS} "
                                  "allowed (the event grid has 64 points per harmonic)")
        c = np.pad(c, (0, n - len(c)))
        s = np.pad(s, (0, n - len(s)))
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(s)) and np.isfinite(self.a0)):
            raise FdlabInputError("excitation: Fourier coefficients must be finite numbers")
        object.__setattr__(self, "cos", c)
        object.__setattr__(self, "sin", s)
        object.__setattr__(self, "_n", np.arange(1, n + 1, dtype=float))
        # plain-float copies for the scalar fast paths of the event search
        nz = [i for i in range(n) if c[i] != 0.0 or s[i] != 0.0]
        object.__setattr__(self, "_terms", [(float((i + 1) * self.w0), float(c[i]), float(s[i])) for i in nz])

    # ------------------------------------------------------------------ constructors
    @classmethod
    def sine(cls, F0: float, w0: float) -> Excitation:
        """``F0 sin(w0 t)``: the harmonic force of section 2."""
        F0 = require_physical("force_amplitude_n", F0, "excitation", "F0")
        return cls(w0=float(w0), a0=0.0, cos=np.zeros(1), sin=np.array([float(F0)]))

    @classmethod
    def fourier(cls, w0: float, a0: float = 0.0, cos: ArrayLike = (), sin: ArrayLike = ()) -> Excitation:
        """``a0 + sum_n cos[n-1] cos(n w0 t) + sin[n-1] sin(n w0 t)``."""
        cos = np.asarray(cos, dtype=float) if len(cos) else np.zeros(1)
        sin = np.asarray(sin, dtype=float) if len(sin) else np.zeros(1)
        return cls(w0=float(w0), a0=float(a0), cos=cos, sin=sin)

    @classmethod
    def from_samples(cls, samples: ArrayLike, w0: float, n_harmonics: int | None = None) -> Excitation:
        """Fourier series of one period of a force given at equidistant samples.

        Parameters
        ----------
        samples : array_like
            ``F(t_j)`` at ``t_j = j T / N``, ``j = 0 .. N-1`` (one whole period, the end
            point not repeated).
        w0 : float
            Fundamental radian frequency [rad/s].
        n_harmonics : int, optional
            Harmonics kept; default all below the Nyquist limit, at most
            :data:`MAX_HARMONICS` (the higher ones of a smooth force are far below its
            rounding).
        """
        f = np.asarray(samples, dtype=float)
        if f.ndim != 1 or len(f) < 4 or not np.all(np.isfinite(f)):
            raise FdlabInputError("excitation samples: need a 1-D array of at least 4 finite values over one period")
        spec = np.fft.rfft(f) / len(f)
        nmax = (len(f) - 1) // 2
        n = min(nmax, MAX_HARMONICS) if n_harmonics is None else min(int(n_harmonics), nmax)
        coef = spec[1 : n + 1]
        return cls(w0=float(w0), a0=float(spec[0].real), cos=2 * coef.real, sin=-2 * coef.imag)

    # ------------------------------------------------------------------ properties
    @property
    def period(self) -> float:
        """T = 2 pi / w0 [s]."""
        return 2.0 * np.pi / self.w0

    @property
    def n_harmonics(self) -> int:
        return len(self.cos)

    @property
    def harmonic_numbers(self) -> np.ndarray:
        """The harmonic numbers ``n = 1, 2, ...`` of :attr:`cos` and :attr:`sin` (floats)."""
        return self._n

    @property
    def harmonic_frequencies(self) -> np.ndarray:
        """Radian frequencies ``n w0`` of the harmonics n = 1, 2, ... [rad/s]."""
        return self._n * self.w0

    @property
    def is_sine(self) -> bool:
        """True for a pure ``F0 sin(w0 t)`` (no mean, no cosine, no higher harmonics)."""
        return self.a0 == 0 and not np.any(self.cos) and not np.any(self.sin[1:]) and self.sin[0] > 0

    @property
    def half_wave_symmetric(self) -> bool:
        """True when ``F(t + T/2) = -F(t)``: no mean and no even harmonic."""
        return self.a0 == 0 and not np.any(self.cos[1::2]) and not np.any(self.sin[1::2])

    @property
    def amplitude(self) -> float:
        """Half of (max - min) over a period (the amplitude of Eq. 20)."""
        cached = self.__dict__.get("_amplitude")
        if cached is None:
            cached = self._amplitude_from_samples()
            object.__setattr__(self, "_amplitude", cached)
        return cached

    def _amplitude_from_samples(self) -> float:
        t = np.linspace(0.0, self.period, 64 * self.n_harmonics + 1)
        f = self.force(t)
        # refine the extrema with a parabola through the three samples around each
        out = []
        for idx in (int(np.argmax(f)), int(np.argmin(f))):
            i = min(max(idx, 1), len(t) - 2)
            y0, y1, y2 = f[i - 1], f[i], f[i + 1]
            den = y0 - 2 * y1 + y2
            out.append(y1 - 0.125 * (y2 - y0) ** 2 / den if den != 0 else y1)
        return float(0.5 * (out[0] - out[1]))

    @property
    def upward_zero_crossings(self) -> np.ndarray:
        """Instants in ``[0, T)`` where the force passes upward through zero: bracketed on
        64 points per harmonic, refined by Newton to rounding (cached)."""
        cached = self.__dict__.get("_upward_zero_crossings")
        if cached is None:
            n = 64 * self.n_harmonics
            grid = np.arange(n + 1) * self.period / n
            tf = upward_crossings(self.force(grid), grid)
            for _ in range(4):  # Newton from the linear-interpolation estimate
                tf = tf - np.array([self.force_at(t) / self.dforce_at(t) for t in tf])
            cached = np.sort(np.mod(tf, self.period))
            object.__setattr__(self, "_upward_zero_crossings", cached)
        return cached

    @property
    def peak(self) -> float:
        """max |F(t)| over a period."""
        t = np.linspace(0.0, self.period, 256 * self.n_harmonics + 1)
        return float(np.max(np.abs(self.force(t))))

    # ------------------------------------------------------------------ evaluation
    def _phases(self, t):
        return np.multiply.outer(np.asarray(t, dtype=float), self._n * self.w0)

    def force(self, t: ArrayLike) -> np.ndarray:
        """F(t)."""
        if len(self._terms) == 1:
            om, a, b = self._terms[0]
            ph = om * np.asarray(t, dtype=float)
            return self.a0 + (a * np.cos(ph) + b * np.sin(ph) if a else b * np.sin(ph))
        ph = self._phases(t)
        return self.a0 + np.cos(ph) @ self.cos + np.sin(ph) @ self.sin

    def force_at(self, t: float) -> float:
        """F(t) for one instant (plain floats, no numpy overhead)."""
        out = self.a0
        for om, a, b in self._terms:
            ph = om * t
            out += a * math.cos(ph) + b * math.sin(ph)
        return out

    def integral_at(self, t0: float, t: float) -> float:
        """:meth:`integral` for one instant."""
        tau = t - t0
        out = self.a0 * tau
        for om, a, b in self._terms:
            sh = 2.0 * math.sin(0.5 * om * tau) / om
            mid = 0.5 * om * (t + t0)
            out += sh * (a * math.cos(mid) + b * math.sin(mid))
        return out

    def dforce_at(self, t: float) -> float:
        """dF/dt for one instant."""
        out = 0.0
        for om, a, b in self._terms:
            ph = om * t
            out += om * (b * math.cos(ph) - a * math.sin(ph))
        return out

    def double_integral_at(self, t0: float, t: float) -> float:
        """:meth:`double_integral` for one instant."""
        tau = t - t0
        out = 0.5 * self.a0 * tau * tau
        for om, a, b in self._terms:
            th = om * tau
            tms = th**3 / 6 - th**5 / 120 + th**7 / 5040 if abs(th) < 1e-3 else th - math.sin(th)
            omc = 2.0 * math.sin(0.5 * th) ** 2
            c0, s0 = math.cos(om * t0), math.sin(om * t0)
            out += (a * (c0 * omc - s0 * tms) + b * (s0 * omc + c0 * tms)) / (om * om)
        return out

    def dforce(self, t: ArrayLike) -> np.ndarray:
        """dF/dt."""
        ph = self._phases(t)
        om = self._n * self.w0
        return np.cos(ph) @ (self.sin * om) - np.sin(ph) @ (self.cos * om)

    def integral(self, t0: float, t: ArrayLike) -> np.ndarray:
        """``int_{t0}^{t} F(u) du``, written without cancellation for t near t0."""
        t = np.asarray(t, dtype=float)
        tau = t - t0
        if len(self._terms) == 1:  # one harmonic (a sine): no outer products
            om, a, b = self._terms[0]
            sh = (2.0 / om) * np.sin((0.5 * om) * tau)
            mid = (0.5 * om) * (t + t0)
            return self.a0 * tau + sh * (a * np.cos(mid) + b * np.sin(mid) if a else b * np.sin(mid))
        om = self._n * self.w0
        half = np.multiply.outer(tau, om) / 2
        mid = np.multiply.outer(t + t0, om) / 2
        # int cos(om u) = 2 cos(mid) sin(half)/om ; int sin(om u) = 2 sin(mid) sin(half)/om
        sh = np.sin(half)
        return self.a0 * tau + (2 * np.cos(mid) * sh) @ (self.cos / om) + (2 * np.sin(mid) * sh) @ (self.sin / om)

    def double_integral(self, t0: float, t: ArrayLike) -> np.ndarray:
        """``int_{t0}^{t} int_{t0}^{u} F(r) dr du``, without cancellation for t near t0."""
        t = np.asarray(t, dtype=float)
        tau = t - t0
        om = self._n * self.w0
        th = np.multiply.outer(tau, om)
        p0 = om * t0
        # theta - sin(theta) and 1 - cos(theta) with a series for small theta
        small = np.abs(th) < 1e-3
        th_s = np.where(small, th, 0.0)
        t_minus_sin = np.where(small, th_s**3 / 6 - th_s**5 / 120 + th_s**7 / 5040, th - np.sin(th))
        one_minus_cos = 2 * np.sin(th / 2) ** 2
        # for F = cos(om u): int int = [cos(p0)(1-cos th) ... ] derived by hand:
        #   int_{t0}^{t} (sin(om u) - sin p0)/om du = [cos p0 (1 - cos th) ... ]
        ic = (np.cos(p0) * one_minus_cos - np.sin(p0) * t_minus_sin) / om**2
        ic = (ic.T if ic.ndim > 1 else ic)
        isn = (np.sin(p0) * one_minus_cos + np.cos(p0) * t_minus_sin) / om**2
        isn = (isn.T if isn.ndim > 1 else isn)
        if ic.ndim > 1:
            return self.a0 * tau**2 / 2 + self.cos @ ic + self.sin @ isn
        return self.a0 * tau**2 / 2 + ic @ self.cos + isn @ self.sin

    def describe(self) -> dict[str, object]:
        if self.is_sine:
            return {"type": "sine", "F0": float(self.sin[0]), "w0": self.w0}
        return {"type": "fourier", "w0": self.w0, "a0": self.a0,
                "cos": self.cos.tolist(), "sin": self.sin.tolist()}
