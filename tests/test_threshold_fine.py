"""Regime, stick fraction and threshold on the fine-step scene against its truth (issue 12).

Records of ``synthetic/threshold_fine.toml`` regenerated exactly as ``fdlab synth``
writes them (:func:`fdlab.synth.generate.plan_campaign` and ``acquire_record`` with the
scene's seed: the same samples, the same processed numbers as the campaign) for two
sweeps: Coulomb at 13 Hz up (true sticks of 0.5-13.3 %) and Stribeck at 16 Hz down
(0.6-9.8 %), every record with a true stick and the first continuous ones above it.
The truth is the simulator's stick fraction and, for the threshold, the bisection of
:func:`fdlab.synth.truth.threshold_drive`.

Before the fixes these records showed the two biases of the timed stick fraction:
CF13_001 (13.3 % stick) read 0.36 % low (the passages not timed at the block's end
left out of the passages per period), SF16_399 (8.7 %) 0.32 % high (one block's
departures taken for jumps from a mean pulled up by a few passages).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fdlab.processing.record import process_arrays
from fdlab.processing.threshold import find_threshold
from fdlab.synth.generate import acquire_record, plan_campaign, solve_record
from fdlab.synth.scene_file import load_scene
from fdlab.synth.truth import threshold_drive

SCENE = Path(__file__).resolve().parents[1] / "synthetic" / "threshold_fine.toml"
SWEEPS = (("CF", 13.0, "up"), ("SF", 16.0, "down"))
#: continuous records above the last sticking one, per sweep
N_CONTINUOUS = 3


@pytest.fixture(scope="module")
def fine():
    scene = load_scene(SCENE)
    laws = {s.name: s.law for s in scene.series}
    out = {}
    for key in SWEEPS:
        plan = sorted((r for r in plan_campaign(scene)
                       if (r.series, r.excitation_hz, r.direction) == key),
                      key=lambda r: r.drive_v)
        rows, truth, drive = [], [], []
        n_cont = 0
        for rec in plan:
            sol = solve_record(scene, rec)
            n_cont += sol.stick_fraction == 0  # the lowest drive levels stick
            channels, t, _ = acquire_record(scene, rec, sol, scene.seed)
            si = {c.sensor.role: c.volts * c.sensor.si_per_volt for c in channels}
            row = process_arrays(si["force"], si["acceleration"], si["velocity"],
                                 si.get("displacement"), scene.acquisition.sample_rate,
                                 float(t[0]), rec.excitation_hz, scene.rig.sledge_mass).row
            rows.append({**row, "file": rec.file})
            truth.append(sol.stick_fraction)
            drive.append(rec.drive_v)
            if n_cont == N_CONTINUOUS:
                break
        stick = max(d for d, s in zip(drive, truth, strict=True) if s > 0)
        slide = min(d for d, s in zip(drive, truth, strict=True) if s == 0 and d > stick)
        true = threshold_drive(scene.rig, laws[key[0]], key[1], stick, slide)
        out[key] = (rows, np.array(truth), true)
    return out


@pytest.mark.parametrize("key", SWEEPS, ids=lambda k: f"{k[0]}{k[1]:g}{k[2]}")
def test_stick_fraction_and_regime_against_the_truth(fine, key):
    rows, truth, _ = fine[key]
    assert truth.max() > 0.09 and (truth == 0).sum() == N_CONTINUOUS
    for row, s in zip(rows, truth, strict=True):
        # every true stick from 0.5 % is seen, every continuous record is continuous
        if s >= 0.005:
            assert row["regime"] == "stick-slip", (row["file"], s, row["stick_estimate"])
        if s == 0:
            assert row["regime"] == "continuous", (row["file"], row["stick_estimate"])
        # the target, 0.3 % absolute, for every record (measured after the fixes:
        # within 0.11 % over the whole campaign, README)
        assert abs(row["stick_fraction"] - s) <= 0.003, (row["file"], s, row["stick_fraction"])
        # regime and stick fraction never contradict each other
        if row["regime"] == "continuous":
            assert row["stick_fraction"] == 0.0
        if row["regime"] == "stick-slip":
            assert row["stick_fraction"] >= 0.0025


@pytest.mark.parametrize("key", SWEEPS, ids=lambda k: f"{k[0]}{k[1]:g}{k[2]}")
def test_threshold_against_the_truth(fine, key):
    rows, _, true = fine[key]
    th = find_threshold([r["F0_N"] for r in rows], [r["regime"] for r in rows],
                        [r["stick_fraction"] for r in rows],
                        [r["regime_confidence"] for r in rows],
                        files=[r["file"] for r in rows],
                        stick_se=[r["stick_fraction_se"] for r in rows],
                        stick_estimate=[r["stick_estimate"] for r in rows])
    assert th.status == "transition"
    # the estimate lies in the bracket (or the records relabelled are named) and in
    # its interval
    assert th.F0_low <= th.F0_threshold <= th.F0_high or th.relabelled
    assert th.F0_threshold_lo <= th.F0_threshold <= th.F0_threshold_hi
    # the target: within 0.5 % of the true threshold (measured 0.1 % at most
    # over the 24 sweeps of the scene, README)
    assert abs(th.F0_threshold / true["F0_N"] - 1) < 0.005, (key, th.F0_threshold, true)
    assert th.F0_threshold_lo <= true["F0_N"] <= th.F0_threshold_hi
