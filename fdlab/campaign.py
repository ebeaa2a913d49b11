"""A campaign folder: ``rig.toml``, ``manifest.csv`` and the record files they describe.

Parsing and cross-checks of the campaign format (``docs/campaign-format.md``: the rig
file and the manifest), and the mapping of a record's channels to the roles force,
acceleration, velocity and displacement (the quantities of Eqs. 18 and 19 of the paper).

A value left as ``""`` in ``rig.toml`` or as an empty cell in ``manifest.csv`` is a
*blank* (``fdlab init`` writes them for what a record cannot tell). Blanks are gathered
over both files and refused together, one line per kind (:class:`CampaignBlanks`), so
that one ``fdlab ingest`` names everything still to be filled in.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from fdlab.checks import require_choice, require_int, require_keys, require_physical
from fdlab.errors import FdlabInputError
from fdlab.io import is_record_file, supported
from fdlab.record import Channel, Record
from fdlab.tomlfile import parse_toml
from fdlab.units import ROLES, known_units, lookup_unit

RIG_FILE = "rig.toml"
MANIFEST_FILE = "manifest.csv"
FORMAT_DOC = "docs/campaign-format.md"
REQUIRED_ROLES = ("force", "acceleration", "velocity")
#: the processing modes of a campaign (``[rig] mode``): the shaker-driven free mass of the
#: paper (Eqs. 18-21), or a displacement-driven damper's force-displacement loops
MODES = ("free-mass", "loop")
#: the roles each mode needs
MODE_ROLES = {"free-mass": REQUIRED_ROLES, "loop": ("force", "displacement")}
MANIFEST_COLUMNS = ("file", "series", "excitation_hz", "drive_v", "direction", "sequence")
DIRECTIONS = ("up", "down")

#: the tables and keys of rig.toml; anything else is a misspelling and refused
RIG_TABLES = ("rig", "channels", "sensitivity", "csv")
RIG_KEYS = ("sledge_mass_kg", "mode")
#: [csv]: the sample rate of CSV/TSV records without a time column
CSV_KEYS = ("sample_rate_hz",)
SENSITIVITY_KEYS = ("value", "unit")

#: what each blank asks for (the hint of its line in :class:`CampaignBlanks`)
RIG_BLANK_HINTS = {
    "sledge_mass_kg": "the moving mass m of Eq. 18 in kg (sledge + friction head + "
                      "force-cell half)",
    "channels": "the label of the {role} channel as written in the records",
    "sensitivity": "units per volt and the unit of the {role} channel, recorded with EU off",
}
MANIFEST_BLANK_HINTS = {
    "file": "the record's file name",
    "series": "the measurement series (e.g. A to D)",
    "excitation_hz": "the generator frequency in Hz",
    "drive_v": "the drive amplitude in V sent to the amplifier",
    "direction": "up or down (amplitude increased or decreased)",
    "sequence": "the acquisition order within the series, 1, 2, ...",
}

#: largest accepted ``sequence``: an acquisition order, never near a billion; bounded so
#: that it fits every integer type of the run file
MAX_SEQUENCE = 10**9

#: The paper measures every drive level for 25 periods (section 4.1); synthetic scenes
#: are held to it. Ingest stores shorter records: ``process`` rejects a record shorter
#: than one block of ``--periods-per-block`` periods, with that reason.
MIN_PERIODS = 25

#: OutF1 and the manifest frequency agree when within 1e-4 relative: the operator types
#: the frequency with about five significant digits (13.333 for 13.3333... Hz).
OUTF1_RTOL = 1e-4


class CampaignBlanks(FdlabInputError):
    """Blanks left in ``rig.toml`` and/or ``manifest.csv``: one line per kind of blank.

    Attributes
    ----------
    lines : tuple of str
        One line per blank key of ``rig.toml`` and per manifest column with blank cells
        (naming the file, the lines and the record files).
    """

    def __init__(self, folder: Path | str, lines: list[str] | tuple[str, ...]) -> None:
        self.folder = Path(folder)
        self.lines = tuple(lines)
        n = len(self.lines)
        super().__init__(
            f"{self.folder}: {n} kind{'s' if n > 1 else ''} of blank still to fill in "
            f"(see {FORMAT_DOC}):\n" + "\n".join(f"  {line}" for line in self.lines)
        )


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
        The moving mass m of Eq. 18; 0 in loop mode without ``sledge_mass_kg`` (no mass
        between the load cell and the damper).
    roles : dict
        role -> channel label.
    sensitivity : dict
        role -> Sensitivity, for EU-off channels.
    text : str
        The file verbatim (stored in the run file for provenance).
    csv_sample_rate : float or None
        ``[csv] sample_rate_hz``: the sample rate of CSV/TSV records without a time
        column.
    """

    path: Path
    mass_kg: float
    roles: dict[str, str]
    sensitivity: dict[str, Sensitivity] = field(default_factory=dict)
    text: str = ""
    csv_sample_rate: float | None = None
    #: ``[rig] mode``: ``free-mass`` (default) or ``loop``
    mode: str = "free-mass"

    @property
    def reader_options(self) -> dict[str, float]:
        """The keyword options of the readers that rig.toml sets
        (:func:`fdlab.io.read_record` passes each to the formats that take it)."""
        return {} if self.csv_sample_rate is None else {"sample_rate": self.csv_sample_rate}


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
    """The rows of ``manifest.csv``.

    Attributes
    ----------
    rows : tuple of ManifestRow
        The rows whose every value passed its check.
    refused : tuple of (str, str)
        ``(file, message)`` of each row with a value out of its range or of the wrong
        kind: that record is refused, the others go on.
    """

    path: Path
    rows: tuple[ManifestRow, ...]
    text: str = ""
    refused: tuple[tuple[str, str], ...] = ()

    def by_file(self) -> dict[str, ManifestRow]:
        return {r.file: r for r in self.rows}


