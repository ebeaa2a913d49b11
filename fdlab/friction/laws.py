"""Friction laws of section 3 of the paper, one small object each, SI parameters.

Each is one class on one of the two contracts of :mod:`fdlab.friction.base`:

* **set-valued** laws (:class:`Coulomb`, :class:`Stribeck`, :class:`StribeckViscous`) have
  a stick phase in which ``F_r`` is whatever keeps the mass at rest, up to the static
  force ``Fs``. They are integrated event-driven with exact stick.
* **smooth** laws (:class:`ViscousStick`, :class:`Arctan`, :class:`Switch`,
  :class:`LuGre`) give ``F_r`` as a function of the state; they are integrated by a stiff
  solver.

The registry :data:`LAWS` lives in :mod:`fdlab.friction` (one line per law).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.friction.base import SOLVER_RTOL, Parameter, SetValuedLaw, SmoothLaw, param

_FS = {"help": "Static friction force", "unit": "N", "low": 0.0, "force": True, "flag": False}
_FD = {"help": "Friction force", "unit": "N", "low": 0.0, "force": True, "flag": False}
_GAMMA = {"help": "Fd/Fs", "low": 0.0, "high": 1.0, "low_open": True}
_VS = {"help": "Stribeck velocity", "unit": "m/s", "low": 0.0, "low_open": True}
_DELTA = {"help": "Stribeck shape exponent", "low": 0.0, "low_open": True}


# --------------------------------------------------------------------------- Stribeck curve


def _underflow_speed(delta: float) -> float:
    """The normalised speed ``s`` beyond which ``exp(-s^delta)`` is 0 in floats
    (``s^delta > 746``): there the curve is at ``gamma Fs`` and its slope 0, and
    ``s^delta`` (which would overflow for a large delta) is not formed."""
    try:
        return math.exp(math.log(746.0) / delta)
    except OverflowError:
        return math.inf


class _StribeckCurve:
    """The Stribeck curve ``g(v) = Fs [gamma + (1 - gamma) exp(-|v / v_s|^delta)]`` of
    Eq. 16 and its slope, shared by :class:`Stribeck` and :class:`LuGre` (one
    derivation)."""

    Fs: float
    gamma: float
    vs: float
    delta: float

    def _init_curve(self) -> None:
        object.__setattr__(self, "_s_cut", _underflow_speed(self.delta))

    def stribeck_curve(self, speed):
        """g(|v|) of Eq. 16 (vectorised)."""
        s = np.abs(speed) / self.vs
        with np.errstate(over="ignore"):
            return self.Fs * (self.gamma + (1.0 - self.gamma) * np.exp(-(s**self.delta)))

    def stribeck_slope(self, speed):
        """dg/d|v| (vectorised)."""
        s = np.abs(speed) / self.vs
        at_rest = -self.Fs * (1.0 - self.gamma) / self.vs if self.delta == 1.0 else 0.0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            slope = np.where(s > 0, -self.Fs * (1.0 - self.gamma) * self.delta
                             * s ** (self.delta - 1.0) * np.exp(-(s**self.delta)) / self.vs, at_rest)
        return np.where(s < self._s_cut, slope, 0.0)

    def stribeck_curve_at(self, speed: float) -> float:
        """g for one speed >= 0 (plain floats)."""
        s = speed / self.vs
        if s >= self._s_cut:
            return self.Fs * self.gamma
        e = math.exp(-(s if self.delta == 1.0 else s**self.delta))
        return self.Fs * (self.gamma + (1.0 - self.gamma) * e)

    def stribeck_slope_at(self, speed: float) -> float:
        """dg/d|v| for one speed >= 0 (plain floats)."""
        s = speed / self.vs
        if s >= self._s_cut:
            return 0.0
        if self.delta == 1.0:
            return -self.Fs * (1.0 - self.gamma) * math.exp(-s) / self.vs
        if s > 0:
            return (-self.Fs * (1.0 - self.gamma) * self.delta * s ** (self.delta - 1.0)
                    * math.exp(-(s**self.delta)) / self.vs)
        return 0.0


# --------------------------------------------------------------------------- set-valued


@dataclass(frozen=True)
class Coulomb(SetValuedLaw):
    """Coulomb friction, set-valued (Eq. 1), with optional static > dynamic force.

    Parameters
    ----------
    Fs : float
        Static friction force [N]: the mass sticks while the applied force stays within
        ``[-Fs, Fs]``.
    Fd : float, optional
        Dynamic (sliding) friction force [N], ``0 <= Fd <= Fs``; defaults to ``Fs``
        (classical Coulomb friction). ``gamma = Fd / Fs`` may be given instead
        (:meth:`from_params`).
    """

    Fs: float = param(**_FS)
    Fd: float | None = param(None, **{**_FD, "help": "Dynamic friction force (default Fs)"})

    name: ClassVar[str] = "coulomb"
    summary: ClassVar[str] = "set-valued Coulomb friction, Eq. 1 (exact stick)"
    constant_slip: ClassVar[bool] = True
    kernels: ClassVar[str | None] = "fdlab.simulation.jit.dispatch"
    extra_parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("gamma", "Fd/Fs", low=0.0, high=1.0, default=1.0),)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.Fd is None:
            object.__setattr__(self, "Fd", float(self.Fs))
        if not self.Fd <= self.Fs * (1 + 1e-15):
            raise FdlabInputError(f"friction law {self.name!r}: parameter Fd = {self.Fd!r} "
                                  f"must lie in [0, Fs = {self.Fs}]")

    @classmethod
    def from_params(cls, params: dict[str, float]) -> Coulomb:
        """``gamma`` (Fd/Fs) is accepted instead of ``Fd``."""
        params = dict(params)
        if "gamma" in params:
            if "Fd" in params:
                raise FdlabInputError(f"friction law {cls.name!r}: give gamma or Fd, not both")
            gamma = cls.extra_parameters[0].check(params.pop("gamma"), f"friction law {cls.name!r}",
                                                  "parameter gamma")
            params["Fd"] = gamma * params["Fs"]
        return cls(**params)

    def at_level(self, force: float) -> Coulomb:
        """Fs at ``force``, with the same gamma = Fd / Fs."""
        force = float(force)
        return dataclasses.replace(self, Fs=force, Fd=self.gamma * force)

    def level_forces(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Fs, Fd) of :meth:`at_level` at each of ``forces``, in one numpy operation
        (the same products as :meth:`at_level`'s): the levels of a compiled curve
        without a law object per level."""
        forces = np.asarray(forces, dtype=float)
        return forces, self.gamma * forces

    @property
    def monotone(self) -> bool:
        return bool(self.Fd == self.Fs)

    @property
    def gamma(self) -> float:
        """Ratio Fd / Fs (1 for classical Coulomb friction)."""
        return float(self.Fd / self.Fs) if self.Fs > 0 else 1.0

    def slip_force(self, speed):
        return self.Fd + 0.0 * np.asarray(speed) if np.ndim(speed) else float(self.Fd)

    def slip_force_dv(self, speed):
        return 0.0 * np.asarray(speed) if np.ndim(speed) else 0.0

    def slip_force_at(self, speed: float) -> float:
        return float(self.Fd)

    def slip_force_dv_at(self, speed: float) -> float:
        return 0.0


