"""Friction laws of section 3 of the paper, one small object each, SI parameters.

Sign convention (all of fdlab): the friction force ``F_r`` acts against the motion, so
the equation of motion is ``m a = F_ex(t) - c v - k x - F_r`` and the energy dissipated
per period is ``E_d = int F_r v dt >= 0`` (Eqs. 7, 18, 19).

Two families:

* **set-valued** laws (:class:`Coulomb`, :class:`Stribeck`, :class:`StribeckViscous`) have
  a stick phase in which ``F_r`` is whatever keeps the mass at rest, up to the static
  force ``Fs``. They are integrated event-driven with exact stick.
* **smooth** laws (:class:`ViscousStick`, :class:`Arctan`, :class:`Switch`,
  :class:`LuGre`) give ``F_r`` as a function of the state; they are integrated by a stiff
  solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from fdlab.errors import FdlabInputError


def _require(cond: bool, law: str, name: str, value: float, what: str) -> None:
    if not cond:
        raise FdlabInputError(f"friction law {law!r}: parameter {name} = {value!r} {what}")


@dataclass(frozen=True)
class FrictionLaw:
    """Base class: holds the parameter checks and the common description."""

    name: ClassVar[str] = ""
    set_valued: ClassVar[bool] = False
    #: True for a law whose slip force is a constant (closed-form slip phases).
    constant_slip: ClassVar[bool] = False
    #: number of internal friction states (LuGre: 1).
    n_states: ClassVar[int] = 0

    @property
    def monotone(self) -> bool:
        """True when the friction force never decreases with the velocity (a monotone
        graph, like Coulomb with Fs = Fd). Then the difference of two motions of the
        same scene loses energy, so there is one periodic solution whatever the start."""
        return False

    @property
    def static_force(self) -> float:
        """The largest friction force, used for f_r = Fs / F0 (Eq. 2, Fig. 4)."""
        raise NotImplementedError

    def describe(self) -> dict[str, float | str]:
        """Parameters as a flat dictionary, with the law's name."""
        out: dict[str, float | str] = {"law": self.name}
        out.update({f.name: getattr(self, f.name) for f in fields(self)})
        return out

    def scaled(self, factor: float) -> FrictionLaw:
        """The same law with every force parameter multiplied by ``factor``."""
        raise NotImplementedError


# --------------------------------------------------------------------------- set-valued


@dataclass(frozen=True)
class Coulomb(FrictionLaw):
    """Coulomb friction, set-valued (Eq. 1), with optional static > dynamic force.

    Parameters
    ----------
    Fs : float
        Static friction force [N]: the mass sticks while the applied force stays within
        ``[-Fs, Fs]``.
    Fd : float, optional
        Dynamic (sliding) friction force [N], ``0 <= Fd <= Fs``; defaults to ``Fs``
        (classical Coulomb friction).
    """

    Fs: float
    Fd: float | None = None

    name: ClassVar[str] = "coulomb"
    set_valued: ClassVar[bool] = True
    constant_slip: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _require(np.isfinite(self.Fs) and self.Fs >= 0, self.name, "Fs", self.Fs, "must be >= 0")
        if self.Fd is None:
            object.__setattr__(self, "Fd", float(self.Fs))
        _require(
            np.isfinite(self.Fd) and 0 <= self.Fd <= self.Fs * (1 + 1e-15),
            self.name, "Fd", self.Fd, f"must lie in [0, Fs = {self.Fs}]",
        )

    @property
    def static_force(self) -> float:
        return float(self.Fs)

    @property
    def monotone(self) -> bool:
        return bool(self.Fd == self.Fs)

    @property
    def gamma(self) -> float:
        """Ratio Fd / Fs (1 for classical Coulomb friction)."""
        return float(self.Fd / self.Fs) if self.Fs > 0 else 1.0

    def slip_force(self, speed: np.ndarray | float) -> np.ndarray | float:
        """Magnitude of the friction force while sliding at ``speed = |v| > 0``."""
        return self.Fd + 0.0 * np.asarray(speed) if np.ndim(speed) else float(self.Fd)

    def slip_force_dv(self, speed: np.ndarray | float) -> np.ndarray | float:
        """Derivative of :meth:`slip_force` with respect to the speed."""
        return 0.0 * np.asarray(speed) if np.ndim(speed) else 0.0

    def slip_force_at(self, speed: float) -> float:
        return float(self.Fd)

    def slip_force_dv_at(self, speed: float) -> float:
        return 0.0

    @property
    def viscous(self) -> float:
        return 0.0

    def scaled(self, factor: float) -> Coulomb:
        return Coulomb(Fs=self.Fs * factor, Fd=self.Fd * factor)


