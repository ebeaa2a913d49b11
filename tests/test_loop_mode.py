"""Issue 15 section 3: ``fdlab process --mode loop`` on force-displacement loops.

The references are closed forms, independent of the processing: a Jenkins element (a
Coulomb slider of slip force Fs behind a contact stiffness k) driven through x = X sin wt
with a viscous part c has the steady loop area E_d = 4 Fs (X - Fs/k) + pi c w X^2, the
force +-Fs at zero velocity and the secant stiffness Fs / X.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.processing.loop import SCATTER_BOUND, loop_area, process_loop

REPO = Path(__file__).resolve().parents[1]
FS, F = 2560.0, 10.0
W = 2 * math.pi * F


def jenkins(x: np.ndarray, slip) -> np.ndarray:
    """The force of a slider behind a spring of 2e5 N/m, sample by sample (written here
    again, independent of fdlab.synth); ``slip`` may change from sample to sample."""
    slip = np.broadcast_to(np.asarray(slip, dtype=float), x.shape)
    k, z, out = 2e5, 0.0, np.empty_like(x)
    for i in range(x.size):
        w = slip[i] / k
        z = min(max(z, x[i] - w), x[i] + w)
        out[i] = k * (x[i] - z)
    return out


def drive(up: int, steady: int, down: int, amp: float = 4e-4):
    """x, v of a drive ramped linearly over ``up`` and ``down`` periods."""
    total = (up + steady + down) / F
    t = np.arange(int(round(total * FS)) + 1) / FS
    env = np.ones_like(t)
    if up:
        env = np.minimum(env, t * F / up)
    if down:
        env = np.minimum(env, (total - t) * F / down)
    env = np.clip(env, 0, 1)
    x = amp * env * np.sin(W * t)
    return t, x, np.gradient(x, t)


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_loop_area_of_an_ellipse_is_pi_f_x_sin_phi():
    # F = F0 sin(wt + phi), x = X sin(wt): closed integral F dx = pi F0 X sin(phi). The
    # interpolants' rule errs by (w h)^2 / 6 relative (sin(wh)/(wh)): 1e-4 at 256 samples
    t = np.arange(257) / 256
    f, x = 3.0 * np.sin(2 * np.pi * t + 0.4), 2.0 * np.sin(2 * np.pi * t)
    assert loop_area(f, x) == pytest.approx(math.pi * 6 * math.sin(0.4), rel=1.1e-4)


def test_ramps_are_left_out_with_their_reason_and_the_steady_loop_is_exact():
    t, x, v = drive(2, 8, 2)
    force = jenkins(x, 20.0) + 5.0 * v
    res = process_loop(force, x, v, FS, F)
    assert res.status == "ok" and not res.flag
    reasons = [c.reason.split(":")[0] for c in res.cycles if not c.used]
    assert reasons.count("ramp_up") >= 1 and reasons.count("ramp_down") >= 1
    X = 4e-4
    exact = 4 * 20.0 * (X - 20.0 / 2e5) + math.pi * 5.0 * W * X * X
    # 256 samples per period: the sampled corners of the loop cost < 2e-4 (measured 1e-4)
    assert res.values["Ed_J"] == pytest.approx(exact, rel=5e-4)
    assert res.values["friction_N"] == pytest.approx(20.0, rel=1e-9)  # F = +-Fs at v = 0
    assert res.values["k_sec_N_m"] == pytest.approx(20.0 / X, rel=1e-9)
    assert res.values["zeta_eq"] == pytest.approx(exact / (2 * math.pi * 20.0 * X), rel=5e-4)


def test_first_full_cycle_of_a_small_stroke_is_unsettled():
    """At X = 1.5 Fs/k the slider sticks at x = 0: the first cycle at full amplitude starts
    from the ramp's smaller reversal and does not close (Masing); its area is ~5 % short."""
    t, x, v = drive(2, 8, 2, amp=1.5e-4)
    res = process_loop(jenkins(x, 20.0), x, v, FS, F)
    first = next(c for c in res.cycles if c.reason.startswith("unsettled"))
    exact = 4 * 20.0 * (1.5e-4 - 1e-4)
    assert first.Ed_J < 0.97 * exact and res.status == "ok"
    assert res.values["Ed_J"] == pytest.approx(exact, rel=5e-3)


