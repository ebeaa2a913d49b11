"""The two contracts a friction law fulfils: :class:`SetValuedLaw` and :class:`SmoothLaw`.

The integrators ask a law only through these (never for its type or name), so a new law
is one class:

* every law declares its parameters with :func:`param` (unit, help, default, range,
  whether it scales with the force level): the checks (through :mod:`fdlab.checks`),
  :meth:`FrictionLaw.describe`, :meth:`FrictionLaw.scaled` and the ``simulate`` / ``curve``
  command-line flags are generated from them;
* a :class:`SetValuedLaw` (exact stick, event-driven integration) gives its slip force
  and the derivative by the speed (Eqs. 1, 15-17);
* a :class:`SmoothLaw` (a stiff solver) gives the friction force and the rates of its
  internal states as functions of the state, their Jacobian, the scales of the
  internal states, its default solver and tolerance, and the velocity below which it
  may count as sticking.

Both carry :attr:`FrictionLaw.kernels`, the slot for compiled (numba) kernels: the
module that holds them, imported only by :meth:`FrictionLaw.compiled` (numba never loads
at import time).

Sign convention (all of fdlab): the friction force ``F_r`` acts against the motion, so
the equation of motion is ``m a = F_ex(t) - c v - k x - F_r`` and the energy dissipated
per period is ``E_d = int F_r v dt >= 0`` (Eqs. 7, 18, 19).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar

from fdlab.checks import require_range

if TYPE_CHECKING:
    import numpy as np

    from fdlab.scene import Scene


@dataclass(frozen=True)
class Parameter:
    """The declaration of one law parameter (see :func:`param`)."""

    name: str
    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    #: multiplied by the factor of :meth:`FrictionLaw.scaled` (a force, or a coefficient
    #: that must grow with the force level to keep the law's shape)
    force: bool = False
    #: a command-line flag of ``simulate`` / ``curve`` (False for the force levels Fs and
    #: Fd, set there through ``--fr`` and ``--gamma``)
    flag: bool = True
    default: Any = None

    def check(self, value: Any, where: str, what: str | None = None) -> float:
        """``value`` as a float within the declared range (:func:`fdlab.checks.require_range`)."""
        return require_range(value, where, what or self.name, self.low, self.high, self.unit,
                             low_open=self.low_open)

    @property
    def range_text(self) -> str:
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        return f"{'(' if self.low_open else '['}{lo}, {hi}]"


def param(default: Any = dataclasses.MISSING, *, help: str, unit: str = "",  # noqa: A002
          low: float | None = None, high: float | None = None, low_open: bool = False,
          force: bool = False, flag: bool = True) -> Any:
    """A law parameter: a dataclass field that carries its :class:`Parameter` declaration."""
    decl = {"help": help, "unit": unit, "low": low, "high": high, "low_open": low_open,
            "force": force, "flag": flag}
    return dataclasses.field(default=default, metadata={"fdlab_param": decl})


#: :meth:`FrictionLaw.parameters` per law class (the declarations are frozen)
_PARAMETERS: dict[type, tuple[Parameter, ...]] = {}


def _compiled_disabled() -> bool:
    return os.environ.get("FDLAB_NO_JIT", "") not in ("", "0")


@dataclass(frozen=True)
class FrictionLaw:
    """What every law has: declared parameters, their checks, description and scaling.

    Class attributes a law sets: :attr:`name` (its name on the command line and in scene
    files), :attr:`level` (the parameter that ``f_r = level / F0`` sets), :attr:`summary`
    (one line for the help) and :attr:`stiff_parameters` (named when a scene is too
    stiff to integrate).
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    set_valued: ClassVar[bool] = False
    #: True for a law whose slip force is a constant (closed-form slip phases).
    constant_slip: ClassVar[bool] = False
    #: number of internal friction states (LuGre: 1).
    n_states: ClassVar[int] = 0
    #: the force parameter set by the normalised friction force f_r = level / F0
    level: ClassVar[str] = "Fs"
    #: parameters that make the law stiff (named by a "too stiff" refusal)
    stiff_parameters: ClassVar[tuple[str, ...]] = ()
    #: parameters accepted by :meth:`from_params` besides the fields (Coulomb's gamma)
    extra_parameters: ClassVar[tuple[Parameter, ...]] = ()
    #: the compiled kernels: ``"module:attribute"`` (filled by the jit package), None for
    #: the pure-Python path only; read through :meth:`compiled`
    kernels: ClassVar[str | None] = None
    #: the default integrator, as reported in ``PeriodicSolution.method`` and the help
    solver: ClassVar[str] = ""
    #: the integrator of the compiled kernels where it is not :attr:`solver` (smooth
    #: laws: Radau IIA); "" for the set-valued laws (their kernels are the same algorithm)
    compiled_solver: ClassVar[str] = ""

    def __post_init__(self) -> None:
        where = f"friction law {self.name!r}"
        for p in self.parameters():
            value = getattr(self, p.name)
            if value is None:
                continue
            object.__setattr__(self, p.name, p.check(value, where, f"parameter {p.name}"))

    # ----------------------------------------------------------------- declarations
    @classmethod
    def parameters(cls) -> tuple[Parameter, ...]:
        """The declared parameters (the dataclass fields), in order (built once per class:
        every law checks them at construction, one per level of a curve)."""
        cached = _PARAMETERS.get(cls)
        if cached is not None:
            return cached
        out = []
        for f in fields(cls):
            decl = f.metadata.get("fdlab_param")
            if decl is None:
                continue
            default = None if f.default is dataclasses.MISSING else f.default
            out.append(Parameter(name=f.name, default=default, **decl))
        _PARAMETERS[cls] = tuple(out)
        return _PARAMETERS[cls]

    @classmethod
    def accepted(cls) -> dict[str, Parameter]:
        """Every parameter name :meth:`from_params` takes, with its declaration."""
        out = {p.name: p for p in cls.parameters()}
        out.update({p.name: p for p in cls.extra_parameters})
        return out

    @classmethod
    def from_params(cls, params: dict[str, float]) -> FrictionLaw:
        """The law from SI parameters (:attr:`extra_parameters` resolved by the law)."""
        return cls(**params)

    # ----------------------------------------------------------------- common
    @property
    def monotone(self) -> bool:
        """True when the friction force never decreases with the velocity (a monotone
        graph, like Coulomb with Fs = Fd). Then the difference of two motions of the
        same scene loses energy, so there is one periodic solution whatever the start."""
        return False

    @property
    def static_force(self) -> float:
        """The largest friction force, used for f_r = Fs / F0 (Eq. 2, Fig. 4)."""
        return float(getattr(self, self.level))

    def describe(self) -> dict[str, float | str]:
        """Parameters as a flat dictionary, with the law's name."""
        out: dict[str, float | str] = {"law": self.name}
        out.update({f.name: getattr(self, f.name) for f in fields(self)})
        return out

    def at_level(self, force: float) -> FrictionLaw:
        """The same law with its level parameter (:attr:`level`, the force that
        ``f_r = level / F0`` sets) at ``force`` [N]: one level of an e_d curve."""
        return dataclasses.replace(self, **{self.level: float(force)})

    def scaled(self, factor: float) -> FrictionLaw:
        """The same law with every force parameter (declared ``force=True``) multiplied
        by ``factor``."""
        return dataclasses.replace(self, **{p.name: getattr(self, p.name) * factor
                                            for p in self.parameters() if p.force})

    def compiled(self) -> Any | None:
        """The compiled kernels of the law (:attr:`kernels`), or None: none declared, or
        ``FDLAB_NO_JIT=1`` (the pure-Python path, the reference)."""
        if self.kernels is None or _compiled_disabled():
            return None
        module, _, attr = self.kernels.partition(":")
        found = importlib.import_module(module)
        return getattr(found, attr) if attr else found

    def default_rtol(self, method: str | None = None) -> float:
        """Default relative tolerance of the law's integrator (``method``: smooth laws)."""
        raise NotImplementedError

    def state_scales(self, scene: Scene, factor: float = 1.0) -> tuple[float, ...]:
        """Typical magnitude of each internal state (:attr:`n_states`) in the scene, times
        ``factor``: its absolute tolerance (``factor = rtol``), its start limit and its
        shooting residual are measured in it."""
        return ()

    def stick_velocity(self, scene: Scene) -> float:
        """Velocity at or below which the motion may count as sticking."""
        raise NotImplementedError


