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

With the sample rate (as the pipeline gives it) the regime and the stick fraction come
from the sub-sample timing of each passage (:mod:`fdlab.processing.passages`: arrival
and departure fitted on either side, the rest between them), which sees a stick of half
a sample per passage; :func:`decide` calls a block or record ``stick-slip`` from a timed
stick fraction of 0.25 %, ``continuous`` below (stick fraction 0), and ``undecided``
(with a reason code of :data:`fdlab.processing.status.UNDECIDED_REASONS`) when the noise
cannot tell a 0.5 % stick from none or too few passages were timed. ``stick`` (at rest
through the block) is still decided from the runs of rest.

Without the sample rate the older decision from the runs of rest alone applies: the
record is ``stick`` when the velocity never leaves its band (or rests for more than
98 % of the block), otherwise ``stick-slip`` when most events are sticks and
``continuous`` when most are crossings. The confidence is the share of events that agree
with that decision times ``min(1, median margin / 2)``. Its floor is ``min_run`` samples
(2-4 % of the period at 100-250 samples per period), and the noise band lengthens each
stick by ``k sigma_a / (da/dt)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fdlab.processing.passages import (  # noqa: F401  (K_SIGMA re-exported)
    K_SIGMA,
    block_stick,
    time_passages,
    velocity_smoothing,
)
from fdlab.processing.stats import grouped_medians, row_medians

#: relative floor of the noise estimate (fraction of the channel's peak magnitude)
REL_FLOOR = 2.5e-4
#: fraction of the block at rest above which a record is "stick"
STICK_ALL = 0.98
#: moving-average width for the acceleration (1: none, see above)
SMOOTH_A = 1

