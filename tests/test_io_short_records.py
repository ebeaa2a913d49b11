"""Records shorter than 25 excitation periods are stored by ingest (issue 11): process
decides by its --periods-per-block and rejects a record shorter than one block."""

from __future__ import annotations

import h5py
import pandas as pd
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.io.siglab_write import write_vos


def test_short_record_stored_then_rejected_by_process(tmp_path, rawdata):
    camp = rawdata.make_campaign(tmp_path / "c")
    # 1000 samples at 2560 Hz hold 1000 / 2560 * 14 = 5.47 periods of 14 Hz: 5 whole ones
    v = [x[:1000] for x in rawdata.volts(14.0)]
    write_vos(camp / "B14_002.vos", rawdata.channels(v), rawdata.fs, rawdata.trig, out_f1=14.0)
    run = tmp_path / "run.h5"
    r = CliRunner().invoke(main, ["ingest", str(camp), "-o", str(run), "--no-progress"])
    assert r.exit_code == 0 and "0 refused" in r.output, r.output
    with h5py.File(run) as f:
        assert f["records/B14_002.vos/force"].shape == (1000,)
    for periods, ok in ((25, False), (5, True), (6, False)):
        out = tmp_path / f"out{periods}"
        r = CliRunner().invoke(main, ["process", str(run), "-o", str(out), "-q", "--no-plots",
                                      "--periods-per-block", str(periods)])
        assert r.exit_code == 0, r.output
        row = pd.read_csv(out / "records.csv").set_index("file").loc["B14_002.vos"]
        if ok:
            assert not str(row["status"]).startswith("rejected: too short"), row["status"]
        else:
            assert row["status"] == f"rejected: too short: 5 whole periods < {periods} per block"
