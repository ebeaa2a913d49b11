"""The stick-slip / continuous-sliding threshold of one sweep and the scaling of Eq. 21.

A *sweep* is the records of one series, one excitation frequency and one direction
(``up``: drive increasing, ``down``: decreasing). Along a sweep the excitation force
amplitude F0 changes while the friction force stays put, so the regime changes from
stick-slip (low F0) to continuous sliding (high F0) at ``F0|threshold``, the drive level
where the stick fraction reaches 0 and ``F_r / F0`` equals the threshold of Eq. 6.

* **Bracket.** Records are ordered by F0 and the split between the two regimes is the
  one that misclassifies the least confidence-weighted records (a clean sweep has a
  split with no misclassification; the records on the wrong side are listed as
  relabelled, with the reason). ``undecided`` records take no side. The bracket is the
  F0 (and drive voltage) of the records on either side of the split.
* **Estimate.** Each stick-slip record implies a threshold through the stick fraction of
  the Coulomb free mass (``fdlab.theory.coulomb_stick_fraction``): the friction force
  ``F_r = s^-1(s_meas) F0`` that gives its measured stick fraction at its F0, over the
  threshold of Eq. 6. For the Coulomb free mass every record implies the same value; for
  another law or a spring to the frame the implied value drifts smoothly with the stick
  fraction (measured on the paper scene: +0.4 % at 5 % stick, +1.6 % at 20 %). A
  straight line through the implied values of the (up to :data:`N_IMPLIED`) stick-slip
  records nearest the split, against their stick fractions and weighted by their
  errors, taken to stick fraction 0 removes that drift to first order:
  ``F0|threshold`` is its intercept, with the intercept's standard error. With one such
  record its implied value stands, with a shape term (:data:`SHAPE_DRIFT` times its
  stick fraction) in its error; with none, the middle of the bracket (in ``1 / F0``)
  with the bracket as its interval.
* **Consistency.** The estimate must lie in the bracket. A continuous record below the
  estimate where the line puts a stick too short for the detector (under the 0.25 % from
  which it calls stick-slip, plus 3 standard errors) is relabelled stick-slip for the
  threshold and the bracket moves past it; otherwise (a stick the detector should have
  seen) the estimate is clamped to the bracket. Both are reported.
* **Interval.** ``F0_threshold_lo_N .. F0_threshold_hi_N`` is the estimate +- 2 standard
  errors (from the records' stick-fraction errors, with a floor of :data:`S_BIAS` for
  the detector's bias, carried through the Coulomb curve's slope, and the records' F0
  accuracy :data:`F0_REL`) intersected with the bracket widened by that F0 accuracy. The bracket-middle fallback's interval is the
  bracket.
  ``method`` says "interpolated" when the estimate lies between the bracket's records,
  "extrapolated" otherwise.
* **Scaling.** The friction force is ``f_r|threshold * F0|threshold`` (with the interval
  that follows) and each record gets ``f_r = friction / F0`` (Eq. 21). A sweep without
  a visible transition (all stick-slip, or all continuous as in the paper's Fig. 10d)
  is reported so and its records' ``f_r`` stays unscaled (NaN) instead of being guessed.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from fdlab.processing.stickslip import STICK_DECIDE
from fdlab.theory import THRESHOLD, coulomb_stick_fraction

#: stick fractions above this are too far from the threshold for the Coulomb curve
MAX_STICK = 0.6
#: how many stick-slip records nearest the split the estimate uses: their implied
#: thresholds on a straight line in the stick fraction (three: the drift is linear over
#: the nearest 5-20 % of stick of a coarse sweep, and a third record gives the line's
#: scatter a degree of freedom)
N_IMPLIED = 3
#: drift of the implied threshold (relative) per unit stick fraction, as one standard
#: error of a one-record estimate: the largest measured on the synthetic campaigns (the
#: paper scene's spring-mass series, +0.08: +0.4 % at 5 % stick)
SHAPE_DRIFT = 0.08
#: how many records either side of the split are listed as evidence
N_EVIDENCE = 3
#: floor of a record's stick-fraction error: the largest bias of the timed stick fraction
#: measured on synthetic Coulomb and Stribeck records (0.11 %, README detection table),
#: as one standard error
S_BIAS = 0.001
#: standard errors either side of the estimate in its interval
K_INTERVAL = 2.0
#: relative standard error of a record's measured F0 (Eq. 20 on noisy, quantised data:
#: within 0.1 % on the synthetic campaigns), in the interval and its margin beyond the
#: bracket (the records' F0 bound the truth only to their own accuracy)
F0_REL = 0.001


@dataclass
class SweepThreshold:
    """The transition found in one sweep.

    Attributes
    ----------
    status : str
        ``transition``, ``no transition: all continuous``, ``no transition: all
        stick-slip`` or ``no transition: no usable record``.
    F0_low, F0_high : float
        F0 of the records on either side of the split (stick-slip side, sliding side)
        after any relabelling, N.
    drive_low, drive_high : float
        Their drive voltages, V.
    F0_threshold : float
        Excitation amplitude where the stick fraction reaches 0, N (NaN without
        transition); also as ``F0_threshold_N`` in :meth:`to_dict`.
    F0_threshold_lo, F0_threshold_hi : float
        Its interval (see the module docstring), N.
    friction_N, friction_lo_N, friction_hi_N : float
        ``THRESHOLD * F0_threshold`` and its interval (Eqs. 6 and 21), N.
    method : str
        How ``F0_threshold`` was obtained ("interpolated ..." or "extrapolated ...").
    misclassified : int
        Records on the wrong side of the chosen split (0 for a monotone sweep).
    relabelled : list of dict
        Records whose regime the threshold does not follow: file, F0_N, regime, as
        (the side taken), reason.
    undecided : list of str
        Files of the ``undecided`` records (no side taken).
    evidence : list of dict
        The records nearest the split: file, drive_v, F0_N, regime, stick_fraction,
        stick_fraction_se, confidence, crossing_accel, implied_friction_N (NaN where
        not used), used (in the estimate), side.
    """

    status: str
    F0_low: float = float("nan")
    F0_high: float = float("nan")
    drive_low: float = float("nan")
    drive_high: float = float("nan")
    F0_threshold: float = float("nan")
    F0_threshold_lo: float = float("nan")
    F0_threshold_hi: float = float("nan")
    friction_N: float = float("nan")
    friction_lo_N: float = float("nan")
    friction_hi_N: float = float("nan")
    method: str = ""
    misclassified: int = 0
    relabelled: list[dict] = field(default_factory=list)
    undecided: list[str] = field(default_factory=list)
    evidence: list[dict] = field(default_factory=list)

    @property
    def scaled(self) -> bool:
        return self.status == "transition"

    def to_dict(self) -> dict:
        """The fields as a dict (lists copied), with the threshold also under the names
        with units (``F0_threshold_N``, ``F0_threshold_lo_N``, ``F0_threshold_hi_N``)."""
        d = dict(self.__dict__)
        d["evidence"] = [dict(e) for e in self.evidence]
        d["relabelled"] = [dict(e) for e in self.relabelled]
        d["undecided"] = list(self.undecided)
        d["F0_threshold_N"] = self.F0_threshold
        d["F0_threshold_lo_N"] = self.F0_threshold_lo
        d["F0_threshold_hi_N"] = self.F0_threshold_hi
        return d


def _split(F0: np.ndarray, sliding: np.ndarray, weight: np.ndarray) -> tuple[int, float]:
    """Index j (records [0, j) stick side, [j, n) sliding side) minimising the weighted misfit."""
    n = len(F0)
    # cost(j) = weight of sliding records left of j + weight of stick records right of j
    left_bad = np.concatenate(([0.0], np.cumsum(weight * sliding)))
    right_bad = np.concatenate((np.cumsum((weight * ~sliding)[::-1])[::-1], [0.0]))
    cost = left_bad + right_bad
    cost[0] = cost[n] = np.inf  # a transition needs records on both sides
    j = int(np.argmin(cost))
    return j, float(cost[j])


@functools.lru_cache(maxsize=1)
def _coulomb_stick_inverse() -> tuple[np.ndarray, np.ndarray]:
    """(stick fraction, f_r) table of the Coulomb curve on [threshold, 1), increasing.

    401 points: the curve is smooth with slope ~1.3-2, so linear interpolation between
    points 1.2e-3 apart in f_r is off by < 1e-6 in f_r.
    """
    f = np.linspace(THRESHOLD, 0.999, 401)
    return np.asarray(coulomb_stick_fraction(f), dtype=float), f


def implied_friction(F0: ArrayLike, stick_fraction: ArrayLike) -> np.ndarray:
    """Friction force each stick-slip record implies through the Coulomb stick fraction.

    ``F_r = s^-1(s_meas) F0`` with ``s(f_r)`` the stick fraction of the Coulomb free mass;
    NaN outside ``0 < s < MAX_STICK``.
    """
    s_tab, f_tab = _coulomb_stick_inverse()
    F0 = np.asarray(F0, dtype=float)
    s = np.asarray(stick_fraction, dtype=float)
    ok = (s > 0) & (s < MAX_STICK)
    return np.where(ok, np.interp(s, s_tab, f_tab) * F0, np.nan)


def _coulomb_slope(s: np.ndarray) -> np.ndarray:
    """``ds / df_r`` of the Coulomb curve at stick fraction ``s`` (from the table)."""
    s_tab, f_tab = _coulomb_stick_inverse()
    slope = np.gradient(s_tab, f_tab)
    return np.interp(s, s_tab, slope)


def weighted_line(x: np.ndarray, y: np.ndarray, sy: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The weighted straight line ``y = alpha + beta x``: ``alpha``, ``beta`` and their
    covariance, scaled up by the reduced chi-square when the points scatter more than
    their errors ``sy``."""
    w = 1.0 / sy ** 2
    X = np.stack([np.ones_like(x), x], axis=1)
    cov = np.linalg.inv(X.T @ (X * w[:, None]))
    alpha, beta = cov @ (X.T @ (w * y))
    dof = len(x) - 2
    if dof > 0:
        chi2 = float(np.sum(w * (y - alpha - beta * x) ** 2)) / dof
        cov = cov * max(1.0, chi2)
    return float(alpha), float(beta), cov


