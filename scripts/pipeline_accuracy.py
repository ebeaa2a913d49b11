"""Accuracy of the measurement pipeline against ground truth (issue 6, part 1, last item).

Synthetic records with a known answer: the free mass with Coulomb friction under a sine
(Fig. 1b), ``m = 1 kg``, 13 Hz (the paper's lowest frequency), ``Fs = 1 N``, whose
periodic solution is fdlab's simulator (checked against the closed form: its e_d is
fdlab.theory's to ~1e-15) and whose truth is the closed form itself:
``E_d = e_d(f_r) F0^2 / (m w0^2)`` (Eqs. 7, 10), ``F0``, and ``f_r = Fs / F0``.

Each record is sampled at the sample rate under test with a random trigger phase, passed
through ``fdlab.synth.acquisition.acquire`` (white noise of the stated level, relative to
each channel's amplitude, and a 16-bit converter over 1.25 times the peak) and processed
by ``fdlab.processing.record.process_arrays`` with the stated periods per block; records
are 2 blocks + 1 period long (not limited to a SigLab frame). ``f_r`` comes from the
threshold of a sweep (``fdlab.processing.threshold.find_threshold``, Eq. 21) over 15 levels
of F0 with f_r from 0.3 to 0.9 (steps of 0.04 in f_r, as a measured sweep would).

Measured per configuration: the worst relative error of E_d and F0 over the levels
f_r = 0.3, 0.45 (continuous sliding) and 0.7 (stick-slip), the relative error of the
friction force from the threshold (``f_r`` of every record scales with it, Eq. 21), and
the processing time per record (median).

    python scripts/pipeline_accuracy.py [--quick] [--out reports/pipeline_accuracy]

Writes ``pipeline_accuracy.csv``, ``pipeline_accuracy.md`` and ``pipeline_accuracy.png``
atomically.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from fdlab import theory
from fdlab.atomic import atomic_path, write_text_atomic
from fdlab.excitation import Excitation
from fdlab.friction import Coulomb
from fdlab.processing.record import ProcessParams, process_arrays
from fdlab.processing.threshold import find_threshold
from fdlab.scene import Scene
from fdlab.simulation import find_periodic_solution
from fdlab.synth.acquisition import Sensor, acquire

M, F_HZ, FS = 1.0, 13.0, 1.0
W0 = 2 * np.pi * F_HZ
#: SigLab rates 51200 / d
RATES = {"full": (512.0, 1280.0, 2560.0, 5120.0, 12800.0), "quick": (512.0, 2560.0, 12800.0)}
PPB = {"full": (1, 5, 10, 25), "quick": (1, 5, 25)}
NOISE = {"full": (0.0, 1e-4, 1e-3, 1e-2), "quick": (0.0, 1e-3, 1e-2)}
LEVELS = (0.3, 0.45, 0.7)
SWEEP = np.round(np.arange(0.30, 0.90 + 1e-9, 0.04), 4)
UNITS = {"force": "N", "acceleration": "m/s^2", "velocity": "m/s", "displacement": "m"}


def solutions(levels) -> dict[float, object]:
    out = {}
    for fr in levels:
        F0 = FS / fr
        scene = Scene(m=M, law=Coulomb(Fs=FS), excitation=Excitation.sine(F0, W0))
        out[fr] = find_periodic_solution(scene)
    return out


def record(sol, rate: float, ppb: int, noise: float, rng: np.random.Generator,
           periods: float | None = None) -> dict:
    """Sampled, noisy, quantised record of a periodic solution (SI arrays): ``periods``
    periods (default two blocks and one period)."""
    n = int(np.ceil((2 * ppb + 1 if periods is None else periods) * rate / F_HZ))
    t = rng.uniform(0, sol.period) + np.arange(n) / rate
    s = sol.sample(t)
    clean = {"force": s["force"], "acceleration": s["a"], "velocity": s["v"], "displacement": s["x"] - s["x"].mean()}
    sensors = []
    for i, (role, sig) in enumerate(clean.items()):
        amp = float(np.max(np.abs(sig))) or 1.0
        sensors.append(Sensor(role=role, label=role, unit=UNITS[role], sensitivity=amp / 8.0,
                              vrng=10.0, noise=noise * amp, number=i + 1))
    chans = acquire(clean, t, sensors, 50.0, rng)
    return {c.sensor.role: c.volts * c.sensor.si_per_volt for c in chans} | {"t0": float(t[0])}


def process(rec: dict, rate: float, ppb: int):
    t = time.perf_counter()
    res = process_arrays(rec["force"], rec["acceleration"], rec["velocity"], rec["displacement"],
                         rate, rec["t0"], F_HZ, M, ProcessParams(periods_per_block=ppb))
    return res.row, time.perf_counter() - t


def run(mode: str, seed: int, log) -> pd.DataFrame:
    sols = solutions(sorted(set(LEVELS) | set(SWEEP.tolist())))
    rows = []
    for rate in RATES[mode]:
        for ppb in PPB[mode]:
            for noise in NOISE[mode]:
                rng = np.random.default_rng([seed, int(rate), ppb, int(noise * 1e6)])
                errs_E, errs_F, times = [], [], []
                for fr in LEVELS:
                    row, dt = process(record(sols[fr], rate, ppb, noise, rng), rate, ppb)
                    times.append(dt)
                    F0 = FS / fr
                    E_true = float(theory.coulomb_ed(fr)) * F0**2 / (M * W0**2)
                    errs_E.append(abs(row["Ed_J"] / E_true - 1) if row["status"] == "ok" else np.nan)
                    errs_F.append(abs(row["F0_N"] / F0 - 1) if row["status"] == "ok" else np.nan)
                sweep_rows = []
                for fr in SWEEP:
                    row, dt = process(record(sols[float(fr)], rate, ppb, noise, rng), rate, ppb)
                    times.append(dt)
                    if row["status"] == "ok":
                        sweep_rows.append(row)
                thr = find_threshold([r["F0_N"] for r in sweep_rows], [r["regime"] for r in sweep_rows],
                                     [r["stick_fraction"] for r in sweep_rows],
                                     [r["regime_confidence"] for r in sweep_rows],
                                     stick_se=[r["stick_fraction_se"] for r in sweep_rows],
                                     stick_estimate=[r["stick_estimate"] for r in sweep_rows]
                                     ) if sweep_rows else None
                fr_err = abs(thr.friction_N / FS - 1) if thr is not None and thr.scaled else np.nan
                rows.append({"sample_rate_hz": rate, "samples_per_period": rate / F_HZ,
                             "periods_per_block": ppb, "noise_rel": noise,
                             "err_E_d": float(np.nanmax(errs_E)) if np.isfinite(errs_E).any() else np.nan,
                             "err_F0": float(np.nanmax(errs_F)) if np.isfinite(errs_F).any() else np.nan,
                             "err_f_r": fr_err, "threshold_method": thr.method if thr else "no records",
                             "time_per_record_s": statistics.median(times)})
                log(f"rate {rate:g} ppb {ppb} noise {noise:g}: E_d {rows[-1]['err_E_d']:.1e} "
                    f"F0 {rows[-1]['err_F0']:.1e} f_r {fr_err:.1e}")
    return pd.DataFrame(rows)


def plot(df: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    for ax, col in zip(axes[:3], ("err_E_d", "err_F0", "err_f_r"), strict=True):
        for (ppb, noise), g in df.groupby(["periods_per_block", "noise_rel"]):
            ax.loglog(g["sample_rate_hz"], np.maximum(g[col], 1e-12), "o-", ms=3, label=f"ppb {ppb}, noise {noise:g}")
        ax.set_xlabel("sample rate [Hz] (13 Hz excitation)")
        ax.set_ylabel(f"relative {col[4:]} error")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=5, ncol=2)
    for ppb, g in df.groupby("periods_per_block"):
        g = g.groupby("sample_rate_hz")["time_per_record_s"].median()
        axes[3].loglog(g.index, g.values, "o-", label=f"ppb {ppb}")
    axes[3].set_xlabel("sample rate [Hz]")
    axes[3].set_ylabel("processing time per record [s]")
    axes[3].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


#: true stick fractions of the detection test (the Coulomb curve inverted for f_r), and
#: the f_r of continuous records just above the threshold (Eq. 6: 0.53703)
STICKS = (0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.02, 0.05)
CONTINUOUS_FR = (0.5368, 0.5360, 0.5340, 0.5300, 0.5000)
DET_RATES = {"full": (512.0, 1280.0, 2560.0, 5120.0, 12800.0), "quick": (1280.0, 2560.0, 5120.0)}
DET_NOISE = {"full": (1e-3, 3e-3, 1e-2), "quick": (3e-3, 1e-2)}
DET_SEEDS = {"full": 4, "quick": 2}
#: one block of the paper's 25 periods per record (and one period for the alignment)
DET_PPB = 25


def detection(mode: str, seed: int, log) -> pd.DataFrame:
    """Regime and stick fraction of records of known stick fraction, per sample rate and
    noise: one row per record."""
    from fdlab.processing.threshold import _coulomb_stick_inverse

    s_tab, f_tab = _coulomb_stick_inverse()
    levels = [(float(np.interp(s, s_tab, f_tab)), s) for s in STICKS]
    levels += [(fr, 0.0) for fr in CONTINUOUS_FR]
    sols = solutions([fr for fr, _ in levels])
    rows = []
    for rate in DET_RATES[mode]:
        for noise in DET_NOISE[mode]:
            rng = np.random.default_rng([seed, int(rate), int(noise * 1e6), 12])
            for fr, _ in levels:
                true_s = float(sols[fr].stick_fraction)
                for _ in range(DET_SEEDS[mode]):
                    rec = record(sols[fr], rate, DET_PPB, noise, rng, periods=DET_PPB + 1)
                    row, dt = process(rec, rate, DET_PPB)
                    rows.append({"sample_rate_hz": rate, "samples_per_period": rate / F_HZ,
                                 "noise_rel": noise, "f_r": fr, "true_stick": true_s,
                                 "regime": row["regime"], "stick_fraction": row["stick_fraction"],
                                 "stick_se": row["stick_fraction_se"],
                                 "time_per_record_s": dt})
            g = [r for r in rows if r["sample_rate_hz"] == rate and r["noise_rel"] == noise]
            log(f"detection rate {rate:g} noise {noise:g}: floor "
                f"{100 * detection_floor(pd.DataFrame(g)):.2f} %")
    return pd.DataFrame(rows)


def detection_floor(g: pd.DataFrame) -> float:
    """Smallest tested true stick fraction from which every record is ``stick-slip``
    (NaN when even the largest is missed, or when a continuous record is not
    ``continuous``)."""
    if (g.loc[g["true_stick"] == 0, "regime"] != "continuous").any():
        return float("nan")
    floor = float("nan")
    for s in sorted(g.loc[g["true_stick"] > 0, "true_stick"].unique(), reverse=True):
        if (g.loc[g["true_stick"] == s, "regime"] == "stick-slip").all():
            floor = s
        else:
            break
    return floor


def detection_summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per sample rate and noise: the floor, the share of continuous records called
    continuous, the worst stick-fraction error at >= 0.5 % and the largest record s.e."""
    out = []
    for (rate, noise), g in df.groupby(["sample_rate_hz", "noise_rel"]):
        cont = g[g["true_stick"] == 0]
        big = g[g["true_stick"] >= 0.005]
        out.append({"sample_rate_hz": rate, "samples_per_period": rate / F_HZ,
                    "noise_rel": noise, "floor": detection_floor(g),
                    "continuous_ok": float((cont["regime"] == "continuous").mean()),
                    "undecided": int((g["regime"] == "undecided").sum()),
                    "max_err_ge_half_pct": float((big["stick_fraction"] - big["true_stick"]).abs().max()),
                    "max_se": float(g["stick_se"].max())})
    return pd.DataFrame(out)


