"""One record in, one row of results out: blocks, quantities and regime (section 4.2).

This is the per-record step of :mod:`fdlab.processing.pipeline`; it holds no state
between records, so the pipeline can stream a run file of any size.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from fdlab.processing.blocks import (
    PERIODS_PER_BLOCK,
    Block,
    SampleGrid,
    plan_blocks,
    upward_zero_crossing,
    whole_periods,
)
from fdlab.processing.plausibility import undersampled_detail
from fdlab.processing.quantities import blocks_quantities, displacement_drift
from fdlab.processing.stats import mean, std1
from fdlab.processing.status import OK, Drop
from fdlab.processing.stickslip import classify_regimes_stacked, combine_blocks
from fdlab.record import Record


@dataclass(frozen=True)
class ProcessParams:
    """Parameters of the processing (recorded as provenance in every output).

    Attributes
    ----------
    periods_per_block : int
        Whole excitation periods per block (the paper: 25).
    peak_window_deg : float
        Half-width, in degrees of the period, of the parabola fitted at each force
        extreme for Eq. 20 (0: the sample extremes, Eq. 20 as written).
    steady_tol : float
        A block whose first-half and second-half mean force amplitudes differ by more
        than this fraction is dropped as not steady (transient).
    keep_flagged : bool
        Process records with an overloaded or clipped channel instead of rejecting them.
    snippet_periods : int
        Periods of processed signal kept per record for the time plots (Fig. 9).
    """

    periods_per_block: int = PERIODS_PER_BLOCK
    peak_window_deg: float = 10.0
    steady_tol: float = 0.02
    keep_flagged: bool = False
    snippet_periods: int = 2

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class RecordResult:
    """The row of one record and, when it was processed, a short snippet for plotting."""

    row: dict
    snippet: dict[str, np.ndarray] | None
    drops: list[Drop]


def _rejected(row: dict, drop: Drop, *, with_detail: bool = False,
              earlier: list[Drop] = ()) -> RecordResult:
    """The result of a record rejected by ``drop`` (its status with the detail or without),
    after the blocks dropped ``earlier``."""
    row["status"] = drop.reason if with_detail else drop.status
    return RecordResult(row, None, [*earlier, drop])


def process_arrays(
    force: np.ndarray,
    acceleration: np.ndarray,
    velocity: np.ndarray,
    displacement: np.ndarray | None,
    sample_rate: float,
    t0: float,
    excitation_hz: float,
    mass: float,
    params: ProcessParams | None = None,
    meta: dict | None = None,
) -> RecordResult:
    """Blocks, F0, E_d, phase, direct friction and regime of one record (SI arrays).

    Returns a :class:`RecordResult` whose ``row`` holds the manifest fields (``meta``:
    ``file``, ``series``, ``direction``, ``drive_v``, ``sequence``, as in
    :attr:`fdlab.record.Record.meta`) plus the quantities and a ``status`` (``ok`` or
    why the record was rejected), and whose ``drops`` lists every block or record that
    was rejected, each a :class:`~fdlab.processing.status.Drop` (code and detail).
    """
    manifest = {k: v for k, v in (meta or {}).items() if k != "excitation_hz"}
    rec = Record.from_arrays(force, acceleration, velocity, displacement,
                                sample_rate=sample_rate, t0=t0, excitation_hz=excitation_hz,
                                **manifest)
    return process_batch([rec], mass, params)[0]


@dataclass
class _Pending:
    """A record between the per-block quantities and its regimes (:func:`process_batch`)."""

    rec: Record
    row: dict
    grid: SampleGrid
    halfwidth: int  # of the parabola at the force extremes (Eq. 20), samples
    kept: list  # [block, BlockQuantities or None, RegimeResult or None]
    drops: list[Drop]


def process_batch(records: list[Record], mass: float,
                  params: ProcessParams | None = None) -> list[RecordResult]:
    """:func:`process_arrays` of several records, each exactly as alone.

    The records are planned one by one, but the per-block quantities
    (:func:`~fdlab.processing.quantities.blocks_quantities`) and the regime of the steady
    blocks (:func:`~fdlab.processing.stickslip.classify_regimes`) run once for all blocks
    of the batch with one layout (the records of a sweep share it): a few dozen numpy
    calls per batch instead of per block.
    """
    params = ProcessParams() if params is None else params
    results = [_plan(rec, params) for rec in records]
    pending = [res for res in results if isinstance(res, _Pending)]
    items = [(res.rec.force, res.rec.acceleration, res.rec.velocity, res.grid, block,
              res.halfwidth) for res in pending for block, _, _ in res.kept]
    quantities = iter(blocks_quantities(items, mass))
    for res in pending:
        kept = []
        for block, _, _ in res.kept:
            q = next(quantities)
            half = len(q.F0_periods) // 2
            if half >= 1:
                a, b = mean(q.F0_periods[:half]), mean(q.F0_periods[-half:])
                if abs(b - a) > params.steady_tol * max(abs(a), abs(b)):
                    res.drops.append(Drop(res.rec.file, "transient", block=block.index,
                                          detail=f"force amplitude changes by "
                                                 f"{100 * (b / a - 1):+.1f} % within the block"))
                    continue
            kept.append([block, q, None])
        res.kept = kept
    groups: dict[tuple[int, float, float], list[tuple[_Pending, int]]] = {}
    for res in pending:
        rate = float(res.rec.sample_rate)
        P = rate / res.rec.excitation_hz
        for k, (block, _, _) in enumerate(res.kept):
            s = block.sample_slice(res.grid)
            groups.setdefault((s.stop - s.start, P, rate), []).append((res, k))
    for (length, P, rate), members in groups.items():
        # velocity rows, then acceleration rows, offsets removed, in one array
        va = np.empty((2 * len(members), length))
        for i, (res, k) in enumerate(members):
            block, q, _ = res.kept[k]
            s = block.sample_slice(res.grid)
            np.subtract(res.rec.velocity[s], q.velocity_mean, out=va[i])
            np.subtract(res.rec.acceleration[s], q.accel_mean, out=va[len(members) + i])
        for (res, k), r in zip(members, classify_regimes_stacked(va, P, sample_rate=rate), strict=True):
            res.kept[k][2] = r
    return [res if isinstance(res, RecordResult) else _finish(res, mass, params)
            for res in results]


def _plan(rec: Record, params: ProcessParams) -> RecordResult | _Pending:
    """The blocks of one record (``kept`` lists them all, before the transient check), or
    the record rejected as too short."""
    row = rec.meta
    row.update(_empty_quantities())
    force, excitation_hz, sample_rate = rec.force, rec.excitation_hz, rec.sample_rate
    detail = undersampled_detail(sample_rate, excitation_hz)
    if detail is not None:  # before anything divides by the period or counts periods
        return _rejected(row, Drop(rec.file, "undersampled", detail))
    grid = SampleGrid(len(force), float(sample_rate), float(rec.t0))
    P = sample_rate / excitation_hz
    row["samples_per_period"] = P
    n_whole = whole_periods(grid, excitation_hz)
    if n_whole < params.periods_per_block:
        return _rejected(row, Drop(rec.file, "too short", f"{n_whole} whole periods < "
                                   f"{params.periods_per_block} per block"), with_detail=True)
    t_up = upward_zero_crossing(force, grid, excitation_hz)
    blocks = plan_blocks(grid, excitation_hz, params.periods_per_block, align_time=t_up)
    halfwidth = int(round(P * params.peak_window_deg / 360.0)) if params.peak_window_deg > 0 else 0
    return _Pending(rec, row, grid, halfwidth, [[block, None, None] for block in blocks], [])


def _finish(pending: _Pending, mass: float, params: ProcessParams) -> RecordResult:
    """The row and snippet of a record whose kept blocks have their regimes."""
    rec, row, kept = pending.rec, pending.row, pending.kept
    if not kept:
        return _rejected(row, Drop(rec.file, "no steady block"), earlier=pending.drops)
    Ed_periods = np.concatenate([q.Ed_periods for _, q, _ in kept])
    F0_periods = np.concatenate([q.F0_periods for _, q, _ in kept])
    reg = combine_blocks([r for _, _, r in kept])
    last_block, last_q, _ = kept[-1]
    row.update(
        F0_N=float(mean(F0_periods)),
        F0_std_N=std1(F0_periods) if len(F0_periods) > 1 else 0.0,
        Ed_J=float(mean(Ed_periods)),
        Ed_std_J=std1(Ed_periods) if len(Ed_periods) > 1 else 0.0,
        regime=reg.regime,
        stick_fraction=reg.stick_fraction,
        regime_confidence=reg.confidence,
        crossing_accel=reg.crossing_accel,
        stick_estimate=reg.stick_estimate,
        stick_fraction_se=reg.stick_se,
        regime_reason=reg.reason,
        phase_rad=_mean([q.phase for _, q, _ in kept]),
        phase_friction_rad=_mean([q.phase_friction for _, q, _ in kept]),
        friction_N_direct=_mean([q.friction_direct for _, q, _ in kept], skip_nan=True),
        force_offset_N=last_q.force_mean,
        accel_offset_m_s2=last_q.accel_mean,
        velocity_offset_m_s=last_q.velocity_mean,
        force_range_N=_range(rec.force),
        accel_range_m_s2=_range(rec.acceleration),
        velocity_range_m_s=_range(rec.velocity),
        force_amp_N=_mean([q.force_amp for _, q, _ in kept]),
        accel_amp_m_s2=_mean([q.accel_amp for _, q, _ in kept]),
        velocity_amp_m_s=_mean([q.velocity_amp for _, q, _ in kept]),
        n_blocks=len(kept),
        n_periods=int(len(Ed_periods)),
        status=OK,
    )
    snippet, drift = _snippet(rec.force, rec.acceleration, rec.velocity, rec.displacement,
                              mass, pending.grid, last_block, last_q, params.snippet_periods)
    row["drift_m_s"] = drift
    return RecordResult(row, snippet, pending.drops)


def _range(x: np.ndarray) -> float:
    """Largest minus smallest sample of the record (0 for a dead or constant channel)."""
    return float(x.max() - x.min())


def _mean(values: list[float], skip_nan: bool = False) -> float:
    """Mean of a few per-block numbers in plain Python (one block: the number itself);
    ``skip_nan`` leaves NaNs out, NaN when nothing is left."""
    if skip_nan:
        values = [v for v in values if not math.isnan(v)]
    return math.fsum(values) / len(values) if values else math.nan


def _empty_quantities() -> dict:
    nan = math.nan
    return {
        "F0_N": nan, "F0_std_N": nan, "Ed_J": nan, "Ed_std_J": nan, "regime": "",
        "stick_fraction": nan, "regime_confidence": nan, "crossing_accel": nan,
        "stick_estimate": nan, "stick_fraction_se": nan, "regime_reason": "",
        "phase_rad": nan, "phase_friction_rad": nan, "friction_N_direct": nan,
        "force_offset_N": nan, "accel_offset_m_s2": nan, "velocity_offset_m_s": nan,
        "drift_m_s": nan, "force_range_N": nan, "accel_range_m_s2": nan, "velocity_range_m_s": nan,
        "force_amp_N": nan, "accel_amp_m_s2": nan, "velocity_amp_m_s": nan,
        "n_blocks": 0, "n_periods": 0, "samples_per_period": nan,
        "status": "",
    }


def _snippet(force, acceleration, velocity, displacement, mass, grid: SampleGrid,
             block: Block, q, n_periods: int) -> tuple[dict[str, np.ndarray], float]:
    """The last ``n_periods`` of the block, offsets removed, time from the block start."""
    s = block.sample_slice(grid)
    cut = (block.n_periods - n_periods) * block.period
    # the first sample with t >= cut: the times from two samples before its estimate on
    est = max(s.start, math.floor((block.t_start + cut - grid.t0) * grid.sample_rate) - 2)
    while True:
        t = (grid.t0 + np.arange(est, s.stop) / grid.sample_rate) - block.t_start
        k = int(np.searchsorted(t, cut, side="left"))  # t >= cut (t increases)
        if k > 0 or est == s.start:
            break
        est = s.start
    keep = slice(est + k, s.stop)
    out = {
        "t": t[k:] - cut,
        "force": force[keep] - q.force_mean,
        "acceleration": acceleration[keep] - q.accel_mean,
        "velocity": velocity[keep] - q.velocity_mean,
    }
    out["friction"] = out["force"] - mass * out["acceleration"]
    drift = math.nan
    if displacement is not None:
        drift, out["displacement"] = displacement_drift(displacement, grid, block,
                                                        first=keep.start - s.start)
    return out, drift