@dataclass(frozen=True)
class Stribeck(FrictionLaw):
    """Stribeck friction with exact stick (Eqs. 15-16).

    While sliding ``F_r = g(v) sgn(v)`` with
    ``g(v) = Fs [gamma + (1 - gamma) exp(-|v / v_s|^delta)]`` (Eq. 16); at rest the force is
    set-valued in ``[-Fs, Fs]``. The paper's switch-model stick (Eq. 15, ``|v| <= eta``) is
    replaced by exact stick, which is the limit ``eta -> 0`` of Eq. 15.

    Parameters
    ----------
    Fs : float
        Static friction force [N].
    gamma : float
        ``Fd / Fs`` in ``(0, 1]`` (default 0.7, the paper's realistic value).
    vs : float
        Stribeck velocity [m/s], > 0 (default 0.01).
    delta : float
        Shape exponent of the Stribeck curve, > 0 (default 1, the paper's value).
    """

    Fs: float
    gamma: float = 0.7
    vs: float = 0.01
    delta: float = 1.0

    name: ClassVar[str] = "stribeck"
    set_valued: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _require(np.isfinite(self.Fs) and self.Fs >= 0, self.name, "Fs", self.Fs, "must be >= 0")
        _require(0 < self.gamma <= 1, self.name, "gamma", self.gamma, "must lie in (0, 1]")
        _require(np.isfinite(self.vs) and self.vs > 0, self.name, "vs", self.vs, "must be > 0 m/s")
        _require(np.isfinite(self.delta) and self.delta > 0, self.name, "delta", self.delta, "must be > 0")

    @property
    def static_force(self) -> float:
        return float(self.Fs)

    @property
    def viscous(self) -> float:
        """Viscous coefficient d of Eq. 17 (0 for the plain Stribeck law)."""
        return 0.0

    def stribeck_curve(self, speed: np.ndarray | float) -> np.ndarray | float:
        """g(|v|) of Eq. 16."""
        s = np.abs(speed) / self.vs
        return self.Fs * (self.gamma + (1.0 - self.gamma) * np.exp(-(s**self.delta)))

    def slip_force(self, speed: np.ndarray | float) -> np.ndarray | float:
        """Magnitude of the friction force while sliding at ``speed = |v| > 0``."""
        return self.stribeck_curve(speed) + self.viscous * np.abs(speed)

    def slip_force_at(self, speed: float) -> float:
        """:meth:`slip_force` for one speed (plain floats)."""
        s = speed / self.vs
        e = math.exp(-(s if self.delta == 1.0 else s**self.delta))
        return self.Fs * (self.gamma + (1.0 - self.gamma) * e) + self.viscous * speed

    def slip_force_dv_at(self, speed: float) -> float:
        """:meth:`slip_force_dv` for one speed (plain floats)."""
        s = speed / self.vs
        if self.delta == 1.0:
            dg = -self.Fs * (1.0 - self.gamma) * math.exp(-s) / self.vs
        elif s > 0:
            dg = (-self.Fs * (1.0 - self.gamma) * self.delta * s ** (self.delta - 1.0)
                  * math.exp(-(s**self.delta)) / self.vs)
        else:
            dg = 0.0
        return dg + self.viscous

    def slip_force_dv(self, speed: np.ndarray | float) -> np.ndarray | float:
        """Derivative of :meth:`slip_force` with respect to the speed."""
        s = np.abs(speed) / self.vs
        with np.errstate(divide="ignore", invalid="ignore"):
            dg = np.where(
                s > 0,
                -self.Fs * (1.0 - self.gamma) * self.delta * s ** (self.delta - 1.0)
                * np.exp(-(s**self.delta)) / self.vs,
                -self.Fs * (1.0 - self.gamma) / self.vs if self.delta == 1.0 else 0.0,
            )
        return dg + self.viscous

    def scaled(self, factor: float) -> Stribeck:
        return Stribeck(Fs=self.Fs * factor, gamma=self.gamma, vs=self.vs, delta=self.delta)


@dataclass(frozen=True)
class StribeckViscous(Stribeck):
    """Stribeck friction plus a viscous term while sliding (Eq. 17): ``g(v) sgn(v) + d v``.

    Parameters as :class:`Stribeck`, and ``d`` [N s/m] >= 0 (default 0.01).
    """

    d: float = 0.01

    name: ClassVar[str] = "stribeck-viscous"

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(np.isfinite(self.d) and self.d >= 0, self.name, "d", self.d, "must be >= 0 N s/m")

    @property
    def viscous(self) -> float:
        return float(self.d)

    def scaled(self, factor: float) -> StribeckViscous:
        return StribeckViscous(Fs=self.Fs * factor, gamma=self.gamma, vs=self.vs,
                               delta=self.delta, d=self.d * factor)


# --------------------------------------------------------------------------- smooth