@dataclass(frozen=True)
class Stribeck(_StribeckCurve, SetValuedLaw):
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

    Fs: float = param(**_FS)
    gamma: float = param(0.7, **_GAMMA)
    vs: float = param(0.01, **_VS)
    delta: float = param(1.0, **_DELTA)

    kernels: ClassVar[str | None] = "fdlab.simulation.jit.dispatch"
    name: ClassVar[str] = "stribeck"
    summary: ClassVar[str] = "Stribeck curve with exact stick, Eqs. 15-16"
    stiff_parameters: ClassVar[tuple[str, ...]] = ("vs", "delta")

    def __post_init__(self) -> None:
        super().__post_init__()
        self._init_curve()

    @property
    def velocity_scale(self) -> float:
        return float(self.vs)

    @property
    def exponential_slip(self) -> tuple[float, float, float] | None:
        if self.delta != 1.0:
            return None
        return self.Fs * self.gamma, self.Fs * (1.0 - self.gamma), 1.0 / self.vs

    def slip_force(self, speed):
        return self.stribeck_curve(speed) + self.viscous * np.abs(speed)

    def slip_force_at(self, speed: float) -> float:
        return self.stribeck_curve_at(speed) + self.viscous * speed

    def slip_force_dv_at(self, speed: float) -> float:
        return self.stribeck_slope_at(speed) + self.viscous

    def slip_force_dv(self, speed):
        return self.stribeck_slope(speed) + self.viscous


