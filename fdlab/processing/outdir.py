"""Where ``fdlab process`` writes by default (both modes), without the processing's imports."""

from __future__ import annotations

import os
from pathlib import Path


def default_out_dir(run_path: str | os.PathLike) -> Path:
    """The folder beside the run file, named after it: ``run.h5`` -> ``run.results/``.

    The ``.results`` suffix keeps it apart from the campaign folder, which is often
    named like the run file (``fdlab ingest P -o P.h5``): the default can never be it.
    """
    run_path = Path(run_path)
    return run_path.with_name(run_path.stem + ".results")
