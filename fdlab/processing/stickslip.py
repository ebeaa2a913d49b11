"""Stick-slip or continuous sliding, per record, from acceleration and velocity (section 4.2).

The paper's test: stick is the velocity at zero *while* the acceleration is zero;
continuous sliding shows a non-zero acceleration where the velocity crosses zero. Both
conditions are evaluated against the noise of the record:

* the noise of each channel is estimated robustly from its 4th differences
  (``var(d4) = 70 sigma^2`` for white noise; the median absolute deviation ignores the
  jumps of the acceleration at the stick/slip switches), with a floor of the
  quantisation step over sqrt(12) (the smallest step between distinct sample values) and
  a relative floor for noise-free signals;
* a sample is *at rest* when ``|v| <= k sigma_v`` and ``|a| <= k sigma_a`` (``k = 4``:
  a sample of pure Gaussian noise passes with probability 6e-5), the velocity after a
  light moving average (about 1/64 of a period; the velocity is continuous), the
  acceleration raw (it jumps to zero where a stick starts, and smoothing would eat a
  sample of every stick there); gaps of up to two samples in a run of rest are closed,
  and runs shorter than ``min_run`` (3) samples are ignored;
* every passage of the velocity through its noise band (``|v| <= k sigma_v``, or a
  direct sign change between two samples outside it) is one *event*: a stick when it
  holds a run of rest, a sliding crossing otherwise. Its *margin* is the run length over
  ``min_run`` for a stick and ``min |a| / (k sigma_a)`` over the passage for a crossing.

Bias of the stick fraction: where a stick ends with Fs = Fd the acceleration ramps up from
zero, so each stick is lengthened by ``k sigma_a / (da/dt)``; with 1 % noise on the
acceleration that is about 1.5 % of the period (0.3 % noise: 0.3 %), measured in
``tests/test_processing_stickslip.py``. Sticks shorter than ``min_run`` samples are not
seen at all: one drive step below the transition a record can read as continuous.

The record is ``stick`` when the velocity never leaves its band (or rests for more than
98 % of the block), otherwise ``stick-slip`` when most events are sticks and
``continuous`` when most are crossings. The confidence is the share of events that agree
with that decision times ``min(1, median margin / 2)``: 1 for a clear record, small at
the transition, where no measurement can tell the regimes apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fdlab.processing.stats import median, row_medians

#: noise band half-width in standard deviations
K_SIGMA = 4.0
#: relative floor of the noise estimate (fraction of the channel's peak magnitude)
REL_FLOOR = 2.5e-4
#: fraction of the block at rest above which a record is "stick"
STICK_ALL = 0.98
#: moving-average width for the acceleration (1: none, see above)
SMOOTH_A = 1

REGIMES = ("stick", "stick-slip", "continuous")


@dataclass(frozen=True)
class RegimeResult:
    """Regime of one block.

    Attributes
    ----------
    regime : str
        ``stick``, ``stick-slip`` or ``continuous``.
    stick_fraction : float
        Fraction of the block's duration at rest (runs of rest only).
    confidence : float
        In [0, 1]; see the module docstring.
    n_stick, n_cross : int
        Events of each kind in the block.
    crossing_accel : float
        Median over sliding crossings of ``min |a|`` at the crossing divided by the
        acceleration's peak magnitude; NaN when there is no crossing. Near 0 at the
        transition, large in clear continuous sliding.
    sigma_v, sigma_a : float
        Noise estimates used (after smoothing), m/s and m/s^2.
    """

    regime: str
    stick_fraction: float
    confidence: float
    n_stick: int
    n_cross: int
    crossing_accel: float
    sigma_v: float
    sigma_a: float


def quantisation_step(x: np.ndarray) -> float:
    """The step of the grid that a quantised record's values lie on (0 for float data).

    A 16-bit record has values on a grid; its step is the smallest difference between
    sorted distinct values. Differences below 1e-6 of the largest one (text rounding of
    an export) are ignored. A record with more distinct values than half its length
    is not quantised at a step that matters.
    """
    x = np.asarray(x, dtype=float).ravel()
    if _many_distinct(x):
        return 0.0
    srt = np.sort(x)
    d = np.diff(srt)
    d = d[d != 0]  # the steps between distinct values (np.unique without the copy)
    if len(d) < 2 or len(d) + 1 > len(srt) // 2:
        return 0.0
    d = d[d > 1e-6 * d.max()]
    return float(d.min())


#: bins of the distinct-value bound: about 4 x the block lengths of the rig (4-5 k samples)
_HASH_BINS = 1 << 14


def _many_distinct(x: np.ndarray) -> bool:
    """True when ``x`` provably holds more than ``len(x) // 2`` distinct values.

    Without sorting: equal values have equal bit patterns (after ``+ 0.0``, which turns
    -0.0 into 0.0), so they fall into the same of the ``_HASH_BINS`` bins given by their
    lowest 14 bits, and the number of occupied bins (one ``bincount``) is a lower bound
    of the number of distinct values. Float noise fills about 1 - exp(-n / bins) of the
    bins; a quantised record fills few and goes on to the sort. False means "not shown",
    never "not many"; NaNs (equal for ``np.unique``, not bit for bit) always give False.
    """
    n = len(x)
    if n < 8 or n // 2 >= _HASH_BINS or np.isnan(x).any():
        return False
    bits = (x + 0.0).view(np.int64) & (_HASH_BINS - 1)
    return int(np.count_nonzero(np.bincount(bits, minlength=_HASH_BINS))) > n // 2


def noise_sigma(x: np.ndarray) -> float:
    """Robust standard deviation of white noise on ``x`` (see the module docstring)."""
    return float(noise_sigmas(np.asarray(x, dtype=float)[None, :])[0])


def noise_sigmas(x: np.ndarray) -> np.ndarray:
    """:func:`noise_sigma` of each row of a 2-D array (the channels of one block)."""
    x = np.asarray(x, dtype=float)
    d4 = x[:, 4:] - 4 * x[:, 3:-1] + 6 * x[:, 2:-2] - 4 * x[:, 1:-3] + x[:, :-4]
    mad = row_medians(np.abs(d4 - row_medians(d4)[:, None]))
    sigma = 1.4826 * mad / np.sqrt(70.0)
    floor = REL_FLOOR * np.abs(x).max(axis=1) if x.shape[1] else np.zeros(len(x))
    return np.array([max(s, quantisation_step(row) / np.sqrt(12.0), f)
                     for s, row, f in zip(sigma.tolist(), x, floor.tolist(), strict=True)])


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    kernel = np.full(width, 1.0 / width)
    return np.convolve(x, kernel, mode="same")


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start (inclusive) and end (exclusive) indices of the runs of True in ``mask``."""
    m = np.concatenate(([False], mask, [False]))
    d = np.diff(m.astype(np.int8))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _close_gaps(mask: np.ndarray, gap: int) -> np.ndarray:
    """``mask`` with its interior runs of False of at most ``gap`` samples set True."""
    starts, ends = _runs(~mask)
    short = (ends - starts <= gap) & (starts > 0) & (ends < len(mask))
    out = mask.copy()
    if short.any():
        starts, ends = starts[short], ends[short]
        # +1 at each start, -1 at each end: the running sum is 1 inside the gaps
        edge = np.zeros(len(mask) + 1, dtype=np.intp)
        np.add.at(edge, starts, 1)
        np.add.at(edge, ends, -1)
        out |= np.cumsum(edge[:-1]) > 0
    return out