@dataclass(frozen=True)
class ViscousStick(FrictionLaw):
    """Viscous-regularised stick (Eq. 11): ``Fd sgn(v)`` for ``|v| > eta``, ``Fd v/eta`` inside.

    Parameters
    ----------
    Fd : float
        Friction force [N].
    eta : float
        Width of the viscous zero-velocity band [m/s], > 0 (default 1e-3, the paper's
        0.001 v0 for the paper scene).
    """

    Fd: float
    eta: float = 1e-3

    name: ClassVar[str] = "viscous"

    @property
    def monotone(self) -> bool:
        return True

    def __post_init__(self) -> None:
        _require(np.isfinite(self.Fd) and self.Fd >= 0, self.name, "Fd", self.Fd, "must be >= 0")
        _require(np.isfinite(self.eta) and self.eta > 0, self.name, "eta", self.eta, "must be > 0 m/s")

    @property
    def static_force(self) -> float:
        return float(self.Fd)

    def force(self, v: np.ndarray | float, applied: np.ndarray | float = 0.0):
        """Friction force for velocity ``v`` (``applied`` is unused by this law)."""
        return self.Fd * np.clip(np.asarray(v) / self.eta, -1.0, 1.0)

    def force_dv(self, v, applied=0.0):
        """d F_r / d v."""
        return np.where(np.abs(v) <= self.eta, self.Fd / self.eta, 0.0)

    def force_da(self, v, applied=0.0):
        """d F_r / d applied (0 for this law)."""
        return 0.0 * np.asarray(v)

    def scaled(self, factor: float) -> ViscousStick:
        return ViscousStick(Fd=self.Fd * factor, eta=self.eta)


@dataclass(frozen=True)
class Arctan(FrictionLaw):
    """Arctan regularisation (Eq. 12): ``F_r = Fd (2/pi) arctan(eps v)``.

    Parameters
    ----------
    Fd : float
        Friction force [N].
    eps : float
        Steepness [s/m], > 0 (default 1e3; the paper: 1 to 1000).
    """

    Fd: float
    eps: float = 1e3

    name: ClassVar[str] = "arctan"

    @property
    def monotone(self) -> bool:
        return True

    def __post_init__(self) -> None:
        _require(np.isfinite(self.Fd) and self.Fd >= 0, self.name, "Fd", self.Fd, "must be >= 0")
        _require(np.isfinite(self.eps) and self.eps > 0, self.name, "eps", self.eps, "must be > 0 s/m")

    @property
    def static_force(self) -> float:
        return float(self.Fd)

    def force(self, v, applied=0.0):
        """Friction force for velocity ``v``."""
        return self.Fd * (2.0 / np.pi) * np.arctan(self.eps * np.asarray(v))

    def force_dv(self, v, applied=0.0):
        """d F_r / d v."""
        ev = self.eps * np.asarray(v)
        return self.Fd * (2.0 / np.pi) * self.eps / (1.0 + ev * ev)

    def force_da(self, v, applied=0.0):
        """d F_r / d applied (0 for this law)."""
        return 0.0 * np.asarray(v)

    def scaled(self, factor: float) -> Arctan:
        return Arctan(Fd=self.Fd * factor, eps=self.eps)


@dataclass(frozen=True)
class Switch(FrictionLaw):
    """Switch model (Eq. 13, Leine et al.): in the band ``|v| <= eta`` the friction force
    balances the applied force up to ``Fd``, plus ``alpha v``; outside it is ``Fd sgn(v)``.

    Parameters
    ----------
    Fd : float
        Friction force [N].
    eta : float
        Zero-velocity band [m/s], > 0 (default and the paper: 0.001).
    alpha : float
        Stabilising coefficient [N s/m], > 0 (default and the paper: 10).
    """

    Fd: float
    eta: float = 1e-3
    alpha: float = 10.0

    name: ClassVar[str] = "switch"

    def __post_init__(self) -> None:
        _require(np.isfinite(self.Fd) and self.Fd >= 0, self.name, "Fd", self.Fd, "must be >= 0")
        _require(np.isfinite(self.eta) and self.eta > 0, self.name, "eta", self.eta, "must be > 0 m/s")
        _require(np.isfinite(self.alpha) and self.alpha > 0, self.name, "alpha", self.alpha, "must be > 0 N s/m")

    @property
    def static_force(self) -> float:
        return float(self.Fd)

    def force(self, v, applied=0.0):
        """Friction force for velocity ``v`` and applied (non-friction) force ``applied``."""
        v = np.asarray(v, dtype=float)
        applied = np.asarray(applied, dtype=float)
        inside = np.clip(applied, -self.Fd, self.Fd) + self.alpha * v
        return np.where(np.abs(v) > self.eta, self.Fd * np.sign(v), inside)

    def force_dv(self, v, applied=0.0):
        """d F_r / d v."""
        return np.where(np.abs(v) > self.eta, 0.0, self.alpha)

    def force_da(self, v, applied=0.0):
        """d F_r / d applied."""
        return np.where((np.abs(v) <= self.eta) & (np.abs(applied) < self.Fd), 1.0, 0.0)

    def scaled(self, factor: float) -> Switch:
        return Switch(Fd=self.Fd * factor, eta=self.eta, alpha=self.alpha * factor)


