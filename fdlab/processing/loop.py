"""Force-displacement loops of a displacement-driven damper (``process --mode loop``).

An actuator moves the damper through ``x(t)``; a load cell gives its force ``F(t)``. The
record is cut into whole excitation periods (the exact period boundaries of
:mod:`fdlab.processing.blocks`, starting at an upward zero crossing of the
displacement's fundamental), and each period (cycle) gives

* ``E_d = closed integral of F dx``, the loop area: the exact integral of the
  piecewise-linear interpolants of ``F`` and ``x`` over the exact period, the partial
  sample intervals at both ends included (in each sample interval both are linear in
  ``t``, so ``integral F dx = (F_a + F_b) / 2 (x_b - x_a)``);
* the friction force level ``F_f``: half the loop height at zero velocity, ``(F(v = 0,
  x = x_max) - F(v = 0, x = x_min)) / 2``; at zero velocity a viscous force vanishes,
  so only the friction (and a parallel spring's ``k X``) remains. The instants of zero
  velocity are the velocity channel's zero crossings when there is one, else the
  displacement's extremes;
* the secant stiffness ``k_sec = (F(x_max) - F(x_min)) / (x_max - x_min)``;
* the equivalent viscous damping ratio ``zeta_eq = E_d / (4 pi E_s)`` with the strain
  energy ``E_s = k_sec X^2 / 2`` at the amplitude ``X = (x_max - x_min) / 2``.

Cycles whose amplitude is more than :data:`STEADY_RTOL` below the record's largest are
ramp cycles (``ramp_up`` before the steady ones, ``ramp_down`` after, ``unsteady`` in
between), and the cycles after the ramp-up whose loops do not close yet
(:data:`CLOSURE_RTOL`: the contact has not settled into its steady loop; at most
:data:`MAX_UNSETTLED`) are ``unsettled``; each is left out with its reason
(:data:`fdlab.processing.status.LOOP_CYCLE_REASONS`).
A record's results are the means over its steady cycles; a record whose steady cycles'
E_d scatter by more than :data:`SCATTER_BOUND` (relative standard deviation) is flagged.
The threshold machinery of the free-mass mode (F0, f_r, e_d: Eqs. 18-21) does not apply.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from fdlab.processing.blocks import SampleGrid, plan_blocks, upward_zero_crossing
from fdlab.processing.status import LOOP_FLAGS, OK, loop_cycle_reason, rejected

#: a cycle is steady when its amplitude is within 2 % of the record's largest: a linear
#: ramp over two cycles changes the amplitude by 25-50 % per cycle, the noise of a good
#: displacement sensor by far less than 1 %
STEADY_RTOL = 0.02
#: a steady loop closes: the force at the end of its period is within 2 % of the force
#: amplitude of the force at its start. The first cycle after an amplitude change does not
#: (the contact's stick/slip state still carries the smaller cycles': Masing's rule) and
#: its area is off by up to tens of per cent; sensor noise moves the ends by < 0.5 %
CLOSURE_RTOL = 0.02
#: at most this many cycles after the ramp-up are left out as unsettled: a Jenkins
#: contact settles within one cycle (Masing), a real one within a few; loops that stay
#: open beyond are a contact that keeps changing, kept and seen in the record's scatter
MAX_UNSETTLED = 2
#: fewest steady cycles a record needs (a mean and a spread)
MIN_CYCLES = 3
#: a record is flagged when the relative standard deviation of its steady cycles' E_d
#: exceeds 5 %: cycle-to-cycle changes of a settled friction contact are ~1 %
SCATTER_BOUND = 0.05
#: fewest samples per period: the loop's corners need them (as undersampled elsewhere)
MIN_SAMPLES_PER_PERIOD = 8


@dataclass(frozen=True)
class Cycle:
    """One whole period of a record and what its loop gives (SI units)."""

    index: int
    t_start: float
    amplitude_m: float
    force_amp_N: float
    Ed_J: float
    friction_N: float
    k_sec_N_m: float
    zeta_eq: float
    used: bool
    reason: str = ""
    #: ``|F(end) - F(start)|`` over the force amplitude: 0 for a closed loop
    closure: float = 0.0


@dataclass
class LoopResult:
    """A record's loop results: the means over its steady cycles and every cycle."""

    status: str
    cycles: list[Cycle] = field(default_factory=list)
    values: dict[str, float] = field(default_factory=dict)
    flag: str = ""

    @property
    def used(self) -> list[Cycle]:
        return [c for c in self.cycles if c.used]


