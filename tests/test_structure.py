"""Module structure: the plots leave the user's matplotlib backend alone, the pipeline and
the plots do not import each other, and ``fdlab.processing`` imports its entry points
lazily (issue 12, section 4)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap


def _python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (this checkout first on the path)."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=dict(os.environ),
                          capture_output=True, text=True, timeout=120)


def test_plots_keep_the_users_backend(tmp_path):
    """A notebook's backend (here svg, set before the import) is still the backend after
    importing every plot module and drawing a figure to a file; pyplot is never imported."""
    res = _python(f"""
        import sys
        import matplotlib
        matplotlib.use("svg")
        import pandas as pd
        import importlib
        import pkgutil
        import fdlab.plots
        for m in pkgutil.iter_modules(fdlab.plots.__path__):  # every plot module
            importlib.import_module("fdlab.plots." + m.name)
        import fdlab.plots.curve_plot as curve
        import fdlab.plots.process_plots  # noqa: F401
        assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
        table = pd.DataFrame({{"f_r": [0.2, 0.5, 0.9], "e_d": [0.6, 1.2, 0.9],
                              "regime": ["continuous", "continuous", "stick-slip"]}})
        path = curve.plot_curve(table, {str(tmp_path / "c.png")!r})
        assert open(path, "rb").read(8) == b"\\x89PNG\\r\\n\\x1a\\n"
        assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
        assert "matplotlib.pyplot" not in sys.modules
        print("ok")
    """)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def test_pipeline_and_plots_are_independent():
    """The pipeline imports no plot module, the plots no pipeline module."""
    res = _python("""
        import sys
        import fdlab.processing.pipeline  # noqa: F401
        assert not [m for m in sys.modules if m.startswith("fdlab.plots")]
        assert "matplotlib" not in sys.modules
        for m in [m for m in sys.modules if m.startswith("fdlab")]:
            del sys.modules[m]
        import fdlab.plots.process_plots  # noqa: F401
        assert "fdlab.processing.pipeline" not in sys.modules
        print("ok")
    """)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def test_process_run_from_the_package_lazily():
    """``from fdlab.processing import process_run`` is the pipeline's function, and
    importing ``fdlab.processing`` alone loads neither the pipeline nor pandas."""
    res = _python("""
        import sys
        import fdlab.processing
        assert "fdlab.processing.pipeline" not in sys.modules and "pandas" not in sys.modules
        from fdlab.processing import ProcessParams, process_run
        from fdlab.processing.pipeline import process_run as direct
        from fdlab.processing.record import ProcessParams as params
        assert process_run is direct and ProcessParams is params
        print("ok")
    """)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def _small_run(path):
    """A run file of two records of 40 periods of a sine on every channel, and its
    campaign metadata."""
    from pathlib import Path

    import numpy as np

    from fdlab.campaign import ManifestRow
    from fdlab.record import Channel, Record
    from fdlab.runfile import CampaignMeta, RecordEntry, write_run

    fs, f, roles = 2560.0, 16.0, ("force", "acceleration", "velocity")
    t = np.arange(int(40 * fs / f)) / fs

    def entries():
        for i in range(2):
            chans = {role: Channel(role, k + 1, (1 + i) * np.sin(2 * np.pi * f * t + k), role,
                                   "N", True, 1.0, 1.0, 10.0, False)
                     for k, role in enumerate(roles)}
            rec = Record(Path(f"r{i}.vos"), "vos", fs, 0, tuple(chans.values()), "0" * 64)
            yield RecordEntry(rec, ManifestRow(f"r{i}.vos", "A", f, 0.1 + i, "up", i + 1, i,
                                               i + 2), chans)

    meta = CampaignMeta(source_folder="t", sledge_mass_kg=1.32, roles={r: r for r in roles},
                        rig_toml="[rig]\n", manifest_csv="file\n", strict=True)
    write_run(path, meta, entries())
    return meta


def test_one_campaign_type_for_writer_and_reader(tmp_path):
    """The reader gives back the writer's CampaignMeta, with the fields the file adds."""
    import dataclasses

    from fdlab import __version__
    from fdlab.runfile import open_run
    from fdlab.runfile.schema import format_version

    meta = _small_run(tmp_path / "run.h5")
    with open_run(tmp_path / "run.h5") as run:
        got = run.campaign
    assert got == dataclasses.replace(meta, fdlab_version=__version__,
                                      created_utc=got.created_utc,
                                      format_version=format_version(), n_records=2)