def plot_detection(summary: pd.DataFrame, path: Path) -> None:
    """Detection floor against samples per period, one line per noise level."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.2, 3.6))
    ax = fig.add_subplot()
    for noise, g in summary.groupby("noise_rel"):
        g = g.sort_values("samples_per_period")
        ax.semilogx(g["samples_per_period"], 100 * g["floor"], "o-",
                    label=f"noise {100 * noise:g} % of each channel's peak")
    ax.axhline(0.5, color="0.5", ls="--", lw=0.8, label="issue 12 target: 0.5 %")
    ax.set_xlabel("samples per period (13 Hz)")
    ax.set_ylabel("detection floor: true stick fraction [%]")
    ax.set_title("Smallest stick seen in every record (Coulomb, 25 periods)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.14, bottom=0.14, right=0.97, top=0.9)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def detection_markdown(summary: pd.DataFrame) -> list[str]:
    md = ["# Stick detection floor (Coulomb free mass, 13 Hz, 25 periods, 16 bit)", "",
          "| samples/period | noise | floor (true stick) | continuous called continuous "
          "| undecided | worst stick error at >= 0.5 % | largest s.e. |",
          "|---|---|---|---|---|---|---|"]
    for r in summary.itertuples():
        floor = "-" if not np.isfinite(r.floor) else f"{100 * r.floor:.2f} %"
        md.append(f"| {r.samples_per_period:.0f} | {100 * r.noise_rel:g} % | {floor} | "
                  f"{100 * r.continuous_ok:.0f} % | {r.undecided} | "
                  f"{100 * r.max_err_ge_half_pct:.2f} % | {100 * r.max_se:.2f} % |")
    return md


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="reports/pipeline_accuracy")
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--part", choices=("all", "accuracy", "detection"), default="all",
                    help="the accuracy grid, the stick-detection floor, or both")
    ap.add_argument("--docs", default=None,
                    help="also write the detection-floor figure here (e.g. docs)")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    log = (lambda m: None) if a.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    out = Path(a.out)
    if a.part in ("all", "detection"):
        det = detection("quick" if a.quick else "full", a.seed, log)
        summary = detection_summary(det)
        with atomic_path(out / "detection.csv") as tmp:
            det.to_csv(tmp, index=False, float_format="%.6g")
        md = detection_markdown(summary)
        write_text_atomic(out / "detection.md", "\n".join(md) + "\n")
        plot_detection(summary, out / "detection_floor.png")
        if a.docs:
            plot_detection(summary, Path(a.docs) / "detection_floor.png")
        print("\n".join(md))
    if a.part == "detection":
        print(f"wrote {out}/ in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        return 0
    df = run("quick" if a.quick else "full", a.seed,
             log)
    with atomic_path(out / "pipeline_accuracy.csv") as tmp:
        df.to_csv(tmp, index=False, float_format="%.6g")
    md = ["# Pipeline accuracy (Coulomb free mass, 13 Hz, truth from the closed form)", "",
          "| sample rate [Hz] | periods/block | noise | E_d rel. error | F0 rel. error | f_r rel. error | time/record [s] |",
          "|---|---|---|---|---|---|---|"]
    md += [f"| {r.sample_rate_hz:g} | {r.periods_per_block} | {r.noise_rel:g} | {r.err_E_d:.1e} | "
           f"{r.err_F0:.1e} | {r.err_f_r:.1e} | {r.time_per_record_s:.4f} |" for r in df.itertuples()]
    write_text_atomic(out / "pipeline_accuracy.md", "\n".join(md) + "\n")
    plot(df, out / "pipeline_accuracy.png")
    print("\n".join(md))
    print(f"wrote {out}/ in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