def implied_threshold(F0: np.ndarray, s: np.ndarray, s_err: np.ndarray,
                      threshold: float = THRESHOLD) -> tuple[float, float]:
    """``F0|threshold`` and its standard error from stick-slip records nearest the split.

    Each record's implied threshold ``s^-1(s) F0 / threshold`` (see
    :func:`implied_friction`), its error ``s_err`` through the Coulomb curve's slope;
    with two records or more, the intercept at stick fraction 0 of the weighted straight
    line through them against ``s`` (the drift of the implied value with the stick
    fraction removed to first order); with one, its value, with :data:`SHAPE_DRIFT`
    times its stick fraction added to its error.
    """
    q = implied_friction(F0, s) / threshold
    dq = s_err / _coulomb_slope(s) * F0 / threshold
    if len(q) == 1 or np.ptp(s) <= 1e-9:  # one record (or no spread to draw a line): the nearest
        return float(q[-1]), float(math.hypot(dq[-1], SHAPE_DRIFT * s[-1] * q[-1]))
    alpha, _, cov = weighted_line(s, q, dq)
    return alpha, float(math.sqrt(max(cov[0, 0], 0.0)))


def find_threshold(
    F0: ArrayLike,
    regime: ArrayLike,
    stick_fraction: ArrayLike,
    confidence: ArrayLike | None = None,
    drive_v: ArrayLike | None = None,
    files: ArrayLike | None = None,
    crossing_accel: ArrayLike | None = None,
    threshold: float = THRESHOLD,
    stick_se: ArrayLike | None = None,
    stick_estimate: ArrayLike | None = None,
) -> SweepThreshold:
    """Find the stick-slip / continuous transition of one sweep (section 4.2, Eq. 21).

    Parameters
    ----------
    F0 : array_like
        Force amplitude of each accepted record (Eq. 20), N.
    regime : array_like of str
        ``stick``, ``stick-slip``, ``continuous`` or ``undecided`` per record; ``stick``
        counts on the stick-slip side, ``undecided`` on neither.
    stick_fraction : array_like
        Fraction of the period at rest per record.
    confidence : array_like, optional
        Regime confidence in [0, 1] (weights of the split; 1 when omitted).
    drive_v, files, crossing_accel : array_like, optional
        Reported with the bracket and the evidence.
    threshold : float
        Normalised friction force at the transition (Eq. 6 for Coulomb friction).
    stick_se : array_like, optional
        Standard error of each stick fraction (0 when omitted; :data:`S_BIAS` is the floor).
    stick_estimate : array_like, optional
        The signed stick estimate (negative in continuous sliding) of each record, used
        to decide whether a continuous record below the estimate may be relabelled
        (the stick fraction when omitted).
    """
    F0 = np.asarray(F0, dtype=float)
    n = len(F0)
    regime = np.asarray(regime, dtype=object)
    sf = np.asarray(stick_fraction, dtype=float)
    conf = np.ones(n) if confidence is None else np.asarray(confidence, dtype=float)
    drive = np.full(n, np.nan) if drive_v is None else np.asarray(drive_v, dtype=float)
    names = np.array([""] * n, dtype=object) if files is None else np.asarray(files, dtype=object)
    xacc = np.full(n, np.nan) if crossing_accel is None else np.asarray(crossing_accel, dtype=float)
    se = np.zeros(n) if stick_se is None else np.asarray(stick_se, dtype=float)
    est = sf.copy() if stick_estimate is None else np.asarray(stick_estimate, dtype=float)
    decided = np.isin(regime, ("stick", "stick-slip", "continuous"))
    usable = np.isfinite(F0) & (F0 > 0)
    undecided = [str(x) for x in names[usable & ~decided]]
    usable &= decided
    if not usable.any():
        return SweepThreshold("no transition: no usable record", undecided=undecided)
    order = np.argsort(np.where(usable, F0, np.inf), kind="stable")[: int(usable.sum())]
    F0, regime, sf, conf = F0[order], regime[order], sf[order], conf[order]
    drive, names, xacc, se, est = drive[order], names[order], xacc[order], se[order], est[order]
    se_eff = np.sqrt(np.where(np.isfinite(se), se, 0.0) ** 2 + S_BIAS ** 2)
    sliding = regime == "continuous"
    if sliding.all():
        return SweepThreshold("no transition: all continuous", undecided=undecided)
    if not sliding.any():
        return SweepThreshold("no transition: all stick-slip", undecided=undecided)
    # weight: a record of zero confidence still counts a little, so a split always exists
    j, _ = _split(F0, sliding, 0.05 + 0.95 * np.clip(np.nan_to_num(conf), 0.0, 1.0))
    idx = np.arange(len(F0))
    wrong = np.flatnonzero((sliding & (idx < j)) | (~sliding & (idx >= j)))
    relabelled = [{"file": str(names[i]), "F0_N": float(F0[i]), "regime": str(regime[i]),
                   "as": "stick-slip" if i < j else "continuous",
                   "reason": "on the other side of the split that misclassifies the least "
                             "confidence-weighted records (a non-monotone sweep)"}
                  for i in wrong]
    implied = np.full(len(F0), np.nan)
    used = np.zeros(len(F0), dtype=bool)
    cand = np.flatnonzero((idx < j) & (regime == "stick-slip") & (sf > 0))
    pick = cand[sf[cand] < MAX_STICK][-N_IMPLIED:]
    F0_thr, sigma = math.nan, math.nan
    how = ""
    if len(pick):
        implied[pick] = implied_friction(F0[pick], sf[pick])
        F0_thr, sigma = implied_threshold(F0[pick], sf[pick], se_eff[pick], threshold)
        used[pick] = True
        how = (f"the thresholds {len(pick)} record(s) imply through the Coulomb stick-fraction "
               "curve" + (", on a straight line in the stick fraction" if len(pick) > 1 else ""))
        if not (math.isfinite(F0_thr) and F0_thr > 0):
            F0_thr, sigma = math.nan, math.nan
            used[pick] = False
    lo_i, hi_i = j - 1, j
    if not math.isfinite(F0_thr):
        F0_lo, F0_hi = float(F0[lo_i]), float(F0[hi_i])
        F0_thr = 2.0 / (1.0 / F0_lo + 1.0 / F0_hi)
        return _result(F0, drive, names, regime, sf, se, conf, xacc, implied, used, j, lo_i,
                       hi_i, F0_thr, F0_lo, F0_hi, threshold,
                       "interpolated: middle of the bracket (no stick-slip record to fit); "
                       "interval: the bracket", relabelled, undecided, wrong)
    note = ""
    # a continuous record below the estimate: relabelled when the estimate puts a stick
    # there too short for the detector's 0.25 % (the Coulomb curve at f_r = threshold *
    # F0|threshold / F0), else (it should have been seen) a clamp
    while hi_i < len(F0) and F0_thr > F0[hi_i] and sliding[hi_i]:
        pred = float(coulomb_stick_fraction(min(threshold * F0_thr / F0[hi_i], 0.999)))
        if math.isfinite(pred) and pred <= STICK_DECIDE + 3.0 * se_eff[hi_i]:
            relabelled.append({"file": str(names[hi_i]), "F0_N": float(F0[hi_i]),
                               "regime": "continuous", "as": "stick-slip",
                               "reason": f"the estimate puts a stick of {100 * pred:.2f} % at its "
                                         f"F0, too short for the {100 * STICK_DECIDE:g} % from "
                                         "which the detector calls stick-slip (its own "
                                         f"estimate: {100 * est[hi_i]:.2f} %)"})
            hi_i += 1
            lo_i += 1
            continue
        note = (f"; clamped to the first continuous record ({names[hi_i]}, F0 "
                f"{F0[hi_i]:.5g} N), which shows no stick where the fit puts one "
                f"(the fit gave {F0_thr:.5g} N)")
        F0_thr = float(F0[hi_i])
        break
    if hi_i >= len(F0):
        return SweepThreshold("no transition: all stick-slip", undecided=undecided,
                              relabelled=relabelled)
    F0_lo, F0_hi = float(F0[lo_i]), float(F0[hi_i])
    if F0_thr < F0_lo:
        note = (f"; clamped to the last stick-slip record ({names[lo_i]}, F0 {F0_lo:.5g} N): "
                f"the fit gave {F0_thr:.5g} N below it")
        F0_thr = F0_lo
    inside = F0_lo <= F0_thr <= F0_hi
    word = "interpolated" if inside else "extrapolated"
    sigma = math.hypot(sigma, F0_REL * F0_thr) if math.isfinite(sigma) else math.nan
    b_lo, b_hi = F0_lo * (1 - K_INTERVAL * F0_REL), F0_hi * (1 + K_INTERVAL * F0_REL)
    lo = max(F0_thr - K_INTERVAL * sigma, b_lo) if math.isfinite(sigma) else b_lo
    hi = min(F0_thr + K_INTERVAL * sigma, b_hi) if math.isfinite(sigma) else b_hi
    method = (f"{word} (within the bracket): {how}, to stick fraction 0{note}; interval "
              f"+-{K_INTERVAL:g} s.e. ({sigma:.3g} N, the fit and the F0 accuracy) within "
              "the bracket")
    return _result(F0, drive, names, regime, sf, se, conf, xacc, implied, used, j, lo_i, hi_i,
                   F0_thr, min(lo, F0_thr), max(hi, F0_thr), threshold, method, relabelled,
                   undecided, wrong)


