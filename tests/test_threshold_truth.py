"""Short sticks and the threshold against the synthetic rig's ground truth (issue 12).

A handful of records of the synthetic rig (``fdlab synth``'s shaker, sensors with the
default noise and the 16-bit converter, 2560 Hz) at drive levels just below and above
the true threshold, which is found independently by bisection on the simulator's regime
(:func:`fdlab.synth.truth.threshold_drive`). The truth of each record is the
simulator's stick fraction (``truth.csv``'s column). Coulomb (Fs = Fd) at 13 Hz and
Stribeck friction at 18 Hz, the ends of the paper's frequency range, and Coulomb with
Fs > Fd at 15 Hz.
"""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from fdlab.processing.record import process_arrays
from fdlab.processing.threshold import find_threshold
from fdlab.synth.generate import PlannedRecord, acquire_record, solve_record
from fdlab.synth.scene_file import parse_scene
from fdlab.synth.truth import threshold_drive

LAWS = {
    "coulomb": ({"law": "coulomb"}, 13.0),
    "stribeck": ({"law": "stribeck", "gamma": 0.7, "vs": 0.01, "delta": 1.0}, 18.0),
    # Fs = Fd / 0.9: the acceleration jumps at the departure (a different timing)
    "coulomb-fs>fd": ({"law": "coulomb", "gamma": 0.9}, 15.0),
}
#: drive levels relative to the true threshold's: true stick fractions of about 0.25 to
#: 5 % below it (the Coulomb rig: 0.7 % per 1 % of drive), continuous sliding above
STEPS = (-0.07, -0.035, -0.016, -0.008, -0.0035, 0.004, 0.012)


@pytest.fixture(scope="module", params=sorted(LAWS))
def sweep(request):
    friction, f = LAWS[request.param]
    scene = parse_scene({"friction": friction, "campaign": {"seed": 3},
                         "series": [{"name": "T", "Fs": 0.8, "frequencies_hz": [f]}]},
                        "threshold_truth.toml")
    law, rig = scene.series[0].law, scene.rig
    slope = rig.linear_slope(f)
    true = threshold_drive(rig, law, f, 0.8 / (0.75 * slope), 0.8 / (0.5 * slope))
    rows, truth = [], []
    for i, step in enumerate(STEPS):
        drive = true["drive_v"] * (1.0 + step)
        rec = PlannedRecord(i, "T", law, f, drive, "up", i + 1, f"T_{i}.vos", "vos5",
                            dt.datetime(2007, 3, 14))
        sol = solve_record(scene, rec)
        channels, t, _ = acquire_record(scene, rec, sol, scene.seed)
        si = {c.sensor.role: c.volts * c.sensor.si_per_volt for c in channels}
        rows.append(process_arrays(si["force"], si["acceleration"], si["velocity"],
                                   si.get("displacement"), scene.acquisition.sample_rate,
                                   float(t[0]), f, rig.sledge_mass).row)
        truth.append(sol.stick_fraction)
    return request.param, rows, np.array(truth), true


def test_regime_and_stick_fraction_against_the_truth(sweep):
    law, rows, truth, _ = sweep
    assert truth[0] > 0.04 and (truth[:4] >= 0.005).all() and (truth[-2:] == 0).all()
    for row, s in zip(rows, truth, strict=True):
        assert row["status"] == "ok"
        if s >= 0.005:
            assert row["regime"] == "stick-slip", (law, s, row["stick_estimate"])
        if s == 0:
            assert row["regime"] == "continuous", (law, row["stick_estimate"])
        # the 0.3 % (absolute); measured: within 0.11 % over 0.2-7.4 % stick
        # on both laws (README detection table), so 0.3 % is 3x the worst seen
        assert abs(row["stick_fraction"] - s) < 0.003, (law, s, row["stick_fraction"])
        # the regime and the stick fraction never contradict each other
        if row["regime"] == "continuous":
            assert row["stick_fraction"] == 0.0
        if row["regime"] == "stick-slip":
            assert row["stick_fraction"] >= 0.0025


def test_threshold_against_the_truth(sweep):
    law, rows, _, true = sweep
    th = find_threshold([r["F0_N"] for r in rows], [r["regime"] for r in rows],
                        [r["stick_fraction"] for r in rows],
                        [r["regime_confidence"] for r in rows],
                        files=[r["file"] if "file" in r else str(i) for i, r in enumerate(rows)],
                        stick_se=[r["stick_fraction_se"] for r in rows],
                        stick_estimate=[r["stick_estimate"] for r in rows])
    assert th.status == "transition" and th.misclassified == 0
    # the estimate, the bracket and the labels agree
    assert th.F0_low <= th.F0_threshold <= th.F0_high
    assert th.F0_threshold_lo <= th.F0_threshold <= th.F0_threshold_hi
    assert th.method.startswith("interpolated")
    # the target: within 0.5 % of the true threshold (measured: 0.02-0.2 %,
    # the stick fractions' bias of <= 0.1 % over the slope of s in F0)
    assert abs(th.F0_threshold / true["F0_N"] - 1) < 0.005, (law, th.F0_threshold, true)
    # the interval (2 s.e. with the bias floor) holds the truth
    assert th.F0_threshold_lo <= true["F0_N"] <= th.F0_threshold_hi, (law, th, true)
