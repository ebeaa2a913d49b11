"""A scene: the system being simulated (Fig. 1 of the paper).

Mass ``m``; a spring ``k`` and a damper ``c`` only when given (Fig. 1a), otherwise the
free mass of Fig. 1b; a periodic excitation; one friction law. A scene holds only what
it uses.

Defaults (the paper's scene, section 3): ``m = 1 kg``, ``w0 = 1 rad/s``, ``F0 = 1 N``,
so that ``v0 = F0 / (m w0) = 1 m/s`` and a velocity given in m/s reads as a fraction of
v0.

A scene file is TOML::

    [scene]            # all optional
    m = 1.0            # kg
    k = 0.25           # N/m   (omit for a free mass)
    c = 0.1            # N s/m (omit for no damper)

    [excitation]       # either F0 and w0 ...
    F0 = 1.0           # N
    w0 = 1.0           # rad/s   (or f_hz = ...)
    # ... or a Fourier series: a0 = 0.0, cos = [...], sin = [...]
    # ... or samples of one period: samples = [...]

    [friction]
    law = "stribeck"   # coulomb viscous arctan switch stribeck stribeck-viscous lugre
    fr = 0.4           # Fs / F0 (or Fs = ... in N); other parameters in SI, see fdlab.friction
    gamma = 0.7
    vs = 0.01
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdlab.checks import (
    PHYSICAL_RANGES,
    require_keys,
    require_physical,
    require_range,
    require_real,
)
from fdlab.errors import FdlabInputError
from fdlab.excitation import MAX_HARMONICS, Excitation
from fdlab.friction import LAWS, FrictionLaw, make_law

#: The paper's scene defaults (section 3).
PAPER_DEFAULTS = {"m": 1.0, "F0": 1.0, "w0": 1.0}


@dataclass(frozen=True)
class Scene:
    """The simulated system ``m a = F_ex(t) - c v - k x - F_r``.

    Parameters
    ----------
    m : float
        Mass [kg], > 0.
    law : FrictionLaw
        The friction law.
    excitation : Excitation
        The periodic force.
    k : float, optional
        Spring stiffness [N/m]; None (default) for no spring.
    c : float, optional
        Damper [N s/m]; None (default) for no damper.
    """

    m: float
    law: FrictionLaw
    excitation: Excitation
    k: float | None = None
    c: float | None = None

    def __post_init__(self) -> None:
        # the ranges of fdlab.checks.PHYSICAL_RANGES: outside them a scale of the problem
        # overflows, or the closed-form slip phases lose their accuracy (see there)
        m = require_physical("mass_kg", self.m, "scene", "mass m")
        object.__setattr__(self, "m", m)
        require_physical("force_amplitude_n", self.excitation.amplitude, "scene",
                         "force amplitude F0")
        w0 = self.excitation.w0
        for name, unit in (("k", "N/m"), ("c", "N s/m")):
            val = getattr(self, name)
            if val is None:
                continue
            val = require_range(val, "scene", name, 0.0, None, unit)
            object.__setattr__(self, name, val if val > 0 else None)
        if self.k is not None:
            require_physical("spring_ratio", self.k / (m * w0**2), "scene",
                             f"k/(m w0^2) (k = {self.k:g} N/m)")
        if self.c is not None:
            ratio = self.c / (m * w0)
            if self.k is None:  # the damper's offset F/c only matters without a spring
                require_physical("damper_ratio", ratio, "scene", f"c/(m w0) (c = {self.c:g} N s/m)")
            else:
                require_range(ratio, "scene", f"c/(m w0) (c = {self.c:g} N s/m)", None,
                              PHYSICAL_RANGES["damper_ratio"][1])

    def with_law(self, law: FrictionLaw) -> Scene:
        """This scene with another friction law. The scene's own checks do not involve
        the law (which checks itself), so they are not repeated: the levels of a curve
        cost a law each, not a scene (``dataclasses.replace`` would check it again)."""
        new = object.__new__(Scene)
        new.__dict__.update(self.__dict__)
        new.__dict__["law"] = law
        return new

    def at_level(self, f_r: float) -> Scene:
        """This scene at the normalised friction force ``f_r`` (Eq. 2): its law's level
        force (:meth:`FrictionLaw.at_level`) set to ``f_r F0``. One level of an e_d curve
        (:func:`fdlab.simulation.curve.energy_curve` takes the scene itself)."""
        return self.with_law(self.law.at_level(float(f_r) * self.F0))

    # ----------------------------------------------------------------- derived
    @property
    def free_mass(self) -> bool:
        """True for the free mass of Fig. 1b (no spring, no damper)."""
        return self.k is None and self.c is None

    @property
    def position_neutral(self) -> bool:
        """True without a spring: the position does not act back on the motion."""
        return self.k is None

    @property
    def stiffness(self) -> float:
        return 0.0 if self.k is None else float(self.k)

    @property
    def damping(self) -> float:
        return 0.0 if self.c is None else float(self.c)

    @property
    def w0(self) -> float:
        return self.excitation.w0

    @property
    def period(self) -> float:
        return self.excitation.period

    @property
    def F0(self) -> float:
        """Force amplitude (half of max - min, as Eq. 20)."""
        return self.excitation.amplitude

    @property
    def v0(self) -> float:
        """Reference velocity F0 / (m w0) (section 3.1)."""
        return self.F0 / (self.m * self.w0)

    @property
    def f_r(self) -> float:
        """Normalised (static) friction force Fs / F0 (Eq. 2, Fig. 4)."""
        return self.law.static_force / self.F0

    @property
    def natural_frequency_ratio(self) -> float:
        """w_n / w0 (0 for no spring)."""
        return float(np.sqrt(self.stiffness / self.m) / self.w0)

    def describe(self) -> dict[str, object]:
        out: dict[str, object] = {"m": self.m}
        if self.k is not None:
            out["k"] = self.k
        if self.c is not None:
            out["c"] = self.c
        out["excitation"] = self.excitation.describe()
        out["friction"] = self.law.describe()
        return out


# --------------------------------------------------------------------------- builders

_SCENE_KEYS = ("m", "k", "c")
_EXC_KEYS = ("F0", "w0", "f_hz", "a0", "cos", "sin", "samples")
#: The tables of a scene file.
SCENE_TABLES = ("scene", "excitation", "friction")


def _numbers(value, where: str, what: str, max_len: int) -> list[float]:
    """A list of finite numbers of at most ``max_len`` entries (a TOML array)."""
    if not isinstance(value, (list, tuple)):
        raise FdlabInputError(f"{where}: {what} must be a list of numbers, but got "
                              f"{type(value).__name__} instead")
    if len(value) > max_len:
        raise FdlabInputError(f"{where}: {what} has {len(value)} entries, more than the "
                              f"{max_len} allowed")
    return [require_real(v, where, f"{what}[{i}]") for i, v in enumerate(value)]


def build_excitation(spec: dict, where: str = "excitation") -> Excitation:
    """Excitation from a dict with F0/w0 (or f_hz), a Fourier series or samples."""
    require_keys(spec, where, _EXC_KEYS)
    if "w0" in spec and "f_hz" in spec:
        raise FdlabInputError(f"{where}: give w0 (rad/s) or f_hz (Hz), not both")
    if "w0" in spec:
        w0 = require_real(spec["w0"], where, "w0")
    elif "f_hz" in spec:
        w0 = 2 * np.pi * require_real(spec["f_hz"], where, "f_hz")
    else:
        w0 = PAPER_DEFAULTS["w0"]
    kinds = [k for k in ("samples", "cos", "sin", "a0") if k in spec]
    if "samples" in spec:
        if "F0" in spec or "cos" in spec or "sin" in spec:
            raise FdlabInputError(f"{where}: samples exclude F0, cos and sin")
        samples = _numbers(spec["samples"], where, "samples", 64 * MAX_HARMONICS)
        return Excitation.from_samples(samples, w0)
    if kinds:
        if "F0" in spec:
            raise FdlabInputError(f"{where}: give F0 for a sine or a Fourier series (a0, cos, sin), not both")
        return Excitation.fourier(w0, a0=require_real(spec.get("a0", 0.0), where, "a0"),
                                  cos=_numbers(spec.get("cos", []), where, "cos", MAX_HARMONICS),
                                  sin=_numbers(spec.get("sin", []), where, "sin", MAX_HARMONICS))
    return Excitation.sine(require_real(spec.get("F0", PAPER_DEFAULTS["F0"]), where, "F0"), w0)


def build_law(spec: dict, F0: float, where: str = "friction") -> FrictionLaw:
    """Friction law from a dict with ``law`` and its parameters; ``fr`` scales Fs (or Fd) by F0."""
    spec = dict(spec)
    name = spec.pop("law", "coulomb")
    if not (isinstance(name, str) and name in LAWS):
        raise FdlabInputError(f"{where}: unknown law {name!r}; allowed values are {', '.join(LAWS)}")
    force_key = LAWS[name].level
    for key in list(spec):
        spec[key] = require_real(spec[key], where, key)
    if "fr" in spec:
        if force_key in spec:
            raise FdlabInputError(f"{where}: give fr (= {force_key}/F0) or {force_key} in N, not both")
        fr = require_physical("friction_ratio", spec.pop("fr"), where, "fr")
        spec[force_key] = fr * F0
    if force_key not in spec:
        if "gamma" in spec and "gamma" not in {p.name for p in LAWS[name].parameters()}:
            raise FdlabInputError(f"{where}: gamma needs fr or {force_key}")
        raise FdlabInputError(f"{where}: law {name!r} needs fr (normalised) or {force_key} (N)")
    return make_law(name, **spec)


def build_scene(scene: dict | None = None, excitation: dict | None = None,
                friction: dict | None = None, where: str = "scene") -> Scene:
    """A :class:`Scene` from the three tables of a scene file (all optional but friction)."""
    scene = dict(scene or {})
    require_keys(scene, f"{where} [scene]", _SCENE_KEYS)
    values = {key: require_real(scene[key], f"{where} [scene]", key) for key in scene}
    try:
        exc = build_excitation(dict(excitation or {}), where=f"{where} [excitation]")
    except FdlabInputError as exc_:
        msg = str(exc_)
        raise FdlabInputError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    law = build_law(dict(friction or {"law": "coulomb", "fr": 0.5}), exc.amplitude, where=f"{where} [friction]")
    try:
        return Scene(m=values.get("m", PAPER_DEFAULTS["m"]), law=law, excitation=exc,
                     k=values.get("k"), c=values.get("c"))
    except FdlabInputError as exc_:
        raise FdlabInputError(f"{where}: {exc_}") from None


def read_scene_tables(path: str | Path) -> tuple[dict, dict, dict]:
    """The ``[scene]``, ``[excitation]`` and ``[friction]`` tables of a scene file.

    An unknown table (a misspelled ``[excitaton]``, a ``rig.toml``), a top-level key or
    a table that is not a table is an error naming it, never a silent run on defaults.
    """
    from fdlab.tomlfile import read_toml  # (tomllib: only where a scene file is read)

    data = read_toml(path, "scene file")
    require_keys(data, f"{path} (a scene file: tables [scene], [excitation], [friction])",
                 SCENE_TABLES)
    out = []
    for name in SCENE_TABLES:
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise FdlabInputError(f"{path}: {name} must be a table [{name}], but got "
                                  f"{type(table).__name__} instead")
        out.append(dict(table))
    return out[0], out[1], out[2]


def load_scene(path: str | Path) -> Scene:
    """Read a scene TOML file (see the module docstring for the layout)."""
    scene, exc, fric = read_scene_tables(path)
    return build_scene(scene, exc, fric, where=str(path))


def paper_scene(law: str = "coulomb", fr: float = 0.5, **params: float) -> Scene:
    """The paper's free mass (m = 1 kg, w0 = 1 rad/s, F0 = 1 N) with one friction law."""
    return build_scene(None, None, {"law": law, "fr": fr, **params})
