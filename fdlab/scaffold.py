"""Scaffold a campaign from a folder of records (library behind ``fdlab init``).

Real folders arrive with the SigLab records only. :func:`scan_folder` reads every
record's header (channel labels, EU state and unit, sample rate, the generator
frequency ``OutF1`` and the acquisition time where the file has them);
:func:`manifest_text` and :func:`rig_text` turn what was found into a ``manifest.csv``
and a ``rig.toml`` whose unknowns are left as blanks (empty cells, ``""`` values) for the
operator to fill in. ``fdlab ingest`` names every blank still left
(:class:`fdlab.campaign.CampaignBlanks`). The format is ``docs/campaign-format.md``.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from fdlab import __version__
from fdlab.atomic import write_text_atomic
from fdlab.campaign import FORMAT_DOC, MANIFEST_COLUMNS, MANIFEST_FILE, RIG_FILE
from fdlab.errors import FdlabInputError
from fdlab.io import is_record_file, read_record, supported
from fdlab.units import ROLES, known_units

#: label words that suggest the role of a channel recorded with EU off (volts), whose
#: unit cannot tell; matched case-insensitively
ROLE_WORDS: dict[str, tuple[str, ...]] = {
    "force": ("force", "kraft", "load"),
    "acceleration": ("acc",),
    "velocity": ("vel", "speed"),
    "displacement": ("disp", "pos"),
}


@dataclass(frozen=True)
class ChannelHeader:
    """What a record says about one channel."""

    label: str
    eu_on: bool
    unit: str       # the EU text as written, "Volts" when EU is off
    quantity: str   # fdlab.units quantity of the unit; "voltage" means a sensitivity is needed


@dataclass(frozen=True)
class RecordHeader:
    """The header of one record file; ``error`` is the reader's refusal, if any."""

    file: str
    sample_rate: float = float("nan")
    n_samples: int = 0
    out_f1: float = float("nan")
    acquired: _dt.datetime | None = None
    channels: tuple[ChannelHeader, ...] = ()
    error: str = ""


@dataclass(frozen=True)
class Scan:
    """Every record file of a folder, in file-name order."""

    folder: Path
    records: tuple[RecordHeader, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)


def _acquired(text: str) -> _dt.datetime | None:
    if not text:
        return None
    try:
        return _dt.datetime.fromisoformat(text)
    except ValueError:
        return None


def read_header(path: Path) -> RecordHeader:
    """The header of one record (read with :func:`fdlab.io.read_record`)."""
    try:
        rec = read_record(path)
    except FdlabInputError as exc:
        return RecordHeader(file=path.name, error=str(exc))
    chans = tuple(ChannelHeader(c.label, bool(c.eu_on), c.source_unit, c.quantity)
                  for c in rec.channels)
    return RecordHeader(file=path.name, sample_rate=rec.sample_rate, n_samples=rec.n_samples,
                        out_f1=rec.out_f1, acquired=_acquired(rec.acquired), channels=chans)