REGIMES = ("stick", "stick-slip", "continuous", "undecided")
#: stick fraction from which a record is ``stick-slip`` (between the 0 of continuous
#: sliding and the smallest stick, 0.5 %, that must be seen)
STICK_DECIDE = 0.0025
#: the smallest stick fraction that must be told from none
STICK_MIN = 0.005
#: fewest timed passages a decision rests on
MIN_PASSAGES = 4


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
    stick_estimate, stick_se : float
        Stick fraction from the sub-sample timing of the passages
        (:mod:`fdlab.processing.passages`), signed (negative: continuous sliding, the
        acceleration passed zero before the velocity), and its standard error; NaN
        without the sample rate or without timed passages.
    n_timed : int
        Passages timed.
    reason : str
        Why the regime is ``undecided`` (a code of
        :data:`fdlab.processing.status.UNDECIDED_REASONS` and a detail), else ``""``.
    """

    regime: str
    stick_fraction: float
    confidence: float
    n_stick: int
    n_cross: int
    crossing_accel: float
    sigma_v: float
    sigma_a: float
    stick_estimate: float = float("nan")
    stick_se: float = float("nan")
    n_timed: int = 0
    reason: str = ""


def quantisation_step(x: np.ndarray) -> float:
    """The step of the grid that a quantised record's values lie on (0 for float data).

    A 16-bit record has values on a grid; its step is the smallest difference between
    sorted distinct values. Differences below 1e-6 of the largest one (text rounding of
    an export) are ignored. A record with more distinct values than half its length
    is not quantised at a step that matters.
    """
    x = np.asarray(x, dtype=float).ravel()
    return 0.0 if _many_distinct(x) else _step_by_sort(x)


def _step_by_sort(x: np.ndarray) -> float:
    """:func:`quantisation_step` of a 1-D array, by sorting (without the distinct-value
    bound)."""
    srt = np.sort(x)
    d = np.diff(srt)
    d = d[d != 0]  # the steps between distinct values (np.unique without the copy)
    if len(d) < 2 or len(d) + 1 > len(srt) // 2:
        return 0.0
    d = d[d > 1e-6 * d.max()]
    return float(d.min())


def _many_distinct(x: np.ndarray) -> bool:
    """True when ``x`` provably holds more than ``len(x) // 2`` distinct values.

    Shown by its first ``len(x) // 2 + 1`` values being all distinct (one sort of half
    the samples, cheaper than the sort of all of them that finds the step): float noise
    passes, a quantised record repeats values at once and goes on to the full sort.
    False means "not shown", never "not many"; NaNs (equal for ``np.unique``, not for
    ``!=``) always give False, as does -0.0 beside 0.0 (equal, as for ``np.unique``).
    """
    x = np.asarray(x, dtype=float)
    return bool(_many_distinct_rows(x[None, :], finite=not np.isnan(x).any())[0])


def _many_distinct_rows(x: np.ndarray, finite: bool) -> np.ndarray:
    """:func:`_many_distinct` of each row of a 2-D array (one sort for all rows);
    ``finite=False`` gives False for every row (a NaN anywhere: not shown)."""
    rows, n = x.shape
    if not finite or n < 8:
        return np.zeros(rows, dtype=bool)
    head = np.sort(x[:, :n // 2 + 1], axis=1)
    return (head[:, 1:] != head[:, :-1]).all(axis=1)


def noise_sigma(x: np.ndarray) -> float:
    """Robust standard deviation of white noise on ``x`` (see the module docstring)."""
    return float(noise_sigmas(np.asarray(x, dtype=float)[None, :])[0])


def noise_sigmas(x: np.ndarray) -> np.ndarray:
    """:func:`noise_sigma` of each row of a 2-D array (the channels of one block, or of
    a batch of blocks)."""
    x = np.asarray(x, dtype=float)
    rows, n = x.shape
    # finite rows: no NaN checks in the medians (the same values), one bincount
    finite = bool(np.isfinite(x).all())
    d4 = np.diff(x, n=4, axis=1)  # x[4:] - 4 x[3:-1] + 6 x[2:-2] - 4 x[1:-3] + x[:-4]
    # the medians partition d4 in place: only each row's set of values matters
    d4 -= row_medians(d4, finite, overwrite=True)[:, None]
    np.abs(d4, out=d4)
    mad = row_medians(d4, finite, overwrite=True)
    sigma = 1.4826 * mad / np.sqrt(70.0)
    floor = REL_FLOOR * np.maximum(x.max(axis=1), -x.min(axis=1)) if n else np.zeros(rows)
    many = _many_distinct_rows(x, finite)
    step = [0.0 if m else _step_by_sort(row) for m, row in zip(many.tolist(), x, strict=True)]
    return np.array([max(s, q / np.sqrt(12.0), f)
                     for s, q, f in zip(sigma.tolist(), step, floor.tolist(), strict=True)])


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    kernel = np.full(width, 1.0 / width)
    return np.convolve(x, kernel, mode="same")


def _row_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row, start (inclusive) and end (exclusive) of the runs of True in each row of a 2-D
    ``mask``, row by row: one comparison of the rows padded with False on both sides,
    whose changes then alternate start, end within each row."""
    rows, n = mask.shape
    m = np.zeros((rows, n + 2), dtype=bool)
    m[:, 1:-1] = mask
    t = np.flatnonzero(m[:, 1:] != m[:, :-1])
    starts, ends = t[0::2], t[1::2]
    row = starts // (n + 1)
    return row, starts - row * (n + 1), ends - row * (n + 1)


