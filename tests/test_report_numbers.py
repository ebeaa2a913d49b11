"""One precision per quantity (fdlab.report.numbers), the same in threshold.md and the
console summary as in report.html."""

from __future__ import annotations

import math
import re

import pytest

from fdlab.processing.report import render_markdown, summary_lines
from fdlab.report.numbers import FORMATS, MISSING, fmt, fmt_range, number_format


def test_fixed_decimals_per_quantity():
    # a bracket reads with the same decimals at both ends (was "1.09 - 1.208")
    assert fmt_range(1.09, 1.2081, "F0_N") == "1.090 - 1.208"
    assert fmt_range(1.09, 1.2081, "F0_N", unit=True) == "1.090 - 1.208 N"
    # no "0.7" beside "0.6999"
    assert fmt(0.7, "f_r") == "0.700" and fmt(0.6999, "f_r") == "0.700"
    assert fmt(0.0172, "stick_fraction", unit=True) == "1.72 %"
    assert fmt(3.456e-4, "Ed_J") == "3.456e-04"
    assert fmt(-0.0004, "error_pct") == "+0.0" and fmt(-0.04, "F0_N") == "-0.040"
    assert fmt(-1e-9, "e_d") == "0.000"  # no "-0.000"
    assert fmt(12, "count") == "12"
    # the crossing acceleration of a short stick (0.002-0.008 of the peak) keeps 2 digits
    assert fmt(0.0023, "crossing_accel") == "0.0023" and fmt(0.0027, "crossing_accel") == "0.0027"


@pytest.mark.parametrize("missing", [None, math.nan, math.inf, "text", True])
def test_missing_numbers(missing):
    assert fmt(missing, "F0_N") == MISSING
    assert fmt_range(missing, 1.0, "F0_N", unit=True) == f"{MISSING} - 1.000 N"


def test_interval_and_statistic_names_take_the_quantity_format():
    for name in ("F0_threshold_lo_N", "F0_threshold_hi_N", "F0_low", "F0_high", "F0_std_N"):
        assert number_format(name) == FORMATS["F0_threshold" if "threshold" in name else "F0_N"]
    assert number_format("drive_low") == FORMATS["drive_v"]
    assert number_format("friction_N_direct_median") == FORMATS["friction_N_direct"]
    assert number_format("e_d_max") == FORMATS["e_d"]
    assert number_format("f_r_opt_error_pct") == FORMATS["error_pct"]
    with pytest.raises(KeyError, match="no number format for 'wobble'"):
        number_format("wobble")


def _summary():
    sw = {"series": "B", "excitation_hz": 13.0, "direction": "up", "status": "transition",
          "n_records": 20, "drive_low": 0.1, "drive_high": 0.1086, "F0_low": 1.09,
          "F0_high": 1.2081, "F0_threshold": 1.2, "friction_N": 0.6444,
          "friction_N_direct_median": 0.65, "method": "m", "misclassified": 0,
          "evidence": [{"file": "a.vos", "drive_v": 0.1, "F0_N": 1.09, "side": "stick-slip",
                        "regime": "stick-slip", "stick_fraction": 0.0123, "confidence": 1.0,
                        "crossing_accel": 0.004, "implied_friction_N": 0.6444}],
          "optimum": {"e_d_max": 1.3, "f_r_opt": 0.45, "e_d_max_error_pct": 2.1,
                      "f_r_opt_error_pct": -0.04, "method": "parabola", "e_d_theory": 1.2732,
                      "f_r_theory": 0.4502, "phase_friction_at_max_rad": 0.8,
                      "phase_theory_rad": 0.7854}}
    return {"n_records": 20, "n_ok": 20, "n_rejected": 0, "regimes": {"continuous": 14},
            "input": {"path": "run.h5", "sha256": "0" * 64}, "fdlab_version": "0",
            "created_utc": "now", "status_counts": {"ok": 20}, "drop_log": [],
            "parameters": {"sledge_mass_kg": 1.32, "periods_per_block": 25,
                           "threshold_fr": 0.5370292721463151},
            "sweeps": [sw]}


def test_threshold_md_and_summary_use_the_table():
    md = render_markdown(_summary())
    # (no interval in this summary: "-" in the interval columns)
    assert "| 0.1000 - 0.1086 | 1.090 - 1.208 | 1.200 | - | 0.644 | - | 0.650 | 1.300 | +2.1 % " \
           "| 0.450 | +0.0 % |" in md
    assert "| a.vos | 0.1000 | 1.090 | stick-slip | stick-slip | 1.23 | - | 1.00 | 0.0040 | 0.644 " \
           "| no |" in md
    assert "f_r|threshold = 0.5370 (Eq. 6)" in md
    line = summary_lines(_summary())[1]
    assert "between 0.1000 and 0.1086 V (F0 1.090 - 1.208 N), F0|thr = 1.200 N" in line
    # every number in the bracket columns has the decimals of its quantity
    for lo, hi in re.findall(r"(\d+\.\d+) - (\d+\.\d+)", md):
        assert len(lo.split(".")[1]) == len(hi.split(".")[1])


def test_drive_levels_of_the_fine_threshold_scene_print_to_their_0p1_mv_resolution():
    """The fine threshold campaign's drive levels are multiples of 0.1 mV
    (resolution_v = 0.0001, steps of 0.8-1.3 mV): each must print as its own level, so
    that two records of a bracket read apart and the bracket reads as the drive values
    (with 3 decimals 0.1234 V printed as 0.123 V). The levels come from the synth
    planner, not from the formatter."""
    from pathlib import Path

    from fdlab.synth.generate import plan_campaign
    from fdlab.synth.scene_file import load_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "synthetic" / "threshold_fine.toml")
    sweeps: dict[tuple, list[float]] = {}
    for rec in plan_campaign(scene):
        sweeps.setdefault((rec.series, rec.excitation_hz, rec.direction), []).append(rec.drive_v)
    levels = [v for vs in sweeps.values() for v in vs]
    # the scene really uses the 0.1 mV digit (most levels are not whole millivolts)
    assert sum(abs(v * 1e3 - round(v * 1e3)) > 0.05 for v in levels) > len(levels) / 2
    for vs in sweeps.values():
        texts = [fmt(v, "drive_v") for v in vs]
        assert len(set(texts)) == len(set(vs)), texts
        # each text reads back to its level (1e-9 V: float rounding of the multiples)
        assert all(abs(float(t) - v) < 1e-9 for t, v in zip(texts, vs, strict=True))
