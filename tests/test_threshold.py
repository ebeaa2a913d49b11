"""Threshold logic of one sweep on hand-made regime sequences with known answers."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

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