def _read_text(path: Path, what: str) -> str:
    if not path.is_file():
        raise FdlabInputError(
            f"{path}: {what} is missing; every campaign folder needs one (`fdlab init "
            f"{path.parent}` writes a template; see {FORMAT_DOC})"
        )
    try:
        # utf-8-sig: spreadsheet programs save CSV with a byte-order mark
        return path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise FdlabInputError(f"{path}: cannot read {what} ({exc})") from None


def _is_blank(value: object) -> bool:
    return isinstance(value, str) and not value.strip()


def _table(path: Path, doc: dict, name: str, required: bool) -> dict:
    value = doc.get(name)
    if value is None and not required:
        return {}
    if value is None:
        raise FdlabInputError(f"{path}: [{name}] is missing; see {FORMAT_DOC}")
    if not isinstance(value, dict):
        raise FdlabInputError(f"{path}: {name} must be a table [{name}], but got "
                              f"{value!r} ({type(value).__name__}) instead")
    return value


def rig_blanks(path: Path, doc: dict) -> list[str]:
    """One line per blank (``""``) value of a parsed ``rig.toml``."""
    out = []
    rig, channels = doc.get("rig"), doc.get("channels")
    sens = doc.get("sensitivity")
    if isinstance(rig, dict) and _is_blank(rig.get("sledge_mass_kg", 0)):
        out.append(f"{path}: [rig] sledge_mass_kg is blank: "
                   f"{RIG_BLANK_HINTS['sledge_mass_kg']}")
    for role, label in (channels.items() if isinstance(channels, dict) else ()):
        if _is_blank(label):
            out.append(f"{path}: [channels] {role} is blank: "
                       + RIG_BLANK_HINTS["channels"].format(role=role))
    for role, entry in (sens.items() if isinstance(sens, dict) else ()):
        if isinstance(entry, dict):
            keys = [k for k in SENSITIVITY_KEYS if _is_blank(entry.get(k, 0))]
            if keys:
                out.append(f"{path}: [sensitivity] {role} "
                           f"{' and '.join(keys)} {'is' if len(keys) == 1 else 'are'} blank: "
                           + RIG_BLANK_HINTS["sensitivity"].format(role=role))
    return out


