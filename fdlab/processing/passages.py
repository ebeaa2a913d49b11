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
  its noise for :data:`HELD` samples in a row, at least half a sample after ``t1``).
  For Coulomb friction with ``Fs = Fd`` and for a Stribeck curve the acceleration ramps
  up from zero at the departure (a *ramp*), so ``t2`` is the zero of the fitted
  acceleration, where the fitted velocity touches zero (after a rest of more than
  :data:`RAMP_MIN_REST` samples, refined by a change-point fit of the rest and the ramp
  together, :func:`ramp_departures`); with ``Fs > Fd`` the acceleration jumps at the
  departure (a *jump*) and ``t2`` is the fitted velocity's last zero, kept between the
  last sample at rest and the first moving one (the random trigger phase spreads the
  departures evenly over that sample, so the clipping leaves the mean unbiased). Ramp or jump is the friction
  law's, the same at every passage of a block, and is decided once per block: the
  median over its passages of a likelihood ratio (the samples between the two
  candidate zeros at rest or on the fitted motion, plus the miss of the fitted velocity
  at the acceleration's zero) above :data:`JUMP_MEDIAN`. The median, not the mean: a
  ramp's evidence is 0 at most passages, and a few passages whose fit missed the
  departure (Stribeck friction, whose acceleration grows fast once sliding) once
  pulled a block's mean over the jump's threshold and its stick fraction 0.5 % high.
* The rest at the passage lasts ``d = t2 - t1``. In continuous sliding just above the
  threshold the acceleration after the passage is small but already past zero: its zero
  lies *before* ``t1`` and ``d`` is negative (the "virtual" stick, smooth through the
  threshold: how early the force passed the break-away level); far from the threshold
  ``t2 = t1`` and ``d = 0``.

The stick fraction of a block is the (10-90 % trimmed) mean of ``d`` over its passages
times the passages per sample; its standard error follows from the scatter of ``d``.

Measured on synthetic records of the rig (2560 Hz, 13-18 Hz, 16-bit, the synthetic
scenes' noise: 0.5 % of the peak acceleration, 0.2 % of the peak velocity; README,
"Stick detection"), every record with a true stick of 0.5 % or more: the stick
fraction within 0.135 % of the truth on ``synthetic/threshold_fine.toml`` (Coulomb
Fs = Fd, Stribeck; 302 records, 0.5-20 % stick), 0.133 % on ``synthetic/paper.toml``
(also Fs = Fd / 0.9; 172 records up to 42 %), 0.138 % on ``synthetic/small.toml``
(1280 Hz, 98 samples per period), 0.093 % on ``synthetic/stribeck.toml``; a standard
error of 0.02-0.05 % per 25-period block; every truly continuous record below the
0.25 % at which :func:`fdlab.processing.stickslip.decide` calls a record stick-slip.
Before the change-point fit of the ramp, sticks of 30-42 % read up to 0.66 % low.
LuGre friction (``synthetic/lugre.toml``, 1280 Hz) has no rest to time: near each
reversal the sledge creeps, and the simulator's stick fraction of its sticking records
(4.5 %, with ``|v| <= 1 %`` of v0 and ``|a| <= 1 %`` of F0/m) is 0.3-20 % with other
bands; the data show a rest of 9.0 +- 0.1 % within the noise (README, "Stick
detection").
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from fdlab.processing.stats import grouped_medians

#: samples per side of a passage that the arrival and departure fits use, per period
#: (1/16 of a period: 12 samples at 197 samples per period), at least MIN_WINDOW
WINDOW_PER_PERIOD = 1.0 / 16.0
MIN_WINDOW = 5
#: noise band half-width, standard deviations (the band of the velocity and the
#: acceleration here and in :mod:`fdlab.processing.stickslip`)
K_SIGMA = 4.0
#: the velocity's moving average spans about this fraction of a period (the velocity
#: is continuous; an odd number of samples, at least one)
SMOOTH_PER_PERIOD = 1.0 / 64.0
#: the departure is looked for up to this many samples before the window
SEARCH_BACK = 8.0
#: median evidence of a block's passages above which its departures are jumps. Measured
#: on the synthetic rig (2560 Hz, 13-18 Hz, its noise): ramps (Coulomb Fs = Fd, Stribeck;
#: 454 blocks of synthetic/threshold_fine.toml with a true stick above 0.3 %) have a
#: median of at most 0.12, jumps (Fs = Fd / 0.9, 15 and 18 Hz) at least 2.07 at a stick
#: of 0.5 % and 25 (the clip) from 2 %
JUMP_MEDIAN = 1.0
#: the most one passage's evidence may weigh (a passage whose fit failed could weigh
#: thousands)
EVIDENCE_CLIP = 25.0
#: a ramp departure more than this many samples after its arrival is refined by the
#: change-point fit of :func:`ramp_departures`, searched within SEARCH_RAMP samples
RAMP_MIN_REST = 2.0
SEARCH_RAMP = 6
#: the motion has resumed where |a| or |v| stays beyond its band for this many samples
#: in a row: a LuGre contact rings for a sample or two as the sledge arrives (its
#: bristles), beyond the band and towards the new direction, and that ring was taken
#: for the departure (every sticking LuGre record then read a rest of 0)
HELD = 3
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


def velocity_smoothing(samples_per_period: float) -> int:
    """Width in samples of the velocity's moving average before its band is applied."""
    return max(1, int(round(samples_per_period * SMOOTH_PER_PERIOD)) | 1)


def _design(tau: np.ndarray, sv: np.ndarray, sa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted design matrices of ``v = c0 + c1 t + c2 t^2/2 + c3 t^3/6`` and
    ``a dt = c1 + c2 t + c3 t^2/2`` at ``tau`` (events x W), stacked to (E, 2W, 4)."""
    one, zero = np.ones_like(tau), np.zeros_like(tau)
    xv = np.stack([one, tau, tau * tau / 2, tau ** 3 / 6], axis=-1) / sv[:, None, None]
    xa = np.stack([zero, one, tau, tau * tau / 2], axis=-1) / sa[:, None, None]
    return xv, xa


def _inverses(a: np.ndarray) -> np.ndarray:
    """The inverses of the matrices ``a`` (..., 4, 4); NaN for one that is not finite or
    not invertible (a channel whose values overflow when squared, a scale of 1e300),
    so that its passages are not timed instead of the whole run failing."""
    with np.errstate(all="ignore"):
        try:
            return np.linalg.inv(a)  # the common case: all of them fine
        except (np.linalg.LinAlgError, ValueError):
            pass
        bad = ~np.isfinite(a).all(axis=(-2, -1))
        bad |= ~(np.abs(np.linalg.det(np.where(bad[..., None, None], 1.0, a))) > 0)
        out = np.linalg.inv(np.where(bad[..., None, None], np.eye(a.shape[-1]), a))
    out[bad] = np.nan
    return out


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
    cov = _inverses(xtx)
    return np.einsum("eij,ej->ei", cov, xty), cov


@functools.lru_cache(maxsize=8)
def _window_design(W: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Design of the velocity and acceleration model over ``W`` samples in the window's
    own time (from its middle), and their Gram matrices."""
    tl = np.arange(W, dtype=float) - (W - 1) / 2.0
    xv = np.stack([np.ones(W), tl, tl * tl / 2, tl ** 3 / 6], axis=1)
    xa = np.stack([np.zeros(W), np.ones(W), tl, tl * tl / 2], axis=1)
    return xv, xa, xv.T @ xv, xa.T @ xa


def _fit_windows(v: np.ndarray, a: np.ndarray, first: np.ndarray, W: int,
                 origin: np.ndarray, row: np.ndarray, sv: np.ndarray,
                 sa: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_fit` of the windows ``first .. first + W - 1`` (flat indices inside ``v``;
    ``row`` non-decreasing, the noise ``sv``, ``sa`` the same within a row).

    The same least squares, solved in each window's own time ``t - o`` from its middle
    ``o`` (a time from ``origin``) and shifted to the time from ``origin``: the design is
    then one for every window and the normal matrix one per row, so one 4 x 4 matrix is
    inverted per row instead of one per passage. Returns the coefficients in the time
    from ``origin``, the covariance of those in the window's own time, and ``o``.
    """
    xv, xa, gv, ga = _window_design(W)
    new_row = np.ones(len(row), dtype=bool)
    new_row[1:] = row[1:] != row[:-1]
    pick = np.flatnonzero(new_row)
    back = np.cumsum(new_row) - 1
    wv, wa = 1.0 / sv ** 2, 1.0 / sa ** 2
    normal = wv[pick, None, None] * gv + wa[pick, None, None] * ga
    cov = _inverses(normal)[back]
    win = first[:, None] + np.arange(W)[None, :]
    z = (v[win] * wv[:, None]) @ xv + (a[win] * wa[:, None]) @ xa
    d0, d1, d2, d3 = np.einsum("eij,ej->ie", cov, z)
    # v = sum d_i (t - o)^i / i! expanded in powers of t
    o = (first - origin).astype(float) + (W - 1) / 2.0
    c = np.stack([d0 - o * (d1 - o * (d2 / 2 - o * d3 / 6)), d1 - o * (d2 - o * d3 / 2),
                  d2 - o * d3, d3], axis=1)
    return c, cov, o


def _pv(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Fitted velocity (E,) coefficients at ``t`` (E, G)."""
    return c[:, :1] + t * (c[:, 1:2] + t * (c[:, 2:3] / 2 + t * c[:, 3:4] / 6))


def _pa(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Fitted acceleration (velocity per sample) at ``t``."""
    return c[:, 1:2] + t * (c[:, 2:3] + t * c[:, 3:4] / 2)


def _rising_root_quadratic(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Where ``s a(t)`` (the fitted acceleration of coefficients ``c``, times the sign
    ``s``) rises through zero; NaN where it does not. A quadratic rises through zero at
    one root at most: ``(-B + sqrt(D)) / 2A``, written without cancellation."""
    A, B, C = s * c[:, 3] / 2, s * c[:, 2], s * c[:, 1]
    D = B * B - 4 * A * C
    sq = np.sqrt(np.where(D >= 0, D, np.nan))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(B > 0, -2 * C / (B + sq), (-B + sq) / (2 * A))
    return np.where(np.isfinite(t), t, np.nan)


def _last_rising_root_cubic(c: np.ndarray, s: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                            bisections: int = 10, newton: int = 6
                            ) -> tuple[np.ndarray, np.ndarray]:
    """The last place in ``[lo, hi]`` where ``s v(t)`` (the fitted velocity times the
    sign ``s``) goes from ``<= 0`` to ``> 0``, and whether there is one.

    ``s v`` is monotone between the zeros of its derivative ``s a`` (a quadratic): of
    the (up to three) pieces of ``[lo, hi]`` they cut, the last one with ``s v <= 0`` at
    its left end and ``> 0`` at its right holds the root, found by bisection to 1/1024
    of the piece (at most 16 samples) and Newton's method from there, a step that would
    leave the bracket bisecting instead (6 steps; quadratic convergence reaches
    rounding unless the root is near-double).
    """
    A, B, C = s * c[:, 3] / 2, s * c[:, 2], s * c[:, 1]
    D = B * B - 4 * A * C
    sq = np.sqrt(np.where(D > 0, D, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(B > 0, -(B + sq) / 2, -(B - sq) / 2)  # the two roots: q / A, C / q
        z1 = np.where(A != 0, q / A, np.where(B != 0, -C / B, np.nan))
        z2 = np.where((A != 0) & (q != 0), C / q, np.nan)
    z1 = np.where((D > 0) | (A == 0), z1, np.nan)
    z2 = np.where(D > 0, z2, np.nan)
    za, zb = np.fmin(z1, z2), np.fmax(z1, z2)
    za = np.where((za > lo) & (za < hi), za, np.nan)
    zb = np.where((zb > lo) & (zb < hi), zb, np.nan)
    # piece edges: lo, za, zb, hi (a missing zero makes an empty piece)
    ends = np.stack([lo, np.where(np.isnan(za), lo, za), np.where(np.isnan(zb), np.fmax(
        lo, np.where(np.isnan(za), lo, za)), zb), hi], axis=1)
    u = s[:, None] * _pv(c, ends)
    rising = (u[:, :-1] <= 0) & (u[:, 1:] > 0)
    has = rising.any(axis=1)
    k = 2 - np.argmax(rising[:, ::-1], axis=1)
    e = np.arange(len(lo))
    a, b = ends[e, k], ends[e, k + 1]
    # bisection to 1/1024 of the piece, then Newton kept inside the bracket
    for _ in range(bisections):
        m = 0.5 * (a + b)
        up = s * _pv(c, m[:, None])[:, 0] > 0
        a, b = np.where(up, a, m), np.where(up, m, b)
    t = 0.5 * (a + b)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(newton):
            ut = s * _pv(c, t[:, None])[:, 0]
            up = ut > 0
            a, b = np.where(up, a, t), np.where(up, t, b)
            nt = t - ut / (s * _pa(c, t[:, None])[:, 0])
            t = np.where((nt >= a) & (nt <= b), nt, 0.5 * (a + b))  # else bisect
    return np.where(has, t, np.nan), has


def departure_zeros(c: np.ndarray, s: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    v_from: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The zeros of the departure fit (coefficients ``c``, new direction ``s``) that time
    the departure: the last place in ``[v_from, hi]`` where the fitted velocity enters
    the new direction, and the place in ``[lo, hi]`` where the fitted acceleration does,
    each with whether it exists (NaN where not)."""
    r, has_r = _last_rising_root_cubic(c, s, v_from, hi)
    st = _rising_root_quadratic(c, s)
    has_st = (st > lo) & (st <= hi)
    return r, has_r, np.where(has_st, st, np.nan), has_st


def _ramp_fit_sse(v: np.ndarray, a_s: np.ndarray, idx: np.ndarray, k: np.ndarray,
                  use: np.ndarray, tau: np.ndarray, sv: np.ndarray,
                  sa: np.ndarray) -> np.ndarray:
    """Weighted residual sum of squares of the ramp departure at ``tau`` (E, G): rest
    (``v = a = 0``) up to ``tau``, then ``v = b0 u^2 + b1 u^3`` with ``u = t - tau``
    (and ``a = dv/dt``), ``b0``, ``b1`` fitted; over the samples ``idx`` (E, M, flat
    indices) at times ``k`` (E, M, from the passage) where ``use``."""
    wv, wa = (1.0 / sv ** 2)[:, None], (1.0 / sa ** 2)[:, None]
    y_v = np.where(use, v[idx], 0.0)
    y_a = np.where(use, a_s[idx], 0.0)
    # a sample at rest (u = 0) or not used adds only to the sum of squares of the data
    u = np.where(use[:, None, :], np.maximum(k[:, None, :] - tau[:, :, None], 0.0), 0.0)
    u2 = u * u
    u3 = u2 * u
    s2, s3, s4 = u2.sum(-1), u3.sum(-1), (u2 * u2).sum(-1)
    s5, s6 = (u2 * u3).sum(-1), (u3 * u3).sum(-1)
    g00 = wv * s4 + 4 * wa * s2
    g01 = wv * s5 + 6 * wa * s3
    g11 = wv * s6 + 9 * wa * s4
    r0 = wv * np.einsum("egm,em->eg", u2, y_v) + 2 * wa * np.einsum("egm,em->eg", u, y_a)
    r1 = wv * np.einsum("egm,em->eg", u3, y_v) + 3 * wa * np.einsum("egm,em->eg", u2, y_a)
    yy = wv * (y_v * y_v).sum(-1, keepdims=True) + wa * (y_a * y_a).sum(-1, keepdims=True)
    det = g00 * g11 - g01 * g01
    with np.errstate(divide="ignore", invalid="ignore"):
        b0 = (g11 * r0 - g01 * r1) / det
        b1 = (g00 * r1 - g01 * r0) / det
    return np.where(det > 0, yy - b0 * r0 - b1 * r1, np.inf)


def ramp_departures(v: np.ndarray, a_s: np.ndarray, p: np.ndarray, t1: np.ndarray,
                    t2: np.ndarray, last: np.ndarray, sv: np.ndarray, sa: np.ndarray,
                    W: int, chunk: int = 512) -> np.ndarray:
    """Departures of ramps after a rest, refined by a change-point fit.

    The zero of a cubic fitted beyond the noise band (:func:`time_passages`) has to be
    extrapolated back from where the motion became visible; the slower the ramp, the
    farther, and the scatter of that extrapolation (skewed: a quadratic's root) made
    rests of 30-42 % of the period read up to 0.7 % low. Here the departure ``tau`` is
    the one that best fits, jointly, the samples at rest before it (``v = a = 0``) and
    the motion after it (``v`` from ``0`` with ``a = 0`` at ``tau``: the ramp of
    :mod:`fdlab.processing.passages`), over the samples from the arrival ``t1`` (plus
    one) to ``last`` (from the passage index ``p``, the end of the departure window),
    at most ``3 W`` of them; ``tau`` searched within ``SEARCH_RAMP`` samples of the
    first estimate ``t2`` in whole samples, then in quarter samples within one sample of
    the best, then at the vertex of the parabola through the best point and its
    neighbours.
    """
    out = t2.copy()
    M = 3 * W
    coarse = np.arange(-SEARCH_RAMP, SEARCH_RAMP + 1, dtype=float)
    fine = np.arange(-4, 5) / 4.0
    for lo in range(0, len(p), chunk):
        sl = slice(lo, lo + chunk)
        k = last[sl, None] - np.arange(M - 1, -1, -1)[None, :]  # times from p
        use = k > t1[sl, None] + 1.0
        idx = np.clip(p[sl, None] + k, 0, len(v) - 1)
        kf = k.astype(float)
        lo_t, hi_t = t1[sl, None], last[sl, None] - 2.0

        def best(centre, steps):
            tau = np.clip(centre[:, None] + steps[None, :], lo_t, hi_t)
            sse = _ramp_fit_sse(v, a_s, idx, kf, use, tau, sv[sl], sa[sl])
            return tau, sse, np.argmin(sse, axis=1)

        tau, _, b = best(t2[sl], coarse)  # whole samples, then quarters around the best
        e = np.arange(len(b))
        tau, sse, b = best(tau[e, b], fine)
        bm, bp = np.clip(b - 1, 0, None), np.clip(b + 1, None, len(fine) - 1)
        # the parabola only through three points a quarter sample apart (not where the
        # bounds clipped the grid), and its vertex kept within the bounds
        inner = ((b > 0) & (b < len(fine) - 1)
                 & np.isclose(tau[e, b] - tau[e, bm], 0.25)
                 & np.isclose(tau[e, bp] - tau[e, b], 0.25))
        y0, y1, y2 = sse[e, bm], sse[e, b], sse[e, bp]
        with np.errstate(divide="ignore", invalid="ignore"):
            shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        shift = np.where(inner & np.isfinite(shift), np.clip(shift, -1.0, 1.0), 0.0)
        best_tau = np.clip(tau[e, b] + 0.25 * shift, lo_t[:, 0], hi_t[:, 0])
        out[sl] = np.where(np.isfinite(y1), best_tau, t2[sl])
    return out


def _held(mask: np.ndarray) -> np.ndarray:
    """``mask`` (rows x samples) where it holds for :data:`HELD` samples in a row from
    there (the last samples of a row: to its end)."""
    out = mask.copy()
    for k in range(1, HELD):
        out[:, :-k] &= mask[:, k:]
    return out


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
    smooth = velocity_smoothing(samples_per_period)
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
    a_tol = (K_SIGMA * sigma_a / sample_rate)[:, None]
    v_tol = (K_SIGMA * sigma_v)[:, None]
    a2, v2 = a_s.reshape(-1, n), v.reshape(-1, n)
    moving_pos = np.flatnonzero(_held((a2 > a_tol) | (v2 > v_tol)))
    moving_neg = np.flatnonzero(_held((a2 < -a_tol) | (v2 < -v_tol)))
    keep = np.flatnonzero(ok)
    p, q, end, row, start, stop = p[keep], q[keep], end[keep], row[keep], start[keep], stop[keep]
    s_old, s_new, sv, sa = s_old[keep], s_new[keep], sv[keep], sa[keep]
    if not len(p):
        return PassageTiming(row, np.zeros(0), np.zeros(0))
    c1, _, _ = _fit_windows(v, a_s, end - W + 1, W, p, row, sv, sa)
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
    # the windows inside the data in one fit; one that runs past the data's end (the
    # last row's last passage: not valid, but its evidence counts) with the samples
    # beyond the end replaced by the last one
    c2, cov2, o2 = np.empty((len(p), 4)), np.empty((len(p), 4, 4)), np.zeros(len(p))
    inner = j + W <= len(v)
    c2[inner], cov2[inner], o2[inner] = _fit_windows(v, a_s, j[inner], W, p[inner],
                                                     row[inner], sv[inner], sa[inner])
    if not inner.all():
        post = np.clip(j[~inner, None] + np.arange(W)[None, :], 0, len(v) - 1)
        c2[~inner], cov2[~inner] = _fit(v, a_s, post, p[~inner], sv[~inner], sa[~inner])
    # the departure from SEARCH_BACK samples before t1 (virtual rests of continuous
    # sliding) or before the window, whichever is later, to the window
    hi = (j - p).astype(float)
    lo = np.maximum(t1 - SEARCH_BACK, hi - SEARCH_BACK - 8.0)
    r, has_r, st, has_st = departure_zeros(c2, s_new, lo, hi, np.maximum(lo, t1 - 2.0))
    # velocity at the acceleration zero, and its standard error
    stc = np.where(has_st, st, hi)
    sl = stc - o2  # in the time of the covariance
    basis = np.stack([np.ones_like(sl), sl, sl ** 2 / 2, sl ** 3 / 6], axis=1)
    v_st = _pv(c2, stc[:, None])[:, 0] * s_new
    se_st = np.sqrt(np.maximum(((cov2 * basis[:, None, :]).sum(axis=2) * basis).sum(axis=1),
                               0.0))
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
    # chi-square
    with np.errstate(divide="ignore", invalid="ignore"):
        miss = np.where((v_st < 0) & (se_st > 0), (v_st / se_st) ** 2, 0.0)
    # the kind of departure is the friction law's, the same at every passage of a block:
    # decided once per block from the median evidence of its passages (a passage
    # without a number counts as undecided, 0)
    evidence = np.clip(chi_move.sum(axis=1) + miss - chi_rest.sum(axis=1), -EVIDENCE_CLIP,
                       EVIDENCE_CLIP)
    nrow = int(row.max()) + 1 if len(row) else 0
    rows_jump = grouped_medians(np.where(np.isfinite(evidence), evidence, 0.0), row,
                                nrow) > JUMP_MEDIAN
    jump = rows_jump[row]
    t2 = np.where(has_st, np.where(has_r & jump & (rr > stc), r, st),
                  np.where(has_r, r, hi))
    # a ramp whose fitted acceleration is on the new side already where the search
    # starts, SEARCH_BACK before t1, and whose fitted velocity is within half a sample
    # of the arrival: continuous sliding farther from the threshold, the acceleration's
    # zero earlier still, the rest at most -SEARCH_BACK; not 0 (the velocity's zero),
    # which mixed 0 with the -7.5 of the passages found just inside the search and made
    # a continuous record's estimate scatter by 1 % (undecided). A velocity zero later
    # than that is a rest seen (LuGre friction creeps while it sticks: its acceleration
    # is not 0 at rest)
    censored = (~has_st & ~jump & (lo < t1) & (rr <= t1 + 0.5)
                & (s_new * _pa(c2, lo[:, None])[:, 0] > 0))
    t2 = np.where(censored, lo, t2)
    # a ramp after a clear rest: the change-point fit of the rest and the ramp
    ramp = ~jump & ~censored & valid & (t2 - t1 > RAMP_MIN_REST)
    if ramp.any():
        t2[ramp] = ramp_departures(v, a_s, p[ramp], t1[ramp], t2[ramp],
                                   (j - p)[ramp] + W - 1, sv[ramp], sa[ramp], W)
    rest = t2 - t1
    valid &= np.isfinite(rest)
    return PassageTiming(row[valid], rest[valid], (p + t1 - start)[valid])


def block_stick(timing: PassageTiming, rows: int, n: int,
                passages: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stick fraction (signed), its standard error and the passages timed, per row.

    The stick fraction is the trimmed mean rest per timed passage (:data:`TRIM` of
    them cut from each end: a passage whose fit went wrong, e.g. a noise spike beside
    it, would otherwise dominate) times ``passages`` (per row: the velocity passages the
    row holds) over the row's ``n`` samples. Not times the passages *timed*: one whose
    departure window runs past the row's end is not timed, and the longer the stick
    the likelier that is (at a stick of 13 %, one of the 50 passages of a 25-period
    block: the stick fraction 2 % low).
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
        per = max(float(passages[b]), m) / n
        est[b] = core.mean() * per
        # the trimmed mean's standard error from the winsorised variance
        wins = np.clip(d, core[0], core[-1])
        var = wins.var(ddof=1) if m > 1 else 0.0
        se[b] = np.sqrt(var / m) / (1 - 2 * cut / m) * per
    return est, se, count
