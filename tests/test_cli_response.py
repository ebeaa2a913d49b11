"""``fdlab response``: the CSV and PNG pair, the numbers against Den Hartog, one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest
from click.testing import CliRunner

from fdlab import den_hartog
from fdlab.cli import COMMANDS, main
from fdlab.simulation.continuation import BRANCH_COLUMNS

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


@pytest.mark.parametrize("args, words", [
    (["--w", "1:2"], "--w '1:2': expected START:STOP:COUNT"),
    (["--w", "0:2:5"], "START must lie in"),
    (["--w", "1:2:1"], "COUNT >= 2"),
    (["--w", "1:2:1e9"], "expected START:STOP:COUNT"),
    (["--w", "1:2:99999"], "COUNT must lie in [1, 10000]"),
    (["--w", "1:2:5", "--w0", "3"], "--w0: the response runs over --w"),
    (["--w", "1:2:5", "--k", "-1"], "k must lie in"),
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
