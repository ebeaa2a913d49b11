"""Work-precision report (issue 6, part 1): error against run time, per law and method.

For each friction law of section 3 and each method, the tolerance is swept and, at a
set of friction levels across continuous sliding and stick-slip, the report measures

* the error of ``e_d`` (Eq. 10) against a reference,
* the error of the periodic state (the velocity at t = 0 in units of v0, and for LuGre
  also the bristle state in units of Fs/sigma0; the position of the free mass is
  neutral and not part of the periodic state),
* the error of the stick fraction,
* the wall and CPU time of one periodic solution (median of repeats; ``--clock``
  chooses which one the summary, the Pareto test and the plots use).

Scene: the paper's free mass (m = 1 kg, w0 = 1 rad/s, F0 = 1 N, v0 = 1 m/s) under a sine.

Methods
-------
``fdlab event-driven`` (set-valued laws)
    ``find_periodic_solution(scene, rtol=r)``: exact stick, closed-form slip for Coulomb
    (``rtol`` has no effect there, one point), DOP853 slip phases otherwise, shooting.
``fdlab Radau`` / ``fdlab BDF`` / ``fdlab LSODA`` (smooth laws)
    ``find_periodic_solution(scene, rtol=r, method=M)``: shooting on top of solve_ivp
    with fdlab's analytic Jacobian and energies integrated as states.
``scipy RK45`` ... ``scipy LSODA`` (baselines, "what a user writes")
    Time marching from rest, one ``solve_ivp`` call per period (or per phase), until
    ``e_d`` and the velocity at the period start change by less than ``r`` between
    periods (at most ``MAX_PERIODS`` periods); ``e_d`` and the stick fraction are those of
    the last period. ``rtol = r`` and ``atol = r`` times the scale of each state.

    * Smooth laws: the plain ODE ``m a = F(t) - F_r(v[, z, applied])`` with the law's own
      force function and ``E_d`` as an extra state; implicit methods get no Jacobian
      (scipy's finite differences).
    * Set-valued laws (no smooth right-hand side exists): an event-based formulation.
      Slip phases are ``solve_ivp`` with a terminal event at ``v = 0``; there the mass
      sticks if ``|F(t)| <= Fs`` and stays at rest until the (analytic) break-away instant
      of the sine ``|F0 sin(w0 t)| = Fs``, else it slides on in the other direction.

References
----------
* Coulomb and Fs > Fd: the closed form (:mod:`fdlab.theory`), error estimate 0.
* Stribeck, Stribeck + viscous: fdlab event-driven at rtol 1e-13; its error is
  estimated as the larger difference to fdlab at 1e-12 and to the (independent)
  scipy DOP853 event baseline at 1e-13.
* Smooth laws: fdlab Radau at ``REF_RTOL`` (1e-11, quick 1e-10); its error is
  estimated by the difference to the same at ten times that tolerance. The smooth laws'
  stick fraction is fdlab's criterion (|v| and |a| small) on 8192 points: resolution
  1.2e-4, so stick-fraction errors below that are not resolved.

Errors below the reference's error estimate are not resolved; the Pareto test treats
them as equal (floored at the estimate). A summary row measured on fewer levels than its
law's set (runs failed or skipped) takes no part in the Pareto test and is reported as
"incomplete (k of n levels)".

Skipping: once a run of a method takes longer than ``--max-seconds``, its tighter
tolerances are skipped; once a baseline run hits its ``MAX_RUN_S`` timeout at a level,
its tighter tolerances are skipped at that level.

Also the regularisation bias: for each smooth law, e_d against the set-valued Coulomb
closed form as its parameter tightens (viscous eta/v0 1 .. 1e-6, arctan eps v0 1 .. 1e6,
switch eta 1e-1 .. 1e-6 m/s and alpha 1e-3 .. 1e4 N s/m, LuGre sigma0 1e3 .. 1e7 N/m
with gamma = 1), at fdlab's default method and tolerance, with its run time.

Outputs (in ``--out``, default ``reports/work_precision``, written atomically;
``points.csv`` and ``references.csv`` also after each law, so a crash loses one law at most):
``points.csv`` (every run), ``summary.csv`` (per law/method/tolerance: worst error over
the levels, mean time, Pareto flag), ``references.csv``, ``reg_bias.csv``,
``work_precision.png`` (e_d), ``work_precision_state.png``, ``work_precision_stick.png``,
``reg_bias.png`` and ``summary.md`` (the default-method verdicts).

    python scripts/work_precision.py --quick          # a few minutes
    python scripts/work_precision.py                  # the full sweep (~50 min)
    python scripts/work_precision.py --laws coulomb,arctan --out /tmp/wp
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from fdlab import theory
from fdlab.atomic import atomic_path, write_text_atomic
from fdlab.friction import LuGre, Switch
from fdlab.scene import paper_scene
from fdlab.simulation import find_periodic_solution, smooth
from fdlab.simulation.periodic import _smooth_stick_fraction  # fdlab's own stick criterion

#: label -> (law name, parameters); the paper's realistic or default values.
LAW_CASES: dict[str, tuple[str, dict]] = {
    "coulomb": ("coulomb", {}),
    "fs>fd": ("coulomb", {"gamma": 0.7}),
    "stribeck": ("stribeck", {"gamma": 0.7, "vs": 0.01}),
    "stribeck-viscous": ("stribeck-viscous", {"gamma": 0.7, "vs": 0.01, "d": 0.1}),
    "viscous": ("viscous", {"eta": 1e-3}),
    "arctan": ("arctan", {"eps": 1e3}),
    "switch": ("switch", {"eta": 1e-3, "alpha": 10.0}),
    "lugre": ("lugre", {"gamma": 0.8, "vs": 0.01}),
}
#: friction levels: continuous sliding (0.2, near the optimum 0.45) and stick-slip (0.7, 0.9)
LEVELS = {"full": (0.2, 0.45, 0.7, 0.9), "quick": (0.3, 0.7)}
SCIPY_METHODS = ("RK45", "DOP853", "Radau", "BDF", "LSODA")
FDLAB_SMOOTH = ("Radau", "BDF", "LSODA")
TOLS = {
    "full": {"event": (1e-4, 1e-6, 1e-8, 1e-10, 1e-12), "smooth": (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11),
             "baseline": (1e-3, 1e-4, 1e-6, 1e-8, 1e-10)},
    "quick": {"event": (1e-4, 1e-8, 1e-12), "smooth": (1e-4, 1e-6, 1e-9, 1e-11),
              "baseline": (1e-4, 1e-7, 1e-10)},
}
#: smooth-law references: Radau, two orders below the tightest swept tolerance where it can
REF_RTOL = {"full": 1e-12, "quick": 1e-12}
MAX_PERIODS = 400
#: a baseline run stops (as not converged) after this many seconds of marching
MAX_RUN_S = 60.0
#: which timing the summary, Pareto test and plots use: "time_s" (wall) or "cpu_s" (--clock)
TIME_COL = "time_s"
#: floor of the plotted errors (rounding of e_d ~ 1)
ERR_FLOOR = 1e-16


@dataclass
class Outcome:
    """What one run gives: e_d, the periodic state (normalised), the stick fraction."""

    e_d: float
    state: np.ndarray
    stick: float
    converged: bool
    count: int  # Newton iterations (fdlab) or periods marched (baselines)
    timed_out: bool = False  # a baseline march stopped at MAX_RUN_S


def _scales(scene) -> np.ndarray:
    s = [scene.v0]
    if isinstance(scene.law, LuGre):
        s.append(scene.law.Fs / scene.law.sigma0)
    return np.array(s)


# --------------------------------------------------------------------------- fdlab


def run_fdlab(scene, rtol: float | None, method: str | None) -> Outcome:
    sol = find_periodic_solution(scene, rtol=rtol, method=method)
    st = np.asarray(sol.state0[1:], dtype=float) / _scales(scene)
    return Outcome(sol.e_d, st, sol.stick_fraction, sol.converged, sol.iterations)


# --------------------------------------------------------------------------- baselines


def _breakaway(t: float, f: float, w0: float) -> float:
    """Next instant >= t where |sin(w0 t)| reaches f (inf for f >= 1)."""
    if f >= 1.0:
        return math.inf
    a = math.asin(f)
    phi = w0 * t
    n = math.floor(phi / math.pi)
    psi = phi - n * math.pi
    if psi < a:
        return (n * math.pi + a) / w0
    if psi > math.pi - a:
        return ((n + 1) * math.pi + a) / w0
    return t


def march_events(scene, method: str, rtol: float, max_periods: int = MAX_PERIODS) -> Outcome:
    """Set-valued law, event-based: solve_ivp slip phases, analytic stick (module doc)."""
    law, exc, m = scene.law, scene.excitation, scene.m
    F0, w0, T, v0 = exc.amplitude, exc.w0, scene.period, scene.v0
    Fs = float(law.static_force)
    f = Fs / F0
    atol = rtol * np.array([v0 / w0, v0, F0 * v0 / w0])

    def force(t):
        return F0 * math.sin(w0 * t)

    def slip(s):
        def rhs(t, y):
            fr = s * float(law.slip_force(abs(y[1])))
            return [y[1], (force(t) - fr) / m, fr * y[1]]

        def stop(t, y):
            return y[1]

        stop.terminal, stop.direction = True, -s
        return rhs, stop

    slips = {1: slip(1), -1: slip(-1)}
    t, x, v = 0.0, 0.0, 0.0
    prev_e = prev_v = math.nan
    e_d = stick_frac = math.nan
    deadline = time.perf_counter() + MAX_RUN_S
    marched, timed_out = max_periods, False
    for k in range(max_periods):
        if time.perf_counter() > deadline:
            marched, timed_out = k, True
            break
        t_end = (k + 1) * T
        v_start = v
        energy = stuck = 0.0
        while t < t_end:
            if v == 0.0:
                if abs(force(t)) <= Fs:
                    tb = _breakaway(t, f, w0)
                    if tb >= t_end:
                        stuck += t_end - t
                        t = t_end
                        break
                    stuck += tb - t
                    t = tb
                s = 1 if force(t) > 0 else -1
            else:
                s = 1 if v > 0 else -1
            rhs, stop = slips[s]
            sol = solve_ivp(rhs, (t, t_end), [x, v, 0.0], method=method, events=stop,
                            rtol=rtol, atol=atol)
            if sol.status < 0:
                raise RuntimeError(f"solve_ivp {method}: {sol.message}")
            energy += float(sol.y[2, -1])
            if sol.status == 1:
                t, x, v = float(sol.t_events[0][0]), float(sol.y_events[0][0][0]), 0.0
            else:
                t, x, v = t_end, float(sol.y[0, -1]), float(sol.y[1, -1])
        e_d = m * w0**2 * energy / F0**2
        stick_frac = stuck / T
        steady = abs(e_d - prev_e) <= rtol and abs(v_start - prev_v) <= rtol * v0
        prev_e, prev_v = e_d, v_start
        if k >= 1 and steady:
            return Outcome(e_d, np.array([v_start / v0]), stick_frac, True, k + 1)
    return Outcome(e_d, np.array([prev_v / v0]), stick_frac, False, marched, timed_out)


def march_smooth(scene, method: str, rtol: float, max_periods: int = MAX_PERIODS) -> Outcome:
    """Smooth law, plain solve_ivp period after period from rest (module doc)."""
    law, exc, m = scene.law, scene.excitation, scene.m
    k_, c_ = scene.stiffness, scene.damping
    F0, w0, T, v0 = exc.amplitude, exc.w0, scene.period, scene.v0
    lugre, switch = isinstance(law, LuGre), isinstance(law, Switch)
    n = 3 if lugre else 2
    sc = [v0 / w0, v0] + ([law.Fs / law.sigma0] if lugre else []) + [F0 * v0 / w0]
    atol = rtol * np.array(sc)

    def rhs(t, y):
        x, v = y[0], y[1]
        F = F0 * math.sin(w0 * t)
        if lugre:
            zd = law.bristle_rate(v, y[2])
            fr = law.sigma0 * y[2] + law.sigma1 * zd + law.sigma2 * v
            return [v, (F - c_ * v - k_ * x - fr) / m, zd, fr * v]
        fr = float(law.force(v, F - c_ * v - k_ * x)) if switch else float(law.force(v))
        return [v, (F - c_ * v - k_ * x - fr) / m, fr * v]

    y = np.zeros(n + 1)
    prev_e = math.nan
    prev_s = np.full(n - 1, np.nan)
    sol = None
    steady = timed_out = False
    deadline = time.perf_counter() + MAX_RUN_S
    for k in range(max_periods):
        y[-1] = 0.0
        s_start = y[1:n] / np.array(sc[1:n])
        sol = solve_ivp(_with_deadline(rhs, deadline), (k * T, (k + 1) * T), y, method=method,
                        rtol=rtol, atol=atol, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp {method}: {sol.message}")
        y = sol.y[:, -1].copy()
        e_d = m * w0**2 * y[-1] / F0**2
        steady = abs(e_d - prev_e) <= rtol and np.all(np.abs(s_start - prev_s) <= rtol)
        prev_e, prev_s = e_d, s_start
        if k >= 1 and steady:
            break
        if time.perf_counter() > deadline:
            timed_out = True
            break
    t0 = k * T
    dense = sol.sol

    def shifted(t, dense=dense, t0=t0):
        return dense(np.asarray(t) + t0)[:n]

    frac = _smooth_stick_fraction(scene, shifted)
    return Outcome(e_d, s_start, frac, bool(steady), k + 1, timed_out)


class BaselineTimeout(RuntimeError):
    """A baseline run exceeded MAX_RUN_S (e.g. LSODA chattering on the switch model)."""


def _with_deadline(rhs, deadline: float):
    """``rhs`` that raises :class:`BaselineTimeout` once ``deadline`` has passed, so one
    chattering solve_ivp call cannot run (and store dense output) for ever."""
    count = [0]

    def wrapped(t, y):
        count[0] += 1
        if count[0] % 2000 == 0 and time.perf_counter() > deadline:
            raise BaselineTimeout(f"baseline run stopped after {MAX_RUN_S:g} s")
        return rhs(t, y)

    return wrapped


# --------------------------------------------------------------------------- references


def scene_of(label: str, fr: float):
    law, kw = LAW_CASES[label]
    return paper_scene(law, fr, **kw)


def reference(label: str, fr: float, mode: str) -> dict:
    """e_d, state and stick fraction of the reference, with its error estimate."""
    law, kw = LAW_CASES[label]
    scene = scene_of(label, fr)
    if law == "coulomb":
        g = kw.get("gamma", 1.0)
        p = theory.coulomb_periodic(fr, gamma=g)
        v_t0 = float(theory.coulomb_velocity(0.0, fr, gamma=g)[()])
        return {"e_d": float(p.e_d), "state": np.array([v_t0]), "stick": float(p.stick_fraction),
                "err_est": 0.0, "state_err_est": 0.0, "stick_err_est": 0.0,
                "source": "closed form (fdlab.theory)"}
    if scene.law.set_valued:
        a = run_fdlab(scene, 1e-13, None)
        b = run_fdlab(scene, 1e-12, None)
        c = march_events(scene, "DOP853", 1e-13)
        src = "fdlab event-driven rtol 1e-13 (vs 1e-12 and scipy DOP853 events 1e-13)"
        others = (b, c)
    else:
        r = REF_RTOL[mode]
        a = run_fdlab(scene, r, "Radau")
        others = (run_fdlab(scene, 10 * r, "Radau"),)
        src = f"fdlab Radau rtol {r:g} (vs {10 * r:g})"
    return {
        "e_d": a.e_d, "state": a.state, "stick": a.stick, "source": src,
        "err_est": max(abs(o.e_d - a.e_d) for o in others),
        "state_err_est": max(float(np.max(np.abs(o.state - a.state))) for o in others),
        "stick_err_est": max(abs(o.stick - a.stick) for o in others),
    }


# --------------------------------------------------------------------------- sweep


@dataclass(frozen=True)
class Method:
    name: str
    family: str  # "fdlab" or "baseline"
    tols: tuple[float, ...]
    run: Callable[[object, float], Outcome]
    default_tol: float | None = None  # the tolerance fdlab uses by default


def methods_for(label: str, mode: str) -> list[Method]:
    law = scene_of(label, 0.5).law
    tols = TOLS[mode]
    out: list[Method] = []
    if law.set_valued:
        ev_tols = (1e-12,) if law.constant_slip else tols["event"]
        out.append(Method("fdlab event-driven", "fdlab", ev_tols,
                          lambda sc, r: run_fdlab(sc, r, None), default_tol=1e-12))
        for mth in SCIPY_METHODS:
            out.append(Method(f"scipy {mth} + events", "baseline", tols["baseline"],
                              lambda sc, r, mth=mth: march_events(sc, mth, r)))
    else:
        for mth in FDLAB_SMOOTH:
            out.append(Method(f"fdlab {mth}", "fdlab", tols["smooth"],
                              lambda sc, r, mth=mth: run_fdlab(sc, r, mth),
                              default_tol=(smooth.default_rtol(law, mth)
                                           if mth == smooth.default_method(law, scene_of(label, 0.5)) else None)))
        for mth in SCIPY_METHODS:
            out.append(Method(f"scipy {mth}", "baseline", tols["baseline"],
                              lambda sc, r, mth=mth: march_smooth(sc, mth, r)))
    return out


def timed(fn: Callable[[], Outcome], repeats: int,
          repeat_below: float) -> tuple[Outcome, float, float, int]:
    """Run ``fn``; repeat (up to ``repeats`` in all) only while a run is quicker than
    ``repeat_below`` seconds; return the last outcome, the median wall and CPU times
    (the CPU time of this process is robust to other load on the machine) and the count."""
    wall, cpu = [], []
    out = None
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        if wall[-1] > repeat_below:
            break
    return out, statistics.median(wall), statistics.median(cpu), len(wall)


def sweep(labels, mode: str, repeats: int, max_seconds: float, log,
          on_law: Callable[[pd.DataFrame, pd.DataFrame], None] | None = None
          ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """All runs; ``on_law(points, refs)`` is called after each law with the rows so far
    (so a crash later in the sweep loses at most the law in progress)."""
    rows, refs = [], []
    levels = LEVELS[mode]
    for label in labels:
        ref = {}
        for fr in levels:
            t = time.perf_counter()
            ref[fr] = reference(label, fr, mode)
            r = ref[fr]
            refs.append({"law": label, "f_r": fr, "e_d": r["e_d"], "stick_fraction": r["stick"],
                         "state_v": float(r["state"][0]), "err_est_e_d": r["err_est"],
                         "err_est_state": r["state_err_est"], "err_est_stick": r["stick_err_est"],
                         "source": r["source"], "time_s": time.perf_counter() - t})
            log(f"{label} f_r={fr}: reference e_d={r['e_d']:.15g} (+-{r['err_est']:.1e}), {r['source']}")
        for meth in methods_for(label, mode):
            too_slow = False
            timed_out: set[float] = set()  # levels where a baseline run hit MAX_RUN_S
            for tol in meth.tols:
                for fr in levels:
                    base = {"law": label, "method": meth.name, "family": meth.family, "tol": tol,
                            "f_r": fr, "is_default": meth.default_tol == tol,
                            "ref_err_est": ref[fr]["err_est"]}
                    if too_slow:
                        rows.append({**base, "note": f"skipped: a looser tolerance took > {max_seconds:g} s"})
                        continue
                    if fr in timed_out:
                        rows.append({**base, "note": f"skipped: a looser tolerance hit the {MAX_RUN_S:g} s timeout"})
                        continue
                    scene = scene_of(label, fr)
                    try:
                        out, dt, cpu, n = timed(lambda meth=meth, scene=scene, tol=tol: meth.run(scene, tol),
                                                repeats, repeat_below=2.0)
                    except Exception as exc:  # a failing method is a data point, not a crash
                        rows.append({**base, "note": f"failed: {type(exc).__name__}: {exc}"[:200]})
                        log(f"  {meth.name} tol={tol:g} f_r={fr}: FAILED {exc}")
                        if isinstance(exc, BaselineTimeout):
                            timed_out.add(fr)
                        continue
                    r = ref[fr]
                    rows.append({
                        **base, "e_d": out.e_d, "e_d_ref": r["e_d"],
                        "err_e_d": abs(out.e_d - r["e_d"]),
                        "err_state": float(np.max(np.abs(out.state - r["state"]))),
                        "err_stick": abs(out.stick - r["stick"]), "time_s": dt, "cpu_s": cpu, "n_repeats": n,
                        "converged": out.converged, "count": out.count, "note": "",
                    })
                    log(f"  {meth.name} tol={tol:g} f_r={fr}: err {rows[-1]['err_e_d']:.2e} "
                        f"in {dt:.3f} s")
                    too_slow = too_slow or dt > max_seconds
                    if out.timed_out:
                        timed_out.add(fr)
        if on_law is not None:
            on_law(pd.DataFrame(rows), pd.DataFrame(refs))
    return pd.DataFrame(rows), pd.DataFrame(refs)


def _pareto(times: np.ndarray, errs: np.ndarray, margin: float = 0.9) -> np.ndarray:
    """True where no other point is at least 10 % quicker with an error no larger."""
    on = np.ones(len(times), dtype=bool)
    for i in range(len(times)):
        better = (times <= margin * times[i]) & (errs <= errs[i])
        on[i] = not better.any()
    return on


def summarise(points: pd.DataFrame) -> pd.DataFrame:
    """Per law/method/tolerance: worst errors over the levels, mean times, Pareto flag.

    A row measured on fewer levels than its law's full set (``complete`` False: runs
    failed or were skipped) has its worst error over fewer levels; it takes no part in
    the Pareto test (it can neither dominate nor be on the front)."""
    ok = points[points["err_e_d"].notna()] if "err_e_d" in points else points.iloc[:0]
    n_law = points.groupby("law")["f_r"].nunique() if len(points) else {}
    rows = []
    for (law, meth, tol), g in ok.groupby(["law", "method", "tol"], sort=False):
        floor = max(float(g["ref_err_est"].max()), ERR_FLOOR)
        rows.append({
            "law": law, "method": meth, "family": g["family"].iloc[0], "tol": tol,
            "err_e_d": float(g["err_e_d"].max()), "err_state": float(g["err_state"].max()),
            "err_stick": float(g["err_stick"].max()), "time_s": float(g["time_s"].mean()),
            "cpu_s": float(g["cpu_s"].mean()),
            "err_floor": floor, "is_default": bool(g["is_default"].any()),
            "all_converged": bool(g["converged"].all()), "n_levels": len(g),
            "n_levels_law": int(n_law[law]), "complete": len(g) == int(n_law[law]),
        })
    summ = pd.DataFrame(rows)
    if summ.empty:
        return summ
    summ["pareto"] = False
    for _law, g in summ[summ["complete"]].groupby("law"):
        errs = np.maximum(g["err_e_d"].to_numpy(), g["err_floor"].to_numpy())
        summ.loc[g.index, "pareto"] = _pareto(g[TIME_COL].to_numpy(), errs)
    return summ


def verdicts(summ: pd.DataFrame) -> list[str]:
    """One line per law: is fdlab's default on the Pareto front, and what beats it."""
    lines = []
    for law, g in summ.groupby("law", sort=False):
        d = g[g["is_default"]]
        if d.empty:
            lines.append(f"| {law} | (default not run) | | |")
            continue
        d = d.iloc[0]
        g = g[g["complete"]]
        errs = np.maximum(g["err_e_d"], g["err_floor"])
        d_err = max(d["err_e_d"], d["err_floor"])
        beat = g[(g[TIME_COL] <= 0.9 * d[TIME_COL]) & (errs <= d_err)]
        if not d["complete"]:
            note = f"incomplete ({d['n_levels']} of {d['n_levels_law']} levels)"
        elif beat.empty:
            note = "on the front"
        else:
            b = beat.sort_values(TIME_COL).iloc[0]
            note = (f"dominated by {b['method']} at tol {b['tol']:g} "
                    f"({d[TIME_COL] / b[TIME_COL]:.1f}x quicker, error {b['err_e_d']:.1e})")
        lines.append(f"| {law} | {d['method']} tol {d['tol']:g} | {d['err_e_d']:.1e} | "
                     f"{d[TIME_COL]:.3f} | {note} |")
    return lines