def _result(F0, drive, names, regime, sf, se, conf, xacc, implied, used, j, lo_i, hi_i,
            F0_thr, F0_lo_int, F0_hi_int, threshold, method, relabelled, undecided,
            wrong) -> SweepThreshold:
    """The :class:`SweepThreshold` of a sweep with a transition, its evidence listed."""
    window = range(max(0, lo_i + 1 - N_EVIDENCE), min(len(F0), hi_i + N_EVIDENCE))
    evidence = [
        {
            "file": str(names[i]),
            "drive_v": float(drive[i]),
            "F0_N": float(F0[i]),
            "regime": str(regime[i]),
            "stick_fraction": float(sf[i]),
            "stick_fraction_se": float(se[i]),
            "confidence": float(conf[i]),
            "crossing_accel": float(xacc[i]),
            "implied_friction_N": float(implied[i]),
            "used": bool(used[i]),
            "side": "stick-slip" if i <= lo_i else "sliding",
        }
        for i in window
    ]
    return SweepThreshold(
        status="transition",
        F0_low=float(F0[lo_i]),
        F0_high=float(F0[hi_i]),
        drive_low=float(drive[lo_i]),
        drive_high=float(drive[hi_i]),
        F0_threshold=float(F0_thr),
        F0_threshold_lo=float(F0_lo_int),
        F0_threshold_hi=float(F0_hi_int),
        friction_N=float(threshold * F0_thr),
        friction_lo_N=float(threshold * F0_lo_int),
        friction_hi_N=float(threshold * F0_hi_int),
        method=method,
        misclassified=len(wrong),
        relabelled=relabelled,
        undecided=undecided,
        evidence=evidence,
    )