@dataclass(frozen=True)
class LuGre(FrictionLaw):
    """LuGre friction (Canudas de Wit et al. 1995) over the Stribeck curve of Eq. 16.

    Beyond the paper (its section 6 names it as the likely explanation of the plateau at
    0.6 < f_r < 0.8). Internal bristle state ``z``:
    ``dz/dt = v - sigma0 |v| z / g(v)``, ``F_r = sigma0 z + sigma1 dz/dt + sigma2 v``.

    Parameters
    ----------
    Fs, gamma, vs, delta : float
        The Stribeck curve g(v) as in :class:`Stribeck` (defaults 1, 0.01, 1).
    sigma0 : float
        Bristle stiffness [N/m], > 0 (default 1e5).
    sigma1 : float
        Bristle damping [N s/m], >= 0 (default 300, about critical for 1 kg and 1e5 N/m).
    sigma2 : float
        Viscous friction [N s/m], >= 0 (default 0).
    """

    Fs: float
    gamma: float = 1.0
    vs: float = 0.01
    delta: float = 1.0
    sigma0: float = 1e5
    sigma1: float = 300.0
    sigma2: float = 0.0

    name: ClassVar[str] = "lugre"
    n_states: ClassVar[int] = 1

    def __post_init__(self) -> None:
        _require(np.isfinite(self.Fs) and self.Fs > 0, self.name, "Fs", self.Fs, "must be > 0")
        _require(0 < self.gamma <= 1, self.name, "gamma", self.gamma, "must lie in (0, 1]")
        _require(np.isfinite(self.vs) and self.vs > 0, self.name, "vs", self.vs, "must be > 0 m/s")
        _require(np.isfinite(self.delta) and self.delta > 0, self.name, "delta", self.delta, "must be > 0")
        _require(np.isfinite(self.sigma0) and self.sigma0 > 0, self.name, "sigma0", self.sigma0, "must be > 0 N/m")
        _require(np.isfinite(self.sigma1) and self.sigma1 >= 0, self.name, "sigma1", self.sigma1, "must be >= 0 N s/m")
        _require(np.isfinite(self.sigma2) and self.sigma2 >= 0, self.name, "sigma2", self.sigma2, "must be >= 0 N s/m")

    @property
    def static_force(self) -> float:
        return float(self.Fs)

    def stribeck_curve(self, speed):
        """g(|v|) of Eq. 16."""
        s = np.abs(speed) / self.vs
        return self.Fs * (self.gamma + (1.0 - self.gamma) * np.exp(-(s**self.delta)))

    def bristle_rate(self, v, z):
        """dz/dt."""
        return v - self.sigma0 * np.abs(v) * z / self.stribeck_curve(v)

    def force_state(self, v, z):
        """Friction force for velocity ``v`` and bristle state ``z``."""
        return self.sigma0 * z + self.sigma1 * self.bristle_rate(v, z) + self.sigma2 * v

    def scaled(self, factor: float) -> LuGre:
        return LuGre(Fs=self.Fs * factor, gamma=self.gamma, vs=self.vs, delta=self.delta,
                     sigma0=self.sigma0 * factor, sigma1=self.sigma1 * factor,
                     sigma2=self.sigma2 * factor)


#: Law names as used on the command line and in scene files, in one place.
LAWS: dict[str, type[FrictionLaw]] = {
    cls.name: cls
    for cls in (Coulomb, ViscousStick, Arctan, Switch, Stribeck, StribeckViscous, LuGre)
}


def make_law(name: str, **params: float) -> FrictionLaw:
    """Build a friction law by its name (see :data:`LAWS`) from SI parameters.

    Unknown names and parameters give an :class:`~fdlab.errors.FdlabInputError` that
    lists the allowed values.
    """
    try:
        cls = LAWS[name]
    except KeyError:
        raise FdlabInputError(
            f"unknown friction law {name!r}: allowed values are {', '.join(LAWS)}"
        ) from None
    allowed = {f.name for f in fields(cls)}
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise FdlabInputError(
            f"friction law {name!r} takes no parameter {', '.join(unknown)}: "
            f"allowed parameters are {', '.join(sorted(allowed))}"
        )
    try:
        return cls(**params)
    except TypeError as exc:
        raise FdlabInputError(f"friction law {name!r}: {exc}") from None