def load_rig(path: str | os.PathLike) -> Rig:
    """Parse and check ``rig.toml``.

    Raises
    ------
    CampaignBlanks
        Values still ``""`` (one line per blank key).
    FdlabInputError
        Missing file or mass, an unknown table or key, a table of the wrong type, a mass
        outside ``PHYSICAL_RANGES``, a required role (force, acceleration, velocity)
        without a label, two roles with one label, or a sensitivity that is not a
        positive number with a known unit of the role's quantity.
    """
    path = Path(path)
    text = _read_text(path, RIG_FILE)
    doc = parse_toml(text, path)
    require_keys(doc, f"{path}: top level", RIG_TABLES)
    rig = _table(path, doc, "rig", required=False)
    channels = _table(path, doc, "channels", required=False)
    sens_table = _table(path, doc, "sensitivity", required=False)
    csv_table = _table(path, doc, "csv", required=False)
    blanks = rig_blanks(path, doc)
    if blanks:
        raise CampaignBlanks(path.parent, blanks)
    require_keys(rig, f"{path}: [rig]", RIG_KEYS)
    mode = require_choice(rig.get("mode", MODES[0]), f"{path}: [rig]", "mode", MODES)
    if "sledge_mass_kg" not in rig and mode == "loop":
        mass = 0.0  # a displacement-driven damper: the load cell's force is the damper's
    elif "sledge_mass_kg" not in rig:
        raise FdlabInputError(
            f"{path}: [rig] sledge_mass_kg is missing; add the moving mass in kg "
            "(sledge + friction head + force-cell half)"
        )
    else:
        mass = require_physical("sledge_mass_kg", rig["sledge_mass_kg"], f"{path}: [rig]")

    if "channels" not in doc:
        raise FdlabInputError(f"{path}: [channels] is missing; map the roles "
                              f"{', '.join(ROLES)} to channel labels")
    for role, label in channels.items():
        if role not in ROLES:
            raise FdlabInputError(f"{path}: [channels] {role}: unknown role; allowed roles "
                                  f"are {', '.join(ROLES)}")
        if not isinstance(label, str):
            raise FdlabInputError(f"{path}: [channels] {role}: expected a channel label "
                                  f"string, got {label!r}")
    for role in MODE_ROLES[mode]:
        if role not in channels:
            raise FdlabInputError(f"{path}: [channels] {role} is missing; give the label of "
                                  f"the {role} channel as written in ChanLabel"
                                  + (" (mode = \"loop\" needs force and displacement)"
                                     if mode == "loop" else ""))
    roles = {role: channels[role].strip() for role in ROLES if role in channels}
    labels = list(roles.values())
    for role, label in roles.items():
        if labels.count(label) > 1:
            other = [r for r, lab in roles.items() if lab == label and r != role]
            raise FdlabInputError(f"{path}: [channels] {role}: label {label!r} is also given "
                                  f"to {', '.join(other)}; each role needs its own channel")

    sens = {}
    for role, entry in sens_table.items():
        where = f"[sensitivity] {role}"
        if role not in roles:
            raise FdlabInputError(f"{path}: {where}: no such role in [channels]")
        if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
            raise FdlabInputError(f"{path}: {where}: expected {{ value = ..., unit = \"...\" }}, "
                                  f"but got {entry!r} instead")
        require_keys(entry, f"{path}: {where}", SENSITIVITY_KEYS)
        unit = entry["unit"]
        known = lookup_unit(unit) if isinstance(unit, str) else None
        if known is None or known[0] != role:
            raise FdlabInputError(f"{path}: {where}: unit {unit!r} is not a unit of {role}; "
                                  f"known units are {known_units()}")
        value = require_physical("eu_per_volt", entry["value"], f"{path}: {where}.value")
        sens[role] = Sensitivity(value, unit)
    require_keys(csv_table, f"{path}: [csv]", CSV_KEYS)
    csv_rate = (require_physical("sample_rate_hz", csv_table["sample_rate_hz"],
                                 f"{path}: [csv]") if "sample_rate_hz" in csv_table else None)
    return Rig(path=path, mass_kg=mass, roles=roles, sensitivity=sens, text=text,
               csv_sample_rate=csv_rate, mode=mode)


def _line_ranges(lines: list[int]) -> str:
    """``[2, 3, 4, 7]`` -> ``"2-4, 7"``."""
    parts, start, prev = [], lines[0], lines[0]
    for n in lines[1:] + [None]:
        if n is not None and n == prev + 1:
            prev = n
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        if n is not None:
            start = prev = n
    return ", ".join(parts)


