"""Extreme-case report (issue 6, part 2): the wide grid behind tests/test_extreme_cases.py.

Every case runs ``find_periodic_solution`` under a wall-clock guard (a case that gives
no result within ``--guard`` seconds is reported as a hang) and is judged against a
reference with a stated tolerance:

* ``closed form``: fdlab.theory (Coulomb, Fs > Fd), tolerance 1e-12 relative (+1e-15);
* ``Fs>Fd limit`` / ``gamma=1 limit``: Stribeck with v_s -> 0 or v_s -> inf, tolerance
  100 v_s/v0 resp. 0.4 v0/v_s (the measured rates, see the tests);
* ``Coulomb limit``: regularised laws against the set-valued law, tolerance 10 eta/v0
  (viscous, eta <= 1e-3 v0), 2/sqrt(eps v0) (arctan, eps >= 1e3/v0), 5e-3 (switch,
  alpha eta < F0 - Fd); looser parameters are listed as ``bias (reported)``;
* ``creep``: switch with alpha eta >= F0 - Fd, the quasi-static creep formula, 1e-2 rel;
* ``rescaled``: the same normalised problem at m = w0 = F0 = 1, tolerance 1e-9;
* ``tighter run``: the same scene at rtol 1e-13, tolerance 1e-9;
* ``energy balance``: W_in = E_d + E_damper to 1e-9 of W_in (spring scenes).

A result is ``ok`` (finite, converged, within tolerance), ``off`` (finite but outside the
tolerance: a wrong answer), ``not converged`` (flagged by fdlab), ``error`` (an
FdlabError: a clear refusal), ``crash`` (any other exception), ``nan`` or ``hang``.

    python scripts/extreme_cases.py [--out reports/extreme_cases] [--guard 120]

Writes ``extreme_cases.csv`` and ``extreme_cases.md`` atomically.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd

from fdlab import theory
from fdlab.atomic import atomic_path, write_text_atomic
from fdlab.errors import FdlabError
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb
from fdlab.scene import Scene, build_law, paper_scene
from fdlab.simulation import find_periodic_solution

F_STAR = theory.THRESHOLD


def scaled_scene(law: str, fr: float, m: float, w0: float, F0: float, **norm) -> Scene:
    """The normalised problem at m, w0, F0 (velocities in v0, eps in 1/v0, d and alpha in m w0)."""
    v0 = F0 / (m * w0)
    si = {k: (v * v0 if k in ("eta", "vs") else v / v0 if k == "eps" else
              v * m * w0 if k in ("d", "alpha") else v) for k, v in norm.items()}
    return Scene(m=m, law=build_law({"law": law, "fr": fr, **si}, F0), excitation=Excitation.sine(F0, w0))


def creep_ed(fr: float, alpha: float) -> float:
    t1 = math.asin(fr)
    return (2 / alpha) * ((math.pi - 2 * t1) / 2 + math.sin(2 * t1) / 2 - 2 * fr * math.cos(t1))


def cases():
    """(group, label, scene factory, reference kind, reference value or callable, tolerance)."""
    out = []
    for fr in (1e-6, 1e-4, 0.01, 0.1, 0.3, F_STAR - 1e-9, F_STAR, F_STAR + 1e-9, 0.7, 0.9, 0.99,
               0.999999, 1.0, 1.0 + 1e-9, 1.5, 1e3):
        ref = float(theory.coulomb_ed(fr))
        out.append(("f_r", f"coulomb f_r={fr:.10g}", lambda fr=fr: paper_scene("coulomb", fr),
                    "closed form", ref, 1e-12 * ref + 1e-15))
    for g in (0.05, 0.1, 0.3, 0.64, 1.0):
        for fr in (0.3, 0.6, 0.9, 0.99):
            ref = float(theory.coulomb_ed(fr, gamma=g))
            out.append(("gamma", f"coulomb gamma={g} f_r={fr}", lambda fr=fr, g=g: paper_scene("coulomb", fr, gamma=g),
                        "closed form", ref, 1e-12 * ref + 1e-15))
    for vs in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 1e2, 1e3):
        for g, fr in ((0.7, 0.45), (0.7, 0.7), (0.05, 0.9)):
            if vs <= 1e-4:
                kind, ref, tol = "Fs>Fd limit", float(theory.coulomb_ed(fr, gamma=g)), 100 * vs
            elif vs >= 1e2:
                kind, ref, tol = "gamma=1 limit", float(theory.coulomb_ed(fr)), 0.4 / vs * (1 - g) / 0.3
            else:
                kind, ref, tol = "tighter run", None, 1e-9
            out.append(("v_s", f"stribeck gamma={g} v_s={vs:g} f_r={fr}",
                        lambda fr=fr, g=g, vs=vs: paper_scene("stribeck", fr, gamma=g, vs=vs), kind, ref, tol))
    for d in (1e-3, 0.1, 1.0, 10.0, 100.0):
        for fr in (0.45, 0.8):
            out.append(("d", f"stribeck-viscous d={d:g} f_r={fr}",
                        lambda fr=fr, d=d: paper_scene("stribeck-viscous", fr, gamma=0.7, vs=0.01, d=d),
                        "tighter run", None, 1e-9))
    for e in range(0, 7):
        for fr in (0.45, 0.7):
            ref = float(theory.coulomb_ed(fr))
            # loose parameters (eta > 1e-3 v0, eps < 1e3 / v0) are a different model, not
            # an approximation (Fig. 3): their bias is reported without a tolerance
            kind = "Coulomb limit" if e >= 3 else "bias (reported)"
            out.append(("eta", f"viscous eta={10.0**-e:g} v0 f_r={fr}",
                        lambda fr=fr, e=e: paper_scene("viscous", fr, eta=10.0**-e), kind, ref,
                        10 * 10.0**-e if e >= 3 else math.inf))
            out.append(("eps", f"arctan eps={10.0**e:g}/v0 f_r={fr}",
                        lambda fr=fr, e=e: paper_scene("arctan", fr, eps=10.0**e), kind, ref,
                        2 / math.sqrt(10.0**e) if e >= 3 else math.inf))
    for a in (1e-3, 1e-2, 1e-1, 1.0, 10.0, 1e2, 1e3, 1e4):
        fr = 0.45
        if a * 1e-3 < 1 - fr:
            kind, ref, tol = "Coulomb limit", float(theory.coulomb_ed(fr)), 5e-3
        else:
            kind, ref, tol = "creep", creep_ed(fr, a), 1e-2 * creep_ed(fr, a)
        out.append(("alpha", f"switch alpha={a:g} eta=1e-3 f_r={fr}",
                    lambda a=a, fr=fr: paper_scene("switch", fr, eta=1e-3, alpha=a), kind, ref, tol))
    # short slips near full stick after a frozen stick state (a solver whose step grows
    # there jumps over the slip: e_d = 0); bias ~2 eta/v0, so 5e-3 at eta = 1e-3 as above
    # and 1e-5 at eta = 1e-6
    for eta, tol in ((1e-3, 5e-3), (1e-6, 1e-5)):
        for fr in (0.85, 0.95, 0.98, 0.99):
            out.append(("alpha", f"switch alpha=10 eta={eta:g} f_r={fr}",
                        lambda fr=fr, eta=eta: paper_scene("switch", fr, eta=eta, alpha=10.0),
                        "Coulomb limit", float(theory.coulomb_ed(fr)), tol))
    for m in (1e-3, 1.0, 1e3):
        for w0 in (1e-1, 1.0, 1e4):
            for F0 in (1.0, 1e-2):
                ref = float(theory.coulomb_ed(0.45))
                out.append(("scale", f"coulomb m={m:g} w0={w0:g} F0={F0:g}",
                            lambda m=m, w0=w0, F0=F0: scaled_scene("coulomb", 0.45, m, w0, F0),
                            "closed form", ref, 1e-11 * ref))
                out.append(("scale", f"stribeck-viscous m={m:g} w0={w0:g} F0={F0:g} (v0={F0 / (m * w0):.0e})",
                            lambda m=m, w0=w0, F0=F0: scaled_scene("stribeck-viscous", 0.45, m, w0, F0,
                                                                   gamma=0.7, vs=0.01, d=0.1),
                            "rescaled", lambda: scaled_scene("stribeck-viscous", 0.45, 1.0, 1.0, 1.0,
                                                             gamma=0.7, vs=0.01, d=0.1), 1e-9))
    for r in (0.0, 0.3, 0.6, 0.9, 0.99, 0.999):
        for fr in (0.2, 0.7, 1.2):
            out.append(("spring", f"coulomb spring w_n/w0={r} f_r={fr}",
                        lambda r=r, fr=fr: Scene(m=1.0, law=Coulomb(Fs=fr), excitation=Excitation.sine(1, 1),
                                                 k=r * r or None),
                        "energy balance", None, 1e-9))
    out.append(("spring", "coulomb at undamped resonance w_n = w0",
                lambda: Scene(m=1.0, law=Coulomb(Fs=0.3), excitation=Excitation.sine(1, 1), k=1.0),
                "energy balance", None, 1e-9))
    out.append(("spring", "coulomb at resonance with c = 0.02",
                lambda: Scene(m=1.0, law=Coulomb(Fs=0.3), excitation=Excitation.sine(1, 1), k=1.0, c=0.02),
                "energy balance", None, 1e-9))
    return out


def guarded(fn, seconds: float):
    box: dict = {}

    def work():
        try:
            box["out"] = fn()
        except BaseException as exc:
            box["exc"] = exc

    th = threading.Thread(target=work, daemon=True)
    th.start()
    th.join(seconds)
    if th.is_alive():
        return "hang", None
    if "exc" in box:
        return "exc", box["exc"]
    return "ok", box["out"]


def run_case(case, guard: float) -> dict:
    group, label, make, kind, ref, tol = case
    row = {"group": group, "case": label, "reference": kind, "tolerance": tol}
    t = time.perf_counter()
    try:
        scene = make()
    except FdlabError as exc:
        return {**row, "status": "error", "message": str(exc)[:160], "time_s": 0.0}
    st, out = guarded(lambda: find_periodic_solution(scene), guard)
    row["time_s"] = time.perf_counter() - t
    if st == "hang":
        return {**row, "status": "hang", "message": f"no result in {guard:g} s"}
    if st == "exc":
        status = "error" if isinstance(out, FdlabError) else "crash"
        return {**row, "status": status, "message": f"{type(out).__name__}: {out}"[:160]}
    sol = out
    row.update(e_d=sol.e_d, regime=sol.regime, stick_fraction=sol.stick_fraction,
               converged=sol.converged, residual=sol.residual, energy_mismatch=sol.energy_mismatch,
               message=sol.message)
    if not (np.isfinite(sol.e_d) and np.all(np.isfinite(sol.state0))):
        return {**row, "status": "nan"}
    if kind == "tighter run":
        ref = find_periodic_solution(scene, rtol=1e-13).e_d
    elif kind == "rescaled":
        ref = find_periodic_solution(ref()).e_d
    if kind == "energy balance":
        err = abs(sol.energy_mismatch)
    else:
        err = abs(sol.e_d - ref)
        row["e_d_ref"] = ref
    row["error"] = err
    row["status"] = "not converged" if not sol.converged else ("ok" if err <= tol else "off")
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="reports/extreme_cases", help="output folder")
    ap.add_argument("--guard", type=float, default=120.0, help="hang guard per case [s]")
    ap.add_argument("--groups", default="", help="comma-separated subset of the groups")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    groups = {g for g in a.groups.split(",") if g}
    rows = []
    for case in cases():
        if groups and case[0] not in groups:
            continue
        row = run_case(case, a.guard)
        rows.append(row)
        if not a.quiet:
            print(f"{row['status']:>13}  {row['case']}  err={row.get('error', float('nan')):.2e} "
                  f"tol={row['tolerance']:.1e}  {row['time_s']:.2f} s", file=sys.stderr, flush=True)
    df = pd.DataFrame(rows)
    out = Path(a.out)
    with atomic_path(out / "extreme_cases.csv") as tmp:
        df.to_csv(tmp, index=False, float_format="%.17g")
    lines = ["# Extreme cases", "", "| group | case | status | e_d | reference | error | tolerance | time [s] | note |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        note = "" if r["status"] == "ok" else str(r.get("message", ""))[:80]
        lines.append(f"| {r['group']} | {r['case']} | {r['status']} | {r.get('e_d', float('nan')):.10g} | "
                     f"{r['reference']} | {r.get('error', float('nan')):.1e} | {r['tolerance']:.1e} | "
                     f"{r['time_s']:.2f} | {note} |")
    counts = df["status"].value_counts().to_dict()
    lines += ["", "Status counts: " + ", ".join(f"{k} {v}" for k, v in counts.items())]
    write_text_atomic(out / "extreme_cases.md", "\n".join(lines) + "\n")
    print("\n".join(lines[-1:]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
