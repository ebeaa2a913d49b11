"""Scene files of synthetic campaigns: the bundled scenes, defaults, clear errors."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from fdlab.errors import FdlabInputError
from fdlab.friction import Coulomb, LuGre, Stribeck
from fdlab.synth.scene_file import KEYS, SENSOR_DEFAULTS, load_scene, parse_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SYNTHETIC = Path(__file__).resolve().parents[1] / "synthetic"
SERIES = [{"name": "A", "Fs": 0.7, "frequencies_hz": [13]}]


def test_bundled_scenes_load_and_cover_the_paper():
    paper = load_scene(SYNTHETIC / "paper.toml")
    assert [s.name for s in paper.series] == ["A", "B", "C", "D"]
    assert len({s.law.static_force for s in paper.series}) == 4  # different friction forces
    freqs = {f for s in paper.series for f in s.frequencies}
    assert freqs == {13.0, 14.0, 15.0, 16.0, 17.0, 18.0}
    assert isinstance(load_scene(SYNTHETIC / "stribeck.toml").series[0].law, Stribeck)
    assert isinstance(load_scene(SYNTHETIC / "lugre.toml").series[0].law, LuGre)
    small = load_scene(SYNTHETIC / "small.toml")
    assert len(small.series) == 1 and len(small.series[0].frequencies) == 2


@pytest.mark.parametrize("name", ["small", "paper", "stribeck", "lugre"])
def test_bundled_scenes_name_only_what_differs_from_the_defaults(name):
    doc = tomllib.loads((SYNTHETIC / f"{name}.toml").read_text())
    for table, keys in KEYS.items():
        for key, value in doc.get(table, {}).items():
            assert value != keys[key][0], f"{name}.toml [{table}] {key} repeats its default"
    for role, values in doc.get("channels", {}).items():
        for key, value in values.items():
            assert value != SENSOR_DEFAULTS[role][key], f"{name}.toml [channels.{role}] {key}"


def test_defaults_fill_what_a_scene_leaves_out():
    scene = parse_scene({"series": SERIES})
    assert scene.rig.sledge_mass == KEYS["rig"]["sledge_mass_kg"][0]
    assert scene.acquisition.sample_rate == 51200.0 / KEYS["acquisition"]["decimation"][0]
    assert [s.role for s in scene.sensors] == ["force", "acceleration", "velocity",
                                               "displacement"]
    assert scene.series[0].law == Coulomb(Fs=0.7)
    assert scene.name == "<scene>"


def test_series_override_friction_parameters():
    scene = parse_scene({"friction": {"law": "coulomb", "gamma": 0.8},
                         "series": [dict(SERIES[0]), {"name": "B", "Fs": 1.0, "gamma": 0.9,
                                                      "frequencies_hz": [13]}]})
    assert scene.series[0].law == Coulomb(Fs=0.7, Fd=0.7 * 0.8)
    assert scene.series[1].law == Coulomb(Fs=1.0, Fd=0.9)


def test_displacement_channel_can_be_left_out():
    scene = parse_scene({"channels": {"displacement": {"enabled": False}}, "series": SERIES})
    assert scene.sensor("displacement") is None


@pytest.mark.parametrize("doc, message", [
    ({"series": SERIES, "rigg": {}}, r"unknown table\(s\) rigg"),
    ({"series": SERIES, "rig": {"mass": 1.0}}, r"\[rig\]: unknown key\(s\) mass"),
    ({"series": SERIES, "rig": {"sledge_mass_kg": "heavy"}}, "sledge_mass_kg = 'heavy'"),
    ({"series": SERIES, "rig": {"sledge_mass_kg": -1.0}}, "sledge_mass"),
    ({"series": SERIES, "acquisition": {"decimation": 3}}, "decimation"),
    ({"series": SERIES, "acquisition": {"frame_length": 2048}}, "fewer than 25"),
    ({"series": SERIES, "sweep": {"fr_high": 0.5}}, "threshold"),
    ({"series": SERIES, "sweep": {"fr_low": 0.5}}, "optimum"),
    ({"series": SERIES, "sweep": {"resolution_v": 0.05}}, "distinct"),
    ({"series": SERIES, "channels": {"accel": {}}}, r"unknown role\(s\) accel"),
    ({"series": SERIES, "channels": {"force": {"unit": "g"}}}, "not a unit of force"),
    ({"series": SERIES, "channels": {"force": {"gain": 1}}}, r"\[force\]: unknown key"),
    ({"series": SERIES, "channels": {"force": {"label": "Accel"}}}, "used twice"),
    ({"series": SERIES, "channels": {"force": {"enabled": False}}}, "unknown key"),
    ({"series": SERIES, "friction": {"Fs": 1.0}}, r"\[friction\]: Fs"),
    ({"series": SERIES, "friction": {"law": "magic"}}, "unknown law 'magic'"),
    ({"series": SERIES, "friction": {"vs": 0.01}}, "no parameter vs"),
    ({}, r"\[\[series\]\]: missing"),
    ({"series": [{"name": "A", "Fs": 0.7}]}, "frequencies_hz is missing"),
    ({"series": [{"name": "A/B", "Fs": 0.7, "frequencies_hz": [13]}]}, "name = 'A/B'"),
    ({"series": [{"name": "A", "Fs": 0.7, "frequencies_hz": []}]}, "frequencies_hz"),
    ({"series": [{"name": "A", "Fs": 0.0, "frequencies_hz": [13]}]}, "Fs"),
    ({"series": SERIES + SERIES}, "used twice"),
    ({"series": SERIES, "campaign": {"txt_every": -1}}, "txt_every"),
    # beyond the analyzer's range every sample sits at the rail (fuzz: hum = 1e300)
    ({"series": SERIES, "channels": {"velocity": {"hum": 1e300}}},
     r"channels\.velocity: hum = 1e\+300 is 1e\+300 V .* vrng = 2 V"),
    ({"series": SERIES, "channels": {"force": {"noise": 100.0}}}, r"force: noise = 100.0 is"),
    ({"series": SERIES, "channels": {"acceleration": {"offset": -1e3}}}, "acceleration: offset"),
])
def test_bad_scenes_give_one_line_errors_naming_the_field(doc, message):
    with pytest.raises(FdlabInputError, match=message) as info:
        parse_scene(doc, "bad.toml")
    text = str(info.value)
    assert text.startswith("bad.toml: ") and "\n" not in text


def test_unreadable_scene_files(tmp_path):
    with pytest.raises(FdlabInputError, match="not found"):
        load_scene(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig\n")
    with pytest.raises(FdlabInputError, match="not valid TOML"):
        load_scene(bad)
