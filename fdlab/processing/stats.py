"""Order statistics for the per-block loop, cheaper than ``numpy.median``.

``numpy.median`` partitions at both middle elements and goes through its generic
reduction machinery (~45 us for 4,000 samples); :func:`median` partitions once at the
upper middle element and takes the largest element of the lower part (~12 us). The
value is the same as ``numpy.median``'s: the middle element, or the mean of the two
middle elements computed as ``(a + b) / 2`` (``numpy.mean`` of two numbers), and NaN
when the input holds a NaN.
"""

from __future__ import annotations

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


def row_medians(x: np.ndarray) -> np.ndarray:
    """:func:`median` of each row of a 2-D array (one partition for all rows)."""
    x = np.asarray(x, dtype=float)
    rows, n = x.shape
    if n == 0:
        return np.full(rows, np.nan)
    k = n // 2
    part = np.partition(x, k, axis=1)
    out = part[:, k] if n % 2 else (part[:, :k].max(axis=1) + part[:, k]) / 2.0
    out[np.isnan(part[:, k:]).any(axis=1)] = np.nan
    return out
