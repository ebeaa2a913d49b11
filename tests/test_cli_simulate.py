"""``fdlab simulate`` and ``fdlab curve`` through click's CliRunner."""

import json

import numpy as np
import pandas as pd
from click.testing import CliRunner

from fdlab import theory
from fdlab.cli import main


def _run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def test_simulate_json_has_the_documented_keys_and_the_closed_form_value():
    res = _run(["simulate", "--fr", "0.3", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    for key in ("e_d", "E_d", "f_r", "regime", "stick_fraction", "floquet", "residual", "converged"):
        assert key in d
    assert d["converged"] is True
    assert d["regime"] == "continuous"
    assert abs(d["e_d"] - theory.coulomb_ed(0.3)) < 1e-9
    assert abs(d["energy_mismatch"]) < 1e-9


def test_simulate_text_reports_energy_check_and_floquet():
    res = _run(["simulate", "--law", "stribeck", "--fr", "0.8", "--gamma", "0.7", "--vs", "0.01"])
    assert res.exit_code == 0, res.output
    assert "stick-slip" in res.output and "floquet" in res.output and "energy check" in res.output


def test_scene_file_and_flag_override(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[scene]\nm = 2.0\n[excitation]\nF0 = 3.0\nw0 = 5.0\n[friction]\nlaw = "coulomb"\nfr = 0.7\n')
    d = json.loads(_run(["simulate", "--scene", str(scene), "--json"]).output)
    # same normalised problem: e_d depends on f_r only (Eq. 10)
    assert abs(d["e_d"] - theory.coulomb_ed(0.7)) < 1e-9
    assert abs(d["E_d"] - theory.coulomb_ed(0.7) * 9.0 / (2.0 * 25.0)) < 1e-9
    d2 = json.loads(_run(["simulate", "--scene", str(scene), "--fr", "0.3", "--json"]).output)
    assert abs(d2["f_r"] - 0.3) < 1e-12


def test_flags_the_law_does_not_use_are_refused():
    res = CliRunner().invoke(main, ["simulate", "--law", "arctan", "--vs", "0.1"])
    assert res.exit_code != 0
    assert "does not use --vs" in res.output
    assert "Traceback" not in res.output


def test_bad_scene_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene\nm = 1")
    res = CliRunner().invoke(main, ["simulate", "--scene", str(bad)])
    assert res.exit_code != 0 and "not valid TOML" in res.output
    res = CliRunner().invoke(main, ["simulate", "--scene", str(tmp_path / "missing.toml")])
    assert res.exit_code != 0 and "not found" in res.output


def test_curve_writes_csv_and_png(tmp_path):
    out = tmp_path / "c" / "curve.csv"
    res = _run(["curve", "--fr", "0.1:0.9:9", "-o", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out)
    for col in ("f_r", "e_d", "regime", "stick_fraction", "e_d_theory"):
        assert col in table.columns
    np.testing.assert_allclose(table["f_r"], np.linspace(0.1, 0.9, 9))
    np.testing.assert_allclose(table["e_d"], table["e_d_theory"], atol=1e-9)
    png = out.with_suffix(".png")
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert not list(out.parent.glob("*.tmp"))


def test_curve_range_errors():
    res = CliRunner().invoke(main, ["curve", "--fr", "0.1:0.9", "-o", "x.csv"])
    assert res.exit_code != 0 and "START:STOP:COUNT" in res.output


def test_zero_friction_on_a_free_mass_is_refused_with_the_reason():
    res = CliRunner().invoke(main, ["simulate", "--fr", "0"])
    assert res.exit_code == 1 and "no unique periodic solution" in res.output
    # with a damper the velocity is no longer neutral: a linear periodic solution, e_d = 0
    d = json.loads(_run(["simulate", "--fr", "0", "--c", "0.5", "--json"]).output)
    assert d["converged"] and d["e_d"] == 0.0
    # the linear steady state: W_in equals the damper loss pi c V^2 with V = F0 / |i m w - ... |
    v_amp = 1.0 / np.hypot(1.0, 0.5)
    assert abs(d["W_in"] - np.pi * 0.5 * v_amp**2) < 1e-9


def test_lsoda_on_the_switch_model_is_refused_instead_of_hanging():
    res = CliRunner().invoke(main, ["simulate", "--law", "switch", "--fr", "0.45", "--method", "LSODA"])
    assert res.exit_code == 1 and "cannot integrate the switch model" in res.output


def test_curve_param_overlays_one_curve_per_value(tmp_path):
    """``curve --param eps=...``: one curve per value in one CSV (column eps) and one PNG;
    each value's e_d is the one a single ``--eps`` run gives."""

    out = tmp_path / "c.csv"
    args = ["curve", "--law", "arctan", "--fr", "0.3:0.7:3", "--no-progress"]
    res = CliRunner().invoke(main, [*args, "--param", "eps=10,1000", "-o", str(out)])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out)
    assert list(table["eps"]) == [10.0] * 3 + [1000.0] * 3
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    single = tmp_path / "s.csv"
    res = CliRunner().invoke(main, [*args, "--eps", "10", "-o", str(single)])
    assert res.exit_code == 0, res.output
    assert list(pd.read_csv(single)["e_d"]) == list(table["e_d"][:3])
    bad = CliRunner().invoke(main, [*args, "--param", "wobble=1,2", "-o", str(out)])
    assert bad.exit_code == 1 and "expected NAME=V1,V2" in bad.output
    twice = CliRunner().invoke(main, [*args, "--eps", "5", "--param", "eps=1,2", "-o", str(out)])
    assert twice.exit_code == 1 and "--eps is given too" in twice.output


def test_curve_csv_is_what_pandas_writes(tmp_path, monkeypatch):
    """``fdlab curve`` writes its CSV without pandas: the text must be pandas' own
    ``to_csv(index=False, float_format="%.12g")`` of :func:`energy_curve`'s table for
    the same levels (an independent writer), NaN cells (no theory with a spring),
    strings (regime, method), booleans and integers included."""
    from fdlab.cli.simulate_cmd import law_flags, scene_builder
    from fdlab.simulation.curve import energy_curve

    monkeypatch.setenv("FDLAB_NO_JIT", "1")  # the same path on both sides, no compile
    out = tmp_path / "c.csv"
    res = _run(["curve", "--fr", "0.2:0.9:4", "--k", "0.5", "--no-plot", "--no-progress",
                "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert not out.with_suffix(".png").exists() and ".png" not in res.output
    opts = dict.fromkeys(["scene_file", "law", "m", "c", "F0", "w0", "rtol", "method",
                          *law_flags()])
    at, _ = scene_builder({**opts, "k": 0.5}, None)
    table = energy_curve(at, np.linspace(0.2, 0.9, 4))
    assert table["e_d_theory"].isna().all() and table["method"].str.contains(" ").all()
    assert out.read_text() == table.to_csv(index=False, float_format="%.12g")
