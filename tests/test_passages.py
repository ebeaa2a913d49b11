"""The closed-form pieces of the passage timing (fdlab.processing.passages) against
independent constructions: the windowed fit against a plain least squares, the zeros
of the departure fit against a dense grid."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from fdlab.processing import passages


def test_windowed_fit_equals_plain_least_squares():
    # independent reference: np.linalg.lstsq on the weighted stacked design of v and a
    # in the time from the origin (the fit's definition), window by window
    rng = np.random.default_rng(5)
    n_rows, n, W = 3, 400, 12
    v, a = rng.standard_normal(n_rows * n), rng.standard_normal(n_rows * n)
    first = np.sort(np.concatenate([rng.integers(r * n, r * n + n - W, 5) for r in range(n_rows)]))
    row = first // n
    origin = first + rng.integers(-20, 20, len(first))
    sv, sa = np.array([0.3, 1.0, 2.0])[row], np.array([0.05, 0.4, 3.0])[row]
    c, cov, o = passages._fit_windows(v, a, first, W, origin, row, sv, sa)
    for e in range(len(first)):
        t = np.arange(first[e], first[e] + W) - origin[e]
        X = np.concatenate([np.stack([np.ones(W), t, t * t / 2, t ** 3 / 6], 1) / sv[e],
                            np.stack([np.zeros(W), np.ones(W), t, t * t / 2], 1) / sa[e]])
        y = np.concatenate([v[first[e]:first[e] + W] / sv[e], a[first[e]:first[e] + W] / sa[e]])
        ref, *_ = np.linalg.lstsq(X, y, rcond=None)
        # the fit in the window's own time is better conditioned: agreement to rounding
        # of a cubic in t up to 30 samples (t^3 / 6 ~ 5e3)
        assert_allclose(c[e], ref, rtol=1e-8, atol=1e-10)
        # the variance of the fitted velocity at one time, from both covariances
        tt = 3.7
        b = np.array([1, tt, tt * tt / 2, tt ** 3 / 6])
        bl = np.array([1, tt - o[e], (tt - o[e]) ** 2 / 2, (tt - o[e]) ** 3 / 6])
        assert_allclose(bl @ cov[e] @ bl, b @ np.linalg.inv(X.T @ X) @ b, rtol=1e-7)


def grid_zeros(c, s, lo, hi, v_from, step=1e-4):
    """Last rise through zero of s v(t) on [v_from, hi] and of s a(t) on [lo, hi], by
    evaluating on a grid and interpolating linearly (NaN where there is none)."""
    out = []
    for e in range(len(c)):
        res = []
        ce = c[e:e + 1]
        for f, a0 in ((passages._pv, v_from[e]), (passages._pa, lo[e])):
            g = np.arange(a0, hi[e] + step / 2, step)
            y = s[e] * f(ce, g[None, :])[0]
            k = np.flatnonzero((y[:-1] <= 0) & (y[1:] > 0))
            res.append(np.nan if not len(k) else g[k[-1]] - y[k[-1]] * step / (y[k[-1] + 1] - y[k[-1]]))
        out.append(res)
    return np.array(out)


def test_departure_zeros_against_a_dense_grid():
    # cubics with three real roots spread over the search range (the hard case: the
    # last rise is not the only one), with one real root, with none in the range, and
    # both directions
    rng = np.random.default_rng(9)
    E = 300
    roots = rng.uniform(-8, 8, (E, 3))
    scale = rng.choice([-1, 1], E) * rng.uniform(0.1, 10, E)
    # v = scale (t - r1)(t - r2)(t - r3) -> c0 + c1 t + c2 t^2/2 + c3 t^3/6
    r1, r2, r3 = roots.T
    c = np.stack([-scale * r1 * r2 * r3, scale * (r1 * r2 + r1 * r3 + r2 * r3),
                  -2 * scale * (r1 + r2 + r3), 6 * scale], axis=1)
    c[: E // 4, 0] += rng.uniform(-300, 300, E // 4)  # some with a single real root
    s = rng.choice([-1.0, 1.0], E)
    lo = rng.uniform(-10, -4, E)
    hi = rng.uniform(3, 10, E)
    v_from = lo + rng.uniform(0, 3, E)
    r, has_r, st, has_st = passages.departure_zeros(c, s, lo, hi, v_from)
    ref = grid_zeros(c, s, lo, hi, v_from)
    # a zero within two grid steps of an end of its range may be found by one and not
    # the other: those are left out (their share is printed by the assert message)
    near_end = (np.abs(ref[:, 0] - v_from) < 2e-4) | (np.abs(ref[:, 0] - hi) < 2e-4)
    assert near_end.sum() < 3
    keep = ~near_end
    assert np.array_equal(has_r[keep], np.isfinite(ref[keep, 0]))
    # linear interpolation on a 1e-4 grid: error ~ step^2 |v''/v'| < 1e-6 except at a
    # near-double root, where the root itself is ill-conditioned
    assert_allclose(r[keep & has_r], ref[keep & has_r, 0], atol=1e-5)
    assert np.array_equal(has_st, np.isfinite(ref[:, 1]))
    assert_allclose(st[has_st], ref[has_st, 1], atol=1e-5)
    assert has_r.sum() > E // 3 and (~has_r).sum() > 10  # both cases are exercised


def test_block_stick_counts_every_passage_not_only_the_timed_ones():
    # a block of 25 periods of 200 samples (50 passages), each resting 10 samples
    # (stick fraction 50 * 10 / 5000 = 0.1), of which only 49 were timed (the last one's
    # departure window ran past the block's end): still 0.1, not 49 * 10 / 5000
    n = 5000
    timing = passages.PassageTiming(np.zeros(49, dtype=int), np.full(49, 10.0), np.zeros(49))
    est, se, count = passages.block_stick(timing, 1, n, np.array([50.0]))
    assert count[0] == 49
    assert_allclose(est[0], 0.1, rtol=1e-12)
    assert se[0] == 0.0
    # more passages timed than expected (a motion with more stops per period): those
    t2 = passages.PassageTiming(np.zeros(60, dtype=int), np.full(60, 10.0), np.zeros(60))
    assert_allclose(passages.block_stick(t2, 1, n, np.array([50.0]))[0][0], 60 * 10 / n)


def test_a_fit_whose_normal_matrix_overflows_is_not_timed_instead_of_failing():
    from fdlab.processing.passages import _inverses

    rng = np.random.default_rng(2)
    good = rng.standard_normal((3, 4, 4)) + 4 * np.eye(4)
    a = np.concatenate([good, np.zeros((1, 4, 4)), np.full((1, 4, 4), np.inf)])
    inv = _inverses(a)
    assert_allclose(inv[:3] @ good, np.broadcast_to(np.eye(4), (3, 4, 4)), atol=1e-12)
    assert np.isnan(inv[3:]).all()  # singular (a velocity scale of 1e300: weights 0), inf
