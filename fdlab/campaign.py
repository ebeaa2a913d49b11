"""A campaign folder: ``rig.toml``, ``manifest.csv`` and the record files they describe.

Parsing and cross-checks of ``shared/siglab-export.md`` sections 3 and 4, and the
mapping of a record's channels to the roles force, acceleration, velocity and
displacement (the quantities of Eqs. 18 and 19 of the paper).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from fdlab.errors import FdlabInputError
from fdlab.io import EXTENSIONS
from fdlab.record import Channel, Record
from fdlab.tomlfile import parse_toml
from fdlab.units import ROLES, known_units, lookup_unit

RIG_FILE = "rig.toml"
MANIFEST_FILE = "manifest.csv"
REQUIRED_ROLES = ("force", "acceleration", "velocity")
MANIFEST_COLUMNS = ("file", "series", "excitation_hz", "drive_v", "direction", "sequence")
DIRECTIONS = ("up", "down")

#: The paper measures every drive level for 25 periods (section 4.1); synthetic scenes
#: are held to it. Ingest stores shorter records: ``process`` rejects a record shorter
#: than one block of ``--periods-per-block`` periods, with that reason.
MIN_PERIODS = 25

#: OutF1 and the manifest frequency agree when within 1e-4 relative: the operator types
#: the frequency with about five significant digits (13.333 for 13.3333... Hz).
OUTF1_RTOL = 1e-4


@dataclass(frozen=True)
class Sensitivity:
    """Units per volt for a channel recorded with EU off, from ``rig.toml``."""

    value: float
    unit: str


@dataclass(frozen=True)
class Rig:
    """The contents of ``rig.toml``.

    Attributes
    ----------
    path : Path
    mass_kg : float
        The moving mass m of Eq. 18.
    roles : dict
        role -> channel label.
    sensitivity : dict
        role -> Sensitivity, for EU-off channels.
    text : str
        The file verbatim (stored in the run file for provenance).
    """

    path: Path
    mass_kg: float
    roles: dict[str, str]
    sensitivity: dict[str, Sensitivity] = field(default_factory=dict)
    text: str = ""


@dataclass(frozen=True)
class ManifestRow:
    """One row of ``manifest.csv``; ``index`` is its 0-based position (acquisition listing)."""

    file: str
    series: str
    excitation_hz: float
    drive_v: float
    direction: str
    sequence: int
    index: int
    line: int


@dataclass(frozen=True)
class Manifest:
    path: Path
    rows: tuple[ManifestRow, ...]
    text: str = ""

    def by_file(self) -> dict[str, ManifestRow]:
        return {r.file: r for r in self.rows}


def _read_text(path: Path, what: str) -> str:
    if not path.is_file():
        raise FdlabInputError(
            f"{path}: {what} is missing; every campaign folder needs one "
            "(see shared/siglab-export.md)"
        )
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FdlabInputError(f"{path}: cannot read {what} ({exc})") from None


def _positive(path: Path, field_name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FdlabInputError(f"{path}: {field_name}: {value!r} is not a number")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise FdlabInputError(f"{path}: {field_name}: {value:g} must be a positive number")
    return value


def load_rig(path: str | os.PathLike) -> Rig:
    """Parse and check ``rig.toml``.

    Raises
    ------
    FdlabInputError
        Missing file or mass, non-positive mass, a required role (force,
        acceleration, velocity) without a label, an unknown role, two roles with one
        label, or a sensitivity that is not a positive number with a known unit of the
        role's quantity.
    """
    path = Path(path)
    text = _read_text(path, RIG_FILE)
    doc = parse_toml(text, path)
    rig = doc.get("rig")
    if not isinstance(rig, dict) or "sledge_mass_kg" not in rig:
        raise FdlabInputError(
            f"{path}: [rig] sledge_mass_kg is missing; add the moving mass in kg "
            "(sledge + friction head + force-cell half)"
        )
    mass = _positive(path, "[rig] sledge_mass_kg", rig["sledge_mass_kg"])

    channels = doc.get("channels")
    if not isinstance(channels, dict):
        raise FdlabInputError(f"{path}: [channels] is missing; map the roles "
                              f"{', '.join(ROLES)} to channel labels")
    for role, label in channels.items():
        if role not in ROLES:
            raise FdlabInputError(f"{path}: [channels] {role}: unknown role; allowed roles "
                                  f"are {', '.join(ROLES)}")
        if not isinstance(label, str) or not label.strip():
            raise FdlabInputError(f"{path}: [channels] {role}: expected a channel label "
                                  f"string, got {label!r}")
    for role in REQUIRED_ROLES:
        if role not in channels:
            raise FdlabInputError(f"{path}: [channels] {role} is missing; give the label of "
                                  f"the {role} channel as written in ChanLabel")
    roles = {role: channels[role].strip() for role in ROLES if role in channels}
    labels = list(roles.values())
    for role, label in roles.items():
        if labels.count(label) > 1:
            other = [r for r, lab in roles.items() if lab == label and r != role]
            raise FdlabInputError(f"{path}: [channels] {role}: label {label!r} is also given "
                                  f"to {', '.join(other)}; each role needs its own channel")

    sens = {}
    for role, entry in (doc.get("sensitivity") or {}).items():
        where = f"[sensitivity] {role}"
        if role not in roles:
            raise FdlabInputError(f"{path}: {where}: no such role in [channels]")
        if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
            raise FdlabInputError(f"{path}: {where}: expected {{ value = ..., unit = \"...\" }}")
        unit = str(entry["unit"])
        known = lookup_unit(unit)
        if known is None or known[0] != role:
            raise FdlabInputError(f"{path}: {where}: unit {unit!r} is not a unit of {role}; "
                                  f"known units are {known_units()}")
        sens[role] = Sensitivity(_positive(path, f"{where}.value", entry["value"]), unit)
    return Rig(path=path, mass_kg=mass, roles=roles, sensitivity=sens, text=text)


def load_manifest(path: str | os.PathLike) -> Manifest:
    """Parse and check ``manifest.csv``.

    Raises
    ------
    FdlabInputError
        Missing file, missing columns, an empty or duplicate file name, a
        non-numeric or non-positive frequency, a non-numeric or negative drive voltage,
        a direction other than up/down, a non-integer sequence.
    """
    path = Path(path)
    text = _read_text(path, MANIFEST_FILE)
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in MANIFEST_COLUMNS if c not in header]
    if missing:
        raise FdlabInputError(f"{path}: line 1: columns {', '.join(missing)} are missing; the "
                              f"header must be {','.join(MANIFEST_COLUMNS)}")
    reader.fieldnames = header
    rows: list[ManifestRow] = []
    seen: dict[str, int] = {}
    for index, raw in enumerate(reader):
        line = reader.line_num
        row = {k: (v or "").strip() for k, v in raw.items() if k is not None}

        def fail(col: str, what: str, line: int = line, row: dict = row) -> FdlabInputError:
            return FdlabInputError(f"{path}: line {line}: {col}: {row.get(col, '')!r} {what}")

        name = row["file"]
        if not name:
            raise fail("file", "is empty; give the record's file name")
        if name in seen:
            raise fail("file", f"is listed twice (lines {seen[name]} and {line}); each record "
                       "appears once")
        seen[name] = line
        if not row["series"]:
            raise fail("series", "is empty; give the measurement series (e.g. A to D)")
        try:
            freq = float(row["excitation_hz"])
        except ValueError:
            raise fail("excitation_hz", "is not a number (Hz)") from None
        if not (math.isfinite(freq) and freq > 0):
            raise fail("excitation_hz", "must be a positive frequency in Hz")
        try:
            drive = float(row["drive_v"])
        except ValueError:
            raise fail("drive_v", "is not a number (V)") from None
        if not (math.isfinite(drive) and drive >= 0):
            raise fail("drive_v", "must be a non-negative voltage amplitude")
        direction = row["direction"]
        if direction not in DIRECTIONS:
            raise fail("direction", f"is not a direction; allowed values are "
                       f"{', '.join(DIRECTIONS)}")
        try:
            sequence = int(row["sequence"])
        except ValueError:
            raise fail("sequence", "is not an integer") from None
        rows.append(ManifestRow(name, row["series"], freq, drive, direction, sequence,
                                index, line))
    if not rows:
        raise FdlabInputError(f"{path}: no rows; list one record file per row")
    return Manifest(path=path, rows=tuple(rows), text=text)


@dataclass(frozen=True)
class Campaign:
    """A checked campaign folder.

    Attributes
    ----------
    folder : Path
    rig : Rig
    manifest : Manifest
    present : tuple of ManifestRow
        Listed records whose file exists.
    problems : tuple of str
        One line per listed-but-missing file and per unlisted record file on disk
        (each a refusal).
    notes : tuple of str
        Other files in the folder that are not records (ignored, but named).
    """

    folder: Path
    rig: Rig
    manifest: Manifest
    present: tuple[ManifestRow, ...]
    problems: tuple[str, ...]
    notes: tuple[str, ...]


def open_campaign(folder: str | os.PathLike) -> Campaign:
    """Load ``rig.toml`` and ``manifest.csv`` and compare the manifest with the folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FdlabInputError(f"{folder}: not a folder; give the campaign folder")
    rig = load_rig(folder / RIG_FILE)
    manifest = load_manifest(folder / MANIFEST_FILE)
    on_disk = {p.name for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")}
    listed = manifest.by_file()
    problems, notes = [], []
    for row in manifest.rows:
        if row.file not in on_disk:
            problems.append(f"{folder / row.file}: listed in {MANIFEST_FILE} line {row.line} "
                            "but missing from the folder")
        elif Path(row.file).suffix.lower() not in EXTENSIONS:
            problems.append(f"{folder / row.file}: listed in {MANIFEST_FILE} line {row.line} "
                            f"but not a record format ({', '.join(EXTENSIONS)})")
    for name in sorted(on_disk - set(listed) - {RIG_FILE, MANIFEST_FILE}):
        if Path(name).suffix.lower() in EXTENSIONS:
            problems.append(f"{folder / name}: record file on disk but not listed in "
                            f"{MANIFEST_FILE}; add a row for it or move it out")
        else:
            notes.append(f"{folder / name}: not a record file, ignored")
    present = tuple(r for r in manifest.rows
                    if r.file in on_disk and Path(r.file).suffix.lower() in EXTENSIONS)
    return Campaign(folder, rig, manifest, present, tuple(problems), tuple(notes))


def assign_roles(record: Record, rig: Rig) -> dict[str, Channel]:
    """Map the record's channels to roles by label, applying EU-off sensitivities.

    Returns
    -------
    dict
        role -> Channel in SI. The displacement role is present only when ``rig.toml``
        names it.

    Raises
    ------
    FdlabInputError
        A role whose label is not in the record, an EU-off channel without a
        ``[sensitivity]`` entry, a channel whose unit is not of its role's quantity.
    """
    out = {}
    for role, label in rig.roles.items():
        ch = record.channel(label)
        if ch.quantity == "voltage":
            sens = rig.sensitivity.get(role)
            if sens is None:
                raise FdlabInputError(
                    f"{record.source}: channel {label!r} ({role}) was recorded with EU off "
                    f"(volts); add [sensitivity] {role} = {{ value = ..., unit = \"...\" }} "
                    f"to {rig.path}"
                )
            factor = sens.value * lookup_unit(sens.unit)[1]
            ch = ch.replace(data=ch.data * factor, quantity=role, source_unit=sens.unit,
                            eu_value=sens.value, scale_to_si=ch.scale_to_si * factor,
                            sensitivity_source="rig.toml")
        elif ch.quantity != role:
            raise FdlabInputError(
                f"{record.source}: EULabel: channel {label!r} is mapped to {role} in "
                f"{rig.path.name} but its unit {ch.source_unit!r} is a unit of {ch.quantity}"
            )
        out[role] = ch
    return out


def check_against_manifest(record: Record, row: ManifestRow) -> None:
    """OutF1 agrees with the manifest frequency.

    The record's length is not checked here: ``process`` decides by its
    ``--periods-per-block`` and rejects a record shorter than one block.
    """
    f = row.excitation_hz
    if math.isfinite(record.out_f1) and not math.isclose(record.out_f1, f, rel_tol=OUTF1_RTOL):
        raise FdlabInputError(
            f"{record.source}: OutF1: generator frequency {record.out_f1:g} Hz disagrees with "
            f"excitation_hz {f:g} Hz in {MANIFEST_FILE} line {row.line}; correct the manifest"
        )
