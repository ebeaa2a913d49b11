"""The whole chain on the small synthetic campaign, checked against its ground truth."""

from __future__ import annotations

import hashlib
import json
from types import SimpleNamespace

import h5py
import numpy as np
import pandas as pd
import pytest

from fdlab import theory
from fdlab.atomic import MARKER
from fdlab.cli.process_cmd import DEMO_SCENE as SMALL_SCENE
from fdlab.errors import FdlabInputError
from fdlab.ingest import ingest, plan
from fdlab.processing.pipeline import (
    COLUMNS,
    _flag_reason,
    default_out_dir,
    process_run,
)
from fdlab.processing.record import process_arrays
from fdlab.runfile.results import read_results_table
from fdlab.synth.generate import generate_campaign
from fdlab.synth.scene_file import load_scene
from fdlab.synth.truth import threshold_drive


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    root = tmp_path_factory.mktemp("pipeline")
    generate_campaign(load_scene(SMALL_SCENE), root / "campaign")
    run = root / "run.h5"
    ingest(plan(root / "campaign"), run)
    result = process_run(run)
    truth = pd.read_csv(root / "campaign" / "truth.csv")
    table = result.records.merge(truth, on="file", suffixes=("", "_true"))
    return SimpleNamespace(root=root, run=run, result=result, table=table)


def test_outputs_and_provenance(processed):
    out = processed.result.out_dir
    assert out == default_out_dir(processed.run) == processed.root / "run.results"
    csv = pd.read_csv(out / "records.csv")
    assert list(csv.columns[: len(COLUMNS)]) == list(COLUMNS)
    assert len(csv) == 48 and (csv["status"] == "ok").all()
    h5_table = read_results_table(out / "results.h5")
    pd.testing.assert_frame_equal(h5_table[["file", "regime"]], csv[["file", "regime"]])
    np.testing.assert_allclose(h5_table["Ed_J"], csv["Ed_J"], rtol=1e-8)  # %.9g in the CSV
    sha = hashlib.sha256(processed.run.read_bytes()).hexdigest()
    with h5py.File(out / "results.h5") as h5:
        assert h5.attrs["input_sha256"] == sha
        assert json.loads(h5.attrs["parameters"])["periods_per_block"] == 25
        assert "fdlab" in h5.attrs["provenance"]
    summary = json.loads((out / "threshold.json").read_text())
    assert summary["input"]["sha256"] == sha
    assert len(summary["sweeps"]) == 4  # one series x two frequencies x up/down
    md = (out / "threshold.md").read_text()
    assert "F0\\|thr" in md and "Evidence near the threshold" in md
    # nothing left under a temporary name
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [MARKER]


def test_energy_and_force_amplitude_against_truth(processed):
    t = processed.table
    # the small scene has no bearing damping, so what Eq. 19 measures is the friction
    # energy itself
    np.testing.assert_allclose(t["E_eq19_J"], t["E_d_J"], rtol=1e-12)
    # the issue asks 2 % for E_d and 1 % for F0; measured: 0.07 % and 0.07 %
    np.testing.assert_allclose(t["Ed_J"], t["E_d_J"], rtol=0.02)
    np.testing.assert_allclose(t["F0_N"], t["F0_N_true"], rtol=0.01)
    assert (t["Ed_J"] / t["E_d_J"] - 1).abs().max() < 2e-3
    # the friction force read while sliding fast is Fd for Coulomb friction; 1 %
    np.testing.assert_allclose(t["friction_N_direct"], t["Fd_N"], rtol=0.01)


def _sweeps(t):
    yield from t.groupby(["series", "excitation_hz", "direction"])