def test_reader_records_go_to_the_processing_as_they_are(tmp_path):
    """process_batch takes the reader's records as they are; the row of each is what
    process_arrays gives for the same samples and manifest fields (one record per call:
    a batch of several may differ in the last bit, its matrix products are summed in
    another order)."""
    import numpy as np

    from fdlab.processing.record import process_arrays, process_batch
    from fdlab.record import Record, RunRecord
    from fdlab.runfile import open_run

    meta = _small_run(tmp_path / "run.h5")
    with open_run(tmp_path / "run.h5") as run:
        recs = list(run.iter_records())
    # one record type: what the file readers return is what the run-file reader yields
    assert RunRecord is Record and all(type(r) is Record for r in recs)
    for i, rec in enumerate(recs):  # the writer's sines by role, under the rig's labels
        assert rec.roles == meta.roles and rec.file == f"r{i}.vos" and rec.drive_v == 0.1 + i
        t = rec.time()
        np.testing.assert_array_equal(rec.velocity, (1 + i) * np.sin(2 * np.pi * 16.0 * t + 2))
        assert rec.t0 == 0.0 and rec.flagged is False
    rows = [process_batch([rec], 1.32)[0].row for rec in recs]
    for rec, row in zip(recs, rows, strict=True):
        alone = process_arrays(rec.force, rec.acceleration, rec.velocity, None, rec.sample_rate,
                               rec.t0, rec.excitation_hz, 1.32, meta=rec.meta).row
        assert row["status"] == "ok" and row["file"] == rec.file and row["drive_v"] == rec.drive_v
        assert row.keys() == alone.keys()
        assert all(row[k] == alone[k] or row[k] != row[k] and alone[k] != alone[k] for k in row)


def test_drop_log_entries_carry_code_and_detail():
    """A block whose force amplitude grows is dropped with the block code ``transient`` and
    the change in the detail; a record whose every block grows is rejected as ``no steady
    block`` after its block entries; unknown codes are refused."""
    import numpy as np
    import pytest

    from fdlab.processing.record import process_arrays
    from fdlab.processing.status import Drop

    fs, f = 2560.0, 16.0
    t = np.arange(int(60 * fs / f)) / fs  # 60 periods: two blocks of 25
    w = 2 * np.pi * f

    def run(amplitude):
        x = amplitude * np.sin(w * t)
        return process_arrays(x, -w * w * x, w * amplitude * np.cos(w * t), None, fs, 0.0, f,
                              1.0, meta={"file": "g.vos"})

    # +50 % over the first 30 periods, then constant: the first block grows, the last not
    res = run(np.minimum(1.0 + 0.5 * t * f / 30, 1.5))
    blocks = [d for d in res.drops if d.block is not None]
    assert [(d.file, d.code, d.block) for d in blocks] == [("g.vos", "transient", 0)]
    assert blocks[0].reason == f"block 0: transient: {blocks[0].detail}"
    assert blocks[0].detail.startswith("force amplitude changes by +") and res.row["n_blocks"] == 1
    # growing all the time: both blocks dropped, then the record
    res = run(1.0 + t * f / 30)
    assert [(d.code, d.block) for d in res.drops] == [("transient", 0), ("transient", 1),
                                                      ("no steady block", None)]
    assert res.row["status"] == res.drops[-1].status == "rejected: no steady block"
    with pytest.raises(KeyError):
        Drop("g.vos", "transient")  # a block code for a whole record
    with pytest.raises(KeyError):
        Drop("g.vos", "too short", block=0)  # a record code for a block
