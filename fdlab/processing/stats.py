"""Order statistics for the per-block loop, cheaper than ``numpy.median``.

``numpy.median`` partitions at both middle elements and goes through its generic
reduction machinery (~45 us for 4,000 samples); :func:`median` partitions once at the
upper middle element and takes the largest element of the lower part (~12 us). The
value is the same as ``numpy.median``'s: the middle element, or the mean of the two
middle elements computed as ``(a + b) / 2`` (``numpy.mean`` of two numbers), and NaN
when the input holds a NaN.
"""

from __future__ import annotations

import math

import numpy as np


def median(x: np.ndarray) -> float:
    """The median of a 1-D array (NaN for an empty array or one holding NaN)."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if n == 0:
        return float("nan")
    k = n // 2
    part = np.partition(x, k)
    # partition sorts NaN to the end, i.e. into part[k:] (numpy.median checks the same way)
    if np.isnan(part[k:]).any():
        return float("nan")
    if n % 2:
        return float(part[k])
    return float((part[:k].max() + part[k]) / 2.0)


def row_medians(x: np.ndarray, finite: bool = False, overwrite: bool = False) -> np.ndarray:
    """:func:`median` of each row of a 2-D array (one partition for all rows).

    ``finite=True`` says that the caller has checked ``x`` holds no NaN (the NaN check
    is then skipped; the values are the same); ``overwrite=True`` partitions ``x`` (a
    float64 array) in place instead of a copy (each row keeps its values, reordered)."""
    x = np.asarray(x, dtype=float)
    rows, n = x.shape
    if n == 0:
        return np.full(rows, np.nan)
    k = n // 2
    if overwrite:
        x.partition(k, axis=1)
        part = x
    else:
        part = np.partition(x, k, axis=1)
    out = part[:, k].copy() if n % 2 else (part[:, :k].max(axis=1) + part[:, k]) / 2.0
    if not finite:
        out[np.isnan(part[:, k:]).any(axis=1)] = np.nan
    return out


def grouped_medians(values: np.ndarray, groups: np.ndarray, n_groups: int) -> np.ndarray:
    """:func:`median` of ``values[groups == g]`` for every ``g < n_groups`` (NaN for an
    empty group or one holding NaN), from one sort by (group, value) instead of one
    partition per group: for the few per-event numbers of a batch of blocks."""
    values = np.asarray(values, dtype=float)
    groups = np.asarray(groups, dtype=np.intp)
    out = np.full(n_groups, np.nan)
    if len(values) == 0:
        return out
    srt = values[np.lexsort((values, groups))]  # NaN sorts last within its group
    counts = np.bincount(groups, minlength=n_groups)
    first = np.cumsum(counts) - counts
    has = counts > 0
    lo = (first + (counts - 1) // 2)[has]
    hi = (first + counts // 2)[has]
    odd = (counts % 2 == 1)[has]
    out[has] = np.where(odd, srt[lo], (srt[lo] + srt[hi]) / 2.0)
    nan = np.bincount(groups, weights=np.isnan(values), minlength=n_groups) > 0
    out[nan] = np.nan
    return out


def mean(x: np.ndarray) -> np.floating:
    """``x.mean()`` of a 1-D float array without numpy's Python-level wrapper (the same
    sum and division, so the same value, a numpy scalar as numpy's)."""
    return _add(x) / len(x)


def std1(x: np.ndarray) -> float:
    """``x.std(ddof=1)`` of a 1-D float array of at least two values, the same operations
    as numpy's (mean, squared deviations, their sum over n - 1, square root)."""
    d = x - _add(x) / len(x)
    return math.sqrt(_add(d * d) / (len(x) - 1))


#: ``x.sum()`` of a 1-D array is ``np.add.reduce(x)`` behind a Python wrapper
_add = np.add.reduce