def _at(y: np.ndarray, u: float) -> float:
    """The linear interpolant of ``y`` at fractional sample ``u``."""
    i = min(max(int(math.floor(u)), 0), y.size - 2)
    a = u - i
    return float(y[i] + a * (y[i + 1] - y[i]))


def _cycle_points(y: np.ndarray, ua: float, ub: float) -> np.ndarray:
    """``y`` at the period start, the samples strictly inside, and the period end."""
    lo, hi = math.floor(ua) + 1, math.ceil(ub)  # samples with ua < i < ub
    return np.concatenate(([_at(y, ua)], y[lo:hi], [_at(y, ub)]))


def loop_area(force: np.ndarray, disp: np.ndarray) -> float:
    """``closed integral of F dx`` of a sampled loop: the exact integral of the
    piecewise-linear interpolants, ``sum (F_i + F_i+1) / 2 (x_i+1 - x_i)``."""
    return float(0.5 * np.dot(force[1:] + force[:-1], np.diff(disp)))


def _zero_velocity_forces(f: np.ndarray, x: np.ndarray, v: np.ndarray | None) -> tuple[float, float]:
    """The force at the zero-velocity instant nearest the displacement's maximum and
    minimum of the cycle (linear interpolation between samples)."""
    i_max, i_min = int(np.argmax(x)), int(np.argmin(x))
    if v is None:
        return float(f[i_max]), float(f[i_min])

    def at_zero(i_ext: int, falling: bool) -> float:
        s = np.sign(v)
        cross = np.flatnonzero((s[:-1] > 0) & (s[1:] <= 0) if falling
                               else (s[:-1] < 0) & (s[1:] >= 0))
        if cross.size == 0:
            return float(f[i_ext])
        j = int(cross[np.argmin(np.abs(cross - i_ext))])
        a = v[j] / (v[j] - v[j + 1]) if v[j] != v[j + 1] else 0.0
        return float(f[j] + a * (f[j + 1] - f[j]))

    return at_zero(i_max, True), at_zero(i_min, False)


def cycles_of(force: np.ndarray, disp: np.ndarray, velocity: np.ndarray | None,
              grid: SampleGrid, frequency: float) -> list[Cycle]:
    """Every whole period of the record as a :class:`Cycle` (none marked left out)."""
    t_up = upward_zero_crossing(disp, grid, frequency)
    blocks = plan_blocks(grid, frequency, 1, align_time=t_up)
    out = []
    for b in blocks:
        ua = (b.t_start - grid.t0) * grid.sample_rate
        ub = (b.t_end - grid.t0) * grid.sample_rate
        f, x = _cycle_points(force, ua, ub), _cycle_points(disp, ua, ub)
        v = None if velocity is None else _cycle_points(velocity, ua, ub)
        ed = loop_area(f, x)
        amp = 0.5 * float(x.max() - x.min())
        f_hi, f_lo = _zero_velocity_forces(f, x, v)
        k_sec = (float(f[np.argmax(x)] - f[np.argmin(x)]) / (2 * amp)) if amp > 0 else math.nan
        zeta = ed / (2 * math.pi * k_sec * amp * amp) if amp > 0 and k_sec > 0 else math.nan
        f_amp = 0.5 * float(f.max() - f.min())
        closure = abs(float(f[-1] - f[0])) / f_amp if f_amp > 0 else 0.0
        out.append(Cycle(b.index, b.t_start, amp, f_amp, ed, 0.5 * (f_hi - f_lo), k_sec, zeta,
                         True, closure=closure))
    return out