def _blank_line(path: Path, column: str, where: list[tuple[int, str]]) -> str:
    lines = [line for line, _ in where]
    files = [f for _, f in where if f]
    shown = ", ".join(files[:3]) + (f" and {len(files) - 3} more" if len(files) > 3 else "")
    rows = f"{len(where)} row{'s' if len(where) > 1 else ''}"
    return (f"{path}: {column} is blank in {rows}, line{'s' if len(where) > 1 else ''} "
            f"{_line_ranges(lines)}{f' ({shown})' if shown else ''}: "
            f"{MANIFEST_BLANK_HINTS[column]}")


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _whole(text: str) -> int | float | str:
    try:
        return int(text)
    except ValueError:
        return _number(text)


def _check_row(path: Path, line: int, index: int, row: dict[str, str]) -> ManifestRow:
    where = f"{path}: line {line} ({row['file']})"
    freq = require_physical("excitation_hz", _number(row["excitation_hz"]), where)
    drive = require_physical("drive_v", _number(row["drive_v"]), where)
    direction = require_choice(row["direction"], where, "direction", DIRECTIONS)
    sequence = require_int(_whole(row["sequence"]), where, "sequence", 0, MAX_SEQUENCE)
    return ManifestRow(row["file"], row["series"], freq, drive, direction, sequence, index,
                       line)


def load_manifest(path: str | os.PathLike) -> Manifest:
    """Parse and check ``manifest.csv``.

    A row with a value out of range or of the wrong kind (frequency, drive, direction,
    sequence) is put into ``Manifest.refused``: its record is refused, the others go on.

    Raises
    ------
    CampaignBlanks
        Empty cells (one line per column, naming the lines and the record files).
    FdlabInputError
        Missing or unreadable file, a NUL byte, missing columns, no rows, an empty or
        duplicate file name.
    """
    path = Path(path)
    text = _read_text(path, MANIFEST_FILE)
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise FdlabInputError(f"{path}: line {line}: contains a NUL byte; the file is damaged "
                              "or not plain text: save it again as a text CSV")
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in MANIFEST_COLUMNS if c not in header]
    if missing:
        raise FdlabInputError(f"{path}: line 1: columns {', '.join(missing)} are missing; the "
                              f"header must be {','.join(MANIFEST_COLUMNS)}")
    reader.fieldnames = header
    raw_rows: list[tuple[int, dict[str, str]]] = []
    seen: dict[str, int] = {}
    blanks: dict[str, list[tuple[int, str]]] = {}
    extra: dict[int, int] = {}  # line -> values beyond the header's columns
    for raw in reader:
        line = reader.line_num
        row = {k: (v or "").strip() for k, v in raw.items() if k is not None}
        if any(v.strip() for v in raw.get(None) or ()):
            extra[line] = len(header) + len(raw[None])
        name = row["file"]
        if name and name in seen:
            raise FdlabInputError(f"{path}: line {line}: file: {name!r} is listed twice (lines "
                                  f"{seen[name]} and {line}); each record appears once")
        if name:
            seen[name] = line
        for col in MANIFEST_COLUMNS:
            if not row.get(col, ""):
                blanks.setdefault(col, []).append((line, name))
        raw_rows.append((line, row))
    if blanks:
        raise CampaignBlanks(path.parent, [_blank_line(path, col, blanks[col])
                                           for col in MANIFEST_COLUMNS if col in blanks])
    if not raw_rows:
        raise FdlabInputError(f"{path}: no rows; list one record file per row")
    rows: list[ManifestRow] = []
    refused: list[tuple[str, str]] = []
    for index, (line, row) in enumerate(raw_rows):
        try:
            if line in extra:
                raise FdlabInputError(
                    f"{path}: line {line} ({row['file']}): {extra[line]} values but the header "
                    f"has {len(header)} columns; a value holds a comma (quote it) or a "
                    "column is missing from the header")
            rows.append(_check_row(path, line, index, row))
        except FdlabInputError as exc:
            refused.append((row["file"], str(exc)))
    return Manifest(path=path, rows=tuple(rows), text=text, refused=tuple(refused))


