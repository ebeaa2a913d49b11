"""Records that are not measurements never get status ok (issue 10, item 6), and the
report reads and writes strict JSON (item 12).

Each case changes one record of a small synthetic run file the way a broken rig or a
hand edit would, runs ``fdlab process`` and checks that this record is rejected with its
status code while the seven others stay ok, that no ok record has a non-finite quantity
and that the rejected record takes no part in its sweep (threshold and maximum).
"""

from __future__ import annotations

import io
import json
import shutil

import h5py
import numpy as np
import pandas as pd
import pytest

from fdlab.processing.plausibility import check_records
from fdlab.processing.status import FINITE_WHEN_OK, Drop, status_code
from fdlab.processing.threshold import measured_optimum
from fdlab.runfile.results import read_drop_log
from fdlab.theory import ED_MAX, F_OPT


def _scale(role: str, factor: float, offset: float = 0.0):
    def change(g):
        g[role][...] = g[role][()] * factor + offset
    return change


def _noise(role: str, sigma: float):
    def change(g):
        g[role][...] = np.random.default_rng(1).normal(0.0, sigma, g[role].shape)
    return change


#: what is done to the first record -> its expected status
CASES = {
    # a dead force channel gave F0 = 0, e_d = -inf, status ok
    "dead force (zeros)": (_scale("force", 0.0), "rejected: no_signal:force"),
    "force stuck at a constant": (_scale("force", 0.0, 0.25), "rejected: no_signal:force"),
    "dead velocity": (_scale("velocity", 0.0), "rejected: no_signal:velocity"),
    "dead acceleration": (_scale("acceleration", 0.0, 0.01), "rejected: no_signal:acceleration"),
    # an unplugged LDV: noise of 1 um/s while the accelerometer sees ~0.2 m/s^2 x 1/w
    "velocity only noise": (_noise("velocity", 1e-6), "rejected: no_signal:velocity"),
    # a force 1e-6 of the others' (the sweep's F0 is about 1 N): below one 16-bit step
    "force 1e-6 of the others": (_scale("force", 1e-6), "rejected: no_signal:force"),
    # an inverted force polarity gave a negative E_d with status ok
    "force inverted": (_scale("force", -1.0), "rejected: negative_input_power"),
    "velocity inverted": (_scale("velocity", -1.0), "rejected: negative_input_power"),
    # an EU value of 1e308 gave F0 inf, ok
    "force x 1e308": (_scale("force", 1e308), "rejected: nonfinite:F0_N"),
    # an excitation above Nyquist gave e_d inf, ok (1280 Hz sampling)
    "excitation above Nyquist": (lambda g: g.attrs.__setitem__("excitation_hz", 1000.0),
                                 "rejected: undersampled"),
    "6.4 samples per period": (lambda g: g.attrs.__setitem__("excitation_hz", 200.0),
                               "rejected: undersampled"),
}


@pytest.fixture(scope="module")
def baseline(reliability_run, tmp_path_factory):
    from fdlab.processing.pipeline import process_run

    return process_run(reliability_run, tmp_path_factory.mktemp("base"))


