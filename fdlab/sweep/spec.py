"""A sweep file: a scene and the axes of a parameter study.

A sweep file is a scene file (:mod:`fdlab.scene`) with a ``[sweep]`` table; each key is
one axis, in the order given, and the map has one dimension per axis::

    [scene]
    m = 1.0

    [excitation]
    F0 = 1.0
    w0 = 1.0

    [friction]
    law = "stribeck"
    gamma = 0.7
    vs = 0.01

    [sweep]
    fr = "0.05:0.95:19"          # START:STOP:COUNT, inclusive (numpy.linspace)
    vs = "log:1e-3:1e-1:5"       # log:START:STOP:COUNT (numpy.geomspace)
    gamma = [0.5, 0.7, 1.0]      # a list
    law = ["coulomb", "stribeck"]  # several laws

    [solver]                     # optional: rtol, method, tol, max_iter, continuation
    rtol = 1e-12
    continuation = "vs"          # solve along this axis by continuation (fdlab.sweep.along)

An axis may be any scene parameter (``m``, ``k``, ``c``, ``wn_ratio`` = w_n/w0, which
sets ``k = m (wn_ratio w0)^2``), excitation parameter (``F0``, ``w0``, ``f_hz``,
``a0``) or friction parameter (``law``, ``fr``, ``Fs``, ``Fd`` and the laws'
parameters). With several laws, a parameter a law does not take (``vs`` for Coulomb) is
left out at that law's points: its values repeat along that axis.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdlab.checks import (
    require_choice,
    require_int,
    require_keys,
    require_range,
    require_real,
    require_start_stop_count,
)
from fdlab.errors import FdlabInputError
from fdlab.friction import LAWS
from fdlab.tomlfile import read_toml

#: The tables of a sweep file.
SWEEP_TABLES = ("scene", "excitation", "friction", "sweep", "solver")
#: Most values of one axis, and most points of one map (a 1e6-point map of 1-60 ms
#: points is 0.3-17 CPU-hours; a larger study is several maps).
MAX_AXIS_VALUES = 100_000
MAX_POINTS = 1_000_000
#: Version of the layout of a sweep (part of its digest: a store written by another
#: layout is never resumed).
SWEEP_FORMAT = 1

_SCENE_AXES = ("m", "k", "c", "wn_ratio")
_EXCITATION_AXES = ("F0", "w0", "f_hz", "a0")
_SOLVER_KEYS = ("rtol", "method", "tol", "max_iter", "continuation")
_METHODS = ("Radau", "BDF", "LSODA")


def law_parameters(law: str) -> frozenset[str]:
    """The friction-table keys ``law`` takes: its declared parameters (with Coulomb's
    ``gamma``, ``Fd = gamma Fs``) and ``fr``."""
    return frozenset(LAWS[law].accepted()) | {"fr"}


def _friction_axes() -> tuple[str, ...]:
    names: set[str] = {"law"}
    for law in LAWS:
        names |= law_parameters(law)
    return tuple(sorted(names))


def axis_table(name: str) -> str:
    """``"scene"``, ``"excitation"`` or ``"friction"``: the table an axis sets."""
    if name in _SCENE_AXES:
        return "scene"
    if name in _EXCITATION_AXES:
        return "excitation"
    return "friction"


@dataclass(frozen=True)
class Axis:
    """One axis of a sweep: a parameter and its values (floats, or law names)."""

    name: str
    values: tuple
    given: object  # the value as written in the file (for the map's attributes)

    @property
    def is_law(self) -> bool:
        return self.name == "law"

    def __len__(self) -> int:
        return len(self.values)


def parse_axis(name: str, value: object, where: str) -> Axis:
    """An :class:`Axis` from a ``[sweep]`` entry: a list, ``START:STOP:COUNT`` or
    ``log:START:STOP:COUNT``; ``where`` names the file and the key in messages."""
    if name == "law":
        if not isinstance(value, list) or not value:
            raise FdlabInputError(f"{where}: the law axis must be a list of law names, e.g. "
                                  f"law = [\"coulomb\", \"stribeck\"]; allowed laws are "
                                  f"{', '.join(LAWS)}")
        laws = tuple(require_choice(v, where, "each law", tuple(LAWS)) for v in value)
        _no_repeats(laws, where)
        return Axis(name, laws, list(value))
    if isinstance(value, list):
        if not value or len(value) > MAX_AXIS_VALUES:
            raise FdlabInputError(f"{where}: a list axis needs 1 to {MAX_AXIS_VALUES} numbers, "
                                  f"but got {len(value)}")
        vals = tuple(require_real(v, where, f"value [{i}]") for i, v in enumerate(value))
    elif isinstance(value, str):
        vals = _parse_range(value, where)
    else:
        raise FdlabInputError(f"{where}: an axis is a list of values, \"START:STOP:COUNT\" or "
                              f"\"log:START:STOP:COUNT\", but got {value!r}; put a fixed value "
                              "in [scene], [excitation] or [friction] instead")
    _no_repeats(vals, where)
    return Axis(name, vals, value)


def _parse_range(text: str, where: str) -> tuple[float, ...]:
    parts = text.split(":")
    log = parts[0].strip().lower() == "log"
    start, stop, count = require_start_stop_count(
        ":".join(parts[1:]) if log else text, f"{where}: {text!r}",
        '"0.05:0.95:19" (or "log:START:STOP:COUNT", geometric)', MAX_AXIS_VALUES)
    if log:
        require_range(start, where, "START of a log range", 0.0, None, low_open=True)
        require_range(stop, where, "STOP of a log range", 0.0, None, low_open=True)
        return tuple(float(v) for v in np.geomspace(start, stop, count))
    return tuple(float(v) for v in np.linspace(start, stop, count))


def _no_repeats(values: tuple, where: str) -> None:
    if len(set(values)) != len(values):
        raise FdlabInputError(f"{where}: the axis repeats a value; give each value once")


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file: base tables, solver options and axes (picklable: it is what
    every Dask task gets)."""

    path: str
    scene: dict
    excitation: dict
    friction: dict
    solver: dict
    axes: tuple[Axis, ...]

    # ----------------------------------------------------------------- geometry
    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def laws(self) -> tuple[str, ...]:
        """The laws of the sweep (the law axis, or the friction table's one law)."""
        for a in self.axes:
            if a.is_law:
                return a.values
        return (self.friction.get("law", "coulomb"),)

    @property
    def n_multipliers(self) -> int:
        """Length of the Floquet-multiplier dimension (x, v and the laws' own states)."""
        return 2 + max(LAWS[name].n_states for name in self.laws)

    # ----------------------------------------------------------------- points
    def tables_at(self, index: tuple[int, ...]) -> tuple[dict, dict, dict]:
        """The ``[scene]``, ``[excitation]``, ``[friction]`` tables at a grid point."""
        return _tables_with(self, {a.name: a.values[i] for a, i in zip(self.axes, index, strict=True)})

    def scene_at(self, index: tuple[int, ...]):
        """The :class:`~fdlab.scene.Scene` at a grid point (FdlabInputError if invalid)."""
        from fdlab.scene import build_scene

        scene, exc, fric = self.tables_at(index)
        return build_scene(scene, exc, fric, where=f"{self.path} at {self.describe_point(index)}")

    def describe_point(self, index: tuple[int, ...]) -> str:
        return ", ".join(f"{a.name}={a.values[i] if a.is_law else format(a.values[i], 'g')}"
                         for a, i in zip(self.axes, index, strict=True))

    @property
    def continuation(self) -> str | None:
        """The axis solved by continuation (``[solver] continuation``), or None."""
        return self.solver.get("continuation")

    @property
    def shooting_options(self) -> dict:
        """The ``[solver]`` options of :func:`~fdlab.simulation.find_periodic_solution`."""
        return {k: v for k, v in self.solver.items() if k != "continuation"}

    # ----------------------------------------------------------------- identity
    def identity(self) -> dict:
        """What the results depend on (not the file's name): the digest's input."""
        return {"format": SWEEP_FORMAT, "scene": self.scene, "excitation": self.excitation,
                "friction": self.friction, "solver": self.solver,
                "axes": [[a.name, list(a.values)] for a in self.axes]}

    def digest(self) -> str:
        """SHA-256 of :meth:`identity`: a store is resumed only by the same sweep."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _tables_with(spec: SweepSpec, values: dict) -> tuple[dict, dict, dict]:
    scene, exc, fric = dict(spec.scene), dict(spec.excitation), dict(spec.friction)
    for name, v in values.items():
        if name == "wn_ratio":
            continue
        table = axis_table(name)
        if table == "scene":
            scene[name] = v
        elif table == "excitation":
            exc.pop({"w0": "f_hz", "f_hz": "w0"}.get(name, ""), None)
            exc[name] = v
        else:
            if name == "fr":
                fric.pop("Fs", None)
                fric.pop("Fd", None)
            elif name in ("Fs", "Fd"):
                fric.pop("fr", None)
            fric[name] = v
    if "wn_ratio" in values:
        m = scene.get("m", 1.0)
        w0 = exc["w0"] if "w0" in exc else 2 * math.pi * exc["f_hz"] if "f_hz" in exc else 1.0
        scene["k"] = m * (values["wn_ratio"] * w0) ** 2
    if any(a.is_law for a in spec.axes):
        takes = law_parameters(fric.get("law", "coulomb")) | {"law"}
        fric = {k: v for k, v in fric.items() if k in takes}
    return scene, exc, fric


# --------------------------------------------------------------------------- loading

def _table(data: dict, name: str, path: str) -> dict:
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise FdlabInputError(f"{path}: {name} must be a table [{name}], but got "
                              f"{type(table).__name__} instead")
    return dict(table)


def _solver_options(table: dict, where: str) -> dict:
    require_keys(table, where, _SOLVER_KEYS)
    out: dict = {}
    if "rtol" in table:
        from fdlab.checks import require_physical

        out["rtol"] = require_physical("rtol", table["rtol"], where, "rtol")
    if "method" in table:
        out["method"] = require_choice(table["method"], where, "method", _METHODS)
    if "tol" in table:
        out["tol"] = require_range(table["tol"], where, "tol", 0.0, 1e-3, low_open=True)
    if "max_iter" in table:
        out["max_iter"] = require_int(table["max_iter"], where, "max_iter", 1, 1000)
    if "continuation" in table:  # an axis name, checked against the axes (load_sweep)
        out["continuation"] = table["continuation"]
    return out


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (see the module docstring).

    Every value of every axis is checked before any work, by building the scene at it
    (the other axes at their first values), for every law of the sweep that takes it;
    a combination that is invalid only together (``k`` and ``w0`` both swept past the
    spring's range) is recorded at its points as a failure with its reason.
    """
    path = str(path)
    data = read_toml(path, "sweep file")
    require_keys(data, f"{path} (a sweep file: tables [scene], [excitation], [friction], "
                       "[sweep], [solver])", SWEEP_TABLES)
    tables = {name: _table(data, name, path) for name in SWEEP_TABLES}
    where = f"{path} [sweep]"
    if not tables["sweep"]:
        raise FdlabInputError(f"{where}: no axes; add at least one, e.g. fr = \"0.05:0.95:19\"")
    allowed = _SCENE_AXES + _EXCITATION_AXES + _friction_axes()
    require_keys(tables["sweep"], where, allowed)
    if "k" in tables["sweep"] and "wn_ratio" in tables["sweep"]:
        raise FdlabInputError(f"{where}: k and wn_ratio both set the spring; sweep one of them")
    for a, b in (("w0", "f_hz"), ("fr", "Fs")):
        if a in tables["sweep"] and b in tables["sweep"]:
            raise FdlabInputError(f"{where}: {a} and {b} set the same quantity; sweep one of them")
    axes = tuple(parse_axis(name, value, f"{where} {name}")
                 for name, value in tables["sweep"].items())
    n = math.prod(len(a) for a in axes)
    if n > MAX_POINTS:
        raise FdlabInputError(f"{where}: {n} points, more than the {MAX_POINTS} of one map; "
                              "split the study into several sweeps")
    spec = SweepSpec(path=path, scene=tables["scene"], excitation=tables["excitation"],
                     friction=tables["friction"],
                     solver=_solver_options(tables["solver"], f"{path} [solver]"), axes=axes)
    if spec.continuation is not None:
        from fdlab.sweep.along import continuation_axis

        continuation_axis(spec.continuation, axes, f"{path} [solver]")
    _check_values(spec)
    return spec


def _check_values(spec: SweepSpec) -> None:
    """Build the scene at every value of every axis (the others at their first value)."""
    from fdlab.scene import build_scene

    laws = spec.laws
    for axis in spec.axes:
        if not axis.is_law and axis.name not in _SCENE_AXES + _EXCITATION_AXES \
                and not any(axis.name in law_parameters(law) for law in laws):
            raise FdlabInputError(f"{spec.path} [sweep] {axis.name}: no law of the sweep "
                                  f"({', '.join(laws)}) takes {axis.name}; remove the axis")
    base = {a.name: a.values[0] for a in spec.axes}
    for law in laws:
        for axis in spec.axes:
            for v in axis.values if not axis.is_law else (law,):
                values = dict(base, **{axis.name: v})
                if any(a.is_law for a in spec.axes):
                    values["law"] = law
                scene, exc, fric = _tables_with(spec, values)
                shown = v if axis.is_law else format(v, "g")
                build_scene(scene, exc, fric, where=f"{spec.path} [sweep] {axis.name} = {shown} "
                                                    f"(law {law})")