@dataclass(frozen=True)
class Campaign:
    """A checked campaign folder.

    Attributes
    ----------
    folder : Path
    rig : Rig
    manifest : Manifest
    present : tuple of ManifestRow
        Listed records whose file exists and whose manifest row passed its checks.
    problems : tuple of str
        One line per refused manifest row, per listed-but-missing file and per unlisted
        record file on disk (each a refusal).
    notes : tuple of str
        Other files in the folder that are not records (ignored, but named).
    """

    folder: Path
    rig: Rig
    manifest: Manifest
    present: tuple[ManifestRow, ...]
    problems: tuple[str, ...]
    notes: tuple[str, ...]


def open_campaign(folder: str | os.PathLike, format: str | None = None) -> Campaign:
    """Load ``rig.toml`` and ``manifest.csv`` and compare the manifest with the folder.

    A file is a record file when a registered format claims its extension or recognises
    its content (:func:`fdlab.io.is_record_file`); with ``format`` (``ingest
    --format``) every listed file is read as that format.

    Raises
    ------
    CampaignBlanks
        Blanks left in either file, gathered over both (one line per kind).
    FdlabInputError
        A campaign-level fault of either file (see :func:`load_rig`, :func:`load_manifest`).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FdlabInputError(f"{folder}: not a folder; give the campaign folder")
    blanks: list[str] = []
    try:
        rig = load_rig(folder / RIG_FILE)
    except CampaignBlanks as exc:
        blanks += exc.lines
    try:
        manifest = load_manifest(folder / MANIFEST_FILE)
    except CampaignBlanks as exc:
        blanks += exc.lines
    if blanks:
        raise CampaignBlanks(folder, blanks)
    on_disk = {p.name for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")}
    listed = manifest.by_file()
    problems, notes = [msg for _, msg in manifest.refused], []
    checked: dict[str, bool] = {}

    def record_file(name: str) -> bool:  # each file's content is looked at once
        if name not in checked:
            checked[name] = is_record_file(folder / name)
        return checked[name]

    row_refused = {name for name, _ in manifest.refused}
    for row in manifest.rows:
        if row.file not in on_disk:
            problems.append(f"{folder / row.file}: listed in {MANIFEST_FILE} line {row.line} "
                            "but missing from the folder")
        elif format is None and not record_file(row.file):
            problems.append(f"{folder / row.file}: listed in {MANIFEST_FILE} line {row.line} "
                            f"but not a record of any supported format ({supported()})")
    for name in sorted(on_disk - set(listed) - row_refused - {RIG_FILE, MANIFEST_FILE}):
        if record_file(name):
            problems.append(f"{folder / name}: record file on disk but not listed in "
                            f"{MANIFEST_FILE}; add a row for it or move it out")
        else:
            notes.append(f"{folder / name}: not a record file, ignored")
    present = tuple(r for r in manifest.rows
                    if r.file in on_disk and (format is not None or record_file(r.file)))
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
    labels = {c.label for c in record.channels}
    for role, label in rig.roles.items():
        if label not in labels:
            present = ", ".join(repr(c.label) for c in record.channels)
            raise FdlabInputError(
                f"{record.source}: ChanLabel: no channel labelled {label!r}, the {role} "
                f"channel of {rig.path} [channels] (labels: {present}); correct the label "
                "there (labels are compared exactly)"
            )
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
    """OutF1 agrees with the manifest frequency, which lies below the record's Nyquist
    frequency (a record cannot hold an excitation at or above half its sample rate).

    The record's length is not checked here: ``process`` decides by its
    ``--periods-per-block`` and rejects a record shorter than one block.
    """
    f = row.excitation_hz
    nyquist = record.sample_rate / 2
    if f >= nyquist:
        raise FdlabInputError(
            f"{record.source}: excitation_hz {f:g} Hz in {MANIFEST_FILE} line {row.line} is at "
            f"or above the record's Nyquist frequency {nyquist:g} Hz (sample rate "
            f"{record.sample_rate:g} Hz); correct the manifest"
        )
    if math.isfinite(record.out_f1) and not math.isclose(record.out_f1, f, rel_tol=OUTF1_RTOL):
        raise FdlabInputError(
            f"{record.source}: OutF1: generator frequency {record.out_f1:g} Hz disagrees with "
            f"excitation_hz {f:g} Hz in {MANIFEST_FILE} line {row.line}; correct the manifest"
        )