def _closed_runs(mask: np.ndarray, gap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_row_runs` of ``mask`` after its interior runs of False of at most ``gap``
    samples are set True: two runs of one row merge where at most ``gap`` samples lie
    between them."""
    row, start, end = _row_runs(mask)
    if len(start) < 2:
        return row, start, end
    first = np.ones(len(start), dtype=bool)  # the first run of each merged run
    first[1:] = (row[1:] != row[:-1]) | (start[1:] - end[:-1] > gap)
    last = np.ones(len(start), dtype=bool)
    last[:-1] = first[1:]
    return row[first], start[first], end[last]


def _moving_average_rows(x: np.ndarray, width: int) -> np.ndarray:
    """:func:`_moving_average` of each row (``np.convolve`` row by row: the same values)."""
    if width <= 1:
        return x
    return np.stack([_moving_average(row, width) for row in x])


def classify_regime(
    acceleration: np.ndarray,
    velocity: np.ndarray,
    samples_per_period: float,
    k_sigma: float = K_SIGMA,
    sample_rate: float | None = None,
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
    sample_rate : float, optional
        Samples per second. With it the regime and the stick fraction come from the
        sub-sample timing of the passages (:func:`decide`); without it from the runs of
        samples at rest only (a floor of 2-4 % of the period).
    """
    a = np.asarray(acceleration, dtype=float)
    v = np.asarray(velocity, dtype=float)
    return classify_regimes(a[None, :], v[None, :], samples_per_period, k_sigma,
                            sample_rate)[0]


def classify_regimes(
    acceleration: np.ndarray,
    velocity: np.ndarray,
    samples_per_period: float,
    k_sigma: float = K_SIGMA,
    sample_rate: float | None = None,
) -> list[RegimeResult]:
    """:func:`classify_regime` of each row of ``(blocks, samples)`` arrays: a batch of
    blocks of one length and one ``samples_per_period`` (the blocks of several records
    of a sweep) in one pass, each row decided on its own exactly as alone.

    The rows are handled in one flattened index space: runs of rest and velocity
    passages never cross a row boundary (runs are found row by row, a passage needs
    two samples outside the band in one row), and a run of rest belongs to the last
    passage that starts at or before it in its own row.
    """
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    return classify_regimes_stacked(np.concatenate([v, a]), samples_per_period, k_sigma,
                                    sample_rate)


def classify_regimes_stacked(va: np.ndarray, samples_per_period: float,
                             k_sigma: float = K_SIGMA,
                             sample_rate: float | None = None) -> list[RegimeResult]:
    """:func:`classify_regimes` of ``va``, the velocity rows of the blocks followed by
    their acceleration rows (``2 B`` rows), as the noise estimate takes them."""
    rows, n = va.shape[0] // 2, va.shape[1]
    v, a = va[:rows], va[rows:]
    smooth = velocity_smoothing(samples_per_period)
    min_run = max(3, int(round(samples_per_period / 200.0)))
    sig = noise_sigmas(va)
    sig_v, sig_a = sig[:rows] / np.sqrt(smooth), sig[rows:] / np.sqrt(SMOOTH_A)
    vs, as_ = _moving_average_rows(v, smooth), _moving_average_rows(a, SMOOTH_A)
    v_tol, a_tol = k_sigma * sig_v, k_sigma * sig_a
    band = np.abs(vs) <= v_tol[:, None]
    abs_a = np.abs(as_)
    r_row, r_start, r_end = _closed_runs(band & (abs_a <= a_tol[:, None]), 2)
    r_len = r_end - r_start
    keep = r_len >= min_run
    r_row, r_start, r_len = r_row[keep], r_start[keep], r_len[keep]
    stick_fraction = (np.bincount(r_row, weights=r_len, minlength=rows) / n if n
                      else np.zeros(rows))
    a_peak = abs_a.max(axis=1) if n else np.zeros(rows)
    all_stick = band.all(axis=1) | (stick_fraction >= STICK_ALL)

    # events: passages of v through its band between two samples outside it (one row);
    # side: +1 above the band, -1 below, 0 inside. Where vs and the band are finite,
    # outside the band is where ``band`` is False and the side is the sign of vs
    if np.isfinite(v_tol).all() and np.isfinite(vs).all():
        out = np.flatnonzero(~band)
        side = np.where(vs.ravel()[out] > 0, 1, -1).astype(np.int8)
        p, q = out[:-1], out[1:]
        is_event = (q - p > 1) | (side[:-1] != side[1:])
    else:
        full = ((vs > v_tol[:, None]).astype(np.int8) - (vs < -v_tol[:, None])).ravel()
        out = np.flatnonzero(full)
        p, q = out[:-1], out[1:]
        is_event = (q - p > 1) | (full[p] != full[q])
    # no passage from one row's last sample outside the band to the next row's first
    cut = np.searchsorted(out, np.arange(1, rows) * n)  # first sample out of row >= r
    cut = cut[(cut >= 1) & (cut < len(out))]
    is_event[cut - 1] = False
    p, q = p[is_event], q[is_event]
    e_row = p // n if n else p
    timed = None
    if sample_rate is not None and len(p) and np.isfinite(va).all():
        before = np.sign(vs.ravel()[p])
        flip = before != np.sign(vs.ravel()[q])
        timing = time_passages(v.ravel(), a.ravel(), sig[:rows], sig[rows:], p[flip], q[flip],
                               before[flip], n, samples_per_period, float(sample_rate))
        # the passages each row holds: two per period of a block of whole periods
        # (a stick cut by the block's ends is one, its two parts in the block), or
        # as many as were found if more
        found = np.bincount(p[flip] // n, minlength=rows)
        timed = block_stick(timing, rows, n, np.maximum(found, 2.0 * n / samples_per_period))
    # longest run of rest inside each passage (flat indices: row * n + sample)
    longest = np.zeros(len(p), dtype=np.intp)
    if len(p):
        g_start = r_row * n + r_start
        owner = np.searchsorted(p, g_start, side="right") - 1
        inside = (owner >= 0) & (g_start + r_len <= q[np.clip(owner, 0, None)] + 1)
        np.maximum.at(longest, owner[inside], r_len[inside])
    is_stick = longest >= min_run
    # smallest |a| over each passage, its end samples included
    flat_a = abs_a.ravel()
    seg = np.minimum.reduceat(flat_a, np.ravel(np.column_stack([p, q])))[::2] if len(p) else p
    min_a = np.minimum(seg, flat_a[q])
    n_events = np.bincount(e_row, minlength=rows)
    n_stick = np.bincount(e_row[is_stick], minlength=rows)
    cross = ~is_stick
    tol = a_tol[e_row[cross]]
    with np.errstate(divide="ignore", invalid="ignore"):
        cross_margin = np.where(tol > 0, min_a[cross] / tol, np.inf)
    med_min_a = grouped_medians(min_a[cross], e_row[cross], rows)
    med_cross = grouped_medians(cross_margin, e_row[cross], rows)
    med_stick = grouped_medians(longest[is_stick] / min_run, e_row[is_stick], rows)

    results = []
    for b in range(rows):
        sv, sa = sig_v[b], sig_a[b]
        events, ns = int(n_events[b]), int(n_stick[b])
        if all_stick[b]:
            res = RegimeResult("stick", float(stick_fraction[b]), 1.0, 0, 0,
                               float("nan"), sv, sa)
        elif events == 0:
            res = RegimeResult("continuous", 0.0, 0.0, 0, 0, float("nan"), sv, sa)
        else:
            nc = events - ns
            crossing_accel = (float(med_min_a[b] / a_peak[b]) if nc and a_peak[b] > 0
                              else float("nan"))
            if ns > nc:
                regime, share, margin = "stick-slip", ns / events, med_stick[b]
            else:
                regime, share, margin = "continuous", nc / events, med_cross[b]
            confidence = float(share * min(1.0, margin / 2.0))
            res = RegimeResult(regime, float(stick_fraction[b]), confidence, ns, nc,
                               crossing_accel, sv, sa)
        if sample_rate is not None:
            if timed is None:
                timed = (np.full(rows, np.nan), np.full(rows, np.nan), np.zeros(rows, int))
            res = decide(res, float(timed[0][b]), float(timed[1][b]), int(timed[2][b]))
        results.append(res)
    return results


def decide(res: RegimeResult, estimate: float, se: float, n_timed: int) -> RegimeResult:
    """The regime of a block or record from its timed stick fraction (section 4.2).

    ``stick-slip`` when the estimate is at least :data:`STICK_DECIDE` (0.25 %),
    ``continuous`` below; ``undecided`` when fewer than :data:`MIN_PASSAGES` passages
    were timed or when the estimate's 2-sigma interval holds both 0 and
    :data:`STICK_MIN` (the noise does not tell a 0.5 % stick from none). The reported
    stick fraction never contradicts the regime: the estimate for ``stick-slip``
    (at least 0.25 %), 0 for ``continuous``, the estimate clipped at 0 for
    ``undecided``. The confidence is the probability, for a Gaussian error of the
    estimate, that it lies on the decided side of :data:`STICK_DECIDE`. A record at
    rest (``stick``) keeps the decision and the fraction from the runs at rest.
    """
    from fdlab.processing.status import undecided

    if res.regime == "stick":
        return replace(res, stick_estimate=estimate, stick_se=se, n_timed=n_timed)
    if n_timed < MIN_PASSAGES or not np.isfinite(estimate):
        return replace(res, regime="undecided", stick_fraction=float("nan"), confidence=0.0,
                       stick_estimate=estimate, stick_se=se, n_timed=n_timed,
                       reason=undecided("few_passages", f"{n_timed} velocity passages timed, "
                                        f"{MIN_PASSAGES} needed"))
    se = se if np.isfinite(se) else 0.0
    if estimate - 2 * se < 0 < STICK_MIN < estimate + 2 * se:
        return replace(res, regime="undecided", stick_fraction=max(estimate, 0.0),
                       confidence=0.0, stick_estimate=estimate, stick_se=se, n_timed=n_timed,
                       reason=undecided("noisy_timing", f"stick fraction {100 * estimate:.2f} "
                                        f"+- {200 * se:.2f} % (2 s.e.) holds both 0 and "
                                        f"{100 * STICK_MIN:g} %"))
    z = abs(estimate - STICK_DECIDE) / se if se > 0 else np.inf
    confidence = float(math.erf(z / math.sqrt(2.0)))
    if estimate >= STICK_DECIDE:
        return replace(res, regime="stick-slip", stick_fraction=float(estimate),
                       confidence=confidence, stick_estimate=estimate, stick_se=se,
                       n_timed=n_timed)
    return replace(res, regime="continuous", stick_fraction=0.0, confidence=confidence,
                   stick_estimate=estimate, stick_se=se, n_timed=n_timed)


def combine_blocks(results: list[RegimeResult]) -> RegimeResult:
    """One result for the blocks of a record: their timed estimates averaged (weighted by
    the passages timed, standard errors combined) and decided again (:func:`decide`);
    without timing, the majority regime and the mean fraction."""
    if len(results) == 1:
        return results[0]
    timed = [r for r in results if r.n_timed > 0 and np.isfinite(r.stick_estimate)]
    first = results[0]
    stick = [r for r in results if r.regime == "stick"]
    base = replace(first, regime="stick" if len(stick) * 2 > len(results) else first.regime,
                   stick_fraction=_fmean([r.stick_fraction for r in results]),
                   confidence=_fmean([r.confidence for r in results]),
                   crossing_accel=_fmean([r.crossing_accel for r in results
                                          if np.isfinite(r.crossing_accel)]),
                   n_stick=sum(r.n_stick for r in results),
                   n_cross=sum(r.n_cross for r in results), reason="")
    if not timed:
        regimes = [r.regime for r in results]
        return replace(base, regime=max(REGIMES, key=regimes.count))
    w = np.array([r.n_timed for r in timed], dtype=float)
    est = float(np.sum(w * [r.stick_estimate for r in timed]) / w.sum())
    se = float(np.sqrt(np.sum((w * [r.stick_se if np.isfinite(r.stick_se) else 0.0
                                    for r in timed]) ** 2)) / w.sum())
    if base.regime != "stick":
        base = replace(base, regime="continuous")
    return decide(base, est, se, int(w.sum()))


def _fmean(values: list[float]) -> float:
    return math.fsum(values) / len(values) if values else float("nan")