def scan_folder(folder: str | os.PathLike) -> Scan:
    """Read the header of every record file in ``folder`` (not its subfolders).

    Raises
    ------
    FdlabInputError
        Not a folder, or no record file in it.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FdlabInputError(f"{folder}: not a folder; give the folder that holds the records")
    try:
        files = sorted(p for p in folder.iterdir()
                       if p.is_file() and not p.name.startswith(".")
                       and p.name not in (RIG_FILE, MANIFEST_FILE) and is_record_file(p))
    except OSError as exc:
        raise FdlabInputError(f"{folder}: cannot list the folder ({exc.strerror})") from None
    if not files:
        raise FdlabInputError(f"{folder}: no record files in this folder (formats: "
                              f"{supported()})")
    records = tuple(read_header(p) for p in files)
    notes = [f"{r.error} (listed in {MANIFEST_FILE} all the same: ingest will refuse it "
             "until it is fixed or removed)" for r in records if r.error]
    return Scan(folder, records, tuple(notes))


_SERIES = re.compile(r"[A-Za-z]+")
_SEPARATOR = re.compile(r"[_\-. ]")


def guess_series(name: str) -> str:
    """The series from a file name: its leading letters (``B13_001.vos`` -> ``B``).

    Without leading letters, the part of the stem before the first ``_``, ``-``, ``.``
    or blank; ``""`` (a blank to fill) when there is none.
    """
    stem = Path(name).stem
    m = _SERIES.match(stem)
    if m:
        return m.group(0)
    head = _SEPARATOR.split(stem, maxsplit=1)
    return head[0] if len(head) > 1 else ""


def _sequences(scan: Scan, series: dict[str, str]) -> tuple[dict[str, int], list[str]]:
    """Acquisition order within each series: by acquisition time, else by file order."""
    out: dict[str, int] = {}
    notes = []
    groups: dict[str, list[RecordHeader]] = {}
    for r in scan.records:
        groups.setdefault(series[r.file], []).append(r)
    for name, recs in groups.items():
        if all(r.acquired is not None for r in recs):
            recs = sorted(recs, key=lambda r: (r.acquired, r.file))
        else:
            missing = sum(r.acquired is None for r in recs)
            notes.append(f"series {name or '(blank)'}: {missing} of {len(recs)} records have "
                         "no acquisition time; sequence follows the file names, check it")
        for i, r in enumerate(recs, 1):
            out[r.file] = i
    return out, notes


def manifest_rows(scan: Scan) -> tuple[list[dict[str, str]], list[str]]:
    """The manifest rows (strings; blanks ``""``) and notes on how they were guessed.

    Rows are in series order, then acquisition order.
    """
    series = {r.file: guess_series(r.file) for r in scan.records}
    seq, notes = _sequences(scan, series)
    rows = []
    for r in scan.records:
        f1 = r.out_f1
        rows.append({
            "file": r.file,
            "series": series[r.file],
            "excitation_hz": f"{f1:.10g}" if f1 == f1 and f1 > 0 else "",
            "drive_v": "",
            "direction": "",
            "sequence": str(seq[r.file]),
        })
    order = {s: i for i, s in enumerate(dict.fromkeys(series[r.file] for r in scan.records))}
    rows.sort(key=lambda row: (order[row["series"]], int(row["sequence"])))
    return rows, notes


def manifest_text(rows: list[dict[str, str]]) -> str:
    """``manifest.csv`` of the rows of :func:`manifest_rows`, blanks left empty."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=MANIFEST_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


@dataclass
class _Label:
    """A channel label over all records: how it was recorded, in how many records."""

    label: str
    count: int = 0
    kinds: Counter = field(default_factory=Counter)  # (eu_on, unit) -> records
    quantities: set = field(default_factory=set)

    def describe(self) -> str:
        parts = [f"EU on, {unit}" if on else "EU off (volts)"
                 for (on, unit), _ in self.kinds.most_common()]
        return "; ".join(parts)


def _labels(scan: Scan) -> dict[str, _Label]:
    out: dict[str, _Label] = {}
    for r in scan.records:
        for c in r.channels:
            lab = out.setdefault(c.label, _Label(c.label))
            lab.count += 1
            lab.kinds[(c.eu_on, c.unit if c.eu_on else "Volts")] += 1
            lab.quantities.add(c.quantity)
    return out


def guess_roles(labels: dict[str, _Label]) -> dict[str, str]:
    """role -> label: by the unit's quantity where it is unique, else by label words.

    A role that no single label fits is left out (a blank to fill for the required
    roles).
    """
    roles: dict[str, str] = {}
    for role in ROLES:
        fits = [lab.label for lab in labels.values() if lab.quantities == {role}]
        if len(fits) == 1:
            roles[role] = fits[0]
    taken = set(roles.values())
    for role, words in ROLE_WORDS.items():
        if role in roles:
            continue
        fits = [lab.label for lab in labels.values()
                if lab.label not in taken and "voltage" in lab.quantities
                and any(w in lab.label.lower() for w in words)]
        if len(fits) == 1:
            roles[role] = fits[0]
            taken.add(fits[0])
    return roles


def rig_document(scan: Scan) -> dict:
    """The ``rig.toml`` template as a TOML document (blanks are ``""``)."""
    labels = _labels(scan)
    roles = guess_roles(labels)
    channels = {role: roles.get(role, "") for role in ROLES
                if role in roles or role != "displacement"}
    sens = {role: {"value": "", "unit": ""} for role, label in roles.items()
            if "voltage" in labels[label].quantities}
    doc: dict = {"rig": {"sledge_mass_kg": ""}, "channels": channels}
    if sens:
        doc["sensitivity"] = sens
    return doc


