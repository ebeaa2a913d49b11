"""Regime detection and the threshold on records built from the closed-form Coulomb motion.

The velocity is ``fdlab.theory.coulomb_velocity`` (the analytical periodic solution of the
free mass, independent of the processing code), the acceleration follows from
``m a = F0 sin(w t) - F_r`` with ``F_r = f_r F0 sgn(v)`` while sliding and ``a = 0`` at
rest, and noise and 16-bit quantisation are added as the rig's analyzer would.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fdlab import theory
from fdlab.processing.blocks import SampleGrid, plan_blocks, upward_zero_crossing
from fdlab.processing.quantities import block_quantities
from fdlab.processing.stickslip import classify_regime, noise_sigma, quantisation_step
from fdlab.processing.threshold import find_threshold

FS, F_HZ, M = 2560.0, 13.0, 1.32
W = 2 * np.pi * F_HZ
N_SAMPLES = 8192


def quantise(x: np.ndarray, full_scale: float) -> np.ndarray:
    """16-bit converter over +-full_scale."""
    lsb = 2 * full_scale / 2**16
    return np.clip(np.round(x / lsb), -(2**15), 2**15 - 1) * lsb


def coulomb_record(f_r: float, F0: float = 1.0, noise: float = 0.003, seed: int = 0):
    """Force, acceleration, velocity of the free mass with Coulomb friction ``f_r F0``."""
    rng = np.random.default_rng(seed)
    grid = SampleGrid(N_SAMPLES, FS, t0=-0.0371)
    tau = W * grid.times() + 0.9  # the trigger is at a random phase of the excitation
    v0 = F0 / (M * W)
    v = v0 * theory.coulomb_velocity(tau, f_r)
    force = F0 * np.sin(tau)
    a = np.where(v != 0, (force - f_r * F0 * np.sign(v)) / M, 0.0)
    out = []
    for x in (force, a, v):
        peak = np.max(np.abs(x)) or 1.0
        noisy = x + noise * peak * rng.standard_normal(len(x))
        out.append(quantise(noisy, 2.0 * peak))
    return grid, out


def analyse(f_r: float, F0: float = 1.0, noise: float = 0.003, seed: int = 0):
    grid, (force, a, v) = coulomb_record(f_r, F0, noise, seed)
    (block,) = plan_blocks(grid, F_HZ, 25, align_time=upward_zero_crossing(force, grid, F_HZ))
    q = block_quantities(force, a, v, M, grid, block, peak_halfwidth=5)
    s = block.sample_slice(grid)
    r = classify_regime(a[s] - q.accel_mean, v[s] - q.velocity_mean, FS / F_HZ, sample_rate=FS)
    return q, r


def test_noise_and_quantisation_estimates():
    rng = np.random.default_rng(3)
    t = np.arange(8192) / FS
    x = np.sin(W * t) + 0.01 * rng.standard_normal(len(t))
    # the MAD of 4th differences: the sine contributes (w h)^4 ~ 1e-6, negligible; the
    # standard error of a MAD estimate from 8000 samples is ~1.3 %, so 5 % is 4 sigma
    assert_allclose(noise_sigma(x), 0.01, rtol=0.05)
    q = quantise(np.sin(W * t), 2.0)
    assert_allclose(quantisation_step(q), 4.0 / 2**16, rtol=1e-6)
    assert quantisation_step(x) == 0.0  # float data has no grid


@pytest.mark.parametrize(
    ("f_r", "regime"),
    [(1.2, "stick"), (0.95, "stick-slip"), (0.9, "stick-slip"), (0.8, "stick-slip"),
     (0.7, "stick-slip"), (0.6, "stick-slip"),
     (0.48, "continuous"), (0.3, "continuous"), (0.1, "continuous")],
)
def test_regime_and_stick_fraction_of_coulomb_records(f_r, regime):
    q, r = analyse(f_r)
    assert r.regime == regime
    assert r.confidence > 0.9  # clear records away from the threshold
    if regime == "stick":
        return
    truth = theory.coulomb_stick_fraction(f_r)
    # the timed rest per passage, the departure from the change-point fit of the rest
    # and the ramp: measured within 0.05 % of the period from 8 % to 70 % stick (f_r
    # 0.6-0.95, two noise seeds; it was 1.1 % low at 57 % with the extrapolated cubic
    # alone); the 0.3 % (absolute) is the bound
    assert abs(r.stick_fraction - truth) < 0.003
    # E_d against the closed form, Eq. 10 inverted: the Coulomb motion has kinks where the
    # rest starts and ends, so the exact-boundary rule has O(h^2) local errors there, and
    # the noise averages down over 25 periods: 0.5 % covers both (measured < 0.1 %)
    Ed_true = theory.coulomb_ed(f_r) * 1.0**2 / (M * W**2)
    assert_allclose(q.Ed, Ed_true, rtol=5e-3)
    # F0 by Eq. 20 with the parabola fit: the noise of 0.3 % averaged over 11 samples and
    # 25 periods leaves < 0.1 %
    assert_allclose(q.F0, 1.0, rtol=1e-3)
    # while sliding fast the friction force is f_r F0 exactly; the acceleration noise
    # times m scatters it by 0.3 % of m a_peak, and the median of >500 samples beats it down
    assert_allclose(q.friction_direct, f_r, rtol=5e-3)
    # the velocity's fundamental from a dense FFT of the analytical motion (2^16 points
    # over one period: the FFT of a kinked periodic signal converges like 1/N^2)
    tau = 2 * np.pi * np.arange(2**16) / 2**16
    V1 = np.fft.rfft(theory.coulomb_velocity(tau, f_r))[1]
    F1 = np.fft.rfft(np.sin(tau))[1]
    lag = np.angle(F1 / V1)
    # noise of 0.3 % over 25 periods moves a fundamental's phase by < 1e-3 rad
    assert_allclose(q.phase, lag, atol=3e-3)
    if regime == "continuous":
        # the friction force reverses at the velocity's zero crossings, which lag the
        # force by arccos(pi f_r / 2) (theory.coulomb_phase_shift; pi/4 at Eq. 8)
        assert_allclose(q.phase_friction, theory.coulomb_phase_shift(f_r), atol=3e-3)


def test_regime_survives_heavier_noise():
    # 1 % noise on every channel: the decision must stay right one step from the threshold
    for f_r, regime in [(0.62, "stick-slip"), (0.46, "continuous")]:
        _, r = analyse(f_r, noise=0.01, seed=5)
        assert r.regime == regime


def test_threshold_of_a_coulomb_sweep():
    # a sweep in drive steps of 4 %: F0 from 0.6 to 1.6 N against a friction force of
    # 0.45 N, so the true threshold is 0.45 / 0.537 = 0.838 N
    friction = 0.45
    F0s = 0.6 * 1.04 ** np.arange(26)
    rows = [analyse(friction / F0, F0=F0, seed=i) for i, F0 in enumerate(F0s)]
    measured_F0 = np.array([q.F0 for q, _ in rows])
    sweep = find_threshold(
        measured_F0,
        [r.regime for _, r in rows],
        [r.stick_fraction for _, r in rows],
        [r.confidence for _, r in rows],
        drive_v=F0s,
        stick_se=[r.stick_se for _, r in rows],
        stick_estimate=[r.stick_estimate for _, r in rows],
    )
    true_thr = friction / theory.THRESHOLD
    assert sweep.status == "transition"
    assert sweep.misclassified == 0
    # the timed stick fractions see the stick of the record just below the threshold
    # (1.4 samples per half period): the bracket holds the truth
    assert sweep.F0_low < true_thr < sweep.F0_high
    assert sweep.method.startswith("interpolated") and "straight line" in sweep.method
    assert sweep.F0_threshold_lo <= sweep.F0_threshold <= sweep.F0_threshold_hi
    assert sweep.F0_low <= sweep.F0_threshold_lo and sweep.F0_threshold_hi <= sweep.F0_high
    # the stick fractions' bias near the threshold is < 0.05 % (test above), 0.04 % of
    # f_r at slope 1.31 of the Coulomb curve; with their noise the root is measured
    # 0.04 % off: 0.5 % is the target
    assert_allclose(sweep.F0_threshold, true_thr, rtol=0.005)
    assert_allclose(sweep.friction_N, friction, rtol=0.005)
    assert sweep.F0_threshold_lo <= true_thr <= sweep.F0_threshold_hi


@pytest.mark.parametrize("f_r", [0.5395, 0.541, 0.545, 0.55, 0.56, 0.575])
def test_short_sticks_are_seen_and_timed(f_r):
    # true stick fractions 0.30 .. 3.2 % of the closed-form Coulomb motion, 197 samples
    # per period: 0.3-3 samples of rest per half period, below any count of samples
    truth = float(theory.coulomb_stick_fraction(f_r))
    _, r = analyse(f_r, seed=11)
    assert r.regime == "stick-slip"
    # the 0.3 % (absolute); measured within 0.05 % (0.3 % noise on all channels)
    assert abs(r.stick_fraction - truth) < 0.003
    assert r.stick_se < 0.001  # 0.02 % measured per 25-period block


@pytest.mark.parametrize("f_r", [0.537, 0.536, 0.53, 0.5])
def test_continuous_just_above_the_threshold(f_r):
    # f_r = 0.537 lies 2e-5 below Eq. 6: continuous sliding with the force passing the
    # friction force 0.01 % of a period before the velocity's zero
    _, r = analyse(f_r, seed=12)
    assert r.regime == "continuous" and r.stick_fraction == 0.0
    assert r.stick_estimate < 0.0025  # below the decision level, with 10 s.e. margin


def _ringing_record(f_r: float, seed: int):
    """A closed-form Coulomb record whose first sample at rest after each arrival rings,
    as a LuGre contact's bristles do: the velocity 6 sigma into the new direction, the
    acceleration 14 sigma against it (the sizes seen on synthetic/lugre.toml)."""
    noise = 0.003
    grid, (force, a, v) = coulomb_record(f_r, noise=noise, seed=seed)
    tau = W * grid.times() + 0.9
    v_clean = theory.coulomb_velocity(tau, f_r)
    first_rest = np.flatnonzero((v_clean[:-1] != 0) & (v_clean[1:] == 0)) + 1
    new = -np.sign(v_clean[first_rest - 1])
    sv, sa = noise * np.max(np.abs(v)), noise * np.max(np.abs(a))
    v, a = v.copy(), a.copy()
    v[first_rest] += 6 * sv * new
    a[first_rest] -= 14 * sa * new
    return grid, force, a, v


@pytest.mark.parametrize("held", [3, 1])
def test_a_ring_as_the_sledge_arrives_is_not_its_departure(held, monkeypatch):
    from fdlab.processing import passages

    monkeypatch.setattr(passages, "HELD", held)
    f_r = 0.7
    grid, force, a, v = _ringing_record(f_r, seed=4)
    (block,) = plan_blocks(grid, F_HZ, 25, align_time=upward_zero_crossing(force, grid, F_HZ))
    q = block_quantities(force, a, v, M, grid, block, peak_halfwidth=5)
    s = block.sample_slice(grid)
    r = classify_regime(a[s] - q.accel_mean, v[s] - q.velocity_mean, FS / F_HZ, sample_rate=FS)
    truth = float(theory.coulomb_stick_fraction(f_r))  # 22 % of the period
    if held == 3:  # the motion must hold beyond its band for 3 samples: the ring is not
        assert r.regime == "stick-slip"
        assert abs(r.stick_fraction - truth) < 0.003  # the 0.3 %; measured 0.03 %
    else:  # one sample beyond the band was enough: the ring was taken for the departure
        assert r.stick_fraction < truth - 0.05  # measured 12.4 % for 22.2 %