def test_regime_right_away_from_the_transition(processed):
    for _, sw in _sweeps(processed.table):
        sw = sw.sort_values("drive_v").reset_index(drop=True)
        sliding = (sw["regime_true"] == "continuous").to_numpy()
        k = int(np.argmax(sliding))  # first truly continuous record in drive order
        assert sliding[k:].all() and not sliding[:k].any()
        far = np.abs(np.arange(len(sw)) - (k - 0.5)) > 1.0  # more than one step away
        assert (sw.loc[far, "regime"] == sw.loc[far, "regime_true"]).all()


def test_threshold_and_optimum_against_truth(processed):
    summary = processed.result.summary
    t = processed.table
    scene = load_scene(SMALL_SCENE)
    laws = {s.name: s.law for s in scene.series}
    for sweep in summary["sweeps"]:
        assert sweep["status"] == "transition"
        sel = t[(t["series"] == sweep["series"]) & (t["excitation_hz"] == sweep["excitation_hz"])
                & (t["direction"] == sweep["direction"])].sort_values("F0_N_true")
        # the truth: where the simulated rig's stick fraction reaches 0, by bisection on
        # the drive level with the simulator (fdlab.synth.truth.threshold_drive, which
        # also measures F0 there by Eq. 20 on the noise-free force cell), between the
        # sweep's last sticking and first sliding levels; the issue asks 0.5 % (measured
        # at most 0.31 % on this campaign; the old estimate through the nearest record
        # alone was 0.57 % off)
        stick = sel.loc[sel["stick_fraction_true"] > 0, "drive_v"].max()
        slide = sel.loc[(sel["stick_fraction_true"] == 0) & (sel["drive_v"] > stick),
                        "drive_v"].min()
        true = threshold_drive(scene.rig, laws[sweep["series"]], sweep["excitation_hz"],
                               stick, slide)["F0_N"]
        assert abs(sweep["F0_threshold"] / true - 1) < 0.005
        assert sweep["F0_threshold_lo_N"] <= true <= sweep["F0_threshold_hi_N"]
        assert sweep["F0_low"] <= sweep["F0_threshold"] <= sweep["F0_high"]
        opt = sweep["optimum"]
        # the paper's own criterion: within 10 % of Eqs. 8 and 9 (measured < 2 %)
        assert abs(opt["e_d_max"] / theory.ED_MAX - 1) < 0.10
        assert abs(opt["f_r_opt"] / theory.F_OPT - 1) < 0.10
        assert abs(opt["e_d_max_error_pct"] - 100 * (opt["e_d_max"] / theory.ED_MAX - 1)) < 1e-9
    # Eq. 21 and Eq. 10 in the table
    ok = t[t["f_r_scaling"] == "threshold"]
    assert len(ok) == len(t)
    sw = summary["sweeps"][0]
    rows = t[(t["excitation_hz"] == sw["excitation_hz"]) & (t["direction"] == sw["direction"])]
    np.testing.assert_allclose(rows["f_r"], sw["friction_N"] / rows["F0_N"], rtol=1e-12)
    w = 2 * np.pi * t["excitation_hz"]
    m = summary["parameters"]["sledge_mass_kg"]
    np.testing.assert_allclose(t["e_d"], m * w**2 * t["Ed_J"] / t["F0_N"] ** 2, rtol=1e-12)


def test_phase_at_the_optimum_is_read_at_the_interpolated_optimum(processed):
    # issue 12: the friction phase at the e_d maximum comes from the neighbouring records
    # at the fitted f_r opt, not from the record with the largest e_d. Recomputed here
    # from records.csv: the five records around the largest e_d in f_r, a straight line
    # through their phases, evaluated at the summary's f_r_opt
    t = processed.table
    checked = 0
    for sweep in processed.result.summary["sweeps"]:
        opt = sweep["optimum"]
        if not opt["method"].startswith("interpolated"):
            continue
        sel = t[(t["series"] == sweep["series"]) & (t["excitation_hz"] == sweep["excitation_hz"])
                & (t["direction"] == sweep["direction"])].sort_values("f_r")
        f, e, ph = (sel[c].to_numpy(float) for c in ("f_r", "e_d", "phase_friction_rad"))
        k = int(np.argmax(e))
        near = slice(max(0, k - 2), k + 3)
        line = np.polyfit(f[near], ph[near], 1)
        assert opt["f_r_opt"] != f[k]
        np.testing.assert_allclose(opt["phase_friction_at_max_rad"],
                                   np.polyval(line, opt["f_r_opt"]), rtol=1e-9)
        checked += 1
    assert checked >= 2


