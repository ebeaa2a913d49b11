"""One point of a sweep, and one task (a block of points): what a Dask worker runs.

Nothing here knows about Dask or Zarr: :func:`run_block` is a plain function of a
:class:`~fdlab.sweep.spec.SweepSpec` and a block of the grid, returning numpy arrays,
so the serial path and the workers compute the same thing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from fdlab.errors import FdlabError
from fdlab.sweep.deadline import PointTimeout, deadline

#: Regime codes of the ``regime`` variable (0: no periodic solution was found).
REGIMES = ("none", "stick", "stick-slip", "continuous")
#: Characters of ``reason`` kept per point.
REASON_CHARS = 300
#: dtype of ``reason``: numpy's variable-length strings (a stable Zarr type), or
#: objects before numpy 2
STRING = np.dtypes.StringDType() if hasattr(np.dtypes, "StringDType") else np.dtype(object)


@dataclass(frozen=True)
class Variable:
    """A per-point variable of the map: dtype, value where not computed, attributes."""

    dtype: object
    fill: object
    attrs: dict
    per_multiplier: bool = False


#: The per-point variables of a map, in order.
VARIABLES: dict[str, Variable] = {
    "e_d": Variable("f8", np.nan, {"long_name": "normalised energy dissipation e_d (Eq. 10)",
                                   "note": "NaN where not converged"}),
    "E_d": Variable("f8", np.nan, {"long_name": "energy dissipated by friction per period (Eq. 7)",
                                   "units": "J"}),
    "f_r": Variable("f8", np.nan, {"long_name": "normalised static friction force Fs/F0 (Eq. 2)"}),
    "regime": Variable("i1", 0, {"long_name": "regime of the periodic solution",
                                 "flag_values": list(range(len(REGIMES))),
                                 "flag_meanings": " ".join(REGIMES)}),
    "stick_fraction": Variable("f8", np.nan, {"long_name": "fraction of the period at rest"}),
    "phase_lag": Variable("f8", np.nan, {"long_name": "phase from the force's to the velocity's "
                                                      "upward zero crossing", "units": "rad"}),
    "floquet_real": Variable("f8", np.nan, {"long_name": "Floquet multipliers, real part",
                                            "note": "stable where all |multipliers| < 1; NaN "
                                                    "pads a scene with fewer states"}, True),
    "floquet_imag": Variable("f8", np.nan, {"long_name": "Floquet multipliers, imaginary part"}, True),
    "residual": Variable("f8", np.nan, {"long_name": "shooting residual |P(z) - z| / scale"}),
    "iterations": Variable("i4", 0, {"long_name": "Newton iterations"}),
    "converged": Variable("?", False, {"long_name": "periodic solution found to tolerance"}),
    "reason": Variable(STRING, "", {"long_name": "why the point did not converge "
                                                               "(empty where it did)"}),
}


def empty_block(shape: tuple[int, ...], n_mult: int) -> dict[str, np.ndarray]:
    """Arrays of a block, every point at its fill value."""
    out = {}
    for name, var in VARIABLES.items():
        full = shape + (n_mult,) if var.per_multiplier else shape
        out[name] = np.full(full, var.fill, dtype=var.dtype)
    return out


def _reason(text: str) -> str:
    text = " ".join(str(text).split()) or "failed without a message"
    return text if len(text) <= REASON_CHARS else text[: REASON_CHARS - 3] + "..."


def solve_point(spec, index: tuple[int, ...], out: dict[str, np.ndarray],
                at: tuple[int, ...], timeout: float | None = None,
                guess: np.ndarray | None = None):
    """Solve the grid point ``index`` and store it at ``at`` of the block arrays ``out``.

    Never raises for a point: a scene invalid at this combination, a shooting that does
    not converge, an integrator failure or a point still running after ``timeout``
    seconds (reason ``timeout: ...``, see :mod:`fdlab.sweep.deadline`) is recorded in
    ``reason`` (``converged`` False, e_d NaN); so one point never stops the sweep.
    ``guess``: Newton's first iterate (a continuation, :mod:`fdlab.sweep.along`).
    Returns the periodic solution where it converged, else None.
    """
    from fdlab.simulation import find_periodic_solution

    try:
        with deadline(timeout):
            scene = spec.scene_at(index)
            out["f_r"][at] = scene.f_r
            sol = find_periodic_solution(scene, guess=guess, **spec.shooting_options)
    except PointTimeout:
        out["reason"][at] = f"timeout: no periodic solution within {timeout:g} s"
        return None
    except FdlabError as exc:
        out["reason"][at] = _reason(exc)
        return None
    except Exception as exc:  # noqa: BLE001  a failure of one point is data, not a crash
        out["reason"][at] = _reason(f"{type(exc).__name__}: {exc}")
        return None
    out["residual"][at] = sol.residual
    out["iterations"][at] = sol.iterations
    if not sol.converged:
        out["reason"][at] = _reason(sol.message or "shooting did not converge")
        return None
    e_d = sol.e_d
    if not math.isfinite(e_d):  # find_periodic_solution already refuses it; never store one
        out["reason"][at] = _reason(f"e_d = {e_d} is not a finite number")
        return None
    out["converged"][at] = True
    out["e_d"][at] = e_d
    out["E_d"][at] = sol.E_d
    out["regime"][at] = REGIMES.index(sol.regime)
    out["stick_fraction"][at] = sol.stick_fraction
    out["phase_lag"][at] = sol.phase_lag
    mult = np.asarray(sol.floquet, dtype=complex)
    out["floquet_real"][at + (slice(0, mult.size),)] = mult.real
    out["floquet_imag"][at + (slice(0, mult.size),)] = mult.imag
    out["reason"][at] = ""  # (a retry from rest after a failed continued start)
    return sol


@dataclass
class BlockResult:
    """What one task returns: the arrays of its block and what it cost."""

    block: tuple[tuple[int, int], ...]  # (start, stop) per axis
    arrays: dict[str, np.ndarray]
    cpu_s: float  # CPU time of the thread that ran the task (not a worker's other threads)
    wall_s: float


def run_block(spec, block: tuple[tuple[int, int], ...],
              timeout: float | None = None) -> BlockResult:
    """Solve every point of ``block`` (``(start, stop)`` per axis), in C order, each
    within ``timeout`` seconds (None: no limit)."""
    cpu0, wall0 = time.thread_time(), time.perf_counter()
    shape = tuple(stop - start for start, stop in block)
    out = empty_block(shape, spec.n_multipliers)
    if spec.continuation is not None:  # [solver] continuation = "AXIS"
        from fdlab.sweep.along import solve_lines

        solve_lines(spec, block, out, timeout)
    else:
        for local in np.ndindex(*shape):
            index = tuple(start + i for (start, _), i in zip(block, local, strict=True))
            solve_point(spec, index, out, local, timeout)
    return BlockResult(block, out, time.thread_time() - cpu0, time.perf_counter() - wall0)
