"""Ingest a campaign folder into one run file (library behind ``fdlab ingest``).

Each listed record is read, mapped to roles, checked against its manifest row and
written to the run file before the next is read. A record that fails a check is
refused (named, with the reason, in the summary and in ``/campaign/refused``); a
record with overload or clipping is kept and flagged, or refused with ``strict``.
The source folder is only read.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from fdlab.atomic import OutputLock, check_free_space, check_target
from fdlab.campaign import Campaign, assign_roles, check_against_manifest, open_campaign
from fdlab.errors import FdlabInputError
from fdlab.io import read_record
from fdlab.runfile import CampaignMeta, RecordEntry, write_run

#: records stored as decimal text (about 2.5x the size of their float64 samples)
TEXT_EXTENSIONS = (".txt", ".csv", ".tsv")


@dataclass
class IngestReport:
    """Outcome of :func:`ingest`.

    ``refused`` and ``problems`` are one line each; ``ok`` is False when anything was
    refused (the CLI exits non-zero).
    """

    output: Path
    n_records: int = 0
    channels: dict[str, str] = field(default_factory=dict)
    series: list[str] = field(default_factory=list)
    frequencies: list[float] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: False when refusals kept an existing run file (see ``partial`` of :func:`ingest`)
    written: bool = False

    @property
    def ok(self) -> bool:
        return not self.refused


def _flags(entry: RecordEntry) -> list[str]:
    out = []
    for role, ch in entry.roles.items():
        if ch.overload:
            out.append(f"{entry.record.source}: channel {ch.label!r} ({role}): overload flag "
                       "set by the analyzer")
        if ch.clipping.clipped:
            out.append(f"{entry.record.source}: channel {ch.label!r} ({role}): clipped, "
                       f"{ch.clipping.samples} samples in {ch.clipping.runs} runs at the range "
                       f"limit ({ch.clipping.method})")
    return out


def plan(folder: str | os.PathLike, format: str | None = None) -> Campaign:
    """Open and cross-check the campaign (raises FdlabInputError for campaign-level faults);
    ``format`` reads every record as that registered format instead of sniffing each."""
    return open_campaign(folder, format)


def ingest(
    folder: str | os.PathLike | Campaign,
    output: str | os.PathLike,
    *,
    strict: bool = False,
    partial: bool = False,
    on_record: Callable[[str], None] | None = None,
    format: str | None = None,
) -> IngestReport:
    """Read a campaign folder and write ``output`` (a run file).

    Parameters
    ----------
    folder : path-like or Campaign
        The campaign folder (or the result of :func:`plan`).
    output : path-like
        Run file to write; must not be inside the campaign folder.
    strict : bool
        Refuse records with overload or clipping instead of keeping them flagged.
    partial : bool
        When records are refused and ``output`` exists already, replace it anyway with
        the records that passed. Without it the existing run file is kept untouched
        (a new one is still written where there was none).
    on_record : callable or None
        Called with each file name once it has been handled (for progress bars).
    format : str or None
        Read every record as this registered format (:func:`fdlab.io.formats`); None
        sniffs each file's format from its content.

    Raises
    ------
    FdlabInputError
        Campaign-level faults (rig.toml, manifest.csv, output inside the folder) and
        when no record at all could be stored; then no run file is written.
    """
    campaign = folder if isinstance(folder, Campaign) else open_campaign(folder, format)
    output = Path(output)
    src = campaign.folder.resolve()
    if output.is_dir():
        raise FdlabInputError(f"{output}: is a folder; -o names the run file to write, e.g. {output / 'run.h5'}")
    out_dir = output.parent.resolve()
    check_target(output, [campaign.folder / row.file for row in campaign.present]
                 + [campaign.rig.path], what="run file")
    if not out_dir.is_dir():
        raise FdlabInputError(f"{output}: output folder {out_dir} does not exist")
    report = IngestReport(output=output, channels=dict(campaign.rig.roles),
                          refused=list(campaign.problems), notes=list(campaign.notes))
    rig = campaign.rig

    def entries() -> Iterator[RecordEntry]:
        for row in campaign.present:
            path = campaign.folder / row.file
            try:
                record = read_record(path, format, **rig.reader_options)
                roles = assign_roles(record, rig)
                check_against_manifest(record, row)
                used = {c.label for c in roles.values()}
                entry = RecordEntry(record, row, roles,
                                    tuple(c for c in record.channels if c.label not in used))
                flags = _flags(entry)
                if flags and strict:
                    report.refused.extend(f"{f} (refused: --strict)" for f in flags)
                    continue
                report.warnings.extend(flags)
            except FdlabInputError as exc:
                report.refused.append(str(exc))
                continue
            finally:
                if on_record is not None:
                    on_record(row.file)
            report.n_records += 1
            if row.series not in report.series:
                report.series.append(row.series)
            if row.excitation_hz not in report.frequencies:
                report.frequencies.append(row.excitation_hz)
            yield entry

    meta = CampaignMeta(
        source_folder=str(src), sledge_mass_kg=rig.mass_kg, roles=dict(rig.roles),
        rig_toml=rig.text, manifest_csv=campaign.manifest.text, strict=strict,
        mode=rig.mode,
    )
    existed = output.exists()
    # the run file holds every sample as float64, about the size of the binary records
    # (a text record is ~2.5x its samples' size: counted at 1/2); the previous file is
    # kept until the rename, so the new one needs its own room
    sizes = [(campaign.folder / row.file).stat().st_size * (0.5 if row.file.lower().endswith(
        TEXT_EXTENSIONS) else 1.0) for row in campaign.present
        if (campaign.folder / row.file).is_file()]
    check_free_space(output, int(sum(sizes) * 1.05), "run file")

    def commit() -> bool:
        # a run with refused records never replaces a good run file, unless asked to
        return report.ok or partial or not existed

    try:
        with OutputLock(output):
            report.written = write_run(output, meta, entries(), refused=report.refused,
                                       warnings=report.warnings, commit=commit).written
    except FdlabInputError:
        if report.n_records or not report.refused:
            raise
        raise FdlabInputError(
            f"{src}: no record could be stored, {len(report.refused)} refused (first: "
            f"{report.refused[0]}); no run file written"
        ) from None
    return report