@pytest.mark.parametrize("case", list(CASES))
def test_a_record_that_is_no_measurement_is_rejected_with_its_code(
        reliability_run, reliability_cli, baseline, tmp_path, case):
    change, expected = CASES[case]
    run = tmp_path / "run.h5"
    shutil.copy(reliability_run, run)
    with h5py.File(run, "r+") as f:
        # the second record: a sliding one next to the maximum of e_d of the up sweep
        name = sorted(f["records"])[1]
        change(f["records"][name])
    code, lines, exc = reliability_cli(["process", run, "-o", tmp_path / "out", "--no-plots",
                                        "-q"])
    assert exc is None and code == 0, lines
    assert not any("Warning" in ln for ln in lines), lines  # no RuntimeWarning noise
    table = pd.read_csv(tmp_path / "out" / "records.csv").set_index("file")
    assert table.loc[name, "status"] == expected
    assert (table.drop(index=name)["status"] == "ok").all()
    ok = table[table["status"] == "ok"]
    assert np.isfinite(ok[list(FINITE_WHEN_OK)].to_numpy(float)).all()
    assert np.isnan(table.loc[name, "e_d"])
    summary = json.loads((tmp_path / "out" / "threshold.json").read_text())
    assert summary["status_counts"] == {"ok": 7, status_code(expected): 1}
    assert any(d["file"] == name and d["reason"].startswith(expected)
               for d in summary["drop_log"])
    # its drop-log entry: the fixed code, the qualifier and the detail with the numbers,
    # and the reason line made of them
    entry = next(d for d in summary["drop_log"] if d["file"] == name and d["block"] is None)
    assert entry["code"] == status_code(expected) and entry["detail"]
    assert entry["reason"] == Drop(name, entry["code"], entry["detail"], entry["qualifier"]).reason
    assert expected == Drop(name, entry["code"], qualifier=entry["qualifier"]).status
    # results.h5 holds the same drop log as a table
    assert [d.to_dict() for d in read_drop_log(tmp_path / "out" / "results.h5")] == \
        summary["drop_log"]
    # the rejected record is out of its sweep: the sweep counts the three others, and its
    # maximum is the one of those three (as the baseline's records give them)
    direction = table.loc[name, "direction"]
    sweep = next(s for s in summary["sweeps"] if s["direction"] == direction)
    assert sweep["n_records"] == 3 and sweep["status"] == "transition"
    kept = ok[ok["direction"] == direction]
    expected_max = measured_optimum(kept["f_r"], kept["e_d"], ED_MAX, F_OPT).e_d_max
    assert sweep["optimum"]["e_d_max"] == pytest.approx(expected_max, rel=1e-6)  # %.9g CSV
    base = baseline.records.set_index("file")
    others = [f for f in kept.index]
    np.testing.assert_allclose(kept["e_d"], base.loc[others, "e_d"], rtol=1e-8)


def test_checks_keep_every_record_of_a_clean_campaign_with_stick_records(tmp_path):
    """No false alarm: in a stick the velocity and acceleration hold only noise and E_d
    scatters around zero (slightly negative in one record of this campaign); such records
    are measurements and stay ok."""
    from fdlab.ingest import ingest, plan
    from fdlab.processing.pipeline import process_run
    from fdlab.synth.generate import generate_campaign
    from fdlab.synth.scene_file import load_scene

    scene = tmp_path / "stick.toml"
    scene.write_text("[campaign]\nseed = 3\n\n[sweep]\nlevels = 5\nfr_high = 1.4\n"
                     "fr_low = 0.3\n\n[acquisition]\ndecimation = 40\nframe_length = 4096\n"
                     "pretrigger = 128\n\n[[series]]\nname = \"S\"\nFs = 0.7\n"
                     "frequencies_hz = [13]\n")
    generate_campaign(load_scene(scene), tmp_path / "c")
    ingest(plan(tmp_path / "c"), tmp_path / "run.h5")
    table = process_run(tmp_path / "run.h5", tmp_path / "out").records
    assert (table["regime"] == "stick").sum() == 2
    assert (table["status"] == "ok").all(), table[["file", "status"]]


def _row(**over):
    """One ok row of records.csv's columns the checks read (a sliding record, 13 Hz)."""
    w = 2 * np.pi * 13.0
    row = {"file": "r", "status": "ok", "excitation_hz": 13.0, "F0_N": 1.0, "F0_std_N": 1e-3,
           "Ed_J": 3e-4, "Ed_std_J": 1e-6, "e_d": 1.2, "n_periods": 25,
           "force_amp_N": 1.0, "accel_amp_m_s2": 0.7, "velocity_amp_m_s": 0.7 / w,
           "force_range_N": 2.0, "accel_range_m_s2": 1.5, "velocity_range_m_s": 0.02,
           "force_offset_N": 0.02, "accel_offset_m_s2": 0.01, "velocity_offset_m_s": 0.0}
    row.update(over)
    return row


