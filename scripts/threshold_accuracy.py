"""Regime, stick fraction and threshold of a processed synthetic campaign against its truth.

The campaign folder written by ``fdlab synth`` holds ``truth.csv`` (each record's true
regime and stick fraction, from the simulator) and ``synth.json`` (the scene); the
processed folder holds ``records.csv`` and ``threshold.json``. The true threshold of
each series and frequency is found independently, by bisection on the drive level with
the simulator's regime (:func:`fdlab.synth.truth.threshold_drive`, the drive level where
the stick fraction reaches 0), between the sweep's last sticking and first sliding level.

Prints (and writes with ``--out``) three tables: the regime called per band of true
stick fraction, the stick-fraction error per band, and per sweep the threshold against
the truth (error, whether the interval holds it, whether the estimate lies in the
bracket).

Only records whose truth is an exact rest (``stick_definition`` = ``rest``: Coulomb and
Stribeck) are scored. A smooth law (LuGre, arctan, ...) never rests, and its true stick
fraction is the simulator's convention (``|v| <= 1 % v0``, ``|a| <= 1 % F0/m``): its
records and sweeps are listed apart, measured beside that convention, and left out of
the error summaries.

    python scripts/threshold_accuracy.py CAMPAIGN RESULTS [--out DIR]

e.g. ``fdlab synth synthetic/threshold_fine.toml -o fine && fdlab ingest fine -o fine.h5
&& fdlab process fine.h5 --no-plots -o fine.results`` then
``python scripts/threshold_accuracy.py fine fine.results``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from fdlab.atomic import write_text_atomic
from fdlab.synth.scene_file import parse_scene
from fdlab.synth.truth import REST, threshold_drive
from fdlab.tomlfile import parse_toml

#: bands of the true stick fraction (lower edges; 0 alone is continuous sliding)
BANDS = (0.0, 1e-9, 0.0025, 0.005, 0.01, 0.02, 0.05, 0.1, 1.01)
BAND_NAMES = ("0 (continuous)", "0-0.25 %", "0.25-0.5 %", "0.5-1 %", "1-2 %", "2-5 %",
              "5-10 %", ">= 10 %")


def band_of(s: float) -> str:
    if s == 0:
        return BAND_NAMES[0]
    k = int(np.searchsorted(BANDS, s, side="right")) - 1
    return BAND_NAMES[min(max(k, 1), len(BAND_NAMES) - 1)]


def is_rest(truth: pd.DataFrame) -> pd.Series:
    """Rows whose true stick fraction is an exact rest (a campaign written before the
    ``stick_definition`` column: every row, as then only set-valued truths were scored)."""
    if "stick_definition" not in truth:
        return pd.Series(True, index=truth.index)
    return truth["stick_definition"] == REST


def creeping_table(truth: pd.DataFrame, rec: pd.DataFrame) -> list[str]:
    """The records of smooth laws: measured regime and stick fraction beside the
    simulator's convention (not scored)."""
    t = truth[~is_rest(truth)]
    if not len(t):
        return []
    df = rec.merge(t[["file", "law", "stick_fraction", "regime", "stick_definition"]], on="file",
                   suffixes=("", "_true"))
    md = ["", f"Smooth laws, not scored ({len(df)} records; their truth is a "
          f"{t['stick_definition'].iloc[0]}):", "",
          "| record | law | regime | convention's regime | stick fraction | convention's |",
          "|---|---|---|---|---|---|"]
    for _, r in df[(df["stick_fraction"] > 0) | (df["stick_fraction_true"] > 0)
                   | (df["regime"] != df["regime_true"])].iterrows():
        md.append(f"| {r['file']} | {r['law']} | {r['regime']} | {r['regime_true']} | "
                  f"{100 * r['stick_fraction']:.2f} % | {100 * r['stick_fraction_true']:.2f} % |")
    same = int((df["regime"] == df["regime_true"]).sum())
    md.append("")
    md.append(f"Regime as the convention's in {same} of {len(df)} records.")
    return md


