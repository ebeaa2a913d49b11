"""The bounded HDF5 metadata cache of the run file, as read and as written.

Unbounded (HDF5's adaptive default), the cache of a run file read front to back grew by
about 30 KB of resident memory per record (measured: 158 MB over 5,000 records; 0 MB
with the bound), so peak memory of ``fdlab process`` grew with the campaign. These tests
check that every file fdlab opens record by record gets the bound; the memory itself is
measured by ``scripts/bench_process.py --records 100,1000,5000,20000``.
"""

from __future__ import annotations

import h5py

from fdlab.runfile import open_run
from fdlab.runfile.h5cache import METADATA_CACHE_BYTES, bound_metadata_cache


def test_bound_sets_the_maximum(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as f:
        default = f.id.get_mdc_config().max_size
        bound_metadata_cache(f)
        cfg = f.id.get_mdc_config()
    # HDF5's default maximum is 32 MiB: the bound must be below it to change anything
    assert METADATA_CACHE_BYTES < default
    assert cfg.max_size == METADATA_CACHE_BYTES
    assert cfg.min_size <= cfg.max_size


def test_run_file_is_read_with_the_bound(reliability_run):
    with open_run(reliability_run) as run:
        assert run._f.id.get_mdc_config().max_size == METADATA_CACHE_BYTES
        assert sum(1 for _ in run.iter_records()) == 8  # still reads every record