# --------------------------------------------------------------------------- bias


def bias_cases(mode: str) -> list[tuple[str, str, float, dict]]:
    """(law, parameter, value, law parameters) of the regularisation-bias sweep."""
    full = mode == "full"
    dec = (lambda a, b: [10.0**e for e in range(a, b + 1)]) if full else (
        lambda a, b: [10.0**e for e in range(a, b + 1, 2)])
    out = []
    for eta in dec(-6, 0):
        out.append(("viscous", "eta/v0", eta, {"eta": eta}))
    for eps in dec(0, 6):
        out.append(("arctan", "eps*v0", eps, {"eps": eps}))
    for eta in dec(-6, -1):
        out.append(("switch", "eta [m/s] (alpha 10)", eta, {"eta": eta, "alpha": 10.0}))
    for alpha in dec(-3, 4):
        out.append(("switch", "alpha [N s/m] (eta 1e-3)", alpha, {"eta": 1e-3, "alpha": alpha}))
    for s0 in dec(3, 7):
        # sigma1 kept at the default's fraction (~0.47) of critical bristle damping
        out.append(("lugre", "sigma0 [N/m] (gamma 1)", s0,
                    {"gamma": 1.0, "sigma0": s0, "sigma1": 300.0 * math.sqrt(s0 / 1e5)}))
    return out


