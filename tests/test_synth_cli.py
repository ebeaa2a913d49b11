"""``fdlab synth`` through click's CliRunner."""

from __future__ import annotations

import pandas as pd
from click.testing import CliRunner

from fdlab.cli import main

TINY = """
[acquisition]
decimation = 40
frame_length = 2560

[sweep]
levels = 3

[[series]]
name = "C"
Fs = 0.6
frequencies_hz = [15]
"""


def test_synth_writes_a_campaign_and_says_so(tmp_path):
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY)
    out = tmp_path / "camp"
    result = CliRunner().invoke(main, ["synth", str(scene), "-o", str(out), "--seed", "3",
                                       "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "wrote 6 records (5 .vos, 1 .txt, 0 overloaded)" in result.output
    assert "ms per record" in result.output
    assert len(pd.read_csv(out / "truth.csv")) == 6
    assert '"seed": 3' in (out / "synth.json").read_text()
    # a second run into the same folder is refused with one line, the folder kept
    again = CliRunner().invoke(main, ["synth", str(scene), "-o", str(out), "--no-progress"])
    assert again.exit_code == 1
    assert again.output.strip().count("\n") == 0 and "--overwrite" in again.output


def test_synth_reports_a_bad_scene_in_one_line(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text(TINY.replace("levels = 3", "levels = 3\nstep = 1"))
    result = CliRunner().invoke(main, ["synth", str(scene), "-o", str(tmp_path / "c")])
    assert result.exit_code == 1
    assert "bad.toml: [sweep]: unknown key(s) step" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "c").exists()


def test_synth_keys_lists_the_defaults():
    result = CliRunner().invoke(main, ["synth", "--keys"])
    assert result.exit_code == 0
    assert "sledge_mass_kg = 1.32" in result.output
    assert "[channels.displacement]" in result.output
