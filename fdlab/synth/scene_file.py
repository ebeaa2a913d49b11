"""Synthetic-campaign scene files (TOML): parsing, documented defaults, clear errors.

A scene names only what differs from the defaults below; ``fdlab synth --keys`` prints
the same table. Every key is checked: an unknown table or key, a wrong type or a value
out of range is an :class:`~fdlab.errors.FdlabInputError` naming the file, the table
and the key. Example (``synthetic/small.toml``)::

    [acquisition]
    decimation = 40          # 1280 Hz
    frame_length = 4096      # 3.2 s

    [sweep]
    levels = 12

    [[series]]
    name = "A"
    Fs = 0.7                 # N, static friction force
    frequencies_hz = [13, 15]

Tables
------
``[campaign]``, ``[rig]``, ``[acquisition]``, ``[sweep]``: scalars (see :data:`KEYS`).
``[channels.force]``, ``[channels.acceleration]``, ``[channels.velocity]``,
``[channels.displacement]``: one sensor each (:class:`~fdlab.synth.acquisition.Sensor`);
``[channels.displacement] enabled = false`` leaves the optional LDV displacement out.
``[friction]``: ``law`` (a name of :data:`fdlab.friction.LAWS`, default ``coulomb``) and
the law's parameters other than ``Fs`` in SI (``gamma`` for Coulomb means
``Fd = gamma Fs``), shared by all series. ``[[series]]``: ``name`` (letters, digits,
``-``), ``Fs`` [N], ``frequencies_hz`` and optionally any friction parameter that
overrides ``[friction]`` for this series.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fdlab.campaign import MIN_PERIODS  # the paper's periods per drive level (synthetic records)
from fdlab.checks import require_physical
from fdlab.errors import FdlabInputError
from fdlab.friction import LAWS, FrictionLaw
from fdlab.scene import build_law
from fdlab.synth.acquisition import Acquisition, Sensor
from fdlab.synth.shaker import Rig
from fdlab.synth.sweep import Sweep
from fdlab.tomlfile import read_toml
from fdlab.units import ROLES

#: (default, description) of every scalar key, per table. The single source of the
#: defaults: the parser and ``fdlab synth --keys`` both read it.
KEYS: dict[str, dict[str, tuple[Any, str]]] = {
    "campaign": {
        "name": (None, "campaign name (default: the scene file's stem)"),
        "seed": (0, "seed of the random numbers (noise, phases, offsets); --seed overrides"),
        "start": (_dt.datetime(2007, 3, 14, 15, 41, 7), "acquisition time of the first record"),
        "record_interval_s": (20.0, "seconds between two records (their vi_timestamp)"),
        "txt_every": (4, "every n-th record of a series is a SigLab .txt export (0: none)"),
        "mat4_every": (0, "of the .vos records, every n-th is MAT Level 4 (0: all Level 5)"),
        "mat_version": (2, "layout of the Level 5 .vos records: 2 = struct SLm (SigLab 3.x), "
                           "1 = flat arrays (Level 4 records are always 1)"),
    },
    "rig": {
        "sledge_mass_kg": (1.32, "m_s: sledge + friction head + force-cell half (Eq. 18)"),
        "armature_mass_kg": (0.2, "m_a: shaker armature"),
        "coil_gain_n_per_v": (9.8, "G0: static gain of amplifier and shaker"),
        "gain_resonance_hz": (25.0, "f_g of G(f) = G0 / |1 - (f/f_g)^2 + 2i zeta f/f_g|"),
        "gain_damping": (0.1, "zeta of G(f)"),
        "back_emf_damping_ns_per_m": (10.0, "c_a: back-EMF damping of the armature"),
        "bearing_damping_ns_per_m": (0.0, "c_b: viscous damping of the sledge's bearings"),
        "spring_n_per_m": (0.0, "k: weak spring from sledge to frame (0: free mass)"),
    },
    "acquisition": {
        "system_clock_hz": (51200.0, "SystemClk: 51200 (SigLab 20-22, 20-42) or 128000 (50-21)"),
        "decimation": (20, "SampleRate = system_clock_hz / decimation"),
        "frame_length": (8192, "TDL, samples per channel (64 .. 8192)"),
        "pretrigger": (256, "samples before the trigger (TrigDelay = -pretrigger)"),
        "mains_hz": (50.0, "frequency of the mains hum"),
    },
    "sweep": {
        "fr_high": (0.8, "Fs/F0 aimed at by the lowest drive level (Coulomb theory)"),
        "fr_low": (0.3, "Fs/F0 aimed at by the highest drive level"),
        "levels": (12, "drive levels per direction (up, then down)"),
        "resolution_v": (0.001, "generator amplitude resolution, V"),
    },
}

_SENSOR_DOC = {
    "label": "ChanLabel",
    "unit": "engineering unit of the sensor (N, g, m/s^2, mm/s, um, ...)",
    "sensitivity": "engineering units per volt",
    "vrng": "analyzer input range, V",
    "eu_on": "engineering units applied by the analyzer (false: volts, rig.toml sensitivity)",
    "noise": "white noise, standard deviation, SI",
    "offset": "DC offset, SI",
    "offset_jitter": "record-to-record change of the offset, standard deviation, SI",
    "drift": "linear drift, SI per second",
    "hum": "mains hum amplitude at the analyzer input, V",
}

#: Defaults of the four sensors (SI for noise, offset, drift). Force cell 11.24 mV/N,
#: accelerometer 100 mV/g, LDV velocity decoder 25 mm/s/V, LDV displacement 200 um/V.
SENSOR_DEFAULTS: dict[str, dict[str, Any]] = {
    "force": dict(label="Force", unit="N", sensitivity=88.9680, vrng=0.1, eu_on=True,
                  noise=0.003, offset=0.02, offset_jitter=0.002, drift=0.0, hum=0.0),
    "acceleration": dict(label="Accel", unit="g", sensitivity=10.0, vrng=0.5, eu_on=True,
                         noise=0.005, offset=0.03, offset_jitter=0.003, drift=0.0, hum=0.0),
    "velocity": dict(label="LDV vel", unit="mm/s", sensitivity=25.0, vrng=2.0, eu_on=True,
                     noise=2e-5, offset=0.0, offset_jitter=0.0, drift=0.0, hum=0.0),
    "displacement": dict(label="LDV disp", unit="um", sensitivity=200.0, vrng=5.0,
                         eu_on=True, noise=2e-7, offset=0.0, offset_jitter=5e-5,
                         drift=2e-5, hum=0.0),
}

#: Most records of one campaign: 1e5 records are hours of simulation and gigabytes.
MAX_RECORDS = 100_000
_TABLES = ("campaign", "rig", "acquisition", "channels", "friction", "sweep", "series")
_SERIES_NAME = re.compile(r"^[A-Za-z0-9-]{1,8}$")


@dataclass(frozen=True)
class Series:
    """One measurement series: a friction law (new plate, new normal force), frequencies."""

    name: str
    law: FrictionLaw
    frequencies: tuple[float, ...]


@dataclass(frozen=True)
class SynthScene:
    """Everything a synthetic campaign is made from (see the module docstring)."""

    path: Path
    name: str
    seed: int
    start: _dt.datetime
    record_interval_s: float
    txt_every: int
    mat4_every: int
    rig: Rig
    acquisition: Acquisition
    sensors: tuple[Sensor, ...]
    sweep: Sweep
    series: tuple[Series, ...]
    mat_version: int = 2

    def sensor(self, role: str) -> Sensor | None:
        """The sensor of a role, None when the scene has none."""
        return next((s for s in self.sensors if s.role == role), None)


def describe_keys() -> str:
    """The documented keys and defaults as text (``fdlab synth --keys``)."""
    lines = []
    for table, keys in KEYS.items():
        lines.append(f"[{table}]")
        for key, (default, doc) in keys.items():
            shown = "<file stem>" if default is None else _toml_value(default)
            lines.append(f"  {key + ' = ' + shown:<36} # {doc}")
    for role, defaults in SENSOR_DEFAULTS.items():
        lines.append(f"[channels.{role}]")
        for key, value in defaults.items():
            lines.append(f"  {key + ' = ' + _toml_value(value):<36} # {_SENSOR_DOC[key]}")
    lines.append("  enabled = true                       # displacement only: false leaves it out")
    lines.append("[friction]")
    lines.append('  law = "coulomb"                      # coulomb viscous arctan switch stribeck '
                 "stribeck-viscous lugre")
    lines.append("  ...                                  # the law's parameters except Fs, SI")
    lines.append("[[series]]                             # at least one")
    lines.append('  name = "A"                           # required: letters, digits, -')
    lines.append("  Fs = 0.7                             # required: static friction force, N")
    lines.append("  frequencies_hz = [13, 14]            # required")
    lines.append("  ...                                  # friction parameters for this series only")
    return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, _dt.datetime):
        return value.isoformat()
    return repr(value)


def _fail(path: Path, where: str, what: str) -> FdlabInputError:
    return FdlabInputError(f"{path}: {where}: {what}")


def _check_type(path: Path, where: str, key: str, value: Any, default: Any) -> Any:
    """``value`` converted to the type of ``default``, or a clear error."""
    kind = type(default)
    ok: bool
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok:
            value = float(value)
            ok = math.isfinite(value)
    elif isinstance(default, _dt.datetime):
        ok = isinstance(value, _dt.datetime)
    else:  # str, or None (a name)
        kind = str
        ok = isinstance(value, str)
    if not ok:
        raise _fail(path, where, f"{key} = {value!r}: expected a finite {kind.__name__}")
    return value


def _table(path: Path, doc: dict, name: str, spec: dict[str, Any]) -> dict[str, Any]:
    """The keys of table ``name`` with defaults filled in; unknown keys are errors."""
    given = doc.get(name, {})
    if not isinstance(given, dict):
        raise _fail(path, f"[{name}]", "expected a table")
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise _fail(path, f"[{name}]", f"unknown key(s) {', '.join(unknown)}; allowed keys "
                    f"are {', '.join(spec)}")
    return {key: (_check_type(path, f"[{name}]", key, given[key], default) if key in given
                  else default)
            for key, default in spec.items()}


def _scalars(path: Path, doc: dict, name: str) -> dict[str, Any]:
    return _table(path, doc, name, {k: d for k, (d, _) in KEYS[name].items()})


def _sensors(path: Path, doc: dict) -> tuple[Sensor, ...]:
    channels = doc.get("channels", {})
    if not isinstance(channels, dict):
        raise _fail(path, "[channels]", "expected tables [channels.<role>]")
    unknown = sorted(set(channels) - set(ROLES))
    if unknown:
        raise _fail(path, "[channels]", f"unknown role(s) {', '.join(unknown)}; allowed "
                    f"roles are {', '.join(ROLES)}")
    sensors = []
    for number, role in enumerate(ROLES, start=1):
        spec = dict(SENSOR_DEFAULTS[role])
        if role == "displacement":
            spec["enabled"] = True
        values = _table(path, channels, role, spec)
        values = {k: v for k, v in values.items()}
        if not values.pop("enabled", True):
            continue
        try:
            sensors.append(Sensor(role=role, number=number, **values))
        except FdlabInputError as exc:
            raise FdlabInputError(f"{path}: {exc}") from None
    labels = [s.label for s in sensors]
    for s in sensors:
        if labels.count(s.label) > 1:
            raise _fail(path, f"[channels.{s.role}]", f"label {s.label!r} is used twice; "
                        "give each channel its own label")
        if not (0 < len(s.label) < 20 and "~" not in s.label and s.label.isprintable()
                and s.label.isascii()):
            raise _fail(path, f"[channels.{s.role}]", f"label {s.label!r}: 1 to 19 printable "
                        "ASCII characters (SigLab's ChanLabel), no '~'")
    return tuple(sensors)


def _series(path: Path, doc: dict) -> tuple[Series, ...]:
    friction = doc.get("friction", {})
    if not isinstance(friction, dict):
        raise _fail(path, "[friction]", "expected a table")
    for forbidden in ("Fs", "fr"):
        if forbidden in friction:
            raise _fail(path, "[friction]", f"{forbidden}: give the static friction force "
                        "Fs [N] in each [[series]], not here")
    entries = doc.get("series")
    if not isinstance(entries, list) or not entries:
        raise _fail(path, "[[series]]", "missing; give at least one series with name, Fs "
                    "and frequencies_hz")
    out: list[Series] = []
    for i, entry in enumerate(entries, start=1):
        where = f"[[series]] #{i}"
        if not isinstance(entry, dict):
            raise _fail(path, where, "expected a table")
        entry = dict(entry)
        for key in ("name", "Fs", "frequencies_hz"):
            if key not in entry:
                raise _fail(path, where, f"{key} is missing (name, Fs and frequencies_hz are "
                            "required)")
        name = entry.pop("name")
        if not (isinstance(name, str) and _SERIES_NAME.match(name)):
            raise _fail(path, where, f"name = {name!r}: 1 to 8 letters, digits or '-'")
        if any(s.name == name for s in out):
            raise _fail(path, where, f"name {name!r} is used twice")
        freqs = entry.pop("frequencies_hz")
        if not (isinstance(freqs, list) and freqs and all(
                isinstance(f, (int, float)) and not isinstance(f, bool) and math.isfinite(f)
                and f > 0 for f in freqs)):
            raise _fail(path, where, f"frequencies_hz = {freqs!r}: give a list of numbers > 0")
        for f in freqs:
            require_physical("excitation_hz", f, f"{path}: {where}", "frequencies_hz")
        if len(set(freqs)) != len(freqs):
            raise _fail(path, where, f"frequencies_hz = {freqs!r} repeats a frequency")
        if "fr" in entry:
            raise _fail(path, where, "fr: give the static friction force Fs in N")
        spec = {**friction, **entry}
        law_name = spec.get("law", "coulomb")
        if isinstance(law_name, str) and law_name in LAWS and LAWS[law_name].level != "Fs":
            spec["Fd"] = spec.pop("Fs")  # laws with Fs = Fd name their force Fd
        try:
            law = build_law(spec, math.nan, where=f"{path}: {where}")
        except FdlabInputError as exc:
            msg = str(exc)
            raise FdlabInputError(msg if msg.startswith(str(path)) else f"{path}: {where}: {msg}"
                                  ) from None
        if not law.static_force > 0:
            raise _fail(path, where, f"Fs = {law.static_force!r} must be > 0")
        out.append(Series(name=name, law=law, frequencies=tuple(float(f) for f in freqs)))
    return tuple(out)


def parse_scene(doc: dict, path: str | Path = "<scene>") -> SynthScene:
    """A :class:`SynthScene` from a parsed TOML document (see the module docstring)."""
    path = Path(path)
    unknown = sorted(set(doc) - set(_TABLES))
    if unknown:
        raise _fail(path, "top level", f"unknown table(s) {', '.join(unknown)}; allowed are "
                    f"{', '.join(_TABLES)}")
    camp = _scalars(path, doc, "campaign")
    for key in ("txt_every", "mat4_every"):
        if camp[key] < 0:
            raise _fail(path, "[campaign]", f"{key} = {camp[key]} must be >= 0")
    if camp["mat_version"] not in (1, 2):
        raise _fail(path, "[campaign]", f"mat_version = {camp['mat_version']}: allowed values "
                    "are 1 and 2")
    require_physical("record_interval_s", camp["record_interval_s"], f"{path}: [campaign]")
    if camp["seed"] < 0:
        raise _fail(path, "[campaign]", "seed must be >= 0")
    rig_keys = _scalars(path, doc, "rig")
    acq_keys = _scalars(path, doc, "acquisition")
    sweep_keys = _scalars(path, doc, "sweep")
    try:
        rig = Rig(
            sledge_mass=rig_keys["sledge_mass_kg"],
            armature_mass=rig_keys["armature_mass_kg"],
            coil_gain=rig_keys["coil_gain_n_per_v"],
            gain_resonance_hz=rig_keys["gain_resonance_hz"],
            gain_damping=rig_keys["gain_damping"],
            back_emf_damping=rig_keys["back_emf_damping_ns_per_m"],
            bearing_damping=rig_keys["bearing_damping_ns_per_m"],
            spring=rig_keys["spring_n_per_m"],
        )
        acq = Acquisition(system_clock=acq_keys["system_clock_hz"], **{
            k: acq_keys[k] for k in ("decimation", "frame_length", "pretrigger", "mains_hz")})
        sweep = Sweep(**sweep_keys)
    except FdlabInputError as exc:
        raise FdlabInputError(f"{path}: {exc}") from None
    sensors = _sensors(path, doc)
    for role in ("force", "acceleration", "velocity"):
        if not any(s.role == role for s in sensors):  # pragma: no cover - always present
            raise _fail(path, "[channels]", f"{role} is required")
    series = _series(path, doc)
    n_records = sum(2 * sweep.levels * len(s.frequencies) for s in series)
    if n_records > MAX_RECORDS:
        raise _fail(path, "[[series]]", (
            f"{n_records} records (2 x {sweep.levels} levels per frequency), more than the "
            f"{MAX_RECORDS} a campaign may have; split it into several scene files"))
    for s in series:
        for f in s.frequencies:
            periods = acq.duration() * f
            if periods < MIN_PERIODS:
                raise _fail(path, f"[[series]] {s.name}", (
                    f"at {f:g} Hz a record of {acq.frame_length} samples at "
                    f"{acq.sample_rate:g} Hz holds {periods:.1f} periods, fewer than "
                    f"{MIN_PERIODS}; raise frame_length or the decimation"))
            w2m = rig.moving_mass * (2.0 * math.pi * f) ** 2
            if rig.spring and not rig.damping and math.isclose(rig.spring, w2m, rel_tol=1e-9):
                raise _fail(path, f"[[series]] {s.name} at {f:g} Hz", (
                    f"undamped resonance: spring_n_per_m = {rig.spring:g} is (m_s + m_a) w^2 "
                    "with no damping; give back_emf_damping_ns_per_m or "
                    "bearing_damping_ns_per_m > 0, or another frequency"))
            try:
                volts = sweep.drive_levels(s.law.static_force, f, rig)  # raises on a bad set
                for v in (volts[0], volts[-1]):  # the simulator's ranges, before any work
                    rig.scene(float(v), f, s.law)
            except FdlabInputError as exc:
                raise _fail(path, f"[[series]] {s.name} at {f:g} Hz", str(exc)) from None
    last = camp["record_interval_s"] * max(n_records - 1, 0)
    if last > (_dt.datetime.max - camp["start"]).total_seconds():
        raise _fail(path, "[campaign]", (
            f"start = {camp['start']} plus {n_records - 1} x record_interval_s = "
            f"{camp['record_interval_s']:g} s passes the year 9999; give a shorter interval"))
    return SynthScene(
        path=path, name=camp["name"] or path.stem, seed=camp["seed"], start=camp["start"],
        record_interval_s=camp["record_interval_s"], txt_every=camp["txt_every"],
        mat4_every=camp["mat4_every"], rig=rig, acquisition=acq, sensors=sensors,
        sweep=sweep, series=series, mat_version=camp["mat_version"])


def load_scene(path: str | Path) -> SynthScene:
    """Read and check a synthetic-campaign scene file."""
    path = Path(path)
    return parse_scene(read_toml(path, "scene file"), path)