def regularisation_bias(mode: str, labels, log) -> pd.DataFrame:
    rows = []
    for law, param, value, kw in bias_cases(mode):
        if law not in labels:
            continue
        for fr in LEVELS[mode]:
            scene = paper_scene(law, fr, **kw)
            base = {"law": law, "parameter": param, "value": value, "f_r": fr,
                    "e_d_coulomb": float(theory.coulomb_ed(fr)),
                    "stick_coulomb": float(theory.coulomb_stick_fraction(fr))}
            try:
                t, c = time.perf_counter(), time.process_time()
                sol = find_periodic_solution(scene)
                dt, cpu = time.perf_counter() - t, time.process_time() - c
            except Exception as exc:
                rows.append({**base, "note": f"failed: {type(exc).__name__}: {exc}"[:200]})
                continue
            rows.append({**base, "e_d": sol.e_d, "err_e_d": abs(sol.e_d - base["e_d_coulomb"]),
                         "stick_fraction": sol.stick_fraction, "regime": sol.regime,
                         "converged": sol.converged, "time_s": dt, "cpu_s": cpu, "note": ""})
            log(f"bias {law} {param}={value:g} f_r={fr}: err {rows[-1]['err_e_d']:.2e} in {dt:.2f} s")
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- plots


def clock_name() -> str:
    """The clock of the summary, Pareto test and plots (``--clock``)."""
    return "CPU" if TIME_COL == "cpu_s" else "wall"