def classify_regime(
    acceleration: np.ndarray,
    velocity: np.ndarray,
    samples_per_period: float,
    k_sigma: float = K_SIGMA,
) -> RegimeResult:
    """Decide stick / stick-slip / continuous for one block of whole periods.

    Parameters
    ----------
    acceleration, velocity : numpy.ndarray
        The block's samples, DC offsets removed (their means over whole periods).
    samples_per_period : float
        ``sample_rate / excitation_hz``.
    k_sigma : float
        Noise band half-width in standard deviations.
    """
    a = np.asarray(acceleration, dtype=float)
    v = np.asarray(velocity, dtype=float)
    n = len(v)
    smooth = max(1, int(round(samples_per_period / 64.0)) | 1)
    min_run = max(3, int(round(samples_per_period / 200.0)))
    sig_v, sig_a = noise_sigmas(np.stack([v, a])) / np.sqrt([smooth, SMOOTH_A])
    vs, as_ = _moving_average(v, smooth), _moving_average(a, SMOOTH_A)
    v_tol, a_tol = k_sigma * sig_v, k_sigma * sig_a
    band = np.abs(vs) <= v_tol
    abs_a = np.abs(as_)
    rest = _close_gaps(band & (abs_a <= a_tol), 2)
    r_start, r_end = _runs(rest)
    keep = (r_end - r_start) >= min_run
    r_start, r_end = r_start[keep], r_end[keep]
    stick_fraction = float((r_end - r_start).sum() / n) if n else 0.0
    a_peak = float(abs_a.max()) if n else 0.0

    if band.all() or stick_fraction >= STICK_ALL:
        return RegimeResult("stick", stick_fraction, 1.0, 0, 0, float("nan"), sig_v, sig_a)

    # events: passages of v through its band between two samples outside it
    side = (vs > v_tol).astype(np.int8) - (vs < -v_tol)
    out = np.flatnonzero(side != 0)
    p, q = out[:-1], out[1:]
    is_event = (q - p > 1) | (side[p] != side[q])
    p, q = p[is_event], q[is_event]
    if len(p) == 0:
        return RegimeResult("continuous", 0.0, 0.0, 0, 0, float("nan"), sig_v, sig_a)
    # longest run of rest inside each passage
    longest = np.zeros(len(p), dtype=np.intp)
    owner = np.searchsorted(p, r_start, side="right") - 1
    inside = (owner >= 0) & (r_end <= q[np.clip(owner, 0, None)] + 1)
    np.maximum.at(longest, owner[inside], (r_end - r_start)[inside])
    is_stick = longest >= min_run
    # smallest |a| over each passage, its end samples included
    seg = np.minimum.reduceat(abs_a, np.ravel(np.column_stack([p, q])))[::2]
    min_a = np.minimum(seg, abs_a[q])
    n_stick = int(is_stick.sum())
    n_cross = int((~is_stick).sum())
    cross_margin = min_a[~is_stick] / a_tol if a_tol > 0 else np.full(n_cross, np.inf)
    crossing_accel = float(median(min_a[~is_stick]) / a_peak) if n_cross and a_peak > 0 else float("nan")
    if n_stick > n_cross:
        regime, share = "stick-slip", n_stick / len(p)
        margin = median(longest[is_stick] / min_run)
    else:
        regime, share = "continuous", n_cross / len(p)
        margin = median(cross_margin)
    confidence = float(share * min(1.0, margin / 2.0))
    return RegimeResult(regime, stick_fraction, confidence, n_stick, n_cross, crossing_accel, sig_v, sig_a)