@dataclass(frozen=True)
class StribeckViscous(Stribeck):
    """Stribeck friction plus a viscous term while sliding (Eq. 17): ``g(v) sgn(v) + d v``.

    Parameters as :class:`Stribeck`, and ``d`` [N s/m] >= 0 (default 0.01).
    """

    d: float = param(0.01, help="Viscous coefficient of Eq. 17", unit="N s/m", low=0.0,
                     force=True)

    name: ClassVar[str] = "stribeck-viscous"
    summary: ClassVar[str] = "Stribeck curve plus viscous friction, Eq. 17"
    stiff_parameters: ClassVar[tuple[str, ...]] = ("vs", "delta", "d")

    @property
    def viscous(self) -> float:
        return float(self.d)


# --------------------------------------------------------------------------- smooth


@dataclass(frozen=True)
class RegularisedCoulomb(SmoothLaw):
    """The common part of the laws that smooth Coulomb's sign function over a velocity
    band ``eta`` (:class:`ViscousStick`, :class:`~fdlab.friction.tanh.TanhCoulomb`):
    ``F_r = Fd s(v / eta)`` with an odd, non-decreasing ``s`` from -1 to 1."""

    Fd: float = param(**_FD)
    eta: float = param(1e-3, help="Zero-velocity band", unit="m/s", low=0.0, low_open=True)

    level: ClassVar[str] = "Fd"
    stiff_parameters: ClassVar[tuple[str, ...]] = ("eta",)
    kernels: ClassVar[str | None] = "fdlab.simulation.jit.smoothlaws"

    @property
    def monotone(self) -> bool:
        return True

    @property
    def stick_band(self) -> float:
        return float(self.eta)


@dataclass(frozen=True)
class ViscousStick(RegularisedCoulomb):
    """Viscous-regularised stick (Eq. 11): ``Fd sgn(v)`` for ``|v| > eta``, ``Fd v/eta`` inside.

    Parameters
    ----------
    Fd : float
        Friction force [N].
    eta : float
        Width of the viscous zero-velocity band [m/s], > 0 (default 1e-3, the paper's
        0.001 v0 for the paper scene).
    """

    name: ClassVar[str] = "viscous"
    summary: ClassVar[str] = "viscous-regularised stick, Eq. 11"
    compiled_kind: ClassVar[str | None] = "viscous"

    def force(self, v, applied=0.0, z=None):
        """Friction force for velocity ``v`` (``applied`` is unused by this law)."""
        return self.Fd * np.clip(np.asarray(v) / self.eta, -1.0, 1.0)

    def force_dv(self, v, applied=0.0):
        """d F_r / d v."""
        return np.where(np.abs(v) <= self.eta, self.Fd / self.eta, 0.0)

    def rhs(self, v, applied, z):
        return float(self.force(v)), ()

    def jac(self, v, applied, z):
        return float(self.force(v)), float(self.force_dv(v)), 0.0, (), (), ()


@dataclass(frozen=True)
class Arctan(SmoothLaw):
    """Arctan regularisation (Eq. 12): ``F_r = Fd (2/pi) arctan(eps v)``.

    Parameters
    ----------
    Fd : float
        Friction force [N].
    eps : float
        Steepness [s/m], > 0 (default 1e3; the paper: 1 to 1000).
    """

    Fd: float = param(**_FD)
    eps: float = param(1e3, help="Arctan steepness", unit="s/m", low=0.0, low_open=True)

    name: ClassVar[str] = "arctan"
    summary: ClassVar[str] = "arctan regularisation, Eq. 12"
    level: ClassVar[str] = "Fd"
    stiff_parameters: ClassVar[tuple[str, ...]] = ("eps",)
    kernels: ClassVar[str | None] = "fdlab.simulation.jit.smoothlaws"
    compiled_kind: ClassVar[str | None] = "arctan"
    compiled_default: ClassVar[bool] = True
    #: Radau at 1e-10 (the compiled default): e_d error at most 3.5e-12 where LSODA at
    #: 1e-11 has 1.5e-10 .. 2e-9 (spring-damper scenes; the free mass 1e-12 .. 2e-11
    #: against 1.2e-10 .. 3e-10), against Radau at 1e-12 .. 1e-13; at 1e-9 Radau's error
    #: reached 1.9e-9 there, above LSODA's
    solver_rtol: ClassVar[dict[str, float]] = {"Radau": 1e-10}

    @property
    def monotone(self) -> bool:
        return True

    def force(self, v, applied=0.0, z=None):
        """Friction force for velocity ``v``."""
        return self.Fd * (2.0 / np.pi) * np.arctan(self.eps * np.asarray(v))

    def force_dv(self, v, applied=0.0):
        """d F_r / d v."""
        ev = self.eps * np.asarray(v)
        return self.Fd * (2.0 / np.pi) * self.eps / (1.0 + ev * ev)

    def rhs(self, v, applied, z):
        return float(self.force(v)), ()

    def jac(self, v, applied, z):
        return float(self.force(v)), float(self.force_dv(v)), 0.0, (), (), ()


