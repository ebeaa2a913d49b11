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

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.excitation import Excitation
from fdlab.friction import LAWS, FrictionLaw, make_law
from fdlab.tomlfile import read_toml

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
        if not (np.isfinite(self.m) and self.m > 0):
            raise FdlabInputError(f"scene: mass m = {self.m!r} kg must be a finite number > 0")
        for name in ("k", "c"):
            val = getattr(self, name)
            if val is not None and not (np.isfinite(val) and val >= 0):
                raise FdlabInputError(f"scene: {name} = {val!r} must be a finite number >= 0 or omitted")
            if val == 0:
                object.__setattr__(self, name, None)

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

    def with_law(self, law: FrictionLaw) -> Scene:
        return dataclasses.replace(self, law=law)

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

_SCENE_KEYS = {"m", "k", "c"}
_EXC_KEYS = {"F0", "w0", "f_hz", "a0", "cos", "sin", "samples"}


def build_excitation(spec: dict, where: str = "excitation") -> Excitation:
    """Excitation from a dict with F0/w0 (or f_hz), a Fourier series or samples."""
    unknown = sorted(set(spec) - _EXC_KEYS)
    if unknown:
        raise FdlabInputError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed are {', '.join(sorted(_EXC_KEYS))}")
    if "w0" in spec and "f_hz" in spec:
        raise FdlabInputError(f"{where}: give w0 (rad/s) or f_hz (Hz), not both")
    w0 = float(spec["w0"]) if "w0" in spec else (2 * np.pi * float(spec["f_hz"]) if "f_hz" in spec else PAPER_DEFAULTS["w0"])
    kinds = [k for k in ("samples", "cos", "sin", "a0") if k in spec]
    if "samples" in spec:
        if "F0" in spec or "cos" in spec or "sin" in spec:
            raise FdlabInputError(f"{where}: samples exclude F0, cos and sin")
        return Excitation.from_samples(spec["samples"], w0)
    if kinds:
        if "F0" in spec:
            raise FdlabInputError(f"{where}: give F0 for a sine or a Fourier series (a0, cos, sin), not both")
        return Excitation.fourier(w0, a0=spec.get("a0", 0.0), cos=spec.get("cos", ()), sin=spec.get("sin", ()))
    return Excitation.sine(float(spec.get("F0", PAPER_DEFAULTS["F0"])), w0)


def build_law(spec: dict, F0: float, where: str = "friction") -> FrictionLaw:
    """Friction law from a dict with ``law`` and its parameters; ``fr`` scales Fs (or Fd) by F0."""
    spec = dict(spec)
    name = spec.pop("law", "coulomb")
    if name not in LAWS:
        raise FdlabInputError(f"{where}: unknown law {name!r}; allowed values are {', '.join(LAWS)}")
    force_key = "Fs" if "Fs" in {f.name for f in dataclasses.fields(LAWS[name])} else "Fd"
    if "fr" in spec:
        if force_key in spec:
            raise FdlabInputError(f"{where}: give fr (= {force_key}/F0) or {force_key} in N, not both")
        fr = float(spec.pop("fr"))
        if not (np.isfinite(fr) and fr >= 0):
            raise FdlabInputError(f"{where}: fr = {fr!r} must be a finite number >= 0")
        spec[force_key] = fr * F0
        if name == "coulomb" and "gamma" in spec:
            spec["Fd"] = float(spec.pop("gamma")) * spec["Fs"]
    elif name == "coulomb" and "gamma" in spec:
        if "Fs" not in spec:
            raise FdlabInputError(f"{where}: gamma needs fr or Fs")
        spec["Fd"] = float(spec.pop("gamma")) * float(spec["Fs"])
    if force_key not in spec:
        raise FdlabInputError(f"{where}: law {name!r} needs fr (normalised) or {force_key} (N)")
    return make_law(name, **{k: float(v) for k, v in spec.items()})


def build_scene(scene: dict | None = None, excitation: dict | None = None,
                friction: dict | None = None, where: str = "scene") -> Scene:
    """A :class:`Scene` from the three tables of a scene file (all optional but friction)."""
    scene = dict(scene or {})
    unknown = sorted(set(scene) - _SCENE_KEYS)
    if unknown:
        raise FdlabInputError(f"{where}: unknown key(s) {', '.join(unknown)} in [scene]; allowed are m, k, c")
    exc = build_excitation(dict(excitation or {}), where=f"{where} [excitation]")
    law = build_law(dict(friction or {"law": "coulomb", "fr": 0.5}), exc.amplitude, where=f"{where} [friction]")
    return Scene(m=float(scene.get("m", PAPER_DEFAULTS["m"])), law=law, excitation=exc,
                 k=scene.get("k"), c=scene.get("c"))


def load_scene(path: str | Path) -> Scene:
    """Read a scene TOML file (see the module docstring for the layout)."""
    path = Path(path)
    data = read_toml(path, "scene file")
    unknown = sorted(set(data) - {"scene", "excitation", "friction"})
    if unknown:
        raise FdlabInputError(f"{path}: unknown table(s) {', '.join(unknown)}; allowed are [scene], [excitation], [friction]")
    return build_scene(data.get("scene"), data.get("excitation"), data.get("friction"), where=str(path))


def paper_scene(law: str = "coulomb", fr: float = 0.5, **params: float) -> Scene:
    """The paper's free mass (m = 1 kg, w0 = 1 rad/s, F0 = 1 N) with one friction law."""
    return build_scene(None, None, {"law": law, "fr": fr, **params})
