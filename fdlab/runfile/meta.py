"""The campaign metadata of a run file (group ``/campaign`` and the root attributes): one
type for :func:`fdlab.runfile.write_run`, which takes it, and the reader, which gives it
back (``open_run(path).campaign``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CampaignMeta:
    """What the run file records about the campaign.

    The first seven fields are what the ingest knows and :func:`~fdlab.runfile.write_run`
    stores; the others are what the run file itself adds (its fdlab version, creation
    time, format version, number of records and the refusals and warnings of the
    ingest), filled in by the reader and ignored by the writer, which writes its own.
    """

    source_folder: str
    sledge_mass_kg: float
    roles: dict[str, str]
    rig_toml: str
    manifest_csv: str
    strict: bool = False
    #: ``[rig] mode`` of the campaign: ``free-mass`` or ``loop`` (a run file without the
    #: attribute is free-mass)
    mode: str = "free-mass"
    fdlab_version: str = ""
    created_utc: str = ""
    format_version: str = ""
    n_records: int = 0
    refused: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
