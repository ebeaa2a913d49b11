"""``fdlab synth`` refuses bad scene values at parse time, in one line, before any work,
and writes a valid rig.toml for any label it accepts (issue 10, items 11 and 12, synth).
"""

from __future__ import annotations

import sys

import pytest
from click.testing import CliRunner

from fdlab.campaign import load_rig
from fdlab.cli import main
from fdlab.errors import FdlabInputError
from fdlab.synth.generate import generate_campaign, rig_toml_text
from fdlab.synth.scene_file import parse_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Six records, small frames (as tests/test_synth_generate.py).
TINY = {
    "acquisition": {"decimation": 40, "frame_length": 2560, "pretrigger": 64},
    "sweep": {"levels": 3},
    "series": [{"name": "T", "Fs": 0.5, "frequencies_hz": [14]}],
}


def _with(**tables) -> dict:
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in TINY.items()}
    for name, values in tables.items():
        if isinstance(values, dict) and isinstance(doc.get(name), dict):
            doc[name] = {**doc[name], **values}
        else:
            doc[name] = values
    return doc


def _toml(doc: dict) -> str:
    import tomli_w

    return tomli_w.dumps(doc)


@pytest.mark.parametrize("doc, named", [
    # timedelta overflow in the plan (OverflowError traceback)
    (_with(campaign={"record_interval_s": 1e300}), "record_interval_s"),
    (_with(campaign={"record_interval_s": 0.0}), "record_interval_s"),
    # a float level count, and an integer one that filled the memory
    (_with(sweep={"levels": 1e9}), "levels"),
    (_with(sweep={"levels": 1_000_000_000}), "levels"),
    # the shaker's gain at its resonance with zero damping (ZeroDivisionError)
    (_with(rig={"gain_damping": 0.0, "gain_resonance_hz": 14.0}), "gain_damping"),
    # the mechanical resonance with zero damping (refused only when simulated)
    (_with(rig={"spring_n_per_m": 1.52 * (2 * 3.141592653589793 * 14) ** 2,
                "back_emf_damping_ns_per_m": 0.0}), "undamped resonance"),
    # non-ASCII label (UnicodeEncodeError while writing)
    (_with(channels={"force": {"label": "Kraft\u00e9"}}), "label"),
    (_with(channels={"force": {"label": "Force\n2"}}), "label"),
    (_with(friction={"law": ["coulomb"]}), "law"),
    (_with(friction={"law": "viscous", "eta": "wide"}), "eta"),
    (_with(friction={"law": "viscous", "eta": 1e-3, "etta": 1.0}), "etta"),
    (_with(excitaton={"F0": 1.0}), "excitaton"),
    (_with(rig={"sledge_mass_kg": 1e300}), "m"),
    (_with(rig={"coil_gain_n_per_v": 1e300}), "V do not give"),
    (_with(series=[{"name": "T", "Fs": 0.5, "frequencies_hz": [1e300]}]), "frequencies_hz"),
    (_with(series=[{"name": "T", "Fs": 0.5, "frequencies_hz": [14] * 1 + list(range(15, 215))}],
           sweep={"levels": 300}), "records"),
])
def test_bad_synth_scene_is_refused_at_parse_time(tmp_path, monkeypatch, doc, named):
    import fdlab.synth.generate as generate

    def no_work(*args, **kwargs):
        raise AssertionError("a record was simulated before the scene was checked")

    monkeypatch.setattr(generate, "find_periodic_solution", no_work)
    path = tmp_path / "scene.toml"
    path.write_text(_toml(doc), encoding="utf-8")
    res = CliRunner().invoke(main, ["synth", str(path), "-o", str(tmp_path / "out"),
                                    "--no-progress"])
    out = res.output.strip()
    assert res.exit_code == 1, (out, res.exception)
    assert len(out.splitlines()) == 1 and "Traceback" not in out, out
    assert named in out, out
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("label", ['Fo"rce', "back\\slash", "it's"])
def test_any_accepted_label_gives_a_valid_rig_toml(label):
    # a '"' made rig.toml invalid TOML (it was written by string formatting)
    scene = parse_scene(_with(channels={"force": {"label": label}}))
    doc = tomllib.loads(rig_toml_text(scene, 0))
    assert doc["channels"]["force"] == label
    assert doc["rig"]["sledge_mass_kg"] == scene.rig.sledge_mass


def test_quoted_label_campaign_is_ingested(tmp_path):
    """The label with a '"' goes through the records and rig.toml back to its role."""
    from fdlab.ingest import ingest

    scene = parse_scene(_with(channels={"force": {"label": 'F "cell"'}}))
    generate_campaign(scene, tmp_path / "c")
    rig = load_rig(tmp_path / "c" / "rig.toml")
    assert rig.roles["force"] == 'F "cell"'
    report = ingest(tmp_path / "c", tmp_path / "run.h5", strict=True)
    assert report.ok and report.n_records == 6


def test_largest_allowed_interval_plans_a_campaign():
    scene = parse_scene(_with(campaign={"record_interval_s": 1e6}))
    assert scene.record_interval_s == 1e6
    with pytest.raises(FdlabInputError, match="record_interval_s"):
        parse_scene(_with(campaign={"record_interval_s": 1.0000001e6}))
