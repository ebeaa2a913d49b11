"""A bounded HDF5 metadata cache for files with many groups.

HDF5's adaptive metadata cache grows with the number of objects touched (object headers,
B-tree and heap nodes of the groups): through h5py's defaults, reading every record of a
run file once cost about 30 KB of resident memory per record, which the process keeps
(HDF5 reuses it, but never returns it). fdlab reads and writes run files and results
files one record at a time, front to back, so a large cache buys nothing: each object
header is needed once. Bounding the cache at 2 MiB keeps the peak memory independent of
the number of records (measured by ``scripts/bench_process.py --records ...``) at no
measurable cost in time.
"""

from __future__ import annotations

import h5py

METADATA_CACHE_BYTES = 2 * 2**20
"""Upper bound of a file's metadata cache (HDF5's default maximum is 32 MiB)."""


def bound_metadata_cache(h5: h5py.File, max_bytes: int = METADATA_CACHE_BYTES) -> h5py.File:
    """Resize the open file's metadata cache to at most ``max_bytes``; returns ``h5``."""
    cfg = h5.id.get_mdc_config()
    start = min(2**20, max_bytes)
    cfg.set_initial_size = True
    cfg.initial_size = start
    cfg.min_size = start
    cfg.max_size = max_bytes
    h5.id.set_mdc_config(cfg)
    return h5
