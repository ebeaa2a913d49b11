"""Blocks of whole periods and the per-block quantities, on signals with closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fdlab.processing.blocks import (
    SampleGrid,
    block_mean,
    fundamental,
    period_integrals,
    periods_max_min,
    plan_blocks,
    upward_zero_crossing,
)
from fdlab.processing.quantities import (
    block_phase_lag,
    block_quantities,
    displacement_drift,
    sliding_friction,
)

# 2560 / 13 = 196.923... samples per period: not an integer, as in the rig
FS, F_HZ = 2560.0, 13.0
W = 2 * np.pi * F_HZ


def grid_for(periods: float, fs: float = FS, f: float = F_HZ, t0: float = -0.0123) -> SampleGrid:
    return SampleGrid(int(periods * fs / f), fs, t0)


def test_plan_blocks_lengths_and_alignment():
    g = grid_for(41.6)  # 8192 samples at 2560 Hz hold 41.6 periods of 13 Hz
    t_up = 0.0371
    blocks = plan_blocks(g, F_HZ, 25, align_time=t_up)
    assert len(blocks) == 1
    b = blocks[0]
    assert b.aligned
    assert g.t0 <= b.t_start and b.t_end <= g.t_end
    # the start is an upward zero crossing of sin(w (t - t_up)): a whole number of periods away
    k = (b.t_start - t_up) * F_HZ
    assert abs(k - round(k)) < 1e-9
    assert len(plan_blocks(grid_for(60.0), F_HZ, 25)) == 2
    assert plan_blocks(grid_for(24.5), F_HZ, 25) == []
    # exactly 25.3 periods: no room to align, the block ends at the last sample
    g = grid_for(25.3)
    # an alignment half a period after the latest possible start cannot be reached
    (b,) = plan_blocks(g, F_HZ, 25, align_time=g.t_end - 24.5 / F_HZ)
    assert not b.aligned
    assert_allclose(b.t_end, g.t_end, rtol=0, atol=1e-12)


@pytest.mark.parametrize("fs", [2560.0, 512.0, 250.0])
def test_period_integrals_exact_boundaries_beat_rounded_periods(fs):
    # integral of sin^2(w t + 0.3) over one period is T/2 exactly
    g = grid_for(30.0, fs=fs)
    t = g.times()
    y = np.sin(W * t + 0.3) ** 2
    (b,) = plan_blocks(g, F_HZ, 25)
    got = period_integrals(y, g, b)
    T = 1 / F_HZ
    P = fs / F_HZ
    # error O((w h)^3) per period for a smooth periodic integrand; (2 pi / P)^3 / 10 covers
    # it with margin (measured: 5e-9 relative at P = 197, 2e-4 at P = 20)
    tol = (2 * np.pi / P) ** 3 / 10
    assert_allclose(got, T / 2, rtol=tol)
    assert_allclose(got.sum(), 25 * T / 2, rtol=tol / 5)
    # Eq. 19 as written, with P rounded to an integer number of samples, is biased by
    # up to 0.5 / P: here it is visibly worse than the exact-boundary rule
    Pi = int(round(P))
    i0 = int(np.ceil((b.t_start - g.t0) * fs))
    naive = y[i0 : i0 + 25 * Pi].sum() / fs
    assert abs(naive / (25 * T / 2) - 1) > 20 * abs(got.sum() / (25 * T / 2) - 1)


@pytest.mark.parametrize("phi", [0.2, np.pi / 4, 1.3])
def test_energy_of_sine_force_and_phase_shifted_velocity(phi):
    # F = F0 sin(w t), v = V cos(w t - phi), a = dv/dt. Over a period m a v integrates
    # to zero, so E_d = integral F v dt = F0 V (pi / w) sin(phi) (orthogonality of sin/cos)
    F0, V, m = 2.3, 0.04, 1.32
    g = grid_for(41.6)
    t = g.times()
    force = F0 * np.sin(W * t)
    vel = V * np.cos(W * t - phi)
    acc = -V * W * np.sin(W * t - phi)
    t_up = upward_zero_crossing(force, g, F_HZ)
    (b,) = plan_blocks(g, F_HZ, 25, align_time=t_up)
    q = block_quantities(force, acc, vel, m, g, b, peak_halfwidth=5)
    Ed_true = F0 * V * np.pi / W * np.sin(phi)
    # 1e-6: the exact-boundary rule's O((w h)^3) error at 197 samples per period
    assert_allclose(q.Ed_periods, Ed_true, rtol=1e-6)
    assert q.Ed_std < 1e-6 * Ed_true
    # sample max of a sine: low by up to (pi / P)^2 / 2 = 1.3e-4; the least-squares
    # parabola over +-5 samples (+-0.16 rad) leaves the quartic term of the cosine,
    # of order 0.16^4 / 100 = 7e-6 (measured 3.3e-6)
    assert_allclose(q.F0, F0, rtol=7e-6)
    # v = V sin(w t - phi + pi/2) lags the force by phi - pi/2
    assert_allclose(q.phase, phi - np.pi / 2, atol=1e-6)


def test_dc_offsets_do_not_bias_energy():
    # offsets on F, a and v change E_d only through mean(v) and mean(F_r) over whole
    # periods; removing the mean of F_r removes both effects (module docstring)
    F0, V, m, phi = 1.0, 0.02, 1.32, 0.7
    g = grid_for(41.6)
    t = g.times()
    force = F0 * np.sin(W * t)
    vel = V * np.cos(W * t - phi)
    acc = -V * W * np.sin(W * t - phi)
    (b,) = plan_blocks(g, F_HZ, 25)
    clean = block_quantities(force, acc, vel, m, g, b)
    off = block_quantities(force + 0.05, acc - 0.3, vel + 1e-3, m, g, b)
    assert_allclose(off.Ed, clean.Ed, rtol=1e-9)
    assert_allclose(off.F0, clean.F0, rtol=1e-12)
    assert_allclose(off.force_mean, 0.05, atol=1e-7)
    assert_allclose(off.accel_mean, -0.3, atol=1e-6)
    assert_allclose(off.velocity_mean, 1e-3, atol=1e-9)
    # without the mean removal the velocity offset alone would bias E_d by
    # u * integral F_r dt = 1e-3 * (0.05 + 1.32 * 0.3) * 25 T: far more than 1e-9
    Ed_biased = clean.Ed + 1e-3 * (0.05 + m * 0.3) / F_HZ
    assert abs(Ed_biased / clean.Ed - 1) > 1e-2


def test_force_amplitude_of_distorted_periodic_force():
    # Eq. 20 on F = sin(x) + 0.2 sin(3x + 0.4): half of max minus min, against a dense
    # grid of 2e6 points over one period (error < 1e-12)
    x = np.linspace(0, 2 * np.pi, 2_000_001)
    dense = np.sin(x) + 0.2 * np.sin(3 * x + 0.4)
    truth = 0.5 * (dense.max() - dense.min())
    g = grid_for(41.6)
    t = g.times()
    force = np.sin(W * t) + 0.2 * np.sin(3 * W * t + 0.4)
    (b,) = plan_blocks(g, F_HZ, 25, align_time=upward_zero_crossing(force, g, F_HZ))
    fmax, fmin = periods_max_min(force, g, b, halfwidth=0)
    raw = 0.5 * (fmax - fmin)
    # sample extremes are low by up to ~ (3 pi / P)^2 / 2 ~ 1e-3 on the 3rd harmonic
    assert np.all(raw <= truth + 1e-12)
    assert_allclose(raw, truth, rtol=2e-3)
    fmax, fmin = periods_max_min(force, g, b, halfwidth=2)
    # a parabola over +-2 samples at the peak leaves the quartic term, dominated by the
    # 3rd harmonic: 0.2 * 9 * (3 * 0.064)^2 / 12 * ... ~ 5e-5 (measured 1.9e-5); still 50x
    # better than the sample extremes
    assert_allclose(0.5 * (fmax - fmin), truth, rtol=5e-5)


def test_fundamental_and_phase_lag():
    g = grid_for(41.6)
    t = g.times()
    (b,) = plan_blocks(g, F_HZ, 25)
    y = 0.7 * np.sin(W * (t - b.t_start)) + 0.1 + 0.3 * np.cos(2 * W * t)
    assert_allclose(fundamental(y, g, b), -0.7j, atol=1e-7)
    assert_allclose(block_mean(y, g, b), 0.1, atol=1e-8)
    force = np.sin(W * t) + 0.1 * np.sin(3 * W * t)
    vel = 0.5 * np.sin(W * t - 0.6) + 0.05 * np.sin(3 * W * t - 1.0)
    assert_allclose(block_phase_lag(force, vel, g, b), 0.6, atol=1e-7)


def test_sliding_friction_cancels_offset():
    t = np.linspace(0, 1, 5001)
    v = np.sin(2 * np.pi * 3 * t)
    Fr = 0.4 * np.sign(v) + 0.07 + 0.01 * np.sin(2 * np.pi * 50 * t)  # offset and ripple
    # the ripple has zero median over the fast-sliding samples to ~1e-3 of its amplitude
    assert_allclose(sliding_friction(Fr, v), 0.4, atol=1e-3)
    assert np.isnan(sliding_friction(Fr, np.abs(v)))  # never slides backwards


def test_displacement_drift_is_removed():
    g = grid_for(41.6)
    t = g.times()
    (b,) = plan_blocks(g, F_HZ, 25)
    x = 1e-3 * np.sin(W * t) + 2e-4 * t + 5e-5
    slope, detrended = displacement_drift(x, g, b)
    # the periodic part takes the same value at every period boundary, so the slope
    # through the boundary values is the drift up to the linear interpolation between
    # samples: 1e-3 * (w h)^2 / 8 / duration ~ 1e-7 m/s at most
    assert_allclose(slope, 2e-4, atol=2e-7)
    # what is left is the sine, whose mean over whole periods is 0 (less one sample)
    assert abs(detrended.mean()) < 1e-3 / 25
    assert_allclose(detrended.std(), 1e-3 / np.sqrt(2), rtol=1e-2)
