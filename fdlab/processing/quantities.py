"""Per-block quantities of section 4.2: F_r (Eq. 18), E_d (Eq. 19), F0 (Eq. 20), phase.

DC offsets. The force cell and the accelerometer carry DC offsets, the LDV velocity may
carry a small one. A constant offset ``c`` in F_r (from the force, or ``-m`` times the
acceleration offset) changes ``integral F_r v dt`` by ``c * integral v dt``, i.e. by ``c``
times the net displacement over the block, and an offset ``u`` in v changes it by
``u * integral F_r dt``. Both vanish when the mean of F_r over the block's whole periods is
removed before integrating, because ``integral (F_r - mean F_r)(v + u) dt = integral
(F_r - mean F_r) v dt`` exactly for whole periods. That is what :func:`block_quantities`
does. It assumes the true friction force has no mean over a period, which holds for the
free mass in periodic steady state (``m * mean(a) = 0`` over whole periods, so a mean of
F_r would have to be a DC load from the shaker, which the rig of Fig. 7 has none of). F0
by Eq. 20 is a peak-to-peak measure and ignores offsets anyway.

The LDV displacement is not used for any quantity; its drift (the straight line through
its values at the period boundaries) is reported and removed for plotting only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fdlab.processing.blocks import (
    Block,
    SampleGrid,
    around_bounds,
    fundamentals,
    period_integrals_rows,
    periods_max_min_batch,
    phase_sums,
    phase_table,
    rotate_phasors,
)
from fdlab.processing.stats import mean, median


def friction_force(force: np.ndarray, acceleration: np.ndarray, mass: float) -> np.ndarray:
    """F_r(t) = F0(t) - m a(t), the friction force on the free mass (Eq. 18)."""
    return force - mass * acceleration


@dataclass(frozen=True)
class BlockQuantities:
    """What one block of whole periods gives.

    Attributes
    ----------
    F0 : float
        Force amplitude, mean over the periods of half of max minus min (Eq. 20), N.
    F0_periods : numpy.ndarray
        The per-period values.
    Ed : float
        Dissipated energy per period, mean over the block (Eq. 19), J.
    Ed_periods : numpy.ndarray
        The per-period values (their scatter is the period-to-period variation).
    phase : float
        Lag of the velocity's fundamental behind the force's fundamental, rad, in
        (-pi, pi]; 0 for a pure damper, pi/2 for the mass without friction, about pi/4
        at the optimum (section 4.1).
    phase_friction : float
        Lag of the fundamental of F_r behind the force's fundamental, rad. For Coulomb
        sliding the friction force reverses with the velocity's zero crossings, so this
        is the lag of those crossings, the phase the paper reads off Fig. 9
        (``theory.coulomb_phase_shift``; pi/4 at the optimum, Eq. 8).
    friction_direct : float
        Friction force read directly from F_r while sliding fast: half the difference of
        the medians of F_r over the samples with ``v > 0.5 max v`` and ``v < -0.5 max|v|``
        (offsets cancel), N. NaN when the block never slides that fast.
    Fr_mean : float
        Mean of F_r over the block (what the offset treatment removed), N.
    force_mean, accel_mean, velocity_mean : float
        Means over the block (the channels' DC offsets for a periodic motion).
    force_amp, accel_amp, velocity_amp : float
        Amplitudes of the fundamentals of the force, acceleration and velocity (N,
        m/s^2, m/s), for the plausibility checks (:mod:`fdlab.processing.plausibility`).
        The acceleration's is ``|F - F_r| / m`` of the fundamentals (Eq. 18), which costs
        no further sum over the samples.
    """

    F0: float
    F0_periods: np.ndarray
    Ed: float
    Ed_periods: np.ndarray
    phase: float
    phase_friction: float
    friction_direct: float
    Fr_mean: float
    force_mean: float
    accel_mean: float
    velocity_mean: float
    force_amp: float = float("nan")
    accel_amp: float = float("nan")
    velocity_amp: float = float("nan")

    @property
    def Ed_std(self) -> float:
        """Standard deviation of E_d between the periods, J."""
        return float(np.std(self.Ed_periods, ddof=1)) if len(self.Ed_periods) > 1 else 0.0

    @property
    def F0_std(self) -> float:
        """Standard deviation of F0 between the periods, N."""
        return float(np.std(self.F0_periods, ddof=1)) if len(self.F0_periods) > 1 else 0.0


def force_amplitudes_periods(items) -> list[np.ndarray]:
    """Half of max minus min of the force in each period (Eq. 20) of the blocks of
    :func:`blocks_quantities`'s ``items``, those with one peak halfwidth in one
    :func:`~fdlab.processing.blocks.periods_max_min_batch`."""
    out: list[np.ndarray | None] = [None] * len(items)
    by_width: dict[int, list[int]] = {}
    for k, item in enumerate(items):
        by_width.setdefault(item[5], []).append(k)
    for halfwidth, ks in by_width.items():
        extremes = periods_max_min_batch([(items[k][0], items[k][3], items[k][4]) for k in ks],
                                         halfwidth)
        for k, (fmax, fmin) in zip(ks, extremes, strict=True):
            out[k] = 0.5 * (fmax - fmin)
    return out


def block_phase_lag(force: np.ndarray, other: np.ndarray, grid: SampleGrid, block: Block) -> float:
    """Lag of the fundamental of ``other`` behind the force's fundamental, rad in (-pi, pi].

    The block need not hold a whole number of samples per period (exact period
    boundaries, :func:`fdlab.processing.blocks.fundamental`). The simulator's phase
    shift (:func:`fdlab.harmonics.crossing_lag`) is read from zero crossings instead.
    """
    return _lag(*fundamentals([force, other], grid, block))


def _lag(F: complex, V: complex) -> float:
    if F == 0 or V == 0:
        return float("nan")
    z = F / V
    return float(np.arctan2(z.imag, z.real))  # np.angle(z) without its wrapper


def sliding_friction(Fr: np.ndarray, velocity: np.ndarray, fraction: float = 0.5) -> float:
    """Friction force read from F_r while sliding at more than ``fraction`` of the peak speed.

    Half the difference of the medians of F_r over ``v > fraction * max(v)`` and over
    ``v < fraction * min(v)``, so that a DC offset of F_r cancels. NaN when either side has
    no samples (the block does not slide both ways).
    """
    Fr = np.asarray(Fr, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    return sliding_frictions(Fr[None, :], velocity[None, :], fraction)[0]


def sliding_frictions(Fr: np.ndarray, velocity: np.ndarray, fraction: float = 0.5) -> list[float]:
    """:func:`sliding_friction` of each row of ``(blocks, samples)`` arrays."""
    if velocity.shape[1] == 0:
        return [float("nan")] * len(velocity)
    vmax, vmin = velocity.max(axis=1), velocity.min(axis=1)
    pos_all = velocity > (fraction * vmax)[:, None]
    neg_all = velocity < (fraction * vmin)[:, None]
    out = []
    for b, (hi, lo) in enumerate(zip(vmax.tolist(), vmin.tolist(), strict=True)):
        if not (hi > 0 > lo):
            out.append(float("nan"))
            continue
        pos, neg = Fr[b][pos_all[b]], Fr[b][neg_all[b]]
        if len(pos) == 0 or len(neg) == 0:
            out.append(float("nan"))
            continue
        out.append(float(0.5 * (median(pos) - median(neg))))
    return out


def block_quantities(
    force: np.ndarray,
    acceleration: np.ndarray,
    velocity: np.ndarray,
    mass: float,
    grid: SampleGrid,
    block: Block,
    peak_halfwidth: int = 0,
) -> BlockQuantities:
    """F0 (Eq. 20), E_d (Eqs. 18-19), phase and direct friction force of one block.

    The mean of F_r over the block is removed before E_d is integrated (see the module
    docstring: this makes E_d insensitive to DC offsets of all three channels). The
    integral is linear in the integrand, so ``integral (F_r - c) v = integral F_r v -
    c integral v`` per period: all period integrals (F_r, v, F, a, F_r v) come from one
    pass over the stacked signals on the block's samples.
    """
    return blocks_quantities([(force, acceleration, velocity, grid, block, peak_halfwidth)],
                             mass)[0]


def blocks_quantities(items, mass: float) -> list[BlockQuantities]:
    """:func:`block_quantities` of several blocks (of one or several records), each as
    alone: ``items`` holds ``(force, acceleration, velocity, grid, block, peak_halfwidth)``.

    Blocks with the same window (samples, position of the block in it, sample rate,
    period, periods) are stacked as rows, so that F_r, the period integrals, the
    fundamentals and the sliding samples take a few numpy calls per group of blocks
    instead of per block; F0 by :func:`force_amplitudes_periods`.
    """
    out: list[BlockQuantities | None] = [None] * len(items)
    F0_periods = force_amplitudes_periods(items)
    # (item, window start and stop, time of the window's first sample and of the first
    # sample of the period integrals' samples in it) by window layout
    groups: dict[tuple, list[tuple[int, int, int, float, float]]] = {}
    for k, (_, _, _, grid, block, _) in enumerate(items):
        fs = grid.sample_rate
        s0, s1 = block.sample_bounds(grid.n, fs, grid.t0)
        lo, hi = max(0, s0 - 1), min(grid.n, s1 + 1)  # what the integrals look at
        sub_t0 = grid.t0 + lo / fs
        j0, j1, sub2_t0 = around_bounds(block, hi - lo, fs, sub_t0)  # as _around(sub)
        key = (hi - lo, s0 - lo, s1 - lo, j0, j1, fs, block.period, block.n_periods)
        groups.setdefault(key, []).append((k, lo, hi, sub_t0, sub2_t0))
    for key, members in groups.items():
        width, i0, i1, j0, j1, fs, period, n_periods = key
        stack = np.empty((5, len(members), width))  # F_r, v, F, a, F_r v per block
        for b, (k, lo, hi, _, _) in enumerate(members):
            force, acceleration, velocity = items[k][:3]
            stack[2, b], stack[3, b], stack[1, b] = force[lo:hi], acceleration[lo:hi], velocity[lo:hi]
        np.subtract(stack[2], mass * stack[3], out=stack[0])  # Eq. 18
        np.multiply(stack[0], stack[1], out=stack[4])
        blocks = [items[k][4] for k, *_ in members]
        t_start = np.array([bl.t_start for bl in blocks])
        sub_t0 = np.array([m[3] for m in members])
        sub2_t0 = np.array([m[4] for m in members])
        u = ((t_start[:, None] + period * np.arange(n_periods + 1)) - sub2_t0[:, None]) * fs
        ints = period_integrals_rows(stack[..., j0:j1], u, 1.0 / fs)
        means = ints[:4].sum(axis=-1) / (n_periods * period)
        Fr_mean, v_mean, F_mean, a_mean = means
        Ed_periods = ints[4] - Fr_mean[:, None] * ints[1]
        # fundamentals of F, v and F_r over the whole periods (as blocks.fundamentals)
        t_end = np.array([bl.t_end for bl in blocks])
        zc, zs = phase_sums(stack[:3], (t_start - sub_t0) * fs, (t_end - sub_t0) * fs,
                            1.0 / fs, *phase_table(SampleGrid(width, fs), period))
        friction = sliding_frictions(stack[0][:, i0:i1] - Fr_mean[:, None],
                                     stack[1][:, i0:i1] - v_mean[:, None])
        for b, (k, _, _, t0_window, _) in enumerate(members):
            block = items[k][4]
            Frh, Vh, Fh = rotate_phasors(zc[:, b], zs[:, b], block, block.t_start - t0_window)
            out[k] = BlockQuantities(
                F0=float(mean(F0_periods[k])),
                F0_periods=F0_periods[k],
                Ed=float(mean(Ed_periods[b])),
                Ed_periods=Ed_periods[b],
                phase=_lag(Fh, Vh),
                phase_friction=_lag(Fh, Frh),
                friction_direct=friction[b],
                Fr_mean=float(Fr_mean[b]),
                force_mean=float(F_mean[b]),
                accel_mean=float(a_mean[b]),
                velocity_mean=float(v_mean[b]),
                force_amp=abs(Fh),
                accel_amp=abs(Fh - Frh) / mass,
                velocity_amp=abs(Vh),
            )
    return out


def displacement_drift(displacement: np.ndarray, grid: SampleGrid, block: Block,
                       first: int = 0) -> tuple[float, np.ndarray]:
    """Drift rate (m/s) of the LDV displacement over the block and the detrended samples.

    The displacement is interpolated at the block's ``N + 1`` period boundaries, where a
    periodic motion takes one and the same value; the least-squares slope through those
    points is the drift (exact for a linear drift, whatever the phase of the motion),
    and the line through them and then the mean are removed from the block's samples.
    Only the block's samples (and one on each side) are looked at; the slope is the
    closed-form least-squares slope about the mean boundary time, and the block's mean
    after detrending follows from the line's value at the mean sample time. ``first``:
    the detrended samples from the block's sample ``first`` on (the whole block's mean
    removed), e.g. for a snippet.
    """
    b = block.boundaries()
    s = block.sample_slice(grid)
    lo, hi = max(0, s.start - 1), min(grid.n, s.stop + 1)
    t = grid.t0 + np.arange(lo, hi) / grid.sample_rate  # = grid.times()[lo:hi]
    xb = np.interp(b, t, displacement[lo:hi])
    b_mean = mean(b)
    tc = b - b_mean
    intercept = mean(xb)
    slope = float(tc @ (xb - intercept) / (tc @ tc))
    t_mean = grid.t0 + (s.start + s.stop - 1) / (2.0 * grid.sample_rate)  # of the samples
    offset = mean(displacement[s]) - (intercept + slope * (t_mean - b_mean))
    k = s.start + first
    return slope, displacement[k:s.stop] - (intercept + slope * (t[k - lo:s.stop - lo] - b_mean)) - offset
