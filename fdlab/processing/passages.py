"""Sub-sample timing of the velocity's zero passages: how long the sledge rests at each.

At 100-250 samples per period a stick of 0.5 % of the period lasts one sample in
total, half a sample per passage: no count of samples at rest can see it. What can is
the timing of the motion on either side of the passage (section 4.2: stick is "the
acceleration zero where the velocity is zero"):

* **Arrival** ``t1``: before the passage the sledge slides, ``v`` and ``a`` are smooth;
  a cubic ``v(t)`` with ``a = dv/dt`` is fitted jointly to the last ``WINDOW_PER_PERIOD`` of a period
  samples of both channels that lie clearly outside the velocity's noise band (each
  channel weighted by its noise), and ``t1`` is its zero. Its slope there is the
  deceleration, large near the threshold, so ``t1`` is a simple root and well defined.
* **Departure** ``t2``: the same fit over the first ``WINDOW_PER_PERIOD`` of a period samples where the
  motion has clearly resumed in the new direction (``|a|`` or ``|v|`` beyond 4 sigma of
  its noise, at least half a sample after ``t1``). For Coulomb friction with ``Fs = Fd``
  and for a Stribeck curve the acceleration ramps up from zero at the departure (a
  *ramp*), so ``t2`` is the zero of the fitted acceleration, where the fitted velocity
  touches zero; with ``Fs > Fd`` the acceleration jumps at the departure (a *jump*) and
  ``t2`` is the fitted velocity's last zero, kept between the last sample at rest and
  the first moving one (the random trigger phase spreads the departures evenly over
  that sample, so the clipping leaves the mean unbiased). Ramp or jump is the friction
  law's, the same at every passage of a block, and is decided once per block: the mean
  over its passages of a (clipped) likelihood ratio (the samples between the two candidate zeros
  at rest or on the fitted motion, plus the miss of the fitted velocity at the
  acceleration's zero; the jump pays :data:`JUMP_PENALTY` for its extra freedom).
* The rest at the passage lasts ``d = t2 - t1``. In continuous sliding just above the
  threshold the acceleration after the passage is small but already past zero: its zero
  lies *before* ``t1`` and ``d`` is negative (the "virtual" stick, smooth through the
  threshold: how early the force passed the break-away level); far from the threshold
  ``t2 = t1`` and ``d = 0``.

The stick fraction of a block is the (10-90 % trimmed) mean of ``d`` over its passages
times the passages per sample; its standard error follows from the scatter of ``d``.

Measured on synthetic records of the rig (2560 Hz, 13-18 Hz, 16-bit, the synthetic
scenes' noise: 0.5 % of the peak acceleration, 0.2 % of the peak velocity; README,
"Stick detection"): the stick fraction within 0.15 % of the truth from 0.25 to 10 %
stick for Coulomb (Fs = Fd and Fs = 1.1 Fd) and Stribeck friction, a standard error of
0.02-0.05 % per 25-period block, every truly continuous record below the 0.25 %
at which :func:`fdlab.processing.stickslip.decide` calls a record stick-slip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: samples per side of a passage that the arrival and departure fits use, per period
#: (1/16 of a period: 12 samples at 197 samples per period), at least MIN_WINDOW
WINDOW_PER_PERIOD = 1.0 / 16.0
MIN_WINDOW = 5
#: noise band half-width, standard deviations
K_SIGMA = 4.0
#: the departure is looked for up to this many samples before the window
SEARCH_BACK = 8.0
#: resolution of that search, samples
SEARCH_STEP = 0.01
#: chi-square a departure with a jump of the acceleration pays for its extra parameter
#: (a ramp's evidence averages 0.5: half the passages miss by chi-square(1), half not at
#: all; a jump of 12 sigma of the acceleration, Fs = 1.1 Fd, averages 3-6)
JUMP_PENALTY = 1.5
#: the most one passage's evidence may weigh in its block's decision
EVIDENCE_CLIP = 25.0
#: fraction trimmed from each end of the passages' rest durations before the mean
TRIM = 0.1


@dataclass(frozen=True)
class PassageTiming:
    """Rest duration of each timed passage (flat, for a batch of rows).

    Attributes
    ----------
    row : numpy.ndarray of int
        Row (block) of each passage.
    rest : numpy.ndarray of float
        ``t2 - t1`` in samples (negative: the acceleration passed zero before the
        velocity did, continuous sliding).
    t1 : numpy.ndarray of float
        Arrival (velocity zero), sample index within the row.
    """

    row: np.ndarray
    rest: np.ndarray
    t1: np.ndarray


def window_length(samples_per_period: float) -> int:
    """Samples per side of a passage used by the fits."""
    return max(MIN_WINDOW, int(round(samples_per_period * WINDOW_PER_PERIOD)))


def _design(tau: np.ndarray, sv: np.ndarray, sa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted design matrices of ``v = c0 + c1 t + c2 t^2/2 + c3 t^3/6`` and
    ``a dt = c1 + c2 t + c3 t^2/2`` at ``tau`` (events x W), stacked to (E, 2W, 4)."""
    one, zero = np.ones_like(tau), np.zeros_like(tau)
    xv = np.stack([one, tau, tau * tau / 2, tau ** 3 / 6], axis=-1) / sv[:, None, None]
    xa = np.stack([zero, one, tau, tau * tau / 2], axis=-1) / sa[:, None, None]
    return xv, xa


