"""Find samples at the analyzer's range limit (clipping)."""

from __future__ import annotations

import numpy as np

from fdlab.record import Clipping

#: Relative tolerance to the range: a sample with |v| >= Vrng * (1 - RANGE_RTOL) counts as
#: clipped. 1e-4 is about three steps of a 16-bit converter (2 / 65536 = 3.05e-5 of the
#: range), so a signal that really sits at the rail is caught while one that peaks at
#: 99.9 % of the range is not.
RANGE_RTOL = 1e-4

#: A plateau (no range known) is at least this many equal consecutive samples at the
#: channel's maximum or minimum: a sampled sine repeats its extreme sample at most twice.
PLATEAU_MIN_RUN = 3

#: A clipped signal arrives at the rail with the slope it would have had beyond it; a
#: signal that comes to rest at its extreme (the displacement while the sledge sticks in
#: stick-slip) arrives with a vanishing slope. A plateau counts as clipping only if the
#: step into it is at least this fraction of the channel's largest step: a sine whose
#: amplitude exceeds the range by 0.13 % or more enters the rail with
#: sqrt(1 - (R/A)^2) > 0.05 of its peak slope.
PLATEAU_ENTRY_FRACTION = 0.05


def _runs(mask: np.ndarray, min_run: int = 1) -> tuple[int, int]:
    """Return (samples in runs, number of runs) of True values at least min_run long."""
    if not mask.any():
        return 0, 0
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    lengths = edges[1::2] - edges[0::2]
    keep = lengths >= min_run
    return int(lengths[keep].sum()), int(keep.sum())


def clipping_from_range(volts: np.ndarray, vrng: float, peak: float | None = None) -> Clipping:
    """Samples with ``|v| >= vrng (1 - RANGE_RTOL)``; ``volts`` at the analyzer input.

    ``peak`` is ``max |v|`` when the caller has it (one reduction over all channels of a
    record at once); a channel whose peak is below the limit is not searched further.
    """
    limit = vrng * (1.0 - RANGE_RTOL)
    if peak is None:
        peak = float(np.abs(volts).max()) if volts.size else 0.0
    if not peak >= limit:  # NaN peaks are searched
        return Clipping(samples=0, runs=0, method="vrng")
    samples, runs = _runs(np.abs(volts) >= limit)
    return Clipping(samples=samples, runs=runs, method="vrng")


def clipping_from_plateau(values: np.ndarray, quantum: float) -> Clipping:
    """Runs of >= PLATEAU_MIN_RUN samples within ``quantum`` of the channel's max or min,
    entered with a steep step (:data:`PLATEAU_ENTRY_FRACTION`).

    Used when the range is unknown (``.txt`` export); ``quantum`` is the text
    resolution. A constant channel is not reported as clipped, nor is a signal that
    comes to rest at its extreme (stick at the end of a stroke).
    """
    hi, lo = float(values.max()), float(values.min())
    if hi - lo <= 2 * quantum:
        return Clipping(samples=0, runs=0, method="plateau")
    steps = np.abs(np.diff(values))
    min_entry = PLATEAU_ENTRY_FRACTION * float(steps.max())
    s_hi, r_hi = _steep_runs(values >= hi - quantum, steps, min_entry)
    s_lo, r_lo = _steep_runs(values <= lo + quantum, steps, min_entry)
    return Clipping(samples=s_hi + s_lo, runs=r_hi + r_lo, method="plateau")


def _steep_runs(mask: np.ndarray, steps: np.ndarray, min_entry: float) -> tuple[int, int]:
    """(samples, runs) of True runs >= PLATEAU_MIN_RUN long entered or left by a step of
    at least ``min_entry`` (a run at the record's start or end counts by its other side)."""
    if not mask.any():
        return 0, 0
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    starts, ends = edges[0::2], edges[1::2]  # run = [start, end)
    samples = runs = 0
    for a, b in zip(starts, ends, strict=True):
        if b - a < PLATEAU_MIN_RUN:
            continue
        entry = steps[a - 1] if a > 0 else 0.0
        leave = steps[b - 1] if b < len(mask) else 0.0
        if max(entry, leave) >= min_entry:
            samples += int(b - a)
            runs += 1
    return samples, runs
