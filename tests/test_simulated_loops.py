"""Simulated hysteresis loops (fdlab.report.simulated) beside the measured ones: a
synthetic record lies on the loop its scene simulates at its drive level."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from fdlab.report.simulated import series_law, simulated_loop
from fdlab.synth.scene_file import load_scene


@pytest.fixture(scope="module")
def records(reliability_run, tmp_path_factory):
    """records.csv of the 8-record reliability campaign (processed without plots)."""
    from fdlab.processing.pipeline import process_run

    out = tmp_path_factory.mktemp("simloops") / "out"
    return process_run(reliability_run, out).records


def test_simulated_loop_area_is_the_measured_ed_of_a_synthetic_record(reliability_run, records):
    """Each record was made by the simulator at its drive level, then sensor noise,
    offsets and the 16-bit converter were added; the processing's E_d (Eq. 19 over the
    steady blocks) and F0 (Eq. 20) of the noisy record must match the area and force
    amplitude of the loop simulated again from the scene. Tolerances: E_d 0.5 %, F0
    0.2 % (measured: within 0.1 % and 0.04 %; the per-period scatter of E_d is 0.1-0.3 %
    and its mean over ~40 periods is better). Also the loop's area (rectangle rule over
    2048 samples) against the synth's exact E_d (truth.csv E_eq19_J, event-driven
    energies): 1e-4 (the rule errs only at the kinks of v, O(n^-2))."""
    scene = load_scene(reliability_run.parent / "scene.toml")
    with open(reliability_run.parent / "campaign" / "truth.csv", newline="") as fh:
        truth = {r["file"]: r for r in csv.DictReader(fh)}
    ok = records[records["status"] == "ok"]
    assert len(ok) == 8 and set(ok["regime"]) == {"stick-slip", "continuous"}
    for _, r in ok.iterrows():
        loop = simulated_loop(scene, r["series"], float(r["excitation_hz"]), float(r["drive_v"]))
        assert loop is not None
        assert loop.Ed_J == pytest.approx(float(r["Ed_J"]), rel=5e-3), r["file"]
        assert loop.F0_N == pytest.approx(float(r["F0_N"]), rel=2e-3), r["file"]
        assert loop.Ed_J == pytest.approx(float(truth[r["file"]]["E_eq19_J"]), rel=1e-4)
        assert loop.regime == truth[r["file"]]["regime"]
        # a closed loop: the displacement is periodic with its mean removed
        assert abs(np.mean(loop.displacement)) < 1e-12 * np.ptp(loop.displacement) + 1e-15


def test_no_loop_for_a_series_the_scene_lacks(reliability_run):
    scene = load_scene(reliability_run.parent / "scene.toml")
    assert series_law(scene, "S") is not None
    assert series_law(scene, "X") is None
    assert simulated_loop(scene, "X", 13.0, 0.1) is None
    assert simulated_loop(scene, "S", 13.0, float("nan")) is None


def test_plots_plan_simulated_loops_only_for_the_scene_series(records):
    from fdlab.plots.process_plots import plan_plots

    stems = [j.stem for j in plan_plots(records, ["S"])]
    assert "loops_simulated_S_13Hz" in stems
    assert not any(s.startswith("loops_simulated") for s in
                   [j.stem for j in plan_plots(records)] + [j.stem for j in plan_plots(records, ["X"])])


def test_bad_scene_is_one_line_before_processing(reliability_run, tmp_path):
    from fdlab.cli import main

    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["process", str(reliability_run), "-o", str(out), "-q",
                                    "--scene", str(tmp_path / "missing.toml")])
    assert res.exit_code == 1 and "missing.toml" in res.output
    assert len(res.output.strip().splitlines()) == 1, res.output
    assert not out.exists()


def test_scene_with_loop_mode_is_refused(reliability_run, tmp_path):
    """--scene simulates the free-mass rig; with --mode loop it is refused in one line
    before anything is written."""
    from fdlab.cli import main

    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["process", str(reliability_run), "-o", str(out), "-q",
                                    "--mode", "loop", "--scene",
                                    str(reliability_run.parent / "scene.toml")])
    assert res.exit_code == 1 and "does not apply to --mode loop" in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1 and not out.exists()
