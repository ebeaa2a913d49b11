"""Issue 15 section 3, bad input in loop mode: each refused in one line (file, field, what
is wrong, what to do), never a traceback; a record that cannot give a loop gets a status
code, not numbers."""

from __future__ import annotations

import csv

import pytest
from click.testing import CliRunner

from fdlab.cli import main

SCENE = """[damper]
amplitudes_mm = [0.3, 0.5]
ramp_cycles = 1
steady_cycles = 4
"""


@pytest.fixture
def loop_campaign(tmp_path):
    scene = tmp_path / "d.toml"
    scene.write_text(SCENE)
    camp = tmp_path / "camp"
    r = CliRunner().invoke(main, ["synth", str(scene), "-o", str(camp)])
    assert r.exit_code == 0, r.output
    return camp


def _one_line_refusal(r, *words):
    assert r.exit_code == 1 and "Traceback" not in r.output, r.output
    err = [line for line in r.output.splitlines() if line.startswith("Error")]
    assert len(err) == 1, r.output
    for w in words:
        assert w in err[0], err[0]


@pytest.mark.parametrize("rig, words", [
    ('[rig]\nmode = "orbit"\n[channels]\nforce = "Load"\ndisplacement = "Stroke"\n',
     ["rig.toml: [rig]", "mode", "'free-mass', 'loop'", "'orbit'"]),
    ('[rig]\nmode = "loop"\n[channels]\nforce = "Load"\n',
     ["[channels] displacement is missing", "mode = \"loop\""]),
    ('[rig]\n[channels]\nforce = "Load"\ndisplacement = "Stroke"\n',
     ["sledge_mass_kg is missing"]),
])
def test_bad_loop_rig_toml(loop_campaign, tmp_path, rig, words):
    (loop_campaign / "rig.toml").write_text(rig)
    r = CliRunner().invoke(main, ["ingest", str(loop_campaign), "-o", str(tmp_path / "r.h5"),
                                  "--no-progress"])
    _one_line_refusal(r, *words)


def test_loop_mode_without_displacement_channel(rawdata, tmp_path):
    rig = rawdata.rig.replace('displacement = "LDV disp"\n', "")
    camp = rawdata.make_campaign(tmp_path / "c", rig=rig)
    run = tmp_path / "r.h5"
    assert CliRunner().invoke(main, ["ingest", str(camp), "-o", str(run),
                                     "--no-progress"]).exit_code == 0
    r = CliRunner().invoke(main, ["process", str(run), "--mode", "loop", "-o",
                                  str(tmp_path / "o")])
    _one_line_refusal(r, "/campaign", "no displacement channel", "without --mode loop")


def test_dead_force_channel_is_a_status_not_numbers(loop_campaign, tmp_path):
    import numpy as np

    from fdlab.io import read_record
    from fdlab.io.siglab_write import ChannelSpec, write_vos

    name = sorted(p.name for p in loop_campaign.glob("*.vos"))[0]
    rec = read_record(loop_campaign / name)
    specs = [ChannelSpec(c.label, c.source_unit, eu_value=c.eu_value,
                         values=np.zeros(rec.n_samples) if c.label == "Load" else
                         c.data / c.scale_to_si) for c in rec.channels]
    write_vos(loop_campaign / name, specs, rec.sample_rate, rec.trig_delay, out_f1=10.0)
    run = tmp_path / "r.h5"
    assert CliRunner().invoke(main, ["ingest", str(loop_campaign), "-o", str(run),
                                     "--no-progress"]).exit_code == 0
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["process", str(run), "-o", str(out), "-q", "--no-plots"])
    assert r.exit_code == 0 and "Traceback" not in r.output, r.output
    with open(out / "loops.csv", newline="") as fh:
        rows = {row["file"]: row for row in csv.DictReader(fh)}
    assert rows[name]["status"] == "rejected: no_signal:force: the channel is constant"
    assert rows[name]["Ed_J"] == ""
    assert "no_signal" in (out / "loop.md").read_text()
