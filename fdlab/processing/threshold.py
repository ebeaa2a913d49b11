"""The stick-slip / continuous-sliding threshold of one sweep and the scaling of Eq. 21.

A *sweep* is the records of one series, one excitation frequency and one direction
(``up``: drive increasing, ``down``: decreasing). Along a sweep the excitation force
amplitude F0 changes while the friction force stays put, so the regime changes from
stick-slip (low F0) to continuous sliding (high F0) at ``F0|threshold``, where
``F_r / F0`` equals the Coulomb threshold of Eq. 6.

* **Bracket.** Records are ordered by F0 and the split between the two regimes is the
  one that misclassifies the least confidence-weighted records (a clean sweep has a
  split with no misclassification; a noisy one is reported as non-monotone). The bracket
  is the F0 (and drive voltage) of the records on either side of the split.
* **Interpolation.** Eq. 21 rests on the Coulomb model (Eq. 6), and so does the
  interpolation: the Coulomb stick fraction ``s(f_r)`` of the period
  (``fdlab.theory.coulomb_stick_fraction``) rises from 0 at the threshold, steeply and
  with some curvature (slope 1.31 at the threshold, 1.43 at ``f_r = 0.73``). Each
  stick-slip record near the split with ``0 < s < 0.6`` gives, through the inverse of
  that curve, the friction force ``F_r = s^-1(s_meas) F0`` that its stick fraction
  implies; the median over the (up to) three records closest to the split is the
  friction force and ``F0|threshold = F_r / f_r|threshold``. (A straight line through
  two stick fractions at ``f_r`` = 0.73 and 0.64, the curvature ignored, would miss by
  6 %.) The result may lie beyond the bracket's records when those have a low regime
  confidence (a stick of one or two samples per half period is below what the detector
  resolves), but not beyond a confident record: there it is clamped. Without a usable
  stick-slip record the threshold is the middle of the bracket (in ``1 / F0``). The
  method used is recorded, with the friction force implied by each record.
* **Scaling.** The friction force is ``f_r|threshold * F0|threshold`` and each record
  gets ``f_r = friction / F0`` (Eq. 21). A sweep without a visible transition (all
  stick-slip, or all continuous as in the paper's Fig. 10d) is reported so and its
  records' ``f_r`` stays unscaled (NaN) instead of being guessed.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from fdlab.theory import THRESHOLD, coulomb_stick_fraction

#: how many stick-slip records nearest the split the interpolation uses
N_INTERPOLATE = 3
#: stick fractions above this are too far from the threshold to interpolate from
MAX_STICK = 0.6
#: how many records either side of the split are listed as evidence
N_EVIDENCE = 3
#: regime confidence from which a record limits the interpolated threshold
CONFIDENT = 0.5


@dataclass
class SweepThreshold:
    """The transition found in one sweep.

    Attributes
    ----------
    status : str
        ``transition``, ``no transition: all continuous``, ``no transition: all
        stick-slip`` or ``no transition: no usable record``.
    F0_low, F0_high : float
        F0 of the records on either side of the split (stick-slip side, sliding side), N.
    drive_low, drive_high : float
        Their drive voltages, V.
    F0_threshold : float
        Interpolated excitation amplitude at the transition, N (NaN without transition).
    friction_N : float
        ``THRESHOLD * F0_threshold`` (Eqs. 6 and 21), N.
    method : str
        How ``F0_threshold`` was obtained.
    misclassified : int
        Records on the wrong side of the chosen split (0 for a monotone sweep).
    evidence : list of dict
        The records nearest the split: file, drive_v, F0_N, regime, stick_fraction,
        confidence, crossing_accel, implied_friction_N (NaN where not used), side.
    """

    status: str
    F0_low: float = float("nan")
    F0_high: float = float("nan")
    drive_low: float = float("nan")
    drive_high: float = float("nan")
    F0_threshold: float = float("nan")
    friction_N: float = float("nan")
    method: str = ""
    misclassified: int = 0
    evidence: list[dict] = field(default_factory=list)

    @property
    def scaled(self) -> bool:
        return self.status == "transition"

    def to_dict(self) -> dict:
        """The fields as a dict (the evidence entries copied), as ``dataclasses.asdict``
        gives them, without its recursive deep copy of every value."""
        d = dict(self.__dict__)
        d["evidence"] = [dict(e) for e in self.evidence]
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


def find_threshold(
    F0: ArrayLike,
    regime: ArrayLike,
    stick_fraction: ArrayLike,
    confidence: ArrayLike | None = None,
    drive_v: ArrayLike | None = None,
    files: ArrayLike | None = None,
    crossing_accel: ArrayLike | None = None,
    threshold: float = THRESHOLD,
) -> SweepThreshold:
    """Find the stick-slip / continuous transition of one sweep (section 4.2, Eq. 21).

    Parameters
    ----------
    F0 : array_like
        Force amplitude of each accepted record (Eq. 20), N.
    regime : array_like of str
        ``stick``, ``stick-slip`` or ``continuous`` per record; ``stick`` counts on the
        stick-slip side.
    stick_fraction : array_like
        Fraction of the period at rest per record.
    confidence : array_like, optional
        Regime confidence in [0, 1] (weights of the split; 1 when omitted).
    drive_v, files, crossing_accel : array_like, optional
        Reported with the bracket and the evidence.
    threshold : float
        Normalised friction force at the transition (Eq. 6 for Coulomb friction).
    """
    F0 = np.asarray(F0, dtype=float)
    n = len(F0)
    regime = np.asarray(regime, dtype=object)
    sf = np.asarray(stick_fraction, dtype=float)
    conf = np.ones(n) if confidence is None else np.asarray(confidence, dtype=float)
    drive = np.full(n, np.nan) if drive_v is None else np.asarray(drive_v, dtype=float)
    names = np.array([""] * n, dtype=object) if files is None else np.asarray(files, dtype=object)
    xacc = np.full(n, np.nan) if crossing_accel is None else np.asarray(crossing_accel, dtype=float)
    usable = np.isfinite(F0) & (F0 > 0)
    if not usable.any():
        return SweepThreshold("no transition: no usable record")
    order = np.argsort(np.where(usable, F0, np.inf), kind="stable")[: int(usable.sum())]
    F0, regime, sf, conf = F0[order], regime[order], sf[order], conf[order]
    drive, names, xacc = drive[order], names[order], xacc[order]
    sliding = regime == "continuous"
    if sliding.all():
        return SweepThreshold("no transition: all continuous")
    if not sliding.any():
        return SweepThreshold("no transition: all stick-slip")
    # weight: a record of zero confidence still counts a little, so a split always exists
    j, cost = _split(F0, sliding, 0.05 + 0.95 * np.clip(conf, 0.0, 1.0))
    misclassified = int((sliding[:j]).sum() + (~sliding[j:]).sum())
    lo, hi = j - 1, j
    F0_low, F0_high = float(F0[lo]), float(F0[hi])
    implied = np.full(len(F0), np.nan)
    stick_side = np.flatnonzero((regime[:j] == "stick-slip") & (sf[:j] > 0) & (sf[:j] < MAX_STICK))
    stick_side = stick_side[-N_INTERPOLATE:]
    implied[stick_side] = implied_friction(F0[stick_side], sf[stick_side])
    F0_thr = float(np.median(implied[stick_side])) / threshold if len(stick_side) else None
    # the interpolation may pass an unconfident record next to the split (a stick run of
    # a sample or two is below what the detector can resolve), not a confident one
    sure = conf >= CONFIDENT
    sure_high = np.flatnonzero(sliding & sure & (np.arange(len(F0)) >= j))
    sure_low = np.flatnonzero(~sliding & sure & (np.arange(len(F0)) < j))
    limit_high = float(F0[sure_high[0]]) if len(sure_high) else F0_high
    limit_low = float(F0[sure_low[-1]]) if len(sure_low) else F0_low
    if F0_thr is None:
        F0_thr = 2.0 / (1.0 / F0_low + 1.0 / F0_high)
        method = "middle of the bracket (no stick-slip record to interpolate from)"
    elif F0_thr < limit_low:
        F0_thr, method = limit_low, "stick fraction extrapolated below the bracket; clamped"
    elif F0_thr > limit_high:
        F0_thr, method = limit_high, "stick fraction extrapolated beyond the first confident sliding record; clamped"
    else:
        method = f"Coulomb stick-fraction curve through {len(stick_side)} record(s)"
    window = range(max(0, j - N_EVIDENCE), min(len(F0), j + N_EVIDENCE))
    evidence = [
        {
            "file": str(names[i]),
            "drive_v": float(drive[i]),
            "F0_N": float(F0[i]),
            "regime": str(regime[i]),
            "stick_fraction": float(sf[i]),
            "confidence": float(conf[i]),
            "crossing_accel": float(xacc[i]),
            "implied_friction_N": float(implied[i]),
            "side": "stick-slip" if i < j else "sliding",
        }
        for i in window
    ]
    return SweepThreshold(
        status="transition",
        F0_low=F0_low,
        F0_high=F0_high,
        drive_low=float(drive[lo]),
        drive_high=float(drive[hi]),
        F0_threshold=float(F0_thr),
        friction_N=float(threshold * F0_thr),
        method=method,
        misclassified=misclassified,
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
    """Measured maximum of e_d over f_r in one sweep and its comparison with theory."""

    e_d_max: float
    f_r_opt: float
    e_d_max_error_pct: float
    f_r_opt_error_pct: float
    method: str


def measured_optimum(f_r: ArrayLike, e_d: ArrayLike, e_d_theory: float, f_r_theory: float) -> Optimum:
    """Maximum e_d and the f_r where it occurs, against theory (Eqs. 8 and 9) in percent.

    A parabola through the largest e_d and its two neighbours on either side in f_r
    (least squares, up to five points) gives the vertex when it is concave and lies
    inside those points; otherwise the largest measured point is taken.
    """
    f = np.asarray(f_r, dtype=float)
    e = np.asarray(e_d, dtype=float)
    ok = np.isfinite(f) & np.isfinite(e)
    f, e = f[ok], e[ok]
    if len(f) == 0:
        nan = float("nan")
        return Optimum(nan, nan, nan, nan, "no scaled record")
    order = np.argsort(f)
    f, e = f[order], e[order]
    k = int(np.argmax(e))
    e_max, f_opt, method = float(e[k]), float(f[k]), "largest measured point"
    sel = slice(max(0, k - 2), min(len(f), k + 3))
    fs, es = f[sel], e[sel]
    if len(np.unique(fs)) >= 3:
        c2, c1, c0 = np.polyfit(fs, es, 2)
        if c2 < 0:
            vertex = -c1 / (2 * c2)
            if fs[0] <= vertex <= fs[-1]:
                e_max = float(c0 - c1 * c1 / (4 * c2))
                f_opt, method = float(vertex), f"parabola through {len(fs)} points"
    return Optimum(
        e_d_max=e_max,
        f_r_opt=f_opt,
        e_d_max_error_pct=100.0 * (e_max / e_d_theory - 1.0),
        f_r_opt_error_pct=100.0 * (f_opt / f_r_theory - 1.0),
        method=method,
    )
