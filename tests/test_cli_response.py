"""``fdlab response``: the CSV and PNG pair, the numbers against Den Hartog, one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest
from click.testing import CliRunner

from fdlab import den_hartog, theory
from fdlab.cli import COMMANDS, main
from fdlab.friction import LAWS
from fdlab.plots.response_plot import axis_label
from fdlab.scene import build_scene
from fdlab.simulation import find_periodic_solution
from fdlab.simulation.continuation import BRANCH_COLUMNS, response_measures

SCENE = ["--law", "coulomb", "--k", "1", "--c", "0.05", "--fr", "0.3"]


def _run(args):
    return CliRunner().invoke(main, args)


def test_response_writes_the_csv_and_png_pair_with_den_hartogs_amplitudes(tmp_path):
    out = tmp_path / "frc.csv"
    res = _run(["response", *SCENE, "--w", "1.3:2:3", "-o", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "frc.png").stat().st_size > 10_000
    assert f"wrote {out} and {tmp_path / 'frc.png'}" in res.output
    table = pd.read_csv(out)
    assert list(table.columns) == ["w0", *BRANCH_COLUMNS]
    assert table["w0"].iloc[0] == 1.3 and table["w0"].iloc[-1] == 2.0
    assert table["w0"].diff().iloc[1:].max() <= 0.35 + 1e-12  # (2 - 1.3) / (3 - 1)
    assert table["stable"].all() and table["converged"].all()
    assert table["event"].iloc[0] == "start" and table["event"].iloc[-1] == "end"
    for _, row in table.iterrows():
        st = den_hartog.steady_state(row["w0"], 1.0, 1.0, 0.05, 1.0, 0.3)
        # exact slip phases and a 1e-12 shooting residual; the CSV keeps 12 digits: 1e-9
        assert row["amplitude"] == pytest.approx(st.amplitude, rel=1e-9)
        assert row["E_d"] == pytest.approx(st.E_d, rel=1e-9)


def test_response_along_fr_of_the_free_mass_is_the_closed_form_coulomb_curve(tmp_path):
    # the free mass of Fig. 1b across the threshold f_r = 0.537 (Eq. 6): continuous
    # sliding below, stick-slip above, both in closed form (theory.coulomb_ed, Eqs. 5-9)
    out = tmp_path / "fr.csv"
    res = _run(["response", "--law", "coulomb", "--along", "fr=0.45:0.65:3", "-o", str(out),
                "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "points from fr = 0.45 to 0.65, " in res.output
    table = pd.read_csv(out)
    assert list(table.columns) == ["fr", *BRANCH_COLUMNS]
    assert table["fr"].iloc[0] == 0.45 and table["fr"].iloc[-1] == 0.65
    assert table["fr"].diff().iloc[1:].max() <= 0.1 + 1e-12  # (0.65 - 0.45) / (3 - 1)
    assert set(table["regime"]) == {"continuous", "stick-slip"}
    assert table["stable"].all() and table["converged"].all()
    # exact slip phases, shooting residual 1e-12, the CSV's 12 digits: 1e-9
    assert table["e_d"].to_numpy() == pytest.approx(theory.coulomb_ed(table["fr"].to_numpy()),
                                                    abs=1e-9)


def test_response_along_a_law_parameter_matches_single_periodic_solutions(tmp_path):
    # Stribeck velocity vs on the spring-mass-damper above resonance (one solution there:
    # from rest the shooting finds the same motion, independently of the continuation)
    scene_flags = ["--law", "stribeck", "--fr", "0.9", "--gamma", "0.4", "--k", "1", "--c", "0.05",
                   "--w0", "1.6"]
    out = tmp_path / "vs.csv"
    res = _run(["response", *scene_flags, "--along", "vs=0.3:1:3", "-o", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "points from vs = 0.3 to 1 m/s" in res.output
    table = pd.read_csv(out)
    assert table.columns[0] == "vs" and table["converged"].all() and len(table) >= 3
    assert table["vs"].iloc[-1] == 1.0
    for _, row in table.iloc[[0, len(table) // 2, -1]].iterrows():
        scene = build_scene({"k": 1, "c": 0.05}, {"w0": 1.6},
                            {"law": "stribeck", "fr": 0.9, "gamma": 0.4, "vs": row["vs"]})
        sol = find_periodic_solution(scene)  # from rest
        assert sol.converged
        # both shot to 1e-12 on the one solution; the CSV keeps 12 digits: 1e-8
        assert row["e_d"] == pytest.approx(sol.e_d, rel=1e-8)
        assert row["amplitude"] == pytest.approx(response_measures(sol)[0], rel=1e-8)


def test_axis_label_names_the_parameter_and_its_unit():
    law = LAWS["stribeck"](Fs=1.0, gamma=0.5, vs=0.1)
    label, unit = axis_label("vs", law)
    assert label.startswith("vs [m/s] (stribeck friction: ") and unit == "m/s"
    assert axis_label("k", law) == ("spring k [N/m]", "N/m")


@pytest.mark.parametrize("args, words", [
    (["--w", "1:2"], "--w '1:2': expected START:STOP:COUNT"),
    (["--w", "0:2:5"], "START must lie in"),
    (["--w", "1:2:1"], "COUNT >= 2"),
    (["--w", "1:2:1e9"], "expected START:STOP:COUNT"),
    (["--w", "1:2:99999"], "COUNT must lie in [1, 10000]"),
    (["--w", "1:2:5", "--w0", "3"], "--w0: the response runs over --w"),
    (["--w", "1:2:5", "--k", "-1"], "k must lie in"),
    ([], "give the range as --w START:STOP:COUNT"),
    (["--w", "1:2:5", "--along", "k=1:2:3"], "one of them"),
    (["--along", "k"], "expected NAME=START:STOP:COUNT"),
    (["--along", "k=1:2"], "expected START:STOP:COUNT"),
    (["--along", "k=1:1:3"], "two different values"),
    (["--along", "nope=1:2:3"], "parameter allowed values are"),
    (["--along", "k=1:2:3", "--k", "1"], "--k is given too"),
    (["--along", "fr=0.1:0.5:3", "--fr", "0.3"], "--fr is given too"),
    (["--along", "m=1:-1:3"], "--along 'm=1:-1:3': scene: mass m must lie in"),
    (["--along", "vs=0.1:1:3"], "parameter allowed values are"),
])
def test_bad_input_is_one_line_and_status_1(tmp_path, args, words):
    res = _run(["response", *SCENE, *args, "-o", str(tmp_path / "r.csv"), "--no-progress"])
    assert res.exit_code == 1, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], res.output
    assert not (tmp_path / "r.csv").exists()


def test_response_command_imports_no_heavy_module_at_start():
    # the CLI starts light: registering `response` must not import scipy, pandas or
    # matplotlib (the command imports them when it runs)
    code = ("import sys, fdlab.cli; heavy = [m for m in ('scipy', 'pandas', 'matplotlib') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ), check=True)
    assert "response" in COMMANDS
    assert out.stdout.strip() == "", out.stdout


def test_the_closed_form_reference_follows_the_parameter():
    # the plot's reference along k is Den Hartog's amplitude of the scene at each k, along
    # fr on the free mass the Coulomb e_d of Eqs. 5-9; none for a Stribeck scene
    from fdlab.cli.response_cmd import closed_form_reference
    from fdlab.simulation.continuation import scene_family

    spring = build_scene({"k": 1, "c": 0.05}, {"w0": 1.5}, {"law": "coulomb", "fr": 0.3})
    ref = closed_form_reference(scene_family(spring, "k"), pd.DataFrame({"k": [0.5, 2.0]}), "k")
    assert ref["k"].iloc[0] == 0.5 and ref["k"].iloc[-1] == 2.0 and ref["e_d"].isna().all()
    for k, amp in zip(ref["k"].iloc[::150], ref["amplitude"].iloc[::150], strict=True):
        assert amp == den_hartog.steady_state(1.5, 1.0, k, 0.05, 1.0, 0.3).amplitude
    free = build_scene({}, {}, {"law": "coulomb", "fr": 0.3})
    ref = closed_form_reference(scene_family(free, "fr"), pd.DataFrame({"fr": [0.1, 0.9]}), "fr")
    assert ref["amplitude"].isna().all()
    # f_r goes through Fs = f_r F0 and back (rounding): 1e-14
    assert ref["e_d"].to_numpy() == pytest.approx(theory.coulomb_ed(ref["fr"].to_numpy()), abs=1e-14)
    stribeck = build_scene({"k": 1}, {}, {"law": "stribeck", "fr": 0.9, "gamma": 0.4, "vs": 0.5})
    assert closed_form_reference(scene_family(stribeck, "vs"), pd.DataFrame({"vs": [0.1, 1.0]}),
                                 "vs") is None