# --------------------------------------------------------------------------- set-valued


@dataclass(frozen=True)
class SetValuedLaw(FrictionLaw):
    """A law with exact stick: at rest the force is whatever keeps the mass there, up to
    :attr:`static_force`; while sliding it is :meth:`slip_force` against the motion.

    Integrated event-driven (:mod:`fdlab.simulation.event_driven`): closed-form slip
    phases where :attr:`constant_slip`, DOP853 otherwise. A subclass gives
    :meth:`slip_force_at` and :meth:`slip_force_dv_at` (plain floats: they run in the
    slip phases' right-hand side) and their vectorised forms.
    """

    set_valued: ClassVar[bool] = True
    solver: ClassVar[str] = "event-driven"
    #: relative tolerance of the numerical slip phases (closed-form ones are exact)
    rtol: ClassVar[float] = 1e-12

    def slip_force(self, speed: np.ndarray | float) -> np.ndarray | float:
        """Magnitude of the friction force while sliding at ``speed = |v| > 0``."""
        raise NotImplementedError

    def slip_force_dv(self, speed: np.ndarray | float) -> np.ndarray | float:
        """Derivative of :meth:`slip_force` with respect to the speed."""
        raise NotImplementedError

    def slip_force_at(self, speed: float) -> float:
        """:meth:`slip_force` for one speed (plain floats)."""
        raise NotImplementedError

    def slip_force_dv_at(self, speed: float) -> float:
        """:meth:`slip_force_dv` for one speed (plain floats)."""
        raise NotImplementedError

    @property
    def viscous(self) -> float:
        """Linear viscous part ``d`` of the slip force (its value continued past v = 0
        inside the step that brackets a reversal is ``s slip(0) + d v``)."""
        return 0.0

    @property
    def exponential_slip(self) -> tuple[float, float, float] | None:
        """``(Fd, dF, 1/vs)`` when the slip force is ``Fd + dF exp(-speed/vs) + d speed``
        (a fast path of the slip phases' right-hand side), None otherwise."""
        return None

    @property
    def velocity_scale(self) -> float:
        """The velocity over which the slip force changes (NaN: it does not)."""
        return math.nan

    @property
    def method_name(self) -> str:
        """The integrator, as ``PeriodicSolution.method`` reports it."""
        return "event-driven (closed-form slip)" if self.constant_slip else "event-driven (DOP853 slip)"

    def default_rtol(self, method: str | None = None) -> float:
        return self.rtol

    def stick_velocity(self, scene: Scene) -> float:
        """0: the stick of a set-valued law is exact."""
        return 0.0