@dataclass(frozen=True)
class Switch(SmoothLaw):
    """Switch model (Eq. 13, Leine et al.): in the band ``|v| <= eta`` the friction force
    balances the applied force up to ``Fd``, plus ``alpha v``; outside it is ``Fd sgn(v)``.

    Integrated by BDF at rtol 1e-10 (measured, ``scripts/work_precision.py``: LSODA
    chatters inside the band, where the force jumps; BDF at 1e-10 has Radau's error at
    1e-9 or less in 0.5-0.7 of its time, and at 1e-9 twice the error of 1e-10, 5e-8
    against 2e-8 in e_d, for 0.75 of the time). At rest inside the band the state is
    frozen (v' = 0 exactly), so the error estimate is zero and a step could grow over the
    short break-away window near the force peak (e_d = 0 or half of it at f_r >= 0.85):
    the steps are capped at the event grid of the set-valued laws (:attr:`cap_step`).

    Parameters
    ----------
    Fd : float
        Friction force [N].
    eta : float
        Zero-velocity band [m/s], > 0 (default and the paper: 0.001).
    alpha : float
        Stabilising coefficient [N s/m], > 0 (default and the paper: 10).
    """

    Fd: float = param(**_FD)
    eta: float = param(1e-3, help="Zero-velocity band", unit="m/s", low=0.0, low_open=True)
    alpha: float = param(10.0, help="Switch-model coefficient", unit="N s/m", low=0.0,
                         low_open=True, force=True)

    name: ClassVar[str] = "switch"
    summary: ClassVar[str] = "switch model, Eq. 13"
    level: ClassVar[str] = "Fd"
    stiff_parameters: ClassVar[tuple[str, ...]] = ("eta", "alpha")
    solver: ClassVar[str] = "BDF"
    solver_rtol: ClassVar[dict[str, float]] = {"BDF": 1e-10}
    refused_solvers: ClassVar[dict[str, str]] = {
        "LSODA": "its force jumps inside the zero-velocity band and LSODA chatters there "
                 "without end"}
    cap_step: ClassVar[bool] = True

    @property
    def stick_band(self) -> float:
        return float(self.eta)

    def force(self, v, applied=0.0, z=None):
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

    def rhs(self, v, applied, z):
        return float(self.force(v, applied)), ()

    def jac(self, v, applied, z):
        return (float(self.force(v, applied)), float(self.force_dv(v, applied)),
                float(self.force_da(v, applied)), (), (), ())


#: LuGre: above this bristle stiffness ratio sigma0 / (m w0^2) the lightly damped bristle
#: oscillation makes LSODA crawl (measured on the paper scene: sigma0 = 1e5 -> LSODA 5x
#: faster than Radau; sigma0 = 1e6 at f_r = 0.2 -> LSODA 924 s, Radau 1.6 s; 2e5 and 5e5
#: are fine with LSODA), so Radau is used above it.
LUGRE_LSODA_MAX_STIFFNESS = 5e5


