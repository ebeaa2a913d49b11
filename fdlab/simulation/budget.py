"""Work budgets of the integrators: a scene too stiff to integrate is refused, not run on.

A regularised law with a very tight parameter (viscous ``eta = 1e-15``, LuGre
``sigma0 = 1e12``) or a Stribeck curve far steeper than the motion makes the integrators
take ever smaller steps: without a bound ``fdlab simulate`` runs for hours with no
progress. Each integration gets a budget per period of the excitation; past it,
:func:`too_stiff` gives the one-line :class:`~fdlab.errors.FdlabConvergenceError` that
names the law, its stiff parameters and what to do.

The budgets are far above the largest use measured on the test scenes, the extreme-case
grid (``scripts/extreme_cases.py``) and the work-precision ranges (``scripts/
work_precision.py``: tolerances down to 1e-12, the regularisation-bias sweeps viscous
eta/v0 down to 1e-6, arctan eps v0 up to 1e6, switch eta down to 1e-6 m/s and alpha up to
1e4 N s/m, LuGre sigma0 up to 1e7 N/m):

* smooth laws (``solve_ivp``): at most 13 100 right-hand-side evaluations per period
  (LuGre, sigma0 = 1e7 N/m, Radau), 11 700 (viscous, eta = 1e-6 v0, LSODA); the budget
  :data:`MAX_RHS_PER_PERIOD` is 7.6 times that (a refusal then takes about 5 s);
* numerical slip phases (DOP853): at most 8 400 evaluations, 12 per step, so about 700
  steps per period (Stribeck + viscous); the budget :data:`MAX_STEPS_PER_PERIOD` is
  30 times that.
"""

from __future__ import annotations

from fdlab.errors import FdlabConvergenceError

#: Right-hand-side evaluations of a smooth-law integration per period of the excitation.
MAX_RHS_PER_PERIOD = 100_000
#: Accepted DOP853 steps of the numerical slip phases per period of the excitation.
MAX_STEPS_PER_PERIOD = 20_000

class TooStiffError(FdlabConvergenceError):
    """An integration ran out of its work budget: the scene is too stiff. Not retried
    on another shooting path (the half period, the other start): it would be as stiff."""


def periods(scene, t0: float, t1: float) -> float:
    """Length of ``[t0, t1]`` in periods, at least 1 (a budget is never below one period's)."""
    return max(1.0, (t1 - t0) / scene.period)


def too_stiff(scene, budget: int, unit: str, how: str, why: str | None = None) -> TooStiffError:
    """The error for a scene whose integration ran past ``budget`` ``unit`` per period
    (or, with ``why``, failed for that reason: the step size underflowed)."""
    law = scene.law
    params = law.describe()
    named = [f"{p} = {params[p]:g}" for p in law.stiff_parameters if p in params]
    for name in ("k", "c"):
        value = getattr(scene, name)
        if value is not None:
            named.append(f"{name} = {value:g}")
    which = ", ".join(named) if named else "these parameters"
    return TooStiffError(
        f"too stiff: {law.name} with {which} "
        f"{why or f'needs more than {budget} {unit} per period'} ({how}); make the law less stiff (a wider eta or vs, a smaller eps, sigma0 or "
        f"alpha, relative to v0 = {scene.v0:.3g} m/s and m w0^2 = "
        f"{scene.m * scene.w0**2:.3g} N/m) or loosen --rtol")


__all__ = ["MAX_RHS_PER_PERIOD", "MAX_STEPS_PER_PERIOD", "TooStiffError",
           "periods", "too_stiff"]