def record_tables(truth: pd.DataFrame, rec: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    df = rec.merge(truth.loc[is_rest(truth), ["file", "stick_fraction", "regime"]], on="file",
                   suffixes=("", "_true"))
    df = df[df["status"] == "ok"].copy()
    df["band"] = [band_of(s) for s in df["stick_fraction_true"]]
    df["err"] = df["stick_fraction"] - df["stick_fraction_true"]
    md = ["| true stick fraction | records | stick-slip | continuous | undecided | stick | "
          "max abs stick error | mean stick error |", "|---|---|---|---|---|---|---|---|"]
    if not len(df):
        md = ["No record whose truth is an exact rest."]
    for name in BAND_NAMES:
        g = df[df["band"] == name]
        if not len(g):
            continue
        c = g["regime"].value_counts()
        md.append(f"| {name} | {len(g)} | {c.get('stick-slip', 0)} | {c.get('continuous', 0)} | "
                  f"{c.get('undecided', 0)} | {c.get('stick', 0)} | "
                  f"{100 * g['err'].abs().max():.3f} % | {100 * g['err'].mean():+.3f} % |")
    contradict = df[((df["regime"] == "continuous") & (df["stick_fraction"] != 0))
                    | ((df["regime"] == "stick-slip") & ~(df["stick_fraction"] > 0))]
    md.append("")
    md.append(f"Records whose regime and stick fraction contradict each other: {len(contradict)}.")
    return df, md + creeping_table(truth, rec)


def threshold_table(campaign: Path, summary: dict, truth: pd.DataFrame) -> list[str]:
    prov = json.loads((campaign / "synth.json").read_text())
    path = campaign / prov["scene_file"]
    scene = parse_scene(parse_toml(prov["scene_text"], path), path)
    laws = {s.name: s.law for s in scene.series}
    true_thr: dict[tuple[str, float], dict] = {}
    md = ["| sweep | true F0\\|thr (N) | F0\\|thr (N) | error | interval (N) | holds truth "
          "| in bracket | method |", "|---|---|---|---|---|---|---|---|"]
    errs = []
    rest = is_rest(truth)
    for sw in summary["sweeps"]:
        key = (sw["series"], float(sw["excitation_hz"]))
        t = truth[(truth["series"] == key[0]) & (truth["excitation_hz"] == key[1])]
        scored = bool(rest[t.index].all())
        if key not in true_thr:
            stick = t.loc[t["stick_fraction"] > 0, "drive_v"].max()
            slide = t.loc[(t["stick_fraction"] == 0) & (t["drive_v"] > stick), "drive_v"].min()
            true_thr[key] = threshold_drive(scene.rig, laws[key[0]], key[1], stick, slide)
        tr = true_thr[key]
        if sw.get("F0_threshold_N") is None:  # a sweep without a transition: no estimate
            md.append(f"| {sw['series']} {sw['excitation_hz']:g} Hz {sw['direction']} | "
                      f"{tr['F0_N']:.5f} | - | - | - | - | - | {sw['status']} |")
            continue
        est = sw["F0_threshold_N"]
        lo, hi = sw.get("F0_threshold_lo_N", np.nan), sw.get("F0_threshold_hi_N", np.nan)
        err = est / tr["F0_N"] - 1
        if scored:
            errs.append(err)
        md.append(f"| {sw['series']} {sw['excitation_hz']:g} Hz {sw['direction']}"
                  f"{'' if scored else ' (smooth law: convention, not scored)'} | "
                  f"{tr['F0_N']:.5f} | {est:.5f} | {100 * err:+.3f} % | {lo:.5f} - {hi:.5f} | "
                  f"{'yes' if lo <= tr['F0_N'] <= hi else 'NO'} | "
                  f"{'yes' if sw['F0_low'] <= est <= sw['F0_high'] else 'NO'} | "
                  f"{sw['method'].split(':')[0]} |")
    errs = np.abs(np.array(errs, dtype=float))
    md.append("")
    if np.isfinite(errs).any():
        md.append(f"Threshold error over {len(errs)} scored sweeps: max {100 * np.nanmax(errs):.3f} %, "
                  f"median {100 * np.nanmedian(errs):.3f} %.")
    else:
        md.append("No scored sweep has both a threshold estimate and a true threshold.")
    return md


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", type=Path)
    ap.add_argument("results", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="write threshold_accuracy.md here")
    a = ap.parse_args(argv)
    truth = pd.read_csv(a.campaign / "truth.csv")
    rec = pd.read_csv(a.results / "records.csv")
    summary = json.loads((a.results / "threshold.json").read_text())
    _, md1 = record_tables(truth, rec)
    md2 = threshold_table(a.campaign, summary, truth)
    text = "\n".join(["# Regime and stick fraction against the truth", "", *md1, "",
                      "# Threshold against the truth", "", *md2]) + "\n"
    print(text)
    if a.out:
        write_text_atomic(a.out / "threshold_accuracy.md", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