@pytest.mark.parametrize("over, expected", [
    ({}, None),
    # a stick: both motion channels hold noise of different sizes (ratio 1/50), E_d
    # 2 standard errors below 0: a measurement
    ({"accel_amp_m_s2": 1e-4, "velocity_amp_m_s": 2e-6 / (2 * np.pi * 13), "Ed_J": -4e-9,
      "Ed_std_J": 1e-8}, None),
    ({"velocity_amp_m_s": 1e-6 / (2 * np.pi * 13)}, "rejected: no_signal:velocity"),
    ({"accel_amp_m_s2": 1e-3}, "rejected: no_signal:acceleration"),
    ({"Ed_J": -3e-4}, "rejected: negative_input_power"),
    # 5 standard errors (1e-6 / 5) below zero, not 4
    ({"Ed_J": -1.1e-6, "Ed_std_J": 1e-6}, "rejected: negative_input_power"),
    ({"Ed_J": -0.8e-6, "Ed_std_J": 1e-6}, None),
    ({"force_range_N": 0.0, "force_amp_N": 0.0, "F0_N": 0.0, "e_d": -np.inf},
     "rejected: no_signal:force"),
    ({"e_d": np.inf}, "rejected: nonfinite:e_d"),
    ({"Ed_std_J": np.nan}, "rejected: nonfinite:Ed_std_J"),
])
def test_check_records_thresholds(over, expected):
    """The thresholds of :func:`check_records` on hand-made rows (three good records set
    the run's median force)."""
    table = pd.DataFrame([_row(), _row(), _row(), _row(**over)])
    found = check_records(table, mass=1.32)
    assert [(i, d.status) for i, d in found] == ([] if expected is None else [(3, expected)])


def test_status_codes_are_one_table():
    assert status_code("ok") == "ok"
    assert status_code("rejected: too short: 9 whole periods < 25 per block") == "too short"
    assert status_code("rejected: no_signal:force") == "no_signal"
    assert status_code("rejected: nonfinite_samples:velocity: 3 NaN/Inf") == "nonfinite_samples"
    assert status_code("rejected: something else") == ""


# ---- the report and its JSON (item 12) ----------------------------------------------------

def _strict(text: str):
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


def test_threshold_json_is_strict_json_and_reads_back(baseline, reliability_cli):
    """threshold.json held bare NaNs (evidence rows without an implied friction, a
    crossing acceleration of a record that never sticks); now null, read back as NaN."""
    out = baseline.out_dir
    text = (out / "threshold.json").read_text()
    summary = _strict(text)
    assert "null" in text  # there are NaNs to write in this campaign
    evidence = [e for s in summary["sweeps"] for e in s["evidence"]]
    assert any(e["implied_friction_N"] is None for e in evidence)
    with h5py.File(out / "results.h5") as h5:
        _strict(h5.attrs["summary"])
    code, lines, exc = reliability_cli(["report", out, "--markdown"])
    assert exc is None and code == 0
    assert "## Record status" in lines and "| ok | 8 | processed: every check passed |" in lines


def test_simulate_json_uses_the_same_encoder():
    """simulate --json and threshold.json share one encoder (fdlab.jsontext)."""
    import inspect

    import fdlab.cli.simulate_cmd as simulate_cmd
    import fdlab.processing.pipeline as pipeline
    from fdlab.jsontext import dump, dumps

    assert simulate_cmd.dumps is dumps and pipeline.dump is dump
    assert "allow_nan" not in inspect.getsource(simulate_cmd)
    value = {"a": float("nan"), "b": [np.float32("inf"), np.int64(3)]}
    assert dumps(value) == '{"a": null, "b": [null, 3]}'
    text = io.StringIO()  # the streamed form (threshold.json) writes the same text
    dump(value, text)
    assert text.getvalue() == '{"a": null, "b": [null, 3]}'


@pytest.mark.parametrize("content", [
    b"\xff\xfe{\x00}\x00",  # UTF-16 with a byte-order mark: not UTF-8
    b'{"n_records": 1, "n_ok": 1, "n_rejected": 0, "sweeps": "no"}',
    b'{"n_records": 1, "n_ok": 1, "n_rejected": 0, "sweeps": [{"series": "S"}]}',
    b'{"n_records": 1, "n_ok": 1, "n_rejected": 0, "sweeps": [], "regimes": 3}',
    b"[" * 100000,
    b'{"n_records": 1, "n_ok": 1, "n_rejected": 0, "sweeps": [] ',
])
@pytest.mark.parametrize("markdown", [False, True])
def test_report_on_a_broken_threshold_json_is_one_line(tmp_path, reliability_cli, content,
                                                       markdown):
    (tmp_path / "threshold.json").write_bytes(content)
    code, lines, exc = reliability_cli(["report", tmp_path] + (["--markdown"] if markdown else []))
    assert exc is None, f"{type(exc).__name__}: {exc}"
    assert code == 1 and len(lines) == 1 and "threshold.json" in lines[0], lines
    assert "run `fdlab process` again" in lines[0]