def scaled_friction(F0: ArrayLike, sweep: SweepThreshold) -> np.ndarray:
    """f_r of each record by Eq. 21, ``f_r|threshold F0|threshold / F0``; NaN when unscaled."""
    F0 = np.asarray(F0, dtype=float)
    if not sweep.scaled:
        return np.full(F0.shape, np.nan)
    return sweep.friction_N / F0


@dataclass(frozen=True)
class Optimum:
    """Measured maximum of e_d over f_r in one sweep and its comparison with theory.

    ``phase_at_opt_rad`` is the friction force's phase lag at ``f_r_opt``, from a
    straight line through the phases of the same records as the parabola (NaN without
    phases); ``method`` says whether the values are interpolated.
    """

    e_d_max: float
    f_r_opt: float
    e_d_max_error_pct: float
    f_r_opt_error_pct: float
    method: str
    phase_at_opt_rad: float = float("nan")


def measured_optimum(f_r: ArrayLike, e_d: ArrayLike, e_d_theory: float, f_r_theory: float,
                     phase: ArrayLike | None = None) -> Optimum:
    """Maximum e_d and the f_r where it occurs, against theory (Eqs. 8 and 9) in percent.

    A parabola through the largest e_d and its two neighbours on either side in f_r
    (least squares, up to five points) gives the vertex when it is concave and lies
    inside those points ("interpolated"); otherwise the largest measured point is taken
    (the vertex would be extrapolated, or the points are not concave). The phase at the
    optimum is interpolated likewise, on a straight line through the same points.
    """
    f = np.asarray(f_r, dtype=float)
    e = np.asarray(e_d, dtype=float)
    ph = np.full(f.shape, np.nan) if phase is None else np.asarray(phase, dtype=float)
    ok = np.isfinite(f) & np.isfinite(e)
    f, e, ph = f[ok], e[ok], ph[ok]
    if len(f) == 0:
        nan = float("nan")
        return Optimum(nan, nan, nan, nan, "no scaled record")
    order = np.argsort(f)
    f, e, ph = f[order], e[order], ph[order]
    k = int(np.argmax(e))
    e_max, f_opt = float(e[k]), float(f[k])
    phase_opt = float(ph[k])
    method = "largest measured point (fewer than 3 points around it)"
    sel = slice(max(0, k - 2), min(len(f), k + 3))
    fs, es, ps = f[sel], e[sel], ph[sel]
    if len(np.unique(fs)) >= 3:
        method = "largest measured point (the points around it are not concave)"
        c2, c1, c0 = np.polyfit(fs, es, 2)
        if c2 < 0:
            vertex = -c1 / (2 * c2)
            if fs[0] <= vertex <= fs[-1]:
                e_max = float(c0 - c1 * c1 / (4 * c2))
                f_opt, method = float(vertex), f"interpolated: parabola through {len(fs)} points"
                good = np.isfinite(ps)
                if good.sum() >= 2:
                    b1, b0 = np.polyfit(fs[good], ps[good], 1)
                    phase_opt = float(b0 + b1 * vertex)
            else:
                method = ("largest measured point (the parabola's vertex lies outside the "
                          "points: it would be extrapolated)")
    return Optimum(
        e_d_max=e_max,
        f_r_opt=f_opt,
        e_d_max_error_pct=100.0 * (e_max / e_d_theory - 1.0),
        f_r_opt_error_pct=100.0 * (f_opt / f_r_theory - 1.0),
        method=method,
        phase_at_opt_rad=phase_opt,
    )


