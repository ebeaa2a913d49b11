"""Issue 15 section 2: CSV/TSV records (a header row of ``<label> (<unit>)`` columns),
written here with the csv module, not by fdlab; and an ingest of a campaign that mixes
SigLab records with a CSV one."""

from __future__ import annotations

import csv

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.errors import FdlabInputError
from fdlab.io import read_record, resolve
from fdlab.io.csv_table import is_csv

FS = 2000.0
N = 400


def _signals():
    t = (np.arange(N) - 10) / FS
    return t, 12.5 * np.sin(2 * np.pi * 20 * t), 0.8 * np.cos(2 * np.pi * 20 * t)


def r(x) -> str:
    """A double written so that it reads back exactly."""
    return repr(float(x))


def _write(path, header, rows, delimiter=","):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, delimiter=delimiter)
        w.writerow(header)
        w.writerows(rows)
    return path


def test_csv_with_time_column_is_read_in_si(tmp_path):
    t, force, disp_mm = _signals()
    p = _write(tmp_path / "r.csv", ["Time (s)", "Load (kN)", "Disp (mm)"],
               [(f"{a:.7f}", r(b / 1e3), r(c)) for a, b, c in zip(t, force, disp_mm, strict=True)])
    assert is_csv(p) and resolve(p).name == "csv"
    rec = read_record(p)
    # the time column is written to 1e-7 s = 2e-4 sample periods: the fitted rate is
    # within 1e-9 relative of 2 kHz and the first sample lands on sample -10
    assert rec.sample_rate == pytest.approx(FS, rel=1e-9) and rec.trig_delay == -10
    load, disp = rec.channels
    assert [c.label for c in rec.channels] == ["Load", "Disp"]
    assert (load.quantity, load.source_unit, disp.quantity) == ("force", "kN", "displacement")
    # r() round-trips a double; kN -> N and mm -> m by the unit definitions
    np.testing.assert_allclose(load.data, force, rtol=1e-15)
    np.testing.assert_allclose(disp.data, disp_mm * 1e-3, rtol=1e-15)


def test_tsv_without_time_column_takes_the_rate_from_rig_toml(tmp_path):
    _, force, disp_mm = _signals()
    p = _write(tmp_path / "r.tsv", ["F (N)", "x (um)", "Drive (V)"],
               [(r(a), r(b * 1e3), "0.5") for a, b in zip(force, disp_mm, strict=True)], "\t")
    with pytest.raises(FdlabInputError, match=r"r\.tsv: line 1: no time column.*"
                                              r"\[csv\] sample_rate_hz"):
        read_record(p)
    rec = read_record(p, sample_rate=FS)
    assert rec.sample_rate == FS and rec.trig_delay == 0
    assert rec.channels[2].quantity == "voltage" and rec.channels[2].sensitivity_source == "none"
    np.testing.assert_allclose(rec.channels[1].data, disp_mm * 1e-3, rtol=1e-15)


def test_rate_in_rig_toml_must_agree_with_the_time_column(tmp_path):
    t, force, _ = _signals()
    p = _write(tmp_path / "r.csv", ["t (ms)", "F (N)"],
               [(r(a * 1e3), r(b)) for a, b in zip(t, force, strict=True)])
    assert read_record(p, sample_rate=FS).sample_rate == pytest.approx(FS, rel=1e-12)
    with pytest.raises(FdlabInputError, match="sampled at 2000 Hz but rig.toml"):
        read_record(p, sample_rate=2500.0)


def test_campaign_mixing_siglab_and_csv_is_ingested(tmp_path, rawdata):
    """The done-when of issue 15: ``fdlab ingest`` reads a campaign of SigLab records and
    a CSV record; the CSV's samples arrive in the run file in SI."""
    camp = rawdata.make_campaign(tmp_path / "c", formats=("vos5", "txt"), freqs=(13.0, 14.0))
    volts = rawdata.volts(15.0)
    si = [v * k for v, k in zip(volts, rawdata.si_per_volt, strict=True)]
    t = (rawdata.trig + np.arange(rawdata.n)) / rawdata.fs
    units = (1.0, 1 / 9.80665, 1e3, 1e6)  # SI -> N, g, mm/s, um
    _write(camp / "B15_003.csv", ["Time (s)", "Force (N)", "Accel (g)", "LDV vel (mm/s)",
                                  "LDV disp (um)"],
           [(r(row[0]), *(r(x * u) for x, u in zip(row[1:], units, strict=True)))
            for row in zip(t, *si, strict=True)])
    with open(camp / "manifest.csv", "a") as fh:
        fh.write("B15_003.csv,B,15,0.07,down,3\n")
    out = tmp_path / "run.h5"
    res = CliRunner().invoke(main, ["ingest", str(camp), "-o", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "3 records" in res.output
    with h5py.File(out) as f:
        g = f["records/B15_003.csv"]
        assert g.attrs["record"]["source_format"] in ("csv", b"csv")
        # x * u / u is within an ulp or two of x
        np.testing.assert_allclose(g["velocity"][()], si[2], rtol=1e-14)
        np.testing.assert_allclose(g["acceleration"][()], si[1], rtol=1e-14)
        assert sorted(f["records"]) == ["B13_001.vos", "B14_002.txt", "B15_003.csv"]


def test_unlisted_csv_files_are_notes_but_unlisted_csv_records_are_refused(tmp_path, rawdata):
    camp = rawdata.make_campaign(tmp_path / "c", formats=("vos5",), freqs=(13.0,))
    (camp / "truth.csv").write_text("file,E_d_J\nB13_001.vos,0.1\n")
    _write(camp / "extra.csv", ["Time (s)", "Force (N)"], [("0", "1"), ("0.001", "2")])
    out = tmp_path / "run.h5"
    res = CliRunner().invoke(main, ["ingest", str(camp), "-o", str(out), "--no-progress"])
    assert res.exit_code == 1
    assert "extra.csv: record file on disk but not listed" in res.output
    assert "truth.csv: not a record file, ignored" in res.output