def _save_fig(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def plot_work_precision(summ: pd.DataFrame, column: str, ylabel: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = list(dict.fromkeys(summ["law"]))
    ncol = 4
    nrow = max(1, math.ceil(len(laws) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    styles = {"fdlab": "-", "baseline": "--"}
    for ax, law in zip(axes.ravel(), laws, strict=False):
        g = summ[summ["law"] == law]
        for meth, gm in g.groupby("method", sort=False):
            gm = gm.sort_values("tol", ascending=False)
            y = np.maximum(gm[column].to_numpy(dtype=float), ERR_FLOOR)
            line, = ax.loglog(gm[TIME_COL], y, styles[gm["family"].iloc[0]], marker="o", ms=3,
                              label=meth, lw=1.8 if gm["family"].iloc[0] == "fdlab" else 1.0)
            inc = ~gm["complete"].to_numpy(dtype=bool)
            if inc.any():
                ax.loglog(gm[TIME_COL].to_numpy()[inc], y[inc], "x", ms=7, color=line.get_color())
        d = g[g["is_default"]]
        if not d.empty:
            ax.loglog(d[TIME_COL], np.maximum(d[column].to_numpy(dtype=float), ERR_FLOOR), "k*",
                      ms=12, label="fdlab default", zorder=5)
        if column == "err_e_d":
            ax.axhline(max(float(g["err_floor"].max()), ERR_FLOOR), color="grey", lw=0.8, ls=":")
        ax.set_title(law)
        ax.set_xlabel(f"{clock_name()} time per periodic solution [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, loc="best")
    for ax in axes.ravel()[len(laws):]:
        ax.set_visible(False)
    fig.suptitle(f"Work-precision: worst error over the friction levels against {clock_name()} time "
                 "(dotted: reference error estimate; x: measured on fewer levels)", fontsize=10)
    fig.tight_layout()
    _save_fig(fig, path)
    plt.close(fig)


def plot_bias(bias: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    ok = bias[bias["err_e_d"].notna()] if "err_e_d" in bias else bias.iloc[:0]
    params = list(dict.fromkeys(ok["parameter"]))
    fig, axes = plt.subplots(2, max(1, len(params)), figsize=(3.6 * max(1, len(params)), 6.4),
                             squeeze=False)
    for j, param in enumerate(params):
        g = ok[ok["parameter"] == param]
        for fr, gf in g.groupby("f_r"):
            gf = gf.sort_values("value")
            axes[0, j].loglog(gf["value"], np.maximum(gf["err_e_d"], ERR_FLOOR), "o-", ms=3,
                              label=f"f_r = {fr:g}")
            axes[1, j].loglog(gf[TIME_COL], np.maximum(gf["err_e_d"], ERR_FLOOR), "o-", ms=3,
                              label=f"f_r = {fr:g}")
        axes[0, j].set_title(f"{g['law'].iloc[0]}: {param}", fontsize=9)
        axes[0, j].set_xlabel(param)
        axes[1, j].set_xlabel(f"{clock_name()} time [s]")
        axes[1, j].xaxis.set_minor_formatter(NullFormatter())  # narrow time ranges: no overlapping labels
        for ax in axes[:, j]:
            ax.set_ylabel("|e_d - e_d Coulomb|")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("Regularisation bias against the set-valued Coulomb law (fdlab defaults; "
                 f"{clock_name()} time)", fontsize=10)
    fig.tight_layout()
    _save_fig(fig, path)
    plt.close(fig)


# --------------------------------------------------------------------------- main


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.17g")


def markdown(summ: pd.DataFrame, refs: pd.DataFrame, bias: pd.DataFrame, mode: str) -> str:
    out = [f"# Work-precision report ({mode})", "",
           "Default method of each law against the Pareto front (error = worst |e_d| error "
           f"over the friction levels; time = mean {clock_name()} time per periodic solution; "
           "rows measured on fewer levels than the law's set take no part in the Pareto test).", "",
           f"| law | fdlab default | e_d error | {clock_name()} time [s] | verdict |", "|---|---|---|---|---|"]
    out += verdicts(summ)
    out += ["", "## Quickest method meeting e_d error <= 1e-6 (and <= 1e-9), all levels converged", "",
            f"| law | <= 1e-6 | {clock_name()} time [s] | <= 1e-9 | {clock_name()} time [s] |",
            "|---|---|---|---|---|"]
    for law, g in summ.groupby("law", sort=False):
        cells = [law]
        for lim in (1e-6, 1e-9):
            h = g[(np.maximum(g["err_e_d"], 0) <= lim) & g["all_converged"]
                  & g["complete"]].sort_values(TIME_COL)
            cells += ([f"{h.iloc[0]['method']} tol {h.iloc[0]['tol']:g}", f"{h.iloc[0][TIME_COL]:.3f}"]
                      if len(h) else ["none", ""])
        out.append("| " + " | ".join(cells) + " |")
    out += ["", "## References", "", "| law | f_r | e_d | error estimate | source |", "|---|---|---|---|---|"]
    for _, r in refs.iterrows():
        out.append(f"| {r['law']} | {r['f_r']:g} | {r['e_d']:.12g} | {r['err_est_e_d']:.1e} | {r['source']} |")
    if len(bias) and "err_e_d" in bias:
        out += ["", "## Regularisation bias (worst over the levels)", "",
                f"| law | parameter | value | e_d error | {clock_name()} time [s] |", "|---|---|---|---|---|"]
        for (law, param, value), g in bias.groupby(["law", "parameter", "value"], sort=False):
            out.append(f"| {law} | {param} | {value:g} | {g['err_e_d'].max():.2e} | {g[TIME_COL].mean():.2f} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer levels and tolerances (a few minutes)")
    ap.add_argument("--out", default="reports/work_precision", help="output folder")
    ap.add_argument("--laws", default=",".join(LAW_CASES), help="comma-separated subset of " + ", ".join(LAW_CASES))
    ap.add_argument("--repeats", type=int, default=None, help="timing repeats (default 3, quick 1)")
    ap.add_argument("--max-seconds", type=float, default=None,
                    help="skip tighter tolerances of a method once a run takes longer (default 20, quick 4)")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time axis of the summary and plots: wall time (default) or this "
                         "process's CPU time (robust to other load; both are in the CSV)")
    ap.add_argument("--no-bias", action="store_true", help="skip the regularisation-bias sweep")
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr")
    a = ap.parse_args(argv)
    mode = "quick" if a.quick else "full"
    labels = [s.strip() for s in a.laws.split(",") if s.strip()]
    unknown = [s for s in labels if s not in LAW_CASES]
    if unknown:
        ap.error(f"--laws: unknown {', '.join(unknown)}; allowed values are {', '.join(LAW_CASES)}")
    repeats = a.repeats or (1 if a.quick else 3)
    max_seconds = a.max_seconds or (4.0 if a.quick else 20.0)
    out = Path(a.out)
    global TIME_COL
    TIME_COL = "cpu_s" if a.clock == "cpu" else "time_s"

    def log(msg):
        if not a.quiet:
            print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    def flush(points_so_far, refs_so_far):  # progressive, so a crash loses one law at most
        _write_csv(points_so_far, out / "points.csv")
        _write_csv(refs_so_far, out / "references.csv")

    points, refs = sweep(labels, mode, repeats, max_seconds, log, on_law=flush)
    summ = summarise(points)
    bias = pd.DataFrame() if a.no_bias else regularisation_bias(
        mode, [lb for lb in labels if lb in ("viscous", "arctan", "switch", "lugre")], log)
    _write_csv(points, out / "points.csv")
    _write_csv(summ, out / "summary.csv")
    _write_csv(refs, out / "references.csv")
    if len(bias):
        _write_csv(bias, out / "reg_bias.csv")
        plot_bias(bias, out / "reg_bias.png")
    plot_work_precision(summ, "err_e_d", "|e_d error|", out / "work_precision.png")
    plot_work_precision(summ, "err_state", "|periodic state error| / scale", out / "work_precision_state.png")
    plot_work_precision(summ, "err_stick", "|stick fraction error|", out / "work_precision_stick.png")
    write_text_atomic(out / "summary.md", markdown(summ, refs, bias, mode))
    print(markdown(summ, refs, bias, mode))
    print(f"wrote {out}/ in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