# --------------------------------------------------------------------------- smooth


#: Default relative tolerance per solve_ivp method of the smooth laws, from measured
#: error against time (issue 6 note, ``scripts/work_precision.py``): LSODA at rtol 1e-11
#: reaches the error of Radau at 1e-9 (1e-11 .. 1e-9 in e_d) in a third to a tenth of the
#: time for the viscous, arctan and LuGre laws. A law overrides one in its
#: :attr:`SmoothLaw.solver_rtol`.
SOLVER_RTOL: dict[str, float] = {"LSODA": 1e-11, "Radau": 1e-9, "BDF": 1e-9}
#: The stiff methods of solve_ivp a smooth law may be integrated by.
SMOOTH_METHODS: tuple[str, ...] = ("Radau", "BDF", "LSODA")


@dataclass(frozen=True)
class SmoothLaw(FrictionLaw):
    """A law whose friction force is a function of the state: ``F_r(v, applied, z)``
    with internal states ``z`` (:attr:`n_states`) of rates ``dz/dt = r(v, z)``.

    ``applied = F_ex(t) - c v - k x`` is the non-friction force (the switch model's
    stick balances it). Integrated by a stiff solver of ``solve_ivp``
    (:mod:`fdlab.simulation.smooth`) with the Jacobian of :meth:`jac`.

    A subclass gives :meth:`force` (vectorised, for sampling), :meth:`rhs` and
    :meth:`jac` (plain floats, they run in the integrator's right-hand side), and, with
    internal states, :meth:`state_scales`.
    """

    #: default solve_ivp method (:meth:`default_method` may pick another per scene)
    solver: ClassVar[str] = "LSODA"
    #: why a method cannot integrate the law (it is refused with that reason)
    refused_solvers: ClassVar[dict[str, str]] = {}
    #: the law's own default tolerance per method where it differs from SOLVER_RTOL
    solver_rtol: ClassVar[dict[str, float]] = {}
    #: cap the solver's step at the event grid of the set-valued laws (a law whose state
    #: can freeze exactly, so the error estimate cannot see a coming break-away)
    cap_step: ClassVar[bool] = False
    #: names of the internal states (``z`` for LuGre's bristles)
    state_names: ClassVar[tuple[str, ...]] = ()
    #: the law's right-hand side in the compiled kernels (a key of
    #: ``fdlab.simulation.jit.smoothlaws.law_vector``), None: none
    compiled_kind: ClassVar[str | None] = None
    compiled_solver: ClassVar[str] = "Radau"
    #: whether :attr:`compiled_solver` becomes the default once the kernels are loaded
    #: (only where its error at its default rtol is at most that of :attr:`solver`'s,
    #: measured; else the compiled kernels run only when that method is asked for)
    compiled_default: ClassVar[bool] = False

    def force(self, v: Any, applied: Any = 0.0, z: Any = None) -> np.ndarray:
        """Friction force (vectorised) at velocity ``v``, applied force ``applied`` and
        internal states ``z`` (shape ``(n_states, ...)``)."""
        raise NotImplementedError

    def rhs(self, v: float, applied: float, z) -> tuple[float, tuple[float, ...]]:
        """``(F_r, dz/dt)`` at one state (plain floats)."""
        raise NotImplementedError

    def jac(self, v: float, applied: float, z) -> tuple:
        """Partial derivatives at one state: ``(F_r, dF_r/dv, dF_r/d applied, dF_r/dz,
        d(dz/dt)/dv, d(dz/dt)/dz)``, the last three as tuples (rows per state)."""
        raise NotImplementedError

    @property
    def stick_band(self) -> float:
        """The law's own zero-velocity band (inf: none)."""
        return math.inf

    def default_method(self, scene: Scene | None = None) -> str:
        """The default solve_ivp method (``scene``: where the law's stiffness picks it):
        :attr:`solver`, or :attr:`compiled_solver` once the compiled kernels are loaded
        (:meth:`compiled_method`)."""
        return self.compiled_method() or self.solver

    def compiled_method(self) -> str | None:
        """:attr:`compiled_solver` where the law's compiled kernels are loaded in this
        process (a curve loads them) and not switched off (``FDLAB_NO_JIT=1``), else None.
        The default changes with it only for a law whose compiled method at its default
        rtol is at least as accurate as :attr:`solver` (arctan and LuGre, Radau at 1e-10:
        their ``solver_rtol``)."""
        if not self.compiled_default:
            return None
        kernels = self.compiled()
        if kernels is not None and kernels.loaded():
            return self.compiled_solver
        return None

    def default_rtol(self, method: str | None = None) -> float:
        method = method or self.solver
        return self.solver_rtol.get(method, SOLVER_RTOL.get(method, 1e-9))

    def stick_velocity(self, scene: Scene) -> float:
        """Velocity below which the motion may count as sticking: the law's band, at
        most ``STICK_V v0`` (1 % of v0, what a measurement resolves as at rest)."""
        return float(min(self.stick_band, STICK_V * scene.v0))

    @classmethod
    def solver_help(cls) -> str:
        """The default method and tolerance in words (for the command-line help)."""
        return (f"{cls.solver} at rtol {cls.solver_rtol.get(cls.solver, SOLVER_RTOL[cls.solver]):g}"
                f"{cls.compiled_help()}")

    @classmethod
    def compiled_help(cls) -> str:
        """What the compiled kernels use, in words (empty for a law without them)."""
        if not cls.compiled_default:
            return ""
        rtol = cls.solver_rtol.get(cls.compiled_solver, SOLVER_RTOL[cls.compiled_solver])
        return f" (curves: compiled {cls.compiled_solver} at rtol {rtol:g})"


#: A smooth law counts as sticking where |v| <= min(band, STICK_V * v0) and
#: |a| <= STICK_A * F0 / m: velocity at zero while the acceleration is zero, the paper's
#: criterion (section 4.2). Continuous sliding crosses v = 0 with |a| >= (|F| - Fd)/m.
#: 1 % of v0 is what a measurement resolves as "at rest"; the creep of a regularised
#: stick (eps v ~ 1) and LuGre's pre-sliding (v ~ F0 w0 / sigma0) stay below it.
STICK_V, STICK_A = 1e-2, 1e-2


__all__ = ["FrictionLaw", "Parameter", "SMOOTH_METHODS", "SOLVER_RTOL", "STICK_A", "STICK_V",
           "SetValuedLaw", "SmoothLaw", "param"]