def mark_ramps(cycles: list[Cycle], rtol: float = STEADY_RTOL,
               closure_rtol: float = CLOSURE_RTOL) -> list[Cycle]:
    """Mark the cycles that are not steady as left out: an amplitude more than ``rtol``
    below the largest is ``ramp_up`` before the first steady cycle, ``ramp_down`` after
    the last, ``unsteady`` between; the steady-amplitude cycles after the ramp-up up to the
    first whose loop closes (:data:`CLOSURE_RTOL`), :data:`MAX_UNSETTLED` at most, are
    ``unsettled``."""
    if not cycles:
        return []
    amps = np.array([c.amplitude_m for c in cycles])
    steady = amps >= (1.0 - rtol) * amps.max()
    first, last = int(np.argmax(steady)), len(cycles) - 1 - int(np.argmax(steady[::-1]))
    # the steady cycles after the ramp-up that do not close yet (a later open loop is a
    # contact that keeps changing: it stays in, and shows in the record's scatter)
    settling = set()
    for k in range(first, min(last + 1, first + MAX_UNSETTLED)):
        if not steady[k] or cycles[k].closure <= closure_rtol:
            break
        settling.add(k)
    out = []
    for k, c in enumerate(cycles):
        if steady[k] and k not in settling:
            out.append(c)
            continue
        if steady[k]:
            code, detail = "unsettled", (f"the force ends {c.closure:.1%} of its amplitude "
                                         "away from its start")
        else:
            code = "ramp_up" if k < first else "ramp_down" if k > last else "unsteady"
            detail = f"amplitude {amps[k] / amps.max():.1%} of the steady cycles'"
        out.append(dataclasses.replace(c, used=False,
                                       reason=loop_cycle_reason(code, detail)))
    return out


#: the per-record quantities: column -> (Cycle attribute, column of its standard deviation)
QUANTITIES = {"X_m": ("amplitude_m", "X_std_m"), "F_amp_N": ("force_amp_N", "F_amp_std_N"),
              "Ed_J": ("Ed_J", "Ed_std_J"), "friction_N": ("friction_N", "friction_std_N"),
              "k_sec_N_m": ("k_sec_N_m", "k_sec_std_N_m"), "zeta_eq": ("zeta_eq", "zeta_eq_std")}


def process_loop(force: np.ndarray, disp: np.ndarray, velocity: np.ndarray | None,
                 sample_rate: float, frequency: float, t0: float = 0.0) -> LoopResult:
    """Cycle a record and give its loop quantities (see the module docstring).

    Returns
    -------
    LoopResult
        ``status`` ``ok`` or ``rejected: CODE``; ``values`` the means over the steady
        cycles (``X_m``, ``F_amp_N``, ``Ed_J``, ``friction_N``, ``k_sec_N_m``,
        ``zeta_eq``), their standard deviations (``*_std``), ``Ed_spread`` (relative
        standard deviation of E_d), ``n_cycles`` and ``n_used``; ``flag`` names a
        scatter beyond :data:`SCATTER_BOUND`.
    """
    grid = SampleGrid(int(force.size), float(sample_rate), float(t0))
    per_period = sample_rate / frequency
    if per_period < MIN_SAMPLES_PER_PERIOD:
        return LoopResult(rejected("undersampled", detail=f"{per_period:.3g} samples per "
                                   f"period < {MIN_SAMPLES_PER_PERIOD}"))
    for role, y in (("force", force), ("displacement", disp)):
        if not float(np.ptp(y)) > 0:
            return LoopResult(rejected("no_signal", role, "the channel is constant"))
    cycles = mark_ramps(cycles_of(force, disp, velocity, grid, frequency))
    used = [c for c in cycles if c.used]
    if len(cycles) < MIN_CYCLES:
        return LoopResult(rejected("too short", detail=f"{len(cycles)} whole periods < "
                                   f"{MIN_CYCLES} cycles"), cycles)
    if len(used) < MIN_CYCLES:
        return LoopResult(rejected("no_steady_cycles", detail=f"{len(used)} of "
                                   f"{len(cycles)} cycles at a steady amplitude"), cycles)
    values: dict[str, float] = {"n_cycles": len(cycles), "n_used": len(used)}
    for name, (attr, std) in QUANTITIES.items():
        arr = np.array([getattr(c, attr) for c in used])
        values[name], values[std] = float(arr.mean()), float(arr.std(ddof=1))
    ed = values["Ed_J"]
    if not ed > 0:
        return LoopResult(rejected("negative_input_power", detail=f"loop area E_d = {ed:.4g} "
                                   "J <= 0: the force or displacement polarity is inverted"),
                          cycles, values)
    spread = values["Ed_std_J"] / ed
    values["Ed_spread"] = spread
    flag = ""
    if spread > SCATTER_BOUND:
        flag = LOOP_FLAGS["scatter"].format(spread=spread, bound=SCATTER_BOUND)
    return LoopResult(OK, cycles, values, flag)
