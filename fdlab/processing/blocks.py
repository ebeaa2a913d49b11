"""Blocks of whole excitation periods cut from a uniformly sampled record (section 4.2).

A record holds samples ``y[i]`` at ``t0 + i / fs``; ``fs / f`` is rarely an integer, so a
period is not a whole number of samples. Instead of rounding the period to ``P`` samples
(Eq. 19 as written, which biases E_d by up to ``0.5 / P`` relative), every period here
is the exact time interval ``[t_k, t_k + T]`` and integrals over it are the exact
integrals of the piecewise-linear interpolant of the samples, the two partial sample
intervals at the ends included. For a smooth periodic integrand the error of that rule
over ``N`` whole periods is ``O(h^3 f'')`` per block (the Euler-Maclaurin ``h^2`` term
``f'(b) - f'(a)`` vanishes for whole periods), i.e. a relative error of order
``(w h)^3 / (2 pi N)``: about 2e-7 at 197 samples per period and 25 periods, 2e-4 at
20 samples per period (measured in ``tests/test_processing_blocks.py``).

Blocks are laid out from the end of the record backwards (the end is the most settled
part of a record acquired after the drive level was set) and, where the record leaves
room, start at an upward zero crossing of the force fundamental, so that the maxima and
minima of the force (Eq. 20) fall well inside each period.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from fdlab.processing.defaults import PERIODS_PER_BLOCK  # noqa: F401  (re-exported)


@dataclass(frozen=True)
class SampleGrid:
    """The time axis of a record: ``n`` samples at ``t0 + i / sample_rate``."""

    n: int
    sample_rate: float
    t0: float = 0.0

    @property
    def dt(self) -> float:
        return 1.0 / self.sample_rate

    @property
    def t_end(self) -> float:
        """Time of the last sample."""
        return self.t0 + (self.n - 1) / self.sample_rate

    def times(self) -> np.ndarray:
        return self.t0 + np.arange(self.n) / self.sample_rate


@dataclass(frozen=True)
class Block:
    """``n_periods`` whole periods of length ``period`` starting at ``t_start``."""

    index: int
    t_start: float
    period: float
    n_periods: int
    aligned: bool

    @property
    def t_end(self) -> float:
        return self.t_start + self.n_periods * self.period

    def boundaries(self) -> np.ndarray:
        """The ``n_periods + 1`` period boundaries in seconds."""
        return self.t_start + self.period * np.arange(self.n_periods + 1)

    def sample_slice(self, grid: SampleGrid) -> slice:
        """The samples with ``t_start <= t <= t_end`` (the interior of the block)."""
        return slice(*self.sample_bounds(grid.n, grid.sample_rate, grid.t0))

    def sample_bounds(self, n: int, sample_rate: float, t0: float) -> tuple[int, int]:
        """:meth:`sample_slice` (start, stop) on ``n`` samples at ``t0 + i / sample_rate``."""
        lo = max(0, math.ceil((self.t_start - t0) * sample_rate - 1e-9))
        hi = min(n, math.floor((self.t_end - t0) * sample_rate + 1e-9) + 1)
        return lo, hi


def _around(grid: SampleGrid, block: Block) -> tuple[slice, SampleGrid]:
    """The samples covering the block plus one on each side, and their grid."""
    lo, hi, t0 = around_bounds(block, grid.n, grid.sample_rate, grid.t0)
    return slice(lo, hi), SampleGrid(hi - lo, grid.sample_rate, t0)


def around_bounds(block: Block, n: int, sample_rate: float, t0: float) -> tuple[int, int, float]:
    """:func:`_around` as (start, stop, time of the start sample), without objects."""
    lo, hi = block.sample_bounds(n, sample_rate, t0)
    lo, hi = max(0, lo - 1), min(n, hi + 1)
    return lo, hi, t0 + lo / sample_rate


def period_integrals(y: np.ndarray, grid: SampleGrid, block: Block) -> np.ndarray:
    """Integral of ``y`` over each whole period of ``block`` (exact period boundaries).

    The exact integral of the piecewise-linear interpolant: with ``i_k`` the sample at or
    before boundary ``b_k`` and ``p_k`` the integral from sample ``i_k`` to ``b_k``,
    period ``k`` is ``dt (sum_{i_k <= j < i_k+1} y_j + (y_{i_k+1} - y_{i_k}) / 2) + p_{k+1}
    - p_k`` (the trapezoid rule between the two samples, one ``add.reduceat`` for all
    periods, plus the partial sample intervals at both ends).

    ``y`` may be a stack of signals on the grid (rows); the result is then
    ``(n_signals, n_periods)``.
    """
    s, sub = _around(grid, block)
    ys = np.asarray(y, dtype=float)[..., s]
    u = (block.boundaries() - sub.t0) * sub.sample_rate
    return period_integrals_rows(ys[..., None, :], u[None, :], sub.dt)[..., 0, :]


def period_integrals_rows(ys: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """:func:`period_integrals` of ``B`` windows at once: ``ys`` ``(..., B, W)`` holds the
    samples of each window (signals first), ``u`` ``(B, K + 1)`` the period boundaries of
    each in samples from its first sample; returns ``(..., B, K)``. One ``reduceat``
    over the flattened windows (the segment from one window's last boundary to the
    next window's first is computed and dropped)."""
    nb, width = ys.shape[-2:]
    lead = ys.shape[:-2]
    i = np.minimum(np.maximum(np.floor(u).astype(np.intp), 0), width - 2)
    alpha = u - i
    yi = np.take_along_axis(ys, np.broadcast_to(i, lead + i.shape), axis=-1)
    y1 = np.take_along_axis(ys, np.broadcast_to(i + 1, lead + i.shape), axis=-1)
    partial = dt * (alpha * yi + 0.5 * alpha * alpha * (y1 - yi))
    flat = (i + (np.arange(nb) * width)[:, None]).ravel()
    sums = np.add.reduceat(ys.reshape(lead + (nb * width,)), flat, axis=-1)
    sums = sums.reshape(lead + i.shape)[..., :-1]
    sums[..., i[:, 1:] == i[:, :-1]] = 0.0  # reduceat's value for an empty segment is y[i]
    trapezoid = dt * (sums + 0.5 * (yi[..., 1:] - yi[..., :-1]))
    return trapezoid + partial[..., 1:] - partial[..., :-1]


def block_mean(y: np.ndarray, grid: SampleGrid, block: Block) -> float:
    """Time average of ``y`` over the whole periods of ``block``."""
    return float(period_integrals(y, grid, block).sum() / (block.n_periods * block.period))


def fundamental(y: np.ndarray, grid: SampleGrid, block: Block, t_ref: float | None = None) -> complex:
    """Complex amplitude ``Y`` of the fundamental, ``y ~ Re(Y exp(i w (t - t_ref)))``.

    ``Y = (2 / (N T)) * integral y(t) exp(-i w (t - t_ref)) dt`` over the block's whole
    periods, ``w = 2 pi / T``; ``t_ref`` defaults to the block start. A sine
    ``A sin(w (t - t_ref))`` has ``Y = -i A``.
    """
    return fundamentals([y], grid, block, t_ref)[0]


def interpolant_weights(grid: SampleGrid, ta: float, tb: float) -> tuple[slice, np.ndarray]:
    """Weights ``w`` with ``integral_ta^tb interp(y) dt = w @ y[s]`` (``s`` the slice).

    The integral of the piecewise-linear interpolant is linear in the samples: the
    trapezoid weights ``dt (1/2, 1, ..., 1, 1/2)`` between the samples next to ``ta`` and
    ``tb``, corrected at both ends for the partial sample intervals (the same rule as
    :func:`integral_at`, as a dot product).
    """
    ua = (ta - grid.t0) * grid.sample_rate
    ub = (tb - grid.t0) * grid.sample_rate
    w = interpolant_weights_rows(np.array([ua]), np.array([ub]), grid.n, grid.dt)[0]
    ia = min(max(math.floor(ua), 0), grid.n - 2)
    ib = min(max(math.floor(ub), 0), grid.n - 2)
    return slice(ia, ib + 2), w[ia:ib + 2]


def interpolant_weights_rows(ua: np.ndarray, ub: np.ndarray, n: int, dt: float) -> np.ndarray:
    """:func:`interpolant_weights` of ``B`` spans ``[ua, ub]`` (in samples) of ``n``-sample
    windows, as ``(B, n)`` weights, zero outside each span's samples."""
    return _weights_at(*_span_ends(ua, ub, n), np.arange(n), dt)


def _span_ends(ua: np.ndarray, ub: np.ndarray, n: int):
    """The samples before the ends of spans ``[ua, ub]`` and the fractions after them."""
    ia = np.minimum(np.maximum(np.floor(ua).astype(np.intp), 0), n - 2)
    ib = np.minimum(np.maximum(np.floor(ub).astype(np.intp), 0), n - 2)
    return ia, ib, ua - ia, ub - ib


def _weights_at(ia, ib, aa, ab, cols: np.ndarray, dt: float) -> np.ndarray:
    """The interpolant weights of the spans at the sorted columns ``cols``, which hold
    every sample ``ia, ia + 1, ib, ib + 1`` of each span."""
    rows = np.arange(len(ia))
    at = (lambda p: p) if len(cols) and cols[-1] == len(cols) - 1 else (
        lambda p: np.searchsorted(cols, p))
    w = ((cols >= ia[:, None]) & (cols < ib[:, None] + 1)).astype(float)
    w[rows, at(ib + 1)] = 0.0
    w[rows, at(ia)] = 0.5
    w[rows, at(ib)] = 0.5
    same = ib == ia
    w[rows[same], at(ia[same])] = 0.0
    w[rows, at(ib)] += ab - 0.5 * ab * ab
    w[rows, at(ib + 1)] += 0.5 * ab * ab
    w[rows, at(ia)] -= aa - 0.5 * aa * aa
    w[rows, at(ia + 1)] -= 0.5 * aa * aa
    return dt * w


def phase_sums(ys: np.ndarray, ua: np.ndarray, ub: np.ndarray, dt: float,
               cos_a: np.ndarray, sin_a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sum_j ys[s, b, j] w[b, j] cos_a[j]`` and the same with ``sin_a``, ``(S, B)``, for
    the interpolant weights ``w`` of the spans ``[ua[b], ub[b]]`` (in samples) of the
    ``n``-sample windows ``ys`` ``(S, B, n)``: what :func:`fundamentals` sums.

    Inside a span every weight is ``dt``, so the sums are ``dt`` times one matrix
    product of all rows with the phase table, corrected at the few samples at both
    ends of the windows where the weight differs (the partial sample intervals, and
    zero outside the span); rows whose spans end farther in fall back to the full
    weights.
    """
    nsig, nb, n = ys.shape
    edge = 4
    ia, ib, aa, ab = _span_ends(ua, ub, n)
    if n < 2 * edge or ia.max() + 1 >= edge or ib.min() < n - edge:
        w = _weights_at(ia, ib, aa, ab, np.arange(n), dt)
        return (np.einsum("sbj,bj->sb", ys, w * cos_a), np.einsum("sbj,bj->sb", ys, w * sin_a))
    cols = np.r_[0:edge, n - edge:n]
    corr = _weights_at(ia, ib, aa, ab, cols, dt) - dt  # (B, 2 edge)
    flat = ys.reshape(nsig * nb, n)
    ends = ys[..., cols]
    zc = dt * (flat @ cos_a).reshape(nsig, nb) + np.einsum("sbe,be->sb", ends, corr * cos_a[cols])
    zs = dt * (flat @ sin_a).reshape(nsig, nb) + np.einsum("sbe,be->sb", ends, corr * sin_a[cols])
    return zc, zs


#: grids longer than this get no cached phase table (memory: 16 bytes per sample)
_PHASE_CACHE_MAX_N = 1 << 18


def _phase_table(n: int, sample_rate: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of ``w j / sample_rate``, j = 0 .. n-1, ``w = 2 pi / period``."""
    alpha = (2.0 * np.pi / period) * (np.arange(n) / sample_rate)
    return np.cos(alpha), np.sin(alpha)


_cached_phase_table = functools.lru_cache(maxsize=8)(_phase_table)


def phase_table(grid: SampleGrid, period: float) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of ``w (t_j - t0)`` on the samples of ``grid``, ``w = 2 pi / period``.

    Cached for 8 (length, rate, period) combinations (at most 32 MB): the records of a
    campaign share their grids and frequencies, so a table is computed once per
    frequency instead of once per block. Read-only.
    """
    if grid.n <= _PHASE_CACHE_MAX_N:
        return _cached_phase_table(grid.n, float(grid.sample_rate), float(period))
    return _phase_table(grid.n, grid.sample_rate, period)


def _weighted_phase(grid: SampleGrid, ta: float, tb: float,
                    period: float) -> tuple[slice, np.ndarray, np.ndarray]:
    """The samples of ``[ta, tb]`` and their interpolant weights times cos and sin of the
    grid's phase table."""
    s, weights = interpolant_weights(grid, ta, tb)
    cos_a, sin_a = phase_table(grid, period)
    return s, weights * cos_a[s], weights * sin_a[s]


#: the same for the span of all whole periods of a grid (one per grid and frequency)
_span_weighted_phase = functools.lru_cache(maxsize=8)(_weighted_phase)


def fundamentals(ys, grid: SampleGrid, block: Block, t_ref: float | None = None) -> list[complex]:
    """:func:`fundamental` of several signals on one grid (one phasor for all).

    The integral is the dot product of the samples with the interpolant weights
    (:func:`interpolant_weights`) and ``exp(-i w (t - t_ref))``, the latter from the
    grid's phase table (:func:`phase_table`, angle ``a_j = w (t_j - t0)``) rotated by
    ``phi = w (t_ref - t0)``: ``sum z cos(a - phi) = cos phi sum z cos a + sin phi
    sum z sin a``, and likewise for sin. The same rule as :func:`period_integrals`,
    without trigonometry per block or complex temporaries.
    """
    t_ref = block.t_start if t_ref is None else t_ref
    s, wcos, wsin = _weighted_phase(grid, block.t_start, block.t_end, block.period)
    if isinstance(ys, list | tuple):
        stack = np.stack([np.asarray(y, dtype=float)[s] for y in ys])
    else:
        stack = np.atleast_2d(np.asarray(ys, dtype=float)[..., s])
    return rotate_phasors(stack @ wcos, stack @ wsin, block, t_ref - grid.t0)


def rotate_phasors(zc: np.ndarray, zs: np.ndarray, block: Block, dt_ref: float) -> list[complex]:
    """The complex amplitudes of :func:`fundamentals` from the sums ``zc = sum z w cos a``
    and ``zs = sum z w sin a`` of each signal, ``dt_ref = t_ref - t0`` of their grid."""
    phi = 2.0 * np.pi / block.period * dt_ref
    cp, sp = math.cos(phi), math.sin(phi)
    scale = 2.0 / (block.n_periods * block.period)
    return [complex(scale * (cp * c + sp * z), -scale * (cp * z - sp * c))
            for c, z in zip(np.ravel(zc).tolist(), np.ravel(zs).tolist(), strict=True)]


def whole_periods(grid: SampleGrid, frequency: float) -> int:
    """Number of whole excitation periods between the first and last sample."""
    return int(math.floor((grid.t_end - grid.t0) * frequency + 1e-9))


def plan_blocks(
    grid: SampleGrid,
    frequency: float,
    periods_per_block: int = PERIODS_PER_BLOCK,
    align_time: float | None = None,
) -> list[Block]:
    """Lay out non-overlapping blocks of whole periods, from the end of the record back.

    Parameters
    ----------
    grid : SampleGrid
        The record's time axis.
    frequency : float
        Excitation frequency in Hz (the manifest's ``excitation_hz``).
    periods_per_block : int
        Whole periods per block.
    align_time : float, optional
        A time at which a block may start (e.g. an upward zero crossing of the force
        fundamental); blocks then start at ``align_time + k T`` when the record leaves
        room, otherwise (a record shorter than ``periods_per_block + 1`` periods) the only
        block ends at the last sample and ``aligned`` is False.

    Returns
    -------
    list of Block
        Earliest block first; empty when the record is shorter than one block.
    """
    if periods_per_block < 1:
        raise ValueError(f"periods_per_block must be >= 1, got {periods_per_block}")
    if not (math.isfinite(frequency) and frequency > 0 and math.isfinite(grid.sample_rate)
            and grid.sample_rate > 0 and math.isfinite(grid.t0)):
        raise ValueError(f"plan_blocks needs a finite frequency and sample rate > 0 and a "
                         f"finite t0, got {frequency!r} Hz, {grid.sample_rate!r} Hz, "
                         f"t0 {grid.t0!r}")
    period = 1.0 / frequency
    length = periods_per_block * period
    t_first, t_last = grid.t0, grid.t_end
    latest = t_last - length
    if not latest >= t_first - 1e-9 * period:  # also when a time is not finite
        return []
    # the loop below must end on any input: every block covers at least one sample (no
    # more blocks than samples), and each step moves the start back (a length below the
    # resolution of the start time, as for 1e20 Hz, would not)
    if length * grid.sample_rate < 1.0 or not (latest - length < latest):
        raise ValueError(f"plan_blocks: a block of {periods_per_block} periods of "
                         f"{frequency:g} Hz covers fewer than one sample at "
                         f"{grid.sample_rate:g} Hz; check the frequency and the sample rate")
    aligned = False
    start = latest
    if align_time is not None and math.isfinite(align_time):
        k = math.floor((latest - align_time) / period + 1e-9)
        candidate = align_time + k * period
        if candidate >= t_first - 1e-9 * period:
            start, aligned = max(candidate, t_first), True
    starts = []
    while start >= t_first - 1e-9 * period:
        starts.append(max(start, t_first))
        start -= length
    starts.reverse()
    return [Block(i, s, period, periods_per_block, aligned) for i, s in enumerate(starts)]


def upward_zero_crossing(y: np.ndarray, grid: SampleGrid, frequency: float) -> float | None:
    """A time where the fundamental of ``y`` crosses zero upwards, from all whole periods.

    Returns None when the record holds no whole period or ``y`` has no fundamental.
    """
    n = whole_periods(grid, frequency)
    if n < 1:
        return None
    span = Block(0, grid.t_end - n / frequency, 1.0 / frequency, n, False)
    s, wcos, wsin = _span_weighted_phase(grid, span.t_start, span.t_end, span.period)
    ys = np.asarray(y, dtype=float)[s]
    phi = 2.0 * np.pi / span.period * (span.t_start - grid.t0)
    c, z = float(ys @ wcos), float(ys @ wsin)
    # as in fundamentals(); the positive scale 2 / (n T) does not change the angle
    Y = complex(math.cos(phi) * c + math.sin(phi) * z, -(math.cos(phi) * z - math.sin(phi) * c))
    if abs(Y) == 0.0:
        return None
    # y ~ |Y| cos(w (t - t_s) + arg Y) = |Y| sin(w (t - t_s) + arg Y + pi/2): zero, rising,
    # where w (t - t_s) = -(arg Y + pi/2)
    w = 2.0 * np.pi * frequency
    return span.t_start - (np.angle(Y) + 0.5 * np.pi) / w


def periods_max_min(
    y: np.ndarray, grid: SampleGrid, block: Block, halfwidth: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Maximum and minimum of ``y`` in each whole period of ``block``.

    Parameters
    ----------
    halfwidth : int
        0: the largest and smallest sample of the period (Eq. 20 as written). ``w > 0``:
        the extreme is located on a ``2 w + 1``-sample moving average (so that one noisy
        sample does not choose it), and a least-squares parabola through the ``2 w + 1``
        raw samples around it, re-centred once on its vertex, gives the extreme value
        (neighbouring periods' samples included). This removes the sampling bias of the
        sample maximum (up to ``(pi / P)^2 / 2`` relative) and the upward bias that
        noise gives a sample maximum (about ``2 sigma`` for a few hundred samples). Where
        the parabola is not concave (convex) or its vertex leaves the window, the
        sample extreme is kept.
    """
    return periods_max_min_batch([(y, grid, block)], halfwidth)[0]


def periods_max_min_batch(items, halfwidth: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`periods_max_min` of several blocks ``(y, grid, block)`` (of one or several
    records), each as alone: the period bounds of all blocks with one number of periods
    in one 2-D computation, the moving average per block (``np.convolve``, the same
    values), then the extremes of all periods of all blocks located in one pass over the
    averages laid end to end, and all parabolas fitted at once on the signals laid end
    to end (each fit stays inside its own record)."""
    by_periods: dict[int, list[int]] = {}
    for k, (_, _, block) in enumerate(items):
        by_periods.setdefault(block.n_periods, []).append(k)
    order: list[int] = []
    parts: list[tuple[np.ndarray, ...]] = []
    for n_periods, ks in by_periods.items():
        grids = [items[k][1] for k in ks]
        blocks = [items[k][2] for k in ks]
        n = np.array([g.n for g in grids])
        t0 = np.array([g.t0 for g in grids])[:, None]
        fs = np.array([g.sample_rate for g in grids])[:, None]
        t_start = np.array([bl.t_start for bl in blocks])[:, None]
        period = np.array([bl.period for bl in blocks])[:, None]
        # as Block.boundaries(), row by row
        c = np.ceil(((t_start + period * np.arange(n_periods + 1)) - t0) * fs - 1e-9).astype(np.intp)
        lo = np.minimum(np.maximum(c[:, :-1], 0), (n - 1)[:, None])
        hi = np.minimum(np.maximum(c[:, 1:], 1), n[:, None])  # exclusive
        # the moving average only where it is looked at (samples lo[0] .. lo[-1] +
        # width - 1) plus the halfwidth on each side, so that every value is the whole
        # record's average
        last = np.minimum(n, lo[:, -1] + (hi - lo).max(axis=1))
        w0 = np.maximum(0, lo[:, 0] - halfwidth)
        w1 = np.minimum(n, last + halfwidth)
        order += ks
        parts.append((lo, hi, last, w0, w1))
    lo, hi = (np.concatenate([p_[i].ravel() for p_ in parts]) for i in (0, 1))
    last, w0, w1 = (np.concatenate([p_[i] for p_ in parts]) for i in (2, 3, 4))
    kernel = np.full(2 * halfwidth + 1, 1.0 / (2 * halfwidth + 1)) if halfwidth > 0 else None
    locals_ = []
    for k, a, b in zip(order, w0.tolist(), w1.tolist(), strict=True):
        local = items[k][0][a:b]
        locals_.append(np.convolve(local, kernel, mode="same") if kernel is not None else local)
    counts = np.array([items[k][2].n_periods for k in order])
    owner = np.repeat(np.arange(len(order)), counts)  # the block of each period
    shift = (w0 - (np.cumsum(w1 - w0) - (w1 - w0)))[owner]  # sample = averages index + shift
    lo = lo - shift  # index of each period's first sample in the averages laid end to end
    widths = hi - shift - lo
    width = int(widths.max())
    # each period's averages as a row of ``width`` (a copy of contiguous windows; the
    # samples past a shorter period's end are masked, the padding covers the last one)
    flat_avg = np.concatenate(locals_ + [np.full(width, -np.inf)])
    vals = sliding_window_view(flat_avg, width)[lo]
    tail = range(int(widths.min()), width)
    masks = [widths <= c for c in tail] if len(tail) <= 4 else None
    invalid = None if masks is not None else np.arange(width) >= widths[:, None]

    def mask(value: float) -> None:
        if masks is None:
            vals[invalid] = value
        else:
            for c, m in zip(tail, masks, strict=True):
                vals[m, c] = value

    mask(-np.inf)
    jmax = lo + vals.argmax(axis=1)  # the first of equal maxima, as np.argmax
    mask(np.inf)
    jmin = lo + vals.argmin(axis=1)
    # the signals laid end to end: extreme k is sample j[k] of signal ``sig[k]``
    signals: dict[int, int] = {}  # id of a signal -> its index in ``ys``
    ys = []
    for k in order:
        if id(items[k][0]) not in signals:
            signals[id(items[k][0])] = len(ys)
            ys.append(items[k][0])
    sig = np.array([signals[id(items[k][0])] for k in order])[owner]
    sig = np.concatenate([sig, sig])
    j = np.concatenate([jmax, jmin]) + np.concatenate([shift, shift])
    lengths = np.array([len(y) for y in ys])
    y_base = (np.cumsum(lengths) - lengths)[sig]
    flat = ys[0] if len(ys) == 1 else np.concatenate(ys)
    if halfwidth == 0:
        ext = flat[j + y_base].astype(float)
    else:
        ext = _refine_extremes(flat, j, halfwidth, np.repeat([1.0, -1.0], len(lo)),
                               y_base, lengths[sig])
    out: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(items)
    total, k0 = len(lo), 0
    for k, cnt in zip(order, counts.tolist(), strict=True):
        out[k] = (ext[k0:k0 + cnt], ext[total + k0:total + k0 + cnt])
        k0 += cnt
    return out


@functools.lru_cache(maxsize=16)
def _parabola_fit(w: int) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares operator (3, 2w+1) of a parabola on the offsets -w..w, and the offsets."""
    s = np.arange(-w, w + 1)
    return np.linalg.pinv(np.stack([np.ones_like(s), s, s * s], axis=1).astype(float)), s


def _parabola_vertex(y: np.ndarray, j: np.ndarray, w: int,
                     sign: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertex offset (inf where not concave), vertex value and concavity of the LS parabola
    through ``sign * y[j-w : j+w+1]`` (the fit is linear: ``sign`` times the
    coefficients of ``y``, exactly)."""
    op, s = _parabola_fit(w)
    c0, c1, c2 = sign * (op @ y[j[:, None] + s].T)
    concave = c2 < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = -c1 / (2.0 * c2)
        value = c0 - c1 * c1 / (4.0 * c2)
    offset[~concave] = np.inf
    return offset, value, concave


def _refine_extremes(y: np.ndarray, j: np.ndarray, w: int, sign: np.ndarray,
                     base: np.ndarray | int = 0, n: np.ndarray | int | None = None) -> np.ndarray:
    """Parabola-refined maxima (``sign`` +1) and minima (-1) at the samples ``j``.

    ``y`` may hold several records one after another: extreme ``k`` is then sample
    ``j[k]`` of the record of ``n[k]`` samples starting at ``y[base[k]]`` (the windows
    stay inside it)."""
    n = len(y) if n is None else n
    base = np.broadcast_to(base, j.shape)
    n = np.broadcast_to(n, j.shape)
    out = y[j + base].astype(float)
    inside = (j >= w) & (j < n - w)
    jj, sg, bb, nn = j[inside], sign[inside], base[inside], n[inside]
    offset, _, ok = _parabola_vertex(y, jj + bb, w, sg)
    ok &= np.abs(offset) <= w
    step = np.round(offset)
    step[~ok] = 0
    j2 = np.minimum(np.maximum(jj + step.astype(np.intp), w), nn - 1 - w)
    offset2, value2, ok2 = _parabola_vertex(y, j2 + bb, w, sg)
    ok2 &= ok & (np.abs(offset2) <= w)
    out[inside] = np.where(ok2, sg * value2, out[inside])
    return out
