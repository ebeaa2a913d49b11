"""Speed benchmark of issue 2, section 10: fdlab's periodic solutions against a baseline.

The baseline is the straightforward solution a user would write with scipy: the free
mass ``m dv/dt = F0 sin(w0 t) - F_r`` integrated by ``scipy.integrate.solve_ivp``
(DOP853) phase by phase, with a terminal event at ``v = 0``, a stick check there
(``|F_ex| <= Fs``: stick until ``|F_ex|`` reaches ``Fs``, located by a second event), run
from rest period after period until ``e_d`` changes by less than a tolerance between
successive periods, and ``e_d`` (Eq. 10) taken from the last period.

Cases (the paper scene m = 1 kg, w0 = 1 rad/s, F0 = 1 N, so v0 = 1 m/s):

* ``fig2``: Coulomb, 200 levels of f_r in (0, 1); required e_d error <= 1e-9 against the
  closed form (fdlab.theory).
* ``fig4a``: Stribeck, gamma = 0.7, delta = 1, v_s = 0.001, 0.01, 0.1, 1 m/s, 100 levels
  each; required e_d error <= 1e-6 against a much tighter baseline run (the reference).

Both sides run in this one process on the same levels; the table gives the times, the
largest e_d errors and the speed ratio (targets: >= 100 for fig2, >= 20 for fig4a). fdlab
runs twice: ``energy_curve`` (what ``fdlab curve`` runs, the headline ratio; it continues
Newton's start along f_r for laws with one periodic solution, Coulomb here) and one
independent ``find_periodic_solution`` per level (the "per-level" columns).

    python scripts/bench_simulate.py                   # everything (several minutes)
    python scripts/bench_simulate.py --repeat 1        # one run of each side
    python scripts/bench_simulate.py --levels 20       # reduced set, quick
    python scripts/bench_simulate.py --baseline-only   # without fdlab's simulator
    python scripts/bench_simulate.py --compiled        # compiled set-valued kernels
    python scripts/bench_simulate.py --smooth          # compiled smooth laws (arctan, LuGre)
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from fdlab import theory

M, W0, F0 = 1.0, 1.0, 1.0
PERIOD = 2.0 * math.pi / W0


@dataclass(frozen=True)
class Tolerances:
    """Settings of the baseline: integrator tolerances and the steady-state criterion."""

    rtol: float
    atol: float
    steady: float  # stop when |e_d(k) - e_d(k-1)| < steady
    #: largest step of a slip phase, in units of the time ``m v_s / F0`` in which the force
    #: scale changes the velocity by one Stribeck velocity (None: no limit). Without it
    #: DOP853 now and then steps over the sharp rise of g(|v|) just before v = 0 and settles
    #: on a wrong e_d (5e-5 off at v_s = 0.001 m/s, f_r = 0.36), whatever rtol is.
    max_step_vs: float | None = None
    max_periods: int = 20000


# Tuned so that the baseline meets the issue's error bounds (see the report printed by
# --tune): e_d changes between periods as rho^(2k) with rho = ((s - f)/(s + f))^2 for
# continuous Coulomb sliding (s = sin a), so for small f the error is ~ steady / (1 - rho^2)
# ~ steady / (8 f); 1e-11 keeps f = 0.005 within 1e-9 (2.4e-10 measured; rtol 1e-9 gave
# 5.6e-10, steady 1e-10 gave 2.4e-9).
BASELINE = {
    "fig2": Tolerances(rtol=1e-10, atol=1e-12, steady=1e-11),
    "fig4a": Tolerances(rtol=1e-9, atol=1e-12, steady=1e-9, max_step_vs=10.0),
}
# the reference for the Stribeck case: the same method, much tighter (steady 1e-11 rather
# than lower: below ~1e-12 the period-to-period rounding noise can stall the criterion)
REFERENCE = Tolerances(rtol=1e-13, atol=1e-15, steady=1e-11, max_step_vs=10.0, max_periods=50000)


class _Phases:
    """The user's phase loop: ``solve_ivp`` (DOP853) slip by slip with a terminal event at
    ``v = 0``, a stick check there (``|F_ex| <= Fs``: stick until ``|F_ex|`` reaches
    ``Fs``, located by a second event); the friction energy integrated as a state."""

    def __init__(self, Fs: float, slip_force: Callable[[float], float], tol: Tolerances,
                 vs: float | None):
        self.Fs, self.tol = Fs, tol
        self.max_step = math.inf if tol.max_step_vs is None or vs is None else tol.max_step_vs * M * vs / F0

        def breakaway(t, y):  # |F_ex| reaches Fs
            return abs(self.force(t)) - Fs

        breakaway.terminal, breakaway.direction = True, 1.0
        self.breakaway = breakaway

        def slip_rhs(s):
            def rhs(t, y):
                fr = s * slip_force(abs(y[0]))
                return [(self.force(t) - fr) / M, fr * y[0]]

            def stop(t, y):
                return y[0]

            stop.terminal, stop.direction = True, -s
            return rhs, stop

        self.slips = {1.0: slip_rhs(1.0), -1.0: slip_rhs(-1.0)}

    @staticmethod
    def force(t: float) -> float:
        return F0 * math.sin(W0 * t)

    def run(self, t: float, t_end: float, v: float, energy: float) -> tuple[float, float]:
        """(v, friction energy) at ``t_end`` from ``v`` at ``t``."""
        tol = self.tol
        while t < t_end:
            if v == 0.0:
                if abs(self.force(t)) <= self.Fs:  # stick check
                    # a zero right-hand side lets the step grow: cap it so that the window
                    # where |F_ex| > Fs (2 arccos(Fs/F0)/w0, 0.2 s at f_r = 0.995) is not skipped
                    sol = solve_ivp(lambda t, y: [0.0], (t, t_end), [0.0], events=self.breakaway,
                                    max_step=PERIOD / 100)
                    if sol.status != 1:
                        return 0.0, energy
                    t = float(sol.t_events[0][0])
                s = 1.0 if self.force(t) > 0 else -1.0
            else:
                s = 1.0 if v > 0 else -1.0
            rhs, stop = self.slips[s]
            sol = solve_ivp(rhs, (t, t_end), [v, energy], method="DOP853", events=stop,
                            rtol=tol.rtol, atol=tol.atol, max_step=self.max_step)
            t, v, energy = float(sol.t[-1]), float(sol.y[0, -1]), float(sol.y[1, -1])
            if sol.status == 1:
                v = 0.0
        return v, energy


def baseline_ed(Fs: float, slip_force: Callable[[float], float], tol: Tolerances,
                vs: float | None = None) -> tuple[float, int]:
    """e_d of the periodic solution reached from rest, the straightforward way: the
    phase loop (:class:`_Phases`) period after period until e_d settles.

    Parameters
    ----------
    Fs : float
        Static friction force [N].
    slip_force : callable
        Magnitude of the friction force while sliding at speed ``|v| > 0`` [N].
    tol : Tolerances
        Integrator tolerances and steady-state criterion.
    vs : float, optional
        Stribeck velocity [m/s], for ``tol.max_step_vs``.

    Returns
    -------
    (float, int)
        e_d of the last period and the number of periods run.
    """
    loop = _Phases(Fs, slip_force, tol, vs)
    v = 0.0
    previous = math.nan
    for k in range(tol.max_periods):
        v, energy = loop.run(k * PERIOD, (k + 1) * PERIOD, v, 0.0)
        e_d = M * W0**2 * energy / F0**2  # Eq. 10
        if k >= 2 and abs(e_d - previous) < tol.steady:
            return e_d, k + 1
        previous = e_d
    raise RuntimeError(f"baseline: no steady state after {tol.max_periods} periods (Fs = {Fs})")


#: shooting baseline: stop when |G(v) - v| <= SHOOT_TOL v0 on the half-period map
SHOOT_TOL = 1e-11


def shooting_ed(Fs: float, slip_force: Callable[[float], float], tol: Tolerances,
                vs: float | None = None) -> tuple[float, int]:
    """e_d by shooting, what a competent user writes: the half-period map
    ``G(v) = -v(T/2)`` from ``v(0) = v`` (the phase loop of :class:`_Phases`; the laws are
    odd and the force half-wave symmetric), its fixed point by the secant method from
    rest (``v = 0`` and ``G(0)``), ``e_d`` twice the half period's friction energy.
    Returns (e_d, half-period maps run)."""
    loop = _Phases(Fs, slip_force, tol, vs)

    def G(v):
        v1, energy = loop.run(0.0, 0.5 * PERIOD, v, 0.0)
        return -v1, energy

    va = 0.0
    ga, ea = G(va)
    ra = ga - va
    if abs(ra) <= SHOOT_TOL * F0 / (M * W0):
        return 2 * M * W0**2 * ea / F0**2, 1
    vb = ga
    gb, eb = G(vb)
    rb = gb - vb
    n = 2
    while abs(rb) > SHOOT_TOL * F0 / (M * W0):
        if n > 60:
            raise RuntimeError(f"shooting baseline: no convergence (Fs = {Fs})")
        vc = vb - rb * (vb - va) / (rb - ra) if rb != ra else gb
        va, ra = vb, rb
        vb = vc
        gb, eb = G(vb)
        rb = gb - vb
        n += 1
    return 2 * M * W0**2 * eb / F0**2, n


# --------------------------------------------------------------------------- cases


def levels(count: int) -> np.ndarray:
    """``count`` friction levels evenly inside (0, 1), ends excluded."""
    return np.linspace(0.0, 1.0, count + 2)[1:-1]


def coulomb_force(Fs: float) -> Callable[[float], float]:
    return lambda speed: Fs


def stribeck_force(Fs: float, gamma: float, vs: float, delta: float) -> Callable[[float], float]:
    return lambda speed: Fs * (gamma + (1.0 - gamma) * math.exp(-((speed / vs) ** delta)))


@dataclass
class Case:
    name: str
    law: str  # "coulomb" or "stribeck"
    params: dict
    fr: np.ndarray
    bound: float


def make_cases(n_fig2: int, n_fig4: int, vs_list: list[float]) -> list[Case]:
    cases = [Case("fig2 Coulomb", "coulomb", {}, levels(n_fig2), 1e-9)]
    for vs in vs_list:
        cases.append(Case(f"fig4a Stribeck vs={vs:g}", "stribeck",
                          {"gamma": 0.7, "vs": vs, "delta": 1.0}, levels(n_fig4), 1e-6))
    return cases


def run_baseline(case: Case, tol: Tolerances, method=None) -> tuple[np.ndarray, float, int]:
    """The baseline on the case's levels: ``method`` :func:`baseline_ed` (run from rest,
    the default) or :func:`shooting_ed`."""
    method = baseline_ed if method is None else method
    out = np.empty(case.fr.size)
    periods = 0
    t0 = _clock()
    for i, f in enumerate(case.fr):
        Fs = f * F0
        g = coulomb_force(Fs) if case.law == "coulomb" else stribeck_force(Fs, **case.params)
        out[i], n = method(Fs, g, tol, case.params.get("vs"))
        periods += n
    return out, _clock() - t0, periods


#: Time source: this process's CPU time by default (the machine is shared: other
#: processes inflate wall time, unevenly between the two sides); --clock wall for wall time.
_CLOCK = {"cpu": time.process_time, "wall": time.perf_counter}
_clock = _CLOCK["cpu"]


def run_fdlab(case: Case, api: str = "curve") -> tuple[np.ndarray, float, bool]:
    """fdlab's e_d on the case's levels: ``api="curve"`` through
    :func:`fdlab.simulation.energy_curve` (what ``fdlab curve`` runs: the whole table,
    phase lag and theory column included, with continuation where the law allows it),
    ``api="solve"`` one independent :func:`find_periodic_solution` per level."""
    from fdlab.excitation import Excitation
    from fdlab.friction import Coulomb, Stribeck
    from fdlab.scene import Scene
    from fdlab.simulation import find_periodic_solution
    from fdlab.simulation.curve import energy_curve

    exc = Excitation.sine(F0=F0, w0=W0)

    def scene_at(f: float) -> Scene:
        law = Coulomb(Fs=f * F0) if case.law == "coulomb" else Stribeck(Fs=f * F0, **case.params)
        return Scene(m=M, law=law, excitation=exc)

    t0 = _clock()
    if api == "curve":
        table = energy_curve(scene_at, case.fr)
        out, converged = table["e_d"].to_numpy(dtype=float), bool(table["converged"].all())
    else:
        out = np.empty(case.fr.size)
        converged = True
        for i, f in enumerate(case.fr):
            sol = find_periodic_solution(scene_at(float(f)))
            out[i] = sol.e_d
            converged &= bool(sol.converged)
    return out, _clock() - t0, converged


def run_curve(case: Case, compiled: bool, api: str = "callable") -> tuple[np.ndarray, float, bool]:
    """:func:`fdlab.simulation.curve.energy_curve` on the case's levels, compiled or with
    ``FDLAB_NO_JIT=1`` (the pure-Python reference), in this process. ``api="callable"``:
    the levels are one scene with its law swapped (:meth:`fdlab.scene.Scene.with_law`),
    what a caller who makes many levels writes, and the only form the issue's day had;
    ``api="scene"``: the scene itself, whose levels ``energy_curve`` sets
    (:meth:`fdlab.scene.Scene.at_level`: no scene per level on the compiled path)."""

    from fdlab.excitation import Excitation
    from fdlab.friction import Coulomb, Stribeck
    from fdlab.scene import Scene
    from fdlab.simulation.curve import energy_curve

    base = Scene(m=M, law=Coulomb(Fs=0.5 * F0), excitation=Excitation.sine(F0=F0, w0=W0))

    def scene_at(f: float) -> Scene:
        law = Coulomb(Fs=f * F0) if case.law == "coulomb" else Stribeck(Fs=f * F0, **case.params)
        return base.with_law(law)

    if compiled:  # loaded: energy_curve then runs compiled however short the curve
        from fdlab.simulation.jit import setvalued  # noqa: F401

    levels = scene_at(0.5) if api == "scene" else scene_at
    with jit_switch(compiled):
        t0 = _clock()
        table = energy_curve(levels, case.fr)
        dt = _clock() - t0
    return table["e_d"].to_numpy(dtype=float), dt, bool(table["converged"].all())


@contextlib.contextmanager
def jit_switch(compiled: bool):
    """The compiled kernels on, or off (``FDLAB_NO_JIT=1``), within the block."""
    old = os.environ.get("FDLAB_NO_JIT")
    os.environ["FDLAB_NO_JIT"] = "" if compiled else "1"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("FDLAB_NO_JIT")
        else:
            os.environ["FDLAB_NO_JIT"] = old


def _per_level_baselines(case: Case, baseline_levels: int) -> tuple[int, float, float, float]:
    """Both baselines on ``baseline_levels`` levels spread over the case (they take tens
    of ms per level): (levels run, run-from-rest s/level, shooting s/level, shooting's
    worst e_d error against the case's reference)."""
    idx = np.linspace(0, case.fr.size - 1, min(baseline_levels, case.fr.size)).astype(int)
    sub = Case(case.name, case.law, case.params, case.fr[idx], case.bound)
    tol = BASELINE["fig2" if case.law == "coulomb" else "fig4a"]
    sub_ref = reference(sub)[0]
    _, t_run, _ = run_baseline(sub, tol)
    e_sh, t_sh, _ = run_baseline(sub, tol, shooting_ed)
    n = sub.fr.size
    return n, t_run / n, t_sh / n, float(np.max(np.abs(e_sh - sub_ref)))


def compiled_report(cases: list[Case], repeat: int, baseline_levels: int) -> list[dict]:
    """Compiled kernels against the pure-Python reference (issue 13 targets), in this
    process, and per level against both baselines (run from rest; shooting on the
    half-period map), run on ``baseline_levels`` of the case's levels. Prints the kernel
    lines; returns the README rows."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        # the issue's code, extracted once for every round that times it
        tree = _issue_tree(tmp) if any(c.law == "coulomb" for c in cases) else None
        return _compiled_rows(cases, repeat, baseline_levels, tree)


def _compiled_rows(cases: list[Case], repeat: int, baseline_levels: int, tree) -> list[dict]:
    """:func:`compiled_report` with the package at :data:`ISSUE_COMMIT` extracted at
    ``tree`` (None: not available)."""
    import benchkit

    rows = []
    for case in cases:
        ref_vals, name = reference(case)
        run_curve(case, True)  # load (or compile) the kernels outside the timing
        t_ref = t_jit = t_call = t_old = math.inf
        old_day = case.law == "coulomb" and tree is not None  # the issue's own code too
        for _ in range(max(1, repeat)):
            e_ref, t, ok_ref = run_curve(case, False)
            t_ref = min(t_ref, t)
            e_jit, t, ok_jit = run_curve(case, True, "scene")
            t_jit = min(t_jit, t)
            e_call, t, ok_call = run_curve(case, True)
            t_call = min(t_call, t)
            if old_day:  # interleaved with the rest: this machine's speed drifts
                t_old = min(t_old, issue_day_curve_seconds(tree, case.fr.size, 1))
        err_ref, err_jit = np.max(np.abs(e_ref - ref_vals)), np.max(np.abs(e_jit - ref_vals))
        n = case.fr.size
        print(f"[{case.name}, {n} levels] e_d error against the {name}: compiled {err_jit:.1e}, "
              f"reference {err_ref:.1e}, |compiled - reference| {np.max(np.abs(e_jit - e_ref)):.1e}, "
              f"|scene - callable| {np.max(np.abs(e_jit - e_call)):.1e}; converged: {ok_ref and ok_jit and ok_call}")
        benchkit.print_pair("kernel:", t_jit, t_ref,
                            f"energy_curve(scene) compiled against FDLAB_NO_JIT=1 with a scene_at "
                            f"callable: {t_ref / t_jit:.1f}x faster")
        benchkit.print_pair("kernel:", t_call, t_ref,
                            f"energy_curve(scene_at) compiled against the same uncompiled: "
                            f"{t_ref / t_call:.1f}x faster")
        target = 100.0 if case.law == "coulomb" else 10.0
        row = {"benchmark": f"{case.name}, {n} levels, in process (`energy_curve`), e_d error <= {case.bound:g}",
               "baseline": f"the pure-Python reference (FDLAB_NO_JIT=1, a scene_at callable) {t_ref:.3f} s",
               "fdlab": f"compiled {t_jit:.4f} s given the scene ({t_call:.4f} s given the callable, "
                        f"{t_ref / t_call:.1f}x), error {err_jit:.1e}",
               "ratio": f"{t_ref / t_jit:.1f}x faster",
               "target": f">= {target:g}x ({'met' if t_ref / t_jit >= target else 'not met'})"}
        if case.law == "coulomb":
            # "today's energy_curve" of the issue: the code it measured, in its own process
            if math.isfinite(t_old):
                benchkit.print_pair("kernel:", t_jit, t_old,
                                    f"energy_curve(scene) compiled against energy_curve at "
                                    f"{ISSUE_COMMIT} (its own process): {t_old / t_jit:.1f}x faster")
                row["baseline"] += f"; energy_curve at {ISSUE_COMMIT} (timed in its own process) {t_old:.3f} s"
                row["ratio"] += f" ({t_old / t_jit:.1f}x the issue's day)"
                ok = min(t_ref, t_old) / t_jit >= target
                row["target"] = f">= {target:g}x ({'met' if ok else 'not met'})"
        if baseline_levels:
            nb, tr, ts, es = _per_level_baselines(case, baseline_levels)
            tj = t_jit / n
            # the baselines' mean time per level on nb levels, times the case's n levels
            benchkit.print_pair("kernel:", t_jit, tr * n, f"run-from-rest solve_ivp + events, "
                                f"{n} x its mean per level on {nb} levels: {tr / tj:.0f}x faster")
            benchkit.print_pair("kernel:", t_jit, ts * n, f"secant shooting on the half-period map "
                                f"with solve_ivp + events, {n} x its mean per level on {nb} levels "
                                f"(error {es:.1e}): {ts / tj:.0f}x faster")
            row["baseline"] += (f"; per level: run-from-rest solve_ivp {1e3 * tr:.1f} ms, shooting "
                                f"solve_ivp {1e3 * ts:.1f} ms ({nb} levels)")
            row["ratio"] += f" (per level: {tr / tj:.0f}x, {ts / tj:.0f}x)"
        rows.append(row)
    return rows


def _fr_flag(n: int) -> str:
    """``--fr`` of :func:`levels` (``n`` levels inside (0, 1))."""
    return f"{1.0 / (n + 1)!r}:{n / (n + 1)!r}:{n}"


#: The commit whose code issue 13 measured ("today's whole command"): the last one before
#: the issue's work began.
ISSUE_COMMIT = "288af8b"


def _issue_tree(tmp: str):
    """The package ``fdlab`` at :data:`ISSUE_COMMIT`, extracted from this clone's history
    into ``tmp``, as a ``Path`` (None, with a note, where there is no git history to take
    it from)."""
    import io
    import subprocess
    import tarfile
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    dest = Path(tmp) / f"fdlab-{ISSUE_COMMIT}"
    try:
        tar = subprocess.run(["git", "-C", str(root), "archive", ISSUE_COMMIT, "fdlab"],
                             capture_output=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        print(f"note: no baseline at {ISSUE_COMMIT} (git archive failed: {exc})", file=sys.stderr)
        return None
    dest.mkdir()
    with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
        tf.extractall(dest, **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
    return dest


#: ``energy_curve`` of the Coulomb levels at :data:`ISSUE_COMMIT`, timed inside its own
#: process (run from the extracted tree): argv[1] the level count, argv[2] the repeats
_ISSUE_DAY_CURVE = """
import sys, time
import numpy as np
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb
from fdlab.scene import Scene
from fdlab.simulation.curve import energy_curve
n, repeat = int(sys.argv[1]), int(sys.argv[2])
fr = np.linspace(1.0 / (n + 1), n / (n + 1.0), n)
exc = Excitation.sine(F0=1.0, w0=1.0)
best = float("inf")
for _ in range(repeat):
    t0 = time.process_time()
    energy_curve(lambda f: Scene(m=1.0, law=Coulomb(Fs=f), excitation=exc), fr)
    best = min(best, time.process_time() - t0)
print(best)
"""


def issue_day_curve_seconds(tree, n: int, repeat: int) -> float:
    """CPU seconds of ``energy_curve`` over ``n`` Coulomb levels at :data:`ISSUE_COMMIT`
    (extracted at ``tree`` by :func:`_issue_tree`; quickest of ``repeat``, in its own
    process: two versions of the package cannot share one)."""
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "FDLAB_NO_JIT"}
    env["PYTHONPATH"] = str(tree)
    out = subprocess.run([sys.executable, "-c", _ISSUE_DAY_CURVE, str(n), str(repeat)],
                         cwd=str(tree), env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def _three_x_row(benchmark: str, baseline: str, t_fdlab: float, t_base: float) -> dict:
    """Print one whole-command pair and return its table row (target: >= 3x faster)."""
    import benchkit

    ratio = t_base / t_fdlab
    benchkit.print_pair("whole command:", t_fdlab, t_base,
                        f"{benchmark.replace('`', '')} against {baseline} {ratio:.2f}x faster")
    return {"benchmark": benchmark, "baseline": f"{baseline} {t_base:.2f} s",
            "fdlab": f"{t_fdlab:.2f} s", "ratio": f"{ratio:.2f}x faster",
            "target": ">= 3x (" + ("met" if ratio >= 3 else "not met") + ")"}


#: The imports ``fdlab curve`` cannot do without, and nothing else: python, numpy and
#: click, numba with its CPU target set up (the first call of a cached one-line kernel
#: sets it up as fdlab's first kernel call does, and imports scipy.linalg for numba's
#: BLAS check), matplotlib's Figure and Agg canvas. argv[1]: the folder of the kernel.
_IMPORT_FLOOR = """
import sys
sys.path.insert(0, sys.argv[1])
import click, numpy
import floor_kernel
floor_kernel.one(1.0)
import matplotlib.figure, matplotlib.backends.backend_agg
"""


def import_floor_command(tmp: str) -> list[str]:
    """The command of :data:`_IMPORT_FLOOR`, its cached kernel written into ``tmp`` and
    compiled once here (so that every timed run loads it from the cache)."""
    import subprocess

    with open(os.path.join(tmp, "floor_kernel.py"), "w") as fh:
        fh.write("import numba\n\n\n@numba.njit(cache=True)\ndef one(x):\n    return x + 1.0\n")
    argv = [sys.executable, "-c", _IMPORT_FLOOR, tmp]
    subprocess.run(argv, check=True, capture_output=True)
    return argv


def _floor_row(t_floor: float, t_old: float, t_fdlab: float) -> dict:
    """The import floor beside a third of the issue-day command: where the floor is above
    that third, no change inside fdlab reaches 3x with numba and matplotlib loaded."""
    import benchkit

    third = t_old / 3
    benchkit.print_pair("import floor:", t_floor, third,
                        f"python, numpy, click, numba's target, matplotlib's Figure and Agg, "
                        f"nothing computed, against a third of the issue-day command; "
                        f"fdlab curve is {t_fdlab - t_floor:.2f} s above the floor")
    return {"benchmark": "import floor of `fdlab curve` (python, numpy, click, numba's CPU "
                         "target, matplotlib's Figure and Agg; nothing computed)",
            "baseline": f"a third of the issue-day command: {third:.2f} s",
            "fdlab": f"{t_floor:.2f} s (fdlab curve {t_fdlab:.2f} s)",
            "ratio": f"{t_floor / third:.2f}x the third",
            "target": "3x needs the floor below the third"}


def whole_commands(repeat: int, n_curve: int, n_baseline: int) -> list[dict]:
    """The commands a user runs, process start to exit, CPU of the child (benchkit):
    ``fdlab curve`` (warm numba cache) against FDLAB_NO_JIT=1 (the reference) with and
    without the plot, and against the same command at :data:`ISSUE_COMMIT`; ``fdlab curve`` on the Fig. 2 levels against both baselines as
    scripts; ``fdlab simulate`` and ``fdlab --help`` against an empty interpreter."""
    import os
    import tempfile

    import benchkit

    rows = []
    best = lambda argv, env=None: benchkit.best_of(repeat, lambda: benchkit.run_command(argv, env=env).cpu_s)  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        for plot in (True, False):
            argv = benchkit.fdlab_command("curve", "--fr", f"0.01:0.99:{n_curve}", "--no-progress",
                                          "-o", os.path.join(tmp, "c.csv"), *([] if plot else ["--no-plot"]))
            benchkit.run_command(argv)  # warm: the numba cache, bytecode
            t_jit = best(argv)
            t_ref = best(argv, {"FDLAB_NO_JIT": "1"})
            what = "" if plot else " --no-plot"
            rows.append(_three_x_row(
                f"`fdlab curve --fr 0.01:0.99:{n_curve}{what}` (Coulomb), whole command, warm numba cache",
                "the same with FDLAB_NO_JIT=1 (pure Python)", t_jit, t_ref))
            issue_tree = _issue_tree(tmp) if plot else None
            if issue_tree is not None:
                t_floor = best(import_floor_command(tmp))
                # the issue's own baseline: "today's whole command", the code it measured
                # run from the tree, so that ``python -m fdlab`` finds the old package
                # first (the current directory comes before PYTHONPATH on sys.path)
                t_old = benchkit.best_of(repeat, lambda argv=argv, tree=str(issue_tree): benchkit.run_command(
                    argv, env={"PYTHONPATH": tree}, cwd=tree).cpu_s)
                rows.append(_three_x_row(
                    f"`fdlab curve --fr 0.01:0.99:{n_curve}` (Coulomb), whole command, warm numba "
                    "cache, against the issue's day",
                    f"the same command at {ISSUE_COMMIT[:7]}, the code issue 13 measured:", t_jit, t_old))
                rows.append(_floor_row(t_floor, t_old, t_jit))
        argv = benchkit.fdlab_command("curve", "--fr", _fr_flag(n_baseline), "--no-progress",
                                      "-o", os.path.join(tmp, "f2.csv"))
        t_jit = best(argv)
        for method in ("rest", "shoot"):
            base = [sys.executable, __file__, "--baseline-run", method, "--levels", str(n_baseline)]
            t_base = benchkit.best_of(1, lambda base=base: benchkit.run_command(base).cpu_s)
            label = ("run-from-rest solve_ivp + events" if method == "rest"
                     else "secant shooting on the half-period map with solve_ivp + events")
            benchkit.print_pair("whole command:", t_jit, t_base,
                                f"fdlab curve on the {n_baseline} Fig. 2 levels against the {label} "
                                f"as a script (one run): {t_base / t_jit:.1f}x faster")
            rows.append({"benchmark": f"Fig. 2, {n_baseline} Coulomb levels, whole command (`fdlab curve` with its plot)",
                         "baseline": f"{label}, as a script: {t_base:.2f} s",
                         "fdlab": f"{t_jit:.2f} s", "ratio": f"{t_base / t_jit:.1f}x faster", "target": ""})
    empty = best([sys.executable, "-c", "pass"])
    for args, target in ((("simulate", "--fr", "0.45"), 0.4), (("--help",), 0.15)):
        argv = benchkit.fdlab_command(*args)
        benchkit.run_command(argv)
        t = best(argv)
        _drop_pyc()  # fdlab's own .pyc files (a checkout run with PYTHONDONTWRITEBYTECODE=1)
        t_nopyc = best(argv, {"PYTHONDONTWRITEBYTECODE": "1"})
        benchkit.print_pair("whole command:", t, empty,
                            f"fdlab {' '.join(args)}; without bytecode caches {t_nopyc:.3f} s")
        rows.append({"benchmark": f"`fdlab {' '.join(args)}`, whole command, CPU",
                     "baseline": f"`python -c pass` {empty:.3f} s",
                     "fdlab": f"{t:.3f} s ({t_nopyc:.3f} s without bytecode caches)",
                     "ratio": f"{t / empty:.2f}x the empty interpreter",
                     "target": f"<= {target:g} s ({'met' if t <= target else 'not met'})"})
    return rows


def _drop_pyc() -> None:
    """Remove the ``.pyc`` files of this checkout's ``fdlab`` package (not numba's cache):
    the start-up a user sees in a source checkout with PYTHONDONTWRITEBYTECODE=1 (the
    installed libraries keep the bytecode pip wrote)."""
    from pathlib import Path

    for path in (Path(__file__).resolve().parents[1] / "fdlab").rglob("*.pyc"):
        path.unlink()


def baseline_run(method: str, n: int) -> None:
    """``--baseline-run``: a baseline over the Fig. 2 levels as a whole script (what the
    whole-command line times)."""
    case = Case("fig2 Coulomb", "coulomb", {}, levels(n), 1e-9)
    run_baseline(case, BASELINE["fig2"], baseline_ed if method == "rest" else shooting_ed)


#: the smooth laws of the issue's targets (the work-precision scenes): arctan eps = 1e3
#: (100 levels) and LuGre gamma = 0.8, v_s = 0.01 (20 levels), the paper's free mass
SMOOTH_CASES = {"arctan": ({"eps": 1e3}, 100), "lugre": ({"gamma": 0.8, "vs": 0.01}, 20)}


def _smooth_curve(law: str, fr: np.ndarray, compiled: bool, **options) -> tuple[object, float]:
    """``energy_curve`` of a smooth law, compiled or with ``FDLAB_NO_JIT=1``; (table, CPU s)."""
    from fdlab.excitation import Excitation
    from fdlab.friction import make_law
    from fdlab.scene import Scene
    from fdlab.simulation.curve import energy_curve

    params = SMOOTH_CASES[law][0]
    base = Scene(m=M, law=make_law(law, **{"Fd" if law == "arctan" else "Fs": 0.5}, **params),
                 excitation=Excitation.sine(F0=F0, w0=W0))
    key = "Fd" if law == "arctan" else "Fs"
    with jit_switch(compiled):
        t0 = _clock()
        table = energy_curve(lambda f: base.with_law(make_law(law, **{key: f * F0}, **params)), fr,
                             **options)
        dt = _clock() - t0
    return table, dt


def _smooth_costs(law: str, fr: float) -> dict[str, float]:
    """CPU seconds of the parts of one compiled periodic solution: the shooting (period
    maps and the finite-difference monodromy, so the Floquet multipliers), the final
    period with energies and dense output, the stick fraction (8192 samples of the dense
    output) and the phase lag (the velocity's crossings, 8 samples per solver step and
    refined on the dense output); each the quickest of 5."""
    from fdlab.excitation import Excitation
    from fdlab.friction import make_law
    from fdlab.scene import Scene
    from fdlab.simulation import periodic
    from fdlab.simulation.jit import smoothlaws

    params = SMOOTH_CASES[law][0]
    scene = Scene(m=M, law=make_law(law, **{"Fd" if law == "arctan" else "Fs": fr * F0}, **params),
                  excitation=Excitation.sine(F0=F0, w0=W0))
    rtol, method, tol = periodic.solver_settings(scene)
    integrate = smoothlaws.integrator(scene)
    full0 = periodic._start_state(scene, None)
    best: dict[str, float] = {}

    def timed(name, fn):
        t0 = _clock()
        out = fn()
        best[name] = min(best.get(name, math.inf), _clock() - t0)
        return out

    for _ in range(5):
        res, y0 = timed("shooting + Floquet", lambda: periodic._solve_from(
            scene, full0, tol, rtol, method, 40, True, integrate=integrate))
        sol = timed("final period + dense", lambda y0=y0: integrate(scene, 0.0, y0, scene.period, rtol, method,
                                                             energies=True, dense=True))
        segment = periodic.DenseSegment(0.0, scene.period, sol.sol, 2 + scene.law.n_states, sol.y[:, -1])
        timed("stick fraction", lambda seg=segment: seg.stuck_time(scene))
        whole = timed("whole solution", lambda: smoothlaws.periodic_solution(scene, full0, None, tol, 40,
                                                                             True, rtol))
        timed("phase lag", lambda sol=whole: sol.phase_lag)
    return best


def smooth_report(repeat: int, n_levels: int | None) -> None:
    """The smooth laws (issue 13 targets: arctan 100 levels, LuGre 20, >= 30x): today's
    path (``FDLAB_NO_JIT=1``: LSODA at rtol 1e-11) against the compiled Radau IIA (at its
    default, the law's ``solver_rtol``: 1e-10), ``energy_curve`` in process, CPU, the
    quickest of ``repeat``; the e_d error of both against the compiled Radau at rtol 1e-12
    (its own error estimated by the difference to 1e-11); the compiled curve at today's
    error (:func:`equal_error`); and what the parts of one solution cost."""
    from fdlab.simulation.jit import smoothlaws

    smoothlaws.load()
    print(f"{'case':<22} {'n':>4} {'today s':>9} {'compiled s':>11} {'ratio':>7} {'err today':>10} "
          f"{'err comp':>9} {'ref err':>8}")
    for law, (_, count) in SMOOTH_CASES.items():
        fr = levels(n_levels or count)
        _smooth_curve(law, fr[:2], True)  # load the kernels outside the timing
        ref, _ = _smooth_curve(law, fr, True, rtol=1e-12)
        ref11, _ = _smooth_curve(law, fr, True, rtol=1e-11)
        t_py = t_jit = math.inf
        for _ in range(max(1, repeat)):
            py, t = _smooth_curve(law, fr, False)
            t_py = min(t_py, t)
            jit, t = _smooth_curve(law, fr, True)
            t_jit = min(t_jit, t)
        e_ref = ref["e_d"].to_numpy()
        ok = bool(py["converged"].all() and jit["converged"].all() and ref["converged"].all())
        print(f"{law + ' e_d curve':<22} {fr.size:>4} {t_py:>9.3f} {t_jit:>11.4f} {t_py / t_jit:>7.1f} "
              f"{_e_d_error(py, e_ref):>10.1e} {_e_d_error(jit, e_ref):>9.1e} "
              f"{_e_d_error(ref11, e_ref):>8.1e}  (converged: {ok}; "
              f"methods {py['method'].iloc[0]} / {jit['method'].iloc[0]})", flush=True)
        equal_error(law, fr, e_ref, _e_d_error(py, e_ref), t_py, repeat)
    print()
    print("parts of one compiled solution (CPU ms, quickest of 5):")
    for law in SMOOTH_CASES:
        for f in (0.3, 0.8):
            costs = _smooth_costs(law, f)
            print(f"  {law} f_r={f}: " + ", ".join(f"{k} {1e3 * v:.2f}" for k, v in costs.items()),
                  flush=True)


def _e_d_error(table, e_ref: np.ndarray) -> float:
    """The largest |e_d - reference| of a curve table."""
    return float(np.max(np.abs(table["e_d"].to_numpy() - e_ref)))


#: the compiled rtols tried for the row at today's error, tightest first
EQUAL_ERROR_RTOLS = (1e-10, 3e-10, 1e-9, 3e-9, 1e-8)


def equal_error(law: str, fr: np.ndarray, e_ref: np.ndarray, err_today: float, t_today: float,
                repeat: int) -> None:
    """The issue's "at the same error": the compiled curve at an rtol whose e_d error
    (against the same reference) is no larger than today's, timed as the default row
    (quickest of ``repeat``). :data:`EQUAL_ERROR_RTOLS` are tried from the tightest and
    the search stops at the first that misses today's error (or does not converge): the
    row takes the loosest rtol of that unbroken run, so an rtol past a miss is never
    taken. Every rtol tried is printed with its error and CPU time (one run each). The
    compiled default (the law's ``solver_rtol``) stays as it is: this row answers how fast
    the compiled path is at today's accuracy, not what a user gets by default."""
    best = None
    for rtol in EQUAL_ERROR_RTOLS:
        table, t = _smooth_curve(law, fr, True, rtol=rtol)
        err = _e_d_error(table, e_ref)
        ok = bool(table["converged"].all()) and err <= err_today
        print(f"{'    compiled rtol ' + format(rtol, 'g'):<22} {fr.size:>4} {'':>9} {t:>11.4f} "
              f"{'':>7} {'':>10} {err:>9.1e}  ({'within' if ok else 'misses'} today's error"
              f"{'' if table['converged'].all() else '; not all converged'})", flush=True)
        if not ok:
            break
        best = (rtol, err, table["method"].iloc[0])
    if best is None:
        print(f"{'  at equal error':<22} the tightest compiled rtol tried, "
              f"{EQUAL_ERROR_RTOLS[0]:g}, already misses today's error {err_today:.1e}", flush=True)
        return
    rtol, err, method = best
    t = min(_smooth_curve(law, fr, True, rtol=rtol)[1] for _ in range(max(1, repeat)))
    print(f"{'  at equal error':<22} {fr.size:>4} {t_today:>9.3f} {t:>11.4f} {t_today / t:>7.1f} "
          f"{err_today:>10.1e} {err:>9.1e}           (compiled {method} at rtol {rtol:g}: from "
          f"{EQUAL_ERROR_RTOLS[0]:g} up, the loosest before the first miss)", flush=True)


def reference(case: Case) -> tuple[np.ndarray, str]:
    if case.law == "coulomb":
        return np.asarray(theory.coulomb_ed(case.fr)), "closed form"
    ref, _, _ = run_baseline(case, REFERENCE)
    return ref, f"baseline rtol={REFERENCE.rtol:g} steady={REFERENCE.steady:g}"


def _machine() -> str:
    import benchkit

    return benchkit.machine()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", type=int, default=None,
                    help="friction levels per curve for every case (default 200 for fig2, 100 for fig4a)")
    ap.add_argument("--vs", type=float, nargs="+", default=[0.001, 0.01, 0.1, 1.0],
                    help="Stribeck velocities [m/s] of the fig4a set")
    ap.add_argument("--only", choices=["fig2", "fig4a"], default=None, help="run one set only")
    ap.add_argument("--baseline-only", action="store_true", help="do not run fdlab's simulator")
    ap.add_argument("--clock", choices=["cpu", "wall"], default="cpu",
                    help="time source: this process's CPU time (default) or wall time")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each side, interleaved; the quickest of each is reported "
                         "(the same for both sides; default 3)")
    ap.add_argument("--compiled", action="store_true",
                    help="compiled kernels against the pure-Python reference (energy_curve in "
                         "process; Coulomb 2000 levels and the fig4a set, unless --levels), and "
                         "both baselines per level")
    ap.add_argument("--smooth", action="store_true",
                    help="the smooth laws (arctan 100 levels, LuGre 20, unless --levels): compiled "
                         "Radau IIA against today's pure-Python path, and the cost of each part "
                         "of one solution")
    ap.add_argument("--baseline-levels", type=int, default=10,
                    help="with --compiled: levels (spread over each case) on which both baselines "
                         "run, for their per-level time (default 10; 0: none)")
    ap.add_argument("--whole", action="store_true",
                    help="with --compiled: also the whole commands (fdlab curve, simulate, --help), "
                         "process start to exit")
    ap.add_argument("--save", action="store_true",
                    help="with --compiled: write the rows to docs/benchmarks/simulate.json "
                         "(scripts/benchmark_table.py puts them in the README)")
    ap.add_argument("--save-name", default="simulate",
                    help="with --save: the file's name, docs/benchmarks/NAME.json (default simulate)")
    ap.add_argument("--baseline-run", choices=["rest", "shoot"], default=None,
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.baseline_run:
        baseline_run(args.baseline_run, args.levels or 200)
        return 0
    global _clock
    _clock = _CLOCK[args.clock]
    print(f"times: {args.clock} seconds", file=sys.stderr)
    n2 = args.levels or 200
    n4 = args.levels or 100
    if args.smooth:
        smooth_report(args.repeat, args.levels)
        return 0
    if args.compiled:
        cases = [Case("coulomb e_d curve", "coulomb", {}, levels(args.levels or 2000), 1e-12)]
        cases += [Case(c.name, c.law, c.params, c.fr, 1e-9) for c in make_cases(n2, n4, args.vs)[1:]]
        if args.only == "fig2":
            cases = cases[:1]
        elif args.only == "fig4a":
            cases = cases[1:]
        print(f"kernels in process, CPU time, quickest of {args.repeat}; machine: "
              f"{_machine()}")
        rows = compiled_report(cases, args.repeat, args.baseline_levels)
        if args.whole:
            rows += whole_commands(args.repeat, args.levels or 2000, n2)
        if args.save:
            import benchkit

            cmd = "python scripts/bench_simulate.py " + " ".join(sys.argv[1:] if argv is None else argv)
            benchkit.save_rows(args.save_name, cmd, rows)
        return 0

    n2 = args.levels or 200
    n4 = args.levels or 100
    cases = make_cases(n2, n4, args.vs)
    if args.only == "fig2":
        cases = cases[:1]
    elif args.only == "fig4a":
        cases = cases[1:]

    rows = []
    for case in cases:
        key = "fig2" if case.law == "coulomb" else "fig4a"
        tol = BASELINE[key]
        print(f"[{case.name}] reference ...", file=sys.stderr, flush=True)
        ref, ref_name = reference(case)
        # both sides run --repeat times, interleaved, and keep their quickest run: a
        # burst of load on the shared machine then inflates neither side's number
        t_base = t_fd = t_fd1 = math.inf
        for k in range(max(1, args.repeat)):
            print(f"[{case.name}] baseline (run {k + 1}) ...", file=sys.stderr, flush=True)
            base, t, periods = run_baseline(case, tol)
            t_base = min(t_base, t)
            if not args.baseline_only:
                print(f"[{case.name}] fdlab (run {k + 1}) ...", file=sys.stderr, flush=True)
                fd, t, conv = run_fdlab(case, "curve")
                t_fd = min(t_fd, t)
                fd1, t, conv1 = run_fdlab(case, "solve")
                t_fd1 = min(t_fd1, t)
        err_base = float(np.max(np.abs(base - ref)))
        row = {"case": case.name, "n": case.fr.size, "bound": case.bound, "ref": ref_name,
               "t_base": t_base, "err_base": err_base, "periods": periods,
               "tol": f"rtol={tol.rtol:g} atol={tol.atol:g} steady={tol.steady:g}"}
        if not args.baseline_only:
            row.update(t_fd=t_fd, err_fd=float(np.max(np.abs(fd - ref))), conv=conv and conv1,
                       err_cross=float(np.max(np.abs(fd - base))), t_solve=t_fd1,
                       err_solve=float(np.max(np.abs(fd1 - ref))))
        rows.append(row)
        print(f"[{case.name}] baseline {t_base:.2f} s (error {err_base:.1e})"
              + (f", fdlab {row['t_fd']:.3f} s (error {row['err_fd']:.1e})" if "t_fd" in row else ""),
              file=sys.stderr, flush=True)

    print()
    print(f"{'case':<26} {'n':>4} {'bound':>7} {'baseline s':>11} {'err base':>9} "
          f"{'fdlab s':>9} {'err fdlab':>9} {'ratio':>8}  ok   {'per-level s':>11} {'err':>8} {'ratio':>6}")
    for r in rows:
        ok = r["err_base"] <= r["bound"]
        if "t_fd" in r:
            ratio = r["t_base"] / r["t_fd"]
            ok = ok and r["err_fd"] <= r["bound"] and r["err_solve"] <= r["bound"] and r["conv"]
            print(f"{r['case']:<26} {r['n']:>4} {r['bound']:>7.0e} {r['t_base']:>11.2f} "
                  f"{r['err_base']:>9.1e} {r['t_fd']:>9.3f} {r['err_fd']:>9.1e} {ratio:>8.1f}  "
                  f"{'yes' if ok else 'NO':<4} {r['t_solve']:>11.3f} {r['err_solve']:>8.1e} "
                  f"{r['t_base'] / r['t_solve']:>6.1f}")
        else:
            print(f"{r['case']:<26} {r['n']:>4} {r['bound']:>7.0e} {r['t_base']:>11.2f} "
                  f"{r['err_base']:>9.1e} {'-':>9} {'-':>9} {'-':>8}  {'yes' if ok else 'NO'}")
    if any("t_fd" in r for r in rows):
        for key, target in (("coulomb", 100.0), ("stribeck", 20.0)):
            sel = [r for r in rows if key in r["case"].lower() and "t_fd" in r]
            if sel:
                tb = sum(r["t_base"] for r in sel)
                tf = sum(r["t_fd"] for r in sel)
                ts = sum(r["t_solve"] for r in sel)
                print(f"total {key:<9}: baseline {tb:.2f} s, fdlab curve {tf:.3f} s, ratio {tb / tf:.1f} "
                      f"(target >= {target:g}); one solve per level {ts:.3f} s, ratio {tb / ts:.1f}")
    print()
    for r in rows:
        print(f"{r['case']}: reference = {r['ref']}; baseline {r['tol']}, {r['periods']} periods in all"
              + (f"; |fdlab - baseline| max {r['err_cross']:.1e}, all converged: {r['conv']}"
                 if "t_fd" in r else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