def _comment(text: str) -> str:
    return "\n".join(f"# {line}".rstrip() for line in text.splitlines())


def rig_text(scan: Scan) -> str:
    """``rig.toml`` for the records of ``scan``: a comment header, then the template.

    The template is written with tomli-w (so any label is quoted correctly); the header
    lists the channels found and what each blank asks for.
    """
    import tomli_w

    labels = _labels(scan)
    doc = rig_document(scan)
    role_of = {label: role for role, label in doc["channels"].items() if label}
    n = sum(1 for r in scan.records if not r.error)
    width = max((len(repr(lab)) for lab in labels), default=0)
    lines = [
        f"rig.toml for the records in {scan.folder}, written by fdlab init (fdlab {__version__}).",
        'Fill in every "" below; `fdlab ingest` names every blank still left.',
        f"The campaign format: {FORMAT_DOC}.",
        "",
        f"Channels found in {n} record{'s' if n != 1 else ''} (label, as recorded -> role):",
    ]
    for lab in labels.values():
        role = role_of.get(lab.label)
        need = ", needs [sensitivity]" if role in doc.get("sensitivity", {}) else ""
        lines.append(f"  {lab.label!r:<{width}}  {lab.describe()}, {lab.count} "
                     f"record{'s' if lab.count != 1 else ''} "
                     f"-> {role or '(no role)'}{need}")
    rates = Counter(r.sample_rate for r in scan.records if not r.error)
    lines.append("Sample rates: " + ", ".join(f"{fs:g} Hz ({k})" for fs, k in sorted(rates.items())))
    lines += [
        "",
        "[rig] sledge_mass_kg: the moving mass m of Eq. 18 in kg (sledge + friction head +",
        "  force-cell half).",
        "[channels]: role = channel label; force, acceleration and velocity are required,",
        "  displacement is optional.",
        "[sensitivity]: for each channel recorded with EU off, its units per volt and the",
        '  unit, e.g. value = 9.80665, unit = "m/s^2" (or write it inline:',
        '  acceleration = { value = 9.80665, unit = "m/s^2" }).',
        f"  Known units: {known_units()}.",
    ]
    return _comment("\n".join(lines)) + "\n\n" + tomli_w.dumps(doc)


@dataclass(frozen=True)
class Scaffold:
    """What :func:`scaffold` produced."""

    folder: Path
    rig_toml: str
    manifest_csv: str
    notes: tuple[str, ...]
    written: tuple[Path, ...] = ()


def scaffold(folder: str | os.PathLike, *, write: bool = False) -> Scaffold:
    """Scan ``folder`` and make its ``rig.toml`` and ``manifest.csv``.

    Parameters
    ----------
    folder : path-like
        The folder of record files.
    write : bool
        Write both files beside the records (atomically). Refused when either exists:
        an existing rig.toml or manifest.csv is never overwritten.

    Raises
    ------
    FdlabInputError
        Not a folder, no records, or (with ``write``) a file that already exists.
    """
    folder = Path(folder)
    targets = (folder / RIG_FILE, folder / MANIFEST_FILE)
    if write:
        for path in targets:
            if path.exists():
                raise FdlabInputError(
                    f"{path}: already exists; fdlab init never overwrites it: move it away "
                    "first (without --write, fdlab init only prints both files)")
    scan = scan_folder(folder)
    rows, seq_notes = manifest_rows(scan)
    out = Scaffold(folder, rig_text(scan), manifest_text(rows), scan.notes + tuple(seq_notes))
    if not write:
        return out
    for path, text in zip(targets, (out.rig_toml, out.manifest_csv), strict=True):
        try:
            write_text_atomic(path, text)
        except OSError as exc:
            raise FdlabInputError(f"{path}: cannot be written ({exc.strerror}); fdlab init "
                                  "without --write prints both files instead") from None
    return Scaffold(out.folder, out.rig_toml, out.manifest_csv, out.notes, targets)