def test_short_record_and_flagged_record_are_rejected_with_reason():
    fs, f = 1280.0, 13.0
    t = np.arange(int(10 * fs / f)) / fs  # 10 periods < 25 per block
    x = np.sin(2 * np.pi * f * t)
    res = process_arrays(x, x, x, None, fs, 0.0, f, 1.0, meta={"file": "short.vos"})
    assert res.row["status"].startswith("rejected: too short: 9 whole periods < 25")
    assert [d.reason for d in res.drops] == [res.row["status"]] and res.snippet is None
    assert (res.drops[0].code, res.drops[0].detail) == ("too short", "9 whole periods < 25 per block")
    rec = SimpleNamespace(file="f.vos", overload={"force": False, "velocity": True},
                          clipped={"force": True, "velocity": False})
    drop = _flag_reason(rec)
    assert drop.reason.startswith("rejected: overload/clipping: on force, velocity")
    assert (drop.file, drop.code) == ("f.vos", "overload/clipping")
    assert _flag_reason(SimpleNamespace(overload={"force": False}, clipped={"force": False})) is None


def test_bad_input_is_a_clear_error(tmp_path):
    with pytest.raises(FdlabInputError, match="nothere.h5: no such run file"):
        process_run(tmp_path / "nothere.h5")
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    with pytest.raises(FdlabInputError, match="junk.h5"):
        process_run(junk, tmp_path / "out")
    assert junk.read_text() == "not hdf5"  # inputs are never modified


def test_rows_kept_in_chunks_give_the_same_tables(processed, tmp_path, monkeypatch):
    """Result rows are turned into a table every TABLE_CHUNK_ROWS rows (memory: ~0.4 KB
    per record instead of a ~3 KB dict); chunks of 5 rows must give the same records.csv
    and threshold report as one chunk."""
    import fdlab.processing.pipeline as pipeline

    monkeypatch.setattr(pipeline, "TABLE_CHUNK_ROWS", 5)
    again = process_run(processed.run, tmp_path / "out")
    before = (processed.result.out_dir / "records.csv").read_bytes()
    assert (tmp_path / "out" / "records.csv").read_bytes() == before
    pd.testing.assert_frame_equal(again.records, processed.result.records)
    a, b = again.summary["sweeps"], processed.result.summary["sweeps"]
    assert json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def test_nan_samples_in_a_run_file_reject_the_record(processed, tmp_path):
    """ingest refuses NaN/Inf, but a run file edited or written elsewhere may carry them:
    the record is rejected with its reason (not processed into NaN energies or a wrong
    regime), the others are processed, and the input file is not modified."""
    import shutil

    run = tmp_path / "run.h5"
    shutil.copy(processed.run, run)
    with h5py.File(run, "r+") as f:
        group = f["records"] if "records" in f else f
        name = sorted(group.keys())[0]
        data = group[name]["acceleration"][...]
        data[4000] = np.nan
        group[name]["acceleration"][...] = data
    digest = hashlib.sha256(run.read_bytes()).hexdigest()
    result = process_run(run, tmp_path / "out")
    row = result.records.set_index("file").loc[name]
    assert row["status"].startswith(
        "rejected: nonfinite_samples:acceleration: 1 NaN/Inf sample(s); the first at index 4000")
    assert (result.records["status"] == "ok").sum() == len(result.records) - 1
    assert hashlib.sha256(run.read_bytes()).hexdigest() == digest
