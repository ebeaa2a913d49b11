"""Threshold logic of one sweep on hand-made regime sequences with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from fdlab import theory
from fdlab.processing.threshold import find_threshold, measured_optimum, scaled_friction


def test_no_transition_is_reported_and_left_unscaled():
    F0 = [1.0, 1.1, 1.2]
    sweep = find_threshold(F0, ["continuous"] * 3, [0.0] * 3)
    assert sweep.status == "no transition: all continuous" and not sweep.scaled
    assert np.isnan(scaled_friction(F0, sweep)).all()
    sweep = find_threshold(F0, ["stick-slip", "stick", "stick-slip"], [0.2, 0.9, 0.1])
    assert sweep.status == "no transition: all stick-slip"


def test_split_tolerates_one_unconfident_outlier():
    F0 = np.array([1.0, 1.1, 1.2, 1.3, 1.4, 1.5])
    regime = ["stick-slip", "continuous", "stick-slip", "continuous", "continuous", "continuous"]
    conf = [1.0, 0.1, 1.0, 1.0, 1.0, 1.0]
    sweep = find_threshold(F0, regime, [0.3, 0.0, 0.1, 0, 0, 0], conf)
    assert sweep.status == "transition" and sweep.misclassified == 1
    assert (sweep.F0_low, sweep.F0_high) == (1.2, 1.3)


def test_threshold_from_exact_coulomb_stick_fractions():
    # stick fractions of the closed-form Coulomb solution at friction 0.5 N: the inverse
    # of that curve gives the friction back to the table's interpolation error (< 1e-5)
    F0 = np.array([0.6, 0.7, 0.8, 0.9, 1.0])
    fr = 0.5 / F0
    regime = np.where(fr > theory.THRESHOLD, "stick-slip", "continuous")
    sweep = find_threshold(F0, regime, theory.coulomb_stick_fraction(fr))
    assert_allclose(sweep.friction_N, 0.5, rtol=1e-5)
    assert_allclose(sweep.F0_threshold, 0.5 / theory.THRESHOLD, rtol=1e-5)
    assert_allclose(scaled_friction(F0, sweep), fr, rtol=1e-5)  # Eq. 21


def test_optimum_of_the_analytical_curve():
    # five points of the closed-form e_d, 0.05 apart around the optimum: the curve is not
    # symmetric (it falls steeply towards the threshold), so the parabola's vertex is
    # biased: -2.1 % in f_r and +0.15 % in e_d here, far inside the paper's 10 %
    f = np.linspace(0.35, 0.55, 5)
    opt = measured_optimum(f, theory.coulomb_ed(f), theory.ED_MAX, theory.F_OPT)
    assert abs(opt.f_r_opt_error_pct) < 3.0 and abs(opt.e_d_max_error_pct) < 0.3
    assert opt.method.startswith("interpolated")


def _coulomb_sweep(F0_cont):
    """A sweep whose stick-slip records have exactly the Coulomb free mass's stick
    fraction for a friction force of ``THRESHOLD`` N (so the threshold is at F0 = 1 N),
    with continuous records at ``F0_cont``; each stick-slip record has a stick-fraction
    error of 0.02 %."""
    F0_stick = np.array([0.95, 0.97, 0.99])
    F0 = np.concatenate([F0_stick, F0_cont])
    sf = np.concatenate([theory.coulomb_stick_fraction(theory.THRESHOLD / F0_stick),
                         np.zeros(len(F0_cont))])
    regime = ["stick-slip"] * 3 + ["continuous"] * len(F0_cont)
    return find_threshold(F0, regime, sf, files=[f"r{i}" for i in range(len(F0))],
                          stick_se=np.full(len(F0), 2e-4))


#: the implied threshold goes through a 401-point table of the Coulomb curve, linear
#: between points 1.2e-3 apart in f_r: < 1e-6 in f_r, 2e-6 relative (its docstring)
TABLE_RTOL = 1e-5


def test_a_continuous_record_with_a_too_short_stick_is_relabelled():
    # at F0 = 0.997 the Coulomb stick is 0.21 %, under the detector's 0.25 %: the record
    # is relabelled, and the exact threshold (1.0) lies in the moved bracket
    sweep = _coulomb_sweep([0.997, 1.01, 1.03])
    assert [r["file"] for r in sweep.relabelled] == ["r3"]
    assert (sweep.F0_low, sweep.F0_high) == (0.997, 1.01)
    assert_allclose(sweep.F0_threshold, 1.0, rtol=TABLE_RTOL)
    assert sweep.method.startswith("interpolated") and "clamped" not in sweep.method
    assert sweep.F0_threshold_lo < 1.0 < sweep.F0_threshold_hi


def test_a_continuous_record_where_a_stick_must_show_clamps_the_estimate():
    # at F0 = 0.992 the Coulomb stick is 0.57 %, which the detector sees: not relabelled,
    # the estimate is clamped to that record and the method says so
    sweep = _coulomb_sweep([0.992, 1.01])
    assert sweep.relabelled == []
    assert sweep.F0_threshold == 0.992 and "clamped" in sweep.method
    assert sweep.F0_low <= sweep.F0_threshold <= sweep.F0_high


@pytest.mark.parametrize("gamma", [0.8, 0.7])
def test_the_drift_of_another_law_is_taken_out_on_a_coarse_sweep(gamma):
    # Coulomb friction with a static force above the dynamic one (gamma = Fd / Fs): its
    # stick-fraction curve is not the gamma = 1 curve the estimate reads the records
    # through, so each record implies a different threshold, drifting with its stick.
    # The true threshold, where the closed-form stick fraction reaches 0, is found by
    # bisection on that closed form. Records at 5, 11 and 19 % stick (the paper scene's
    # coarse steps): the nearest alone (the old fallback) is off by 0.23 % (gamma 0.8)
    # and 0.48 % (0.7); the straight line in the stick fraction through the three by
    # 0.03 % and 0.11 % (measured), and its interval holds the truth.
    def stick(f):
        return float(theory.coulomb_stick_fraction(f, gamma))

    lo, hi = 0.3, 0.99
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if stick(mid) > 0 else (mid, hi)
    F0_true = 1.0 / hi  # friction 1 N
    f_recs = [brentq(lambda f, t=t: stick(f) - t, hi, 0.99) for t in (0.19, 0.11, 0.05)]
    F0 = np.array([1.0 / f for f in f_recs] + [1.02 * F0_true, 1.05 * F0_true])
    sf = np.array([stick(f) for f in f_recs] + [0.0, 0.0])
    regime = ["stick-slip"] * 3 + ["continuous"] * 2
    one = find_threshold(F0[2:], regime[2:], sf[2:], stick_se=np.full(3, 2e-4))
    sweep = find_threshold(F0, regime, sf, stick_se=np.full(5, 2e-4))
    err_one, err = abs(one.F0_threshold / F0_true - 1), abs(sweep.F0_threshold / F0_true - 1)
    assert err < 2e-3 and err < err_one / 3
    assert sweep.F0_threshold_lo <= F0_true <= sweep.F0_threshold_hi


def test_undecided_records_take_no_side():
    F0 = [0.95, 0.97, 0.99, 1.0, 1.01, 1.03]
    regime = ["stick-slip", "stick-slip", "stick-slip", "undecided", "continuous", "continuous"]
    sf = [0.7 * (1 / 0.95 - 1), 0.7 * (1 / 0.97 - 1), 0.7 * (1 / 0.99 - 1), 0.0, 0.0, 0.0]
    sweep = find_threshold(F0, regime, sf, files=[f"r{i}" for i in range(6)])
    assert sweep.undecided == ["r3"] and sweep.misclassified == 0
    assert (sweep.F0_low, sweep.F0_high) == (0.99, 1.01)


def test_optimum_says_when_it_does_not_interpolate():
    # the points rise to the last one: the parabola's vertex lies beyond them
    f = np.linspace(0.30, 0.40, 5)
    opt = measured_optimum(f, theory.coulomb_ed(f), theory.ED_MAX, theory.F_OPT)
    assert opt.f_r_opt == 0.40 and not opt.method.startswith("interpolated")
    assert "extrapolated" in opt.method


def test_phase_at_the_optimum_is_interpolated():
    # the closed-form friction phase lag arccos(pi f_r / 2) of Coulomb sliding, on a
    # least-squares line through five points 0.025 apart: the curve's curvature leaves
    # 3.1e-3 rad (measured), so 5e-3; the phase of the record at the largest e_d (0.45,
    # 0.009 from the vertex, slope -2.2 rad per unit f_r) would be 0.02 rad off
    f = np.linspace(0.40, 0.50, 5)
    phase = theory.coulomb_phase_shift(f)
    opt = measured_optimum(f, theory.coulomb_ed(f), theory.ED_MAX, theory.F_OPT, phase)
    assert opt.method.startswith("interpolated")
    assert_allclose(opt.phase_at_opt_rad, theory.coulomb_phase_shift(opt.f_r_opt), atol=5e-3)


def test_a_sweep_without_a_transition_names_its_undecided_records():
    """"all continuous" counts the decided records: the report names the undecided ones
    beside it (a LuGre sweep whose one sticking record was undecided read as if it had
    none)."""
    from dataclasses import asdict

    from fdlab.processing.report import no_transition_note

    sweep = find_threshold([1.0, 1.1, 1.2], ["undecided", "continuous", "continuous"],
                           [0.004, 0.0, 0.0], files=["a.vos", "b.vos", "c.vos"])
    assert sweep.status == "no transition: all continuous" and sweep.undecided == ["a.vos"]
    note = no_transition_note(asdict(sweep))
    assert note.startswith("no transition: all continuous: ")
    assert "1 undecided record took no side (a.vos)" in note
    assert "undecided" not in no_transition_note(asdict(find_threshold(
        [1.0, 1.1], ["continuous"] * 2, [0.0, 0.0], files=["b.vos", "c.vos"])))
