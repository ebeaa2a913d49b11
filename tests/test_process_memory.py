"""What ``fdlab process`` keeps per record, so that its memory stays flat in campaign size.

Peak memory of a long campaign is the fixed cost (imports, one batch of records being
processed) plus what is kept per record. ``scripts/bench_process.py --records
100,1000,5000,20000`` measures the whole command's peak RSS and its slope (target <= 5 KB
per record); these tests catch, in seconds, the return of per-record growth on the Python
side (traced by ``tracemalloc``, which also counts numpy's arrays): one result row per
record is all the processing may keep while it streams, and the reader keeps only the
record names. HDF5's own memory is bounded by the metadata cache (``test_h5cache.py``).
"""

from __future__ import annotations

import gc
import importlib.util
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import fdlab.processing.pipeline as pipeline
from fdlab.processing import process_run
from fdlab.runfile import open_run

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
#: records of the test campaign: 4 chunks of CHUNK rows
N_RECORDS = 128
CHUNK = 32
#: 1024 Hz x 2200 samples: 25 periods of 13-17 Hz fit (one block), 2 ms per record
FS, N_SAMPLES = 1024.0, 2200


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """A run file of the benchmark's closed-form Coulomb records (the same mix of
    frequencies, drive levels and sweeps as ``bench_process.py`` measures)."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        spec = importlib.util.spec_from_file_location("bench_process_under_test",
                                                      SCRIPTS / "bench_process.py")
        bench = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(bench)
    finally:
        sys.path.remove(str(SCRIPTS))
    path = tmp_path_factory.mktemp("memory") / "run.h5"
    bench.make_run(path, N_RECORDS, N_SAMPLES, fs=FS)
    return path


def _traced() -> int:
    gc.collect()
    return tracemalloc.get_traced_memory()[0]


def test_processing_keeps_one_row_per_record(campaign, tmp_path, monkeypatch):
    """Traced memory grows by less than 1.2 KB per record from one CHUNK of rows to the
    next (the median of the three steps; one step can be a cache filling): the table row
    a record keeps is ~0.7 KB in chunks of 32 rows (measured; ~0.5 KB of numbers, file name and
    pointers, the rest the fixed cost of a 32-row table, 8x less in the pipeline's chunks
    of 256). Rows kept as the dicts they are made as cost ~3 KB each, rows tabled through
    pandas' list-of-dicts path ~1.6 KB (its text columns are views of an object array of
    every cell), a snippet kept for the plots ~4 KB (156 samples x 6 columns x 4 bytes).

    Measured as each chunk of rows becomes a table, when the state is the same each time
    (CHUNK rows, the records of one batch, the snippet buffer just written, the caches
    of phase tables emptied), so that a step is only what a chunk's records left behind.
    """
    import fdlab.processing.blocks as blocks

    monkeypatch.setattr(pipeline, "TABLE_CHUNK_ROWS", CHUNK)
    monkeypatch.setattr(pipeline, "SNIPPET_FLUSH_ROWS", 1)
    tabled = pipeline._row_table
    at: list[int] = []

    def measured(rows):
        blocks._cached_phase_table.cache_clear()
        blocks._span_weighted_phase.cache_clear()
        at.append(_traced())
        return tabled(rows)

    monkeypatch.setattr(pipeline, "_row_table", measured)
    tracemalloc.start()
    try:
        result = process_run(campaign, tmp_path / "out")
    finally:
        tracemalloc.stop()
    assert (result.records["status"] == "ok").all()  # every record went the whole way
    steps = np.diff(at[:N_RECORDS // CHUNK]) / CHUNK  # at[k]: k + 1 chunks of rows made
    assert len(steps) == 3 and np.median(steps) < 1200, f"bytes kept per record: {steps}"


def test_reader_keeps_only_the_names(campaign):
    """While the records are read one at a time, the reader holds less than 0.3 KB per
    record of the campaign (its name in manifest order, ~80 bytes), whatever it read to
    check them first; the fields of every record kept as read cost ~0.6 KB each."""
    with open_run(campaign) as run:
        for _ in run.iter_records():  # the reader's caches of types filled
            pass
        tracemalloc.start()
        try:
            before = _traced()
            records = run.iter_records()
            rec = next(records)
            held = _traced() - before
        finally:
            tracemalloc.stop()
        samples = sum(x.nbytes for x in (rec.force, rec.acceleration, rec.velocity,
                                         rec.displacement))
        records.close()
    per_record = (held - samples) / N_RECORDS
    assert per_record < 300, f"{per_record:.0f} bytes held per record of the campaign"
