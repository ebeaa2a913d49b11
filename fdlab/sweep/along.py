"""A sweep's block solved by continuation along one axis (``[solver] continuation``).

With ``continuation = "AXIS"`` in a sweep file's ``[solver]`` table, each line of a
block along AXIS (the other axes fixed) is solved in order of AXIS's values, every
point's Newton iteration starting from the state extrapolated (quadratically, through
the last three converged points of the same regime on the line:
:func:`fdlab.simulation.curve.extrapolated_state`) instead of from rest alone; a point
whose extrapolated start does not converge is shot again from rest, and a failed point
or a change of regime (a kink of the branch) restarts the extrapolation. Each point
must meet the same shooting residual as the point-by-point sweep, so where the scene
has one stable periodic solution both maps agree to the shooting tolerance. Where
several coexist (Fs > Fd), the continued map follows the motion of the line's first
value, as a slow sweep of AXIS in an experiment would (the point-by-point map gives
the motion from rest).

The blocks fill the last axis first (:func:`fdlab.sweep.store.chunk_shape_for`): make
AXIS the last ``[sweep]`` key for whole lines per task.
"""

from __future__ import annotations

import numpy as np

from fdlab.checks import require_choice


def continuation_axis(value: object, axes: tuple, where: str) -> str:
    """The checked ``[solver] continuation`` value: the name of a numeric axis."""
    names = tuple(a.name for a in axes if not a.is_law)
    return require_choice(value, where, "continuation (an axis of [sweep])", names)


def solve_lines(spec, block: tuple[tuple[int, int], ...], out: dict[str, np.ndarray],
                timeout: float | None = None) -> None:
    """Solve every point of ``block`` into the block arrays ``out``, line by line along
    ``spec.continuation`` (see the module docstring), each within ``timeout`` seconds
    (a point that ran out of time is not retried)."""
    from fdlab.simulation.curve import extrapolated_state
    from fdlab.sweep.points import solve_point

    axis = spec.dims.index(spec.continuation)
    values = spec.axes[axis].values
    lo, hi = block[axis]
    others = [b for i, b in enumerate(block) if i != axis]
    for rest in np.ndindex(*(stop - start for start, stop in others)):
        run_p: list[float] = []  # the line's preceding converged points of one regime
        run_z: list[np.ndarray] = []
        regime = None
        for i in range(lo, hi):
            local = rest[:axis] + (i - lo,) + rest[axis:]
            index = tuple(start + j for (start, _), j in zip(block, local, strict=True))
            p = float(values[i])
            guess = extrapolated_state(run_p[-3:], run_z[-3:], p) if run_p else None
            sol = solve_point(spec, index, out, local, timeout, guess=guess)
            if sol is None and guess is not None and not str(out["reason"][local]).startswith("timeout"):
                sol = solve_point(spec, index, out, local, timeout)  # misled by the extrapolation
            if sol is None or sol.regime != regime:
                run_p, run_z = [], []
            if sol is not None:
                regime = sol.regime
                run_p.append(p)
                run_z.append(np.asarray(sol.state0, dtype=float))