def optimum_entry(f_r: ArrayLike, e_d: ArrayLike, phase: ArrayLike,
                  sweep: SweepThreshold) -> dict:
    """The ``optimum`` of a scaled sweep's summary: e_d max, f_r opt and the phase at
    the optimum (:func:`measured_optimum`) against theory (Eqs. 8, 9 and pi/4), and the
    interval of f_r opt that the threshold's interval gives (f_r scales with the
    friction force, Eq. 21)."""
    from fdlab.theory import ED_MAX, F_OPT, PHASE_OPT

    opt = measured_optimum(f_r, e_d, ED_MAX, F_OPT, phase)
    scale_lo = sweep.friction_lo_N / sweep.friction_N if sweep.friction_N else math.nan
    scale_hi = sweep.friction_hi_N / sweep.friction_N if sweep.friction_N else math.nan
    return {
        **opt.__dict__,
        "f_r_opt_lo": opt.f_r_opt * scale_lo,
        "f_r_opt_hi": opt.f_r_opt * scale_hi,
        "e_d_theory": ED_MAX,
        "f_r_theory": F_OPT,
        "phase_friction_at_max_rad": opt.phase_at_opt_rad,
        "phase_theory_rad": PHASE_OPT,
    }


def direct_friction(friction_direct: ArrayLike) -> dict:
    """The friction force read directly from F_r while sliding (Eq. 18), over a sweep's
    records: median and the interval of the middle 95 % of the records (NaN without)."""
    x = np.asarray(friction_direct, dtype=float)
    x = x[np.isfinite(x)]
    if not len(x):
        nan = math.nan
        return {"friction_N_direct_median": nan, "friction_direct_lo_N": nan,
                "friction_direct_hi_N": nan}
    lo, med, hi = np.percentile(x, [2.5, 50.0, 97.5])
    return {"friction_N_direct_median": float(med), "friction_direct_lo_N": float(lo),
            "friction_direct_hi_N": float(hi)}