@dataclass(frozen=True)
class LuGre(_StribeckCurve, SmoothLaw):
    """LuGre friction (Canudas de Wit et al. 1995) over the Stribeck curve of Eq. 16.

    Beyond the paper (its section 6 names it as the likely explanation of the plateau at
    0.6 < f_r < 0.8). Internal bristle state ``z``:
    ``dz/dt = v - sigma0 |v| z / g(v)``, ``F_r = sigma0 z + sigma1 dz/dt + sigma2 v``.
    The bristle deflection's scale is ``Fs / sigma0`` (:meth:`state_scales`).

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

    Fs: float = param(**{**_FS, "low_open": True})
    gamma: float = param(1.0, **_GAMMA)
    vs: float = param(0.01, **_VS)
    delta: float = param(1.0, **_DELTA)
    sigma0: float = param(1e5, help="LuGre bristle stiffness", unit="N/m", low=0.0,
                          low_open=True, force=True)
    sigma1: float = param(300.0, help="LuGre bristle damping", unit="N s/m", low=0.0,
                          force=True)
    sigma2: float = param(0.0, help="LuGre viscous term", unit="N s/m", low=0.0, force=True)

    name: ClassVar[str] = "lugre"
    summary: ClassVar[str] = "LuGre bristle model over the Stribeck curve"
    n_states: ClassVar[int] = 1
    state_names: ClassVar[tuple[str, ...]] = ("z",)
    stiff_parameters: ClassVar[tuple[str, ...]] = ("sigma0", "sigma1", "vs")
    kernels: ClassVar[str | None] = "fdlab.simulation.jit.smoothlaws"
    compiled_kind: ClassVar[str | None] = "lugre"
    compiled_default: ClassVar[bool] = True
    #: Radau at 1e-10 (the compiled default): e_d error at most 3.5e-12 where LSODA at
    #: 1e-11 has 1.5e-10 .. 2e-9 (spring-damper scenes; the free mass 1e-12 .. 2e-11
    #: against 1.2e-10 .. 3e-10), against Radau at 1e-12 .. 1e-13; at 1e-9 Radau's error
    #: reached 1.9e-9 there, above LSODA's
    solver_rtol: ClassVar[dict[str, float]] = {"Radau": 1e-10}

    def __post_init__(self) -> None:
        super().__post_init__()
        self._init_curve()

    def state_scales(self, scene, factor: float = 1.0) -> tuple[float, ...]:
        """The bristle deflection at the static force, ``Fs / sigma0`` (the one place
        it is written), times ``factor``."""
        return (factor * self.Fs / self.sigma0,)

    def default_method(self, scene=None) -> str:
        """LSODA, Radau above :data:`LUGRE_LSODA_MAX_STIFFNESS` = sigma0 / (m w0^2) (and
        the compiled Radau once loaded, :meth:`compiled_method`)."""
        if self.compiled_method():
            return self.compiled_solver
        if scene is not None and self.sigma0 / (scene.m * scene.w0**2) > LUGRE_LSODA_MAX_STIFFNESS:
            return "Radau"
        return self.solver

    @classmethod
    def solver_help(cls) -> str:
        return (f"{cls.solver} at rtol {SOLVER_RTOL[cls.solver]:g}, Radau above sigma0/(m w0^2) = "
                f"{LUGRE_LSODA_MAX_STIFFNESS:g}{cls.compiled_help()}")

    def bristle_rate(self, v, z):
        """dz/dt."""
        return v - self.sigma0 * np.abs(v) * z / self.stribeck_curve(v)

    def force_state(self, v, z):
        """Friction force for velocity ``v`` and bristle state ``z``."""
        return self.sigma0 * z + self.sigma1 * self.bristle_rate(v, z) + self.sigma2 * v

    def force(self, v, applied=0.0, z=None):
        """Friction force for velocity ``v`` and states ``z = [bristle state]``."""
        return self.force_state(v, z[0])

    def rhs(self, v, applied, z):
        zz = z[0]
        zd = self.bristle_rate(v, zz)
        return self.sigma0 * zz + self.sigma1 * zd + self.sigma2 * v, (zd,)

    def jac(self, v, applied, z):
        zz = z[0]
        g = float(self.stribeck_curve(v))
        speed = abs(v)
        sgn = np.sign(v)
        dg = float(self.stribeck_slope(speed))
        d_ratio = sgn / g - speed * dg * sgn / g**2
        dzd_dv = 1.0 - self.sigma0 * zz * d_ratio
        dzd_dz = -self.sigma0 * speed / g
        dfr_dv = self.sigma1 * dzd_dv + self.sigma2
        dfr_dz = self.sigma0 + self.sigma1 * dzd_dz
        return (self.force_state(v, zz), dfr_dv, 0.0, (dfr_dz,), (dzd_dv,), ((dzd_dz,),))