def test_seven_cycle_record_is_not_averaged_with_its_ramps():
    """Two ramp cycles each side leave three at full amplitude, the first unsettled: too
    few steady cycles is a rejection that says so, not a mean over ramps with status ok."""
    t, x, v = drive(2, 3, 2, amp=1.5e-4)
    res = process_loop(jenkins(x, 20.0), x, v, FS, F)
    assert res.status.startswith("rejected: no_steady_cycles")
    assert all(not c.used or not c.reason for c in res.cycles)


def test_record_whose_cycles_scatter_is_flagged():
    # the slip force alternates 20 / 24 N from cycle to cycle: E_d spreads by ~10 %
    t, x, v = drive(1, 10, 0)
    slip = np.where(np.floor(t * F).astype(int) % 2 == 0, 20.0, 24.0)
    res = process_loop(jenkins(x, slip), x, v, FS, F)
    assert res.status == "ok" and res.flag.startswith("scatter")
    assert res.values["Ed_spread"] > SCATTER_BOUND


def test_without_velocity_the_zero_velocity_points_are_the_displacement_extremes():
    t, x, v = drive(1, 6, 0)
    force = jenkins(x, 20.0) + 5.0 * v
    with_v, without = process_loop(force, x, v, FS, F), process_loop(force, x, None, FS, F)
    # at the extremes of x the viscous force 5 v is zero up to the half-sample offset of
    # the extreme: < 5 * w X * pi / 256 = 0.01 N
    assert without.values["friction_N"] == pytest.approx(20.0, abs=0.01)
    assert with_v.values["Ed_J"] == without.values["Ed_J"]


def test_process_mode_loop_on_the_synthetic_damper_within_1_percent(tmp_path):
    """The done-when of issue 15: synthetic/damper.toml through synth, ingest and process
    --mode loop; E_d per record within 1 % of the closed-form loop area (truth.csv,
    E_d = 4 Fs (X - Fs/k_t) + pi c w X^2) - measured within 1.1e-4."""
    camp, run, out = tmp_path / "damper", tmp_path / "d.h5", tmp_path / "out"
    cli = CliRunner()
    r = cli.invoke(main, ["synth", str(REPO / "synthetic" / "damper.toml"), "-o", str(camp)])
    assert r.exit_code == 0, r.output
    r = cli.invoke(main, ["ingest", str(camp), "-o", str(run), "--no-progress"])
    assert r.exit_code == 0, r.output
    r = cli.invoke(main, ["process", str(run), "-o", str(out), "--mode", "loop", "-q"])
    assert r.exit_code == 0, r.output
    truth = {row["file"]: row for row in _rows(camp / "truth.csv")}
    loops = _rows(out / "loops.csv")
    assert len(loops) == len(truth) == 6
    for row in loops:
        exact = float(truth[row["file"]]["Ed_J"])
        assert row["status"] == "ok" and not row["flag"], row
        assert float(row["Ed_J"]) == pytest.approx(exact, rel=0.01), row["file"]
        assert float(row["friction_N"]) == pytest.approx(20.0, rel=0.01)
    cycles = _rows(out / "cycles.csv")
    assert {c["reason"].split(":")[0] for c in cycles if c["used"] == "0"} >= {
        "ramp_up", "ramp_down"}
    report = (out / "loop.md").read_text()
    assert "does not apply" in report and "F0|threshold" in report
    assert not (out / "threshold.md").exists()
    r = cli.invoke(main, ["report", str(out)])
    assert r.exit_code == 0 and "does not apply" in r.output
    assert (out / "plots" / "loops.png").stat().st_size > 0
    assert (out / "plots" / "Ed_vs_amplitude.png").stat().st_size > 0
    # the campaign's mode is the default; free-mass processing of it is refused in one line
    r = cli.invoke(main, ["process", str(run), "-o", str(tmp_path / "o2"), "-q",
                          "--no-plots"])
    assert r.exit_code == 0 and "loop mode" in r.output, r.output
    r = cli.invoke(main, ["process", str(run), "-o", str(tmp_path / "o3"),
                          "--mode", "free-mass"])
    assert r.exit_code == 1 and "--mode loop" in r.output and "Traceback" not in r.output