def _fit(v: np.ndarray, a: np.ndarray, idx: np.ndarray, origin: np.ndarray,
         sv: np.ndarray, sa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint weighted least squares of the cubic velocity model at samples ``idx``
    (E x W, flat indices), time in samples from ``origin``; coefficients (E, 4) and
    their covariance (E, 4, 4)."""
    tau = (idx - origin[:, None]).astype(float)
    xv, xa = _design(tau, sv, sa)
    X = np.concatenate([xv, xa], axis=1)
    y = np.concatenate([v[idx] / sv[:, None], a[idx] / sa[:, None]], axis=1)
    xtx = np.einsum("eki,ekj->eij", X, X)
    xty = np.einsum("eki,ek->ei", X, y)
    cov = np.linalg.inv(xtx)
    return np.einsum("eij,ej->ei", cov, xty), cov


def _pv(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Fitted velocity (E,) coefficients at ``t`` (E, G)."""
    return c[:, :1] + t * (c[:, 1:2] + t * (c[:, 2:3] / 2 + t * c[:, 3:4] / 6))


def _pa(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Fitted acceleration (velocity per sample) at ``t``."""
    return c[:, 1:2] + t * (c[:, 2:3] + t * c[:, 3:4] / 2)


def _last_crossing(y: np.ndarray, g: np.ndarray, rising: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Last place in each row where ``y`` goes from ``not rising-side`` to ``rising``
    side (``rising``: boolean (E, G)), linearly interpolated on the grid ``g``; NaN and
    False where there is none."""
    change = ~rising[:, :-1] & rising[:, 1:]
    has = change.any(axis=1)
    k = change.shape[1] - 1 - np.argmax(change[:, ::-1], axis=1)
    e = np.arange(len(y))
    y0, y1 = y[e, k], y[e, k + 1]
    g0, g1 = g[e, k], g[e, k + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(y1 != y0, g0 - y0 * (g1 - g0) / (y1 - y0), g0)
    return np.where(has, t, np.nan), has


def time_passages(v: np.ndarray, a: np.ndarray, sigma_v: np.ndarray, sigma_a: np.ndarray,
                  p: np.ndarray, q: np.ndarray, sign_before: np.ndarray, n: int,
                  samples_per_period: float, sample_rate: float) -> PassageTiming:
    """Arrival, departure and rest duration of each velocity passage.

    Parameters
    ----------
    v, a : numpy.ndarray
        Flat velocity and acceleration (rows of ``n`` samples concatenated), offsets
        removed, SI.
    sigma_v, sigma_a : numpy.ndarray
        Noise of each row's raw velocity and acceleration.
    p, q : numpy.ndarray of int
        Flat index of the last sample outside the (smoothed) velocity band before each
        passage and of the first one after it; only passages that change the sign of
        the velocity are given.
    sign_before : numpy.ndarray
        Sign of the (smoothed) velocity at ``p``: the direction of the arriving motion
        (the raw sample at ``p`` may already lie across zero).
    n : int
        Samples per row.
    samples_per_period, sample_rate : float
    """
    W = window_length(samples_per_period)
    smooth = max(1, int(round(samples_per_period / 64.0)) | 1)
    a_s = a / sample_rate  # velocity change per sample
    row = p // n
    start, stop = row * n, row * n + n
    s_old = np.asarray(sign_before, dtype=float)
    s_new = -s_old
    sv, sa = sigma_v[row], sigma_a[row] / sample_rate
    # arrival window: ends at the last sample whose raw velocity is clearly on the old
    # side, searched from p + smooth // 2 back to p - smooth
    offs = np.arange(smooth // 2, -smooth - 1, -1)
    cand = np.clip(p[:, None] + offs[None, :], 0, len(v) - 1)
    clear = (v[cand] * s_old[:, None] > K_SIGMA * sv[:, None]) & (cand < q[:, None])
    end = np.where(clear.any(axis=1), cand[np.arange(len(p)), np.argmax(clear, axis=1)], p)
    ok = end - W + 1 >= start
    # departure: the first sample after the arrival where the motion has clearly resumed
    moving_pos = np.flatnonzero((a_s > K_SIGMA * sa_flat(sigma_a, n, sample_rate))
                                | (v > K_SIGMA * sv_flat(sigma_v, n)))
    moving_neg = np.flatnonzero((a_s < -K_SIGMA * sa_flat(sigma_a, n, sample_rate))
                                | (v < -K_SIGMA * sv_flat(sigma_v, n)))
    keep = np.flatnonzero(ok)
    p, q, end, row, start, stop = p[keep], q[keep], end[keep], row[keep], start[keep], stop[keep]
    s_old, s_new, sv, sa = s_old[keep], s_new[keep], sv[keep], sa[keep]
    if not len(p):
        return PassageTiming(row, np.zeros(0), np.zeros(0))
    pre = end[:, None] - np.arange(W - 1, -1, -1)[None, :]
    c1, _ = _fit(v, a_s, pre, p, sv, sa)
    # t1: the root of the cubic near the window's end: Newton from the linear estimate
    t1 = (end - p).astype(float) + 0.5
    for _ in range(6):
        val = _pv(c1, t1[:, None])[:, 0]
        der = _pa(c1, t1[:, None])[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(der != 0, val / der, 0.0)
        t1 = t1 - np.clip(step, -2.0, 2.0)
    # half a sample after the arrival at least: a sample right at t1 may still be arriving
    first = np.maximum(end + 1, p + np.ceil(t1 + 0.5).astype(np.intp))
    first = np.clip(first, start, stop - 1)
    jp = moving_pos[np.minimum(np.searchsorted(moving_pos, first), len(moving_pos) - 1)] \
        if len(moving_pos) else first
    jn = moving_neg[np.minimum(np.searchsorted(moving_neg, first), len(moving_neg) - 1)] \
        if len(moving_neg) else first
    j = np.where(s_new > 0, jp, jn)
    # the arrival lies between the last clearly arriving sample and the band's far side
    valid = ((j >= first) & (j + W <= stop) & np.isfinite(t1) & (t1 > end - p - 3)
             & (t1 < q - p + 3))
    post = j[:, None] + np.arange(W)[None, :]
    post = np.clip(post, 0, len(v) - 1)
    c2, cov2 = _fit(v, a_s, post, p, sv, sa)
    # the departure on a fine grid from SEARCH_BACK samples before t1 (virtual rests of
    # continuous sliding) or before the window, whichever is later, to the window
    hi = (j - p).astype(float)
    lo = np.maximum(t1 - SEARCH_BACK, hi - SEARCH_BACK - 8.0)
    G = int(round((SEARCH_BACK + 8.0) / SEARCH_STEP)) + 1
    g = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, G)[None, :]
    vv, aa = _pv(c2, g), _pa(c2, g)
    on_side = (vv * s_new[:, None] > 0) & (g >= t1[:, None] - 2.0)
    r, has_r = _last_crossing(vv, g, on_side)
    a_side = aa * s_new[:, None] > 0
    st, has_st = _last_crossing(aa, g, a_side)
    # velocity at the acceleration zero, and its standard error
    stc = np.where(has_st, st, hi)
    basis = np.stack([np.ones_like(stc), stc, stc ** 2 / 2, stc ** 3 / 6], axis=1)
    v_st = _pv(c2, stc[:, None])[:, 0] * s_new
    se_st = np.sqrt(np.maximum(np.einsum("ei,eij,ej->e", basis, cov2, basis), 0.0))
    # the samples between the two zeros: at rest or on the fitted motion?
    lo_b = np.maximum(stc, t1)
    k = np.floor(lo_b).astype(np.intp) + 1 + np.arange(4)[:, None]  # (4, E) offsets from p
    k = k.T
    # with a jump the departure lies after the last sample at rest, j - 1 where it was
    # looked at (its acceleration is inside the band, a sample after a jump is not), and
    # before j: the
    # velocity's zero is kept in that sample (the trigger phase spreads the departures
    # evenly over it, so the clipping leaves the mean unbiased)
    lo_j = np.where(j > first, np.maximum(hi - 1.0, t1), t1)  # j - 1 checked: at rest
    early = _pv(c2, lo_j[:, None])[:, 0] * s_new > 0  # the zero lies before j - 1
    rr = np.where(has_r, np.clip(r, lo_j, hi), np.where(early, lo_j, hi))
    has_r = np.ones_like(has_r)
    r = rr
    inside = (k > lo_b[:, None]) & (k < rr[:, None])
    idx = np.clip(p[:, None] + k, 0, len(v) - 1)
    kt = k.astype(float)
    chi_rest = np.where(inside, (v[idx] / sv[:, None]) ** 2 + (a_s[idx] / sa[:, None]) ** 2, 0.0)
    chi_move = np.where(inside, ((v[idx] - _pv(c2, kt)) / sv[:, None]) ** 2
                        + ((a_s[idx] - _pa(c2, kt)) / sa[:, None]) ** 2, 0.0)
    # ramp (t2 at the acceleration's zero, where the fitted velocity must touch 0) or
    # jump (t2 at the velocity's zero, the samples before it at rest): the smaller
    # chi-square, the jump paying JUMP_PENALTY for its extra freedom
    with np.errstate(divide="ignore", invalid="ignore"):
        miss = np.where((v_st < 0) & (se_st > 0), (v_st / se_st) ** 2, 0.0)
    # the kind of departure is the friction law's, the same at every passage of a block:
    # decided once per block from the evidence of all its passages
    # (the mean over its passages, each clipped to +-EVIDENCE_CLIP: a passage whose fit
    # failed could weigh thousands)
    evidence = np.clip(chi_move.sum(axis=1) + miss - chi_rest.sum(axis=1), -EVIDENCE_CLIP,
                       EVIDENCE_CLIP)
    nrow = int(row.max()) + 1 if len(row) else 0
    total = np.bincount(row, weights=np.where(np.isfinite(evidence), evidence, 0.0),
                        minlength=nrow)
    count = np.bincount(row, minlength=nrow)
    rows_jump = total > JUMP_PENALTY * count
    jump = rows_jump[row]
    t2 = np.where(has_st, np.where(has_r & jump & (rr > stc), r, st),
                  np.where(has_r, r, hi))
    rest = t2 - t1
    valid &= np.isfinite(rest)
    return PassageTiming(row[valid], rest[valid], (p + t1 - start)[valid])


def sv_flat(sigma_v: np.ndarray, n: int) -> np.ndarray:
    """Each row's velocity noise repeated over its samples."""
    return np.repeat(sigma_v, n)


def sa_flat(sigma_a: np.ndarray, n: int, sample_rate: float) -> np.ndarray:
    """Each row's acceleration noise per sample (velocity units) over its samples."""
    return np.repeat(sigma_a / sample_rate, n)


def block_stick(timing: PassageTiming, rows: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stick fraction (signed), its standard error and the passages timed, per row.

    The stick fraction is the trimmed mean rest per passage times passages per sample
    (:data:`TRIM` of the passages cut from each end: a passage whose fit went wrong,
    e.g. a noise spike beside it, would otherwise dominate).
    """
    est = np.full(rows, np.nan)
    se = np.full(rows, np.nan)
    count = np.bincount(timing.row, minlength=rows)
    order = np.lexsort((timing.rest, timing.row))
    rest_sorted = timing.rest[order]
    bounds = np.concatenate(([0], np.cumsum(count)))
    for b in np.flatnonzero(count >= 3):
        d = rest_sorted[bounds[b]:bounds[b + 1]]
        cut = int(np.floor(TRIM * len(d)))
        core = d[cut:len(d) - cut]
        m = len(d)
        est[b] = core.mean() * m / n
        # the trimmed mean's standard error from the winsorised variance
        wins = np.clip(d, core[0], core[-1])
        var = wins.var(ddof=1) if m > 1 else 0.0
        se[b] = np.sqrt(var / m) / (1 - 2 * cut / m) * m / n
    return est, se, count
