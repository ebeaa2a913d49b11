"""The HDF5 run file ``run.h5``: writer, streaming reader and validator.

Layout: ``raw_data_schema/run_file.schema.json`` (loaded by both writer and
validator) and ``raw_data_schema/README.md``.
"""

from fdlab.record import RunRecord
from fdlab.runfile.meta import CampaignMeta
from fdlab.runfile.reader import RunFile, open_run
from fdlab.runfile.schema import describe, load_schema
from fdlab.runfile.validate import validate_run
from fdlab.runfile.writer import RecordEntry, RunSummary, write_run

__all__ = [
    "CampaignMeta", "RecordEntry", "RunFile", "RunRecord", "RunSummary",
    "describe", "load_schema", "open_run", "validate_run", "write_run",
]
