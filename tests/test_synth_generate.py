"""The campaign writer: layout, the readers of the ingest, the sweep, determinism, atomicity."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fdlab.atomic import MARKER
from fdlab.errors import FdlabInputError
from fdlab.ingest import ingest
from fdlab.synth.generate import generate_campaign, plan_campaign
from fdlab.synth.scene_file import load_scene, parse_scene
from fdlab.theory import F_OPT, THRESHOLD

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SMALL = Path(__file__).resolve().parents[1] / "synthetic" / "small.toml"

#: Six records, all noise sources on, both file formats and both MAT levels.
TINY = {
    "campaign": {"txt_every": 3, "mat4_every": 2},
    "acquisition": {"decimation": 40, "frame_length": 2560, "pretrigger": 64},
    "sweep": {"levels": 3},
    "channels": {"force": {"hum": 0.0005}, "acceleration": {"eu_on": False, "unit": "m/s^2",
                                                            "sensitivity": 98.0665}},
    "series": [{"name": "T", "Fs": 0.5, "frequencies_hz": [14]}],
}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synth") / "small"
    summary = generate_campaign(load_scene(SMALL), folder)
    return folder, summary, pd.read_csv(folder / "truth.csv")


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_small_campaign_layout(small):
    folder, summary, truth = small
    scene = load_scene(SMALL)
    assert summary.records == len(plan_campaign(scene)) == 2 * 2 * scene.sweep.levels
    names = {p.name for p in folder.iterdir()}
    with open(folder / "manifest.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    listed = {r["file"] for r in rows}
    assert names == listed | {"rig.toml", "manifest.csv", "truth.csv", "synth.json", MARKER}
    assert {Path(n).suffix for n in listed} == {".vos", ".txt"}
    assert list(truth["file"]) == [r["file"] for r in rows]
    # manifest values are the truth's (what the operator set)
    assert np.array_equal(truth["drive_v"].to_numpy(), [float(r["drive_v"]) for r in rows])
    assert list(truth["direction"]) == [r["direction"] for r in rows]
    assert not truth["overload"].any()
    assert truth["converged"].all()


def test_small_campaign_passes_the_readers_of_the_ingest(small, tmp_path):
    folder, summary, _ = small
    report = ingest(folder, tmp_path / "run.h5", strict=True)
    assert report.ok, report.refused[:3]
    assert report.n_records == summary.records
    assert not report.warnings  # no overload, no clipping
    assert sorted(report.frequencies) == [13.0, 15.0]


def test_each_sweep_crosses_the_threshold_and_the_maximum_of_e_d(small):
    _, _, truth = small
    for (_f, _direction), sweep in truth.groupby(["excitation_hz", "direction"]):
        sweep = sweep.sort_values("drive_v")
        regimes = list(sweep["regime"])
        assert regimes[0] == "stick-slip" and regimes[-1] == "continuous"
        # one transition, from stick-slip to continuous sliding, as the force rises
        assert regimes == sorted(regimes, key=["stick-slip", "continuous"].index)
        assert sweep["f_r"].max() > THRESHOLD > F_OPT > sweep["f_r"].min()
        k = int(np.argmax(sweep["e_d"].to_numpy()))
        assert 0 < k < len(sweep) - 1  # the maximum of e_d is inside the sweep
        assert np.all(np.diff(sweep["F0_N"].to_numpy()) > 0)


def test_force_amplitude_is_not_the_coil_force(small):
    # part of the coil force accelerates the armature: F0 < G V while the sledge slides
    _, _, truth = small
    sliding = truth[truth["regime"] == "continuous"]
    assert (sliding["F0_N"] < 0.95 * sliding["coil_force_N"]).all()


def test_same_seed_gives_byte_identical_campaigns(tmp_path):
    scene = parse_scene(TINY)
    generate_campaign(scene, tmp_path / "one", seed=11)
    generate_campaign(scene, tmp_path / "two", seed=11)
    generate_campaign(scene, tmp_path / "three", seed=12)
    one, two, three = (_files(tmp_path / n) for n in ("one", "two", "three"))
    assert one == two
    # MAT Level 5 headers carry the record's acquisition time, not the wall clock
    assert one["T14_001.vos"][:116].rstrip().endswith(b"Created on: Wed Mar 14 15:41:07 2007")
    records = [n for n in one if n.endswith((".vos", ".txt"))]
    assert {n[-4:] for n in records} == {".vos", ".txt"}
    assert all(one[n] != three[n] for n in records)
    t1, t3 = (pd.read_csv(tmp_path / n / "truth.csv") for n in ("one", "three"))
    # the physics does not depend on the seed; the trigger phase does
    assert np.array_equal(t1["E_d_J"], t3["E_d_J"])
    assert not np.array_equal(t1["trigger_time_s"], t3["trigger_time_s"])


def test_eu_off_channel_gets_its_sensitivity_in_rig_toml(tmp_path):
    generate_campaign(parse_scene(TINY), tmp_path / "c")
    text = (tmp_path / "c" / "rig.toml").read_text()
    assert tomllib.loads(text)["sensitivity"] == {"acceleration": {"value": 98.0665, "unit": "m/s^2"}}
    report = ingest(tmp_path / "c", tmp_path / "run.h5", strict=True)
    assert report.ok and report.n_records == 6


def test_clipping_sets_the_overload_flag_and_the_truth(tmp_path):
    doc = dict(TINY)
    doc["channels"] = {"velocity": {"vrng": 0.2}}  # +-5 mm/s: the sliding sledge exceeds it
    generate_campaign(parse_scene(doc), tmp_path / "c")
    truth = pd.read_csv(tmp_path / "c" / "truth.csv", keep_default_na=False)
    assert truth["overload"].any()
    assert set(truth.loc[truth["overload"], "clipped_channels"]) == {"velocity"}
    report = ingest(tmp_path / "c", tmp_path / "run.h5")
    flagged = {Path(w.split(":")[0]).name for w in report.warnings}
    assert flagged == set(truth.loc[truth["overload"], "file"])


def test_existing_folder_is_refused_or_replaced_whole(tmp_path):
    scene = parse_scene(TINY)
    target = tmp_path / "c"
    target.mkdir()
    (target / "keep.txt").write_text("x")
    with pytest.raises(FdlabInputError, match="not empty"):
        generate_campaign(scene, target)
    # --overwrite replaces only a folder that synth wrote (its marker), never a user's
    with pytest.raises(FdlabInputError, match="not written by `fdlab synth`"):
        generate_campaign(scene, target, overwrite=True)
    assert (target / "keep.txt").read_text() == "x"
    target = tmp_path / "d"
    generate_campaign(scene, target, seed=1)
    with pytest.raises(FdlabInputError, match="--overwrite"):
        generate_campaign(scene, target, seed=2)
    (target / "stale.vos").write_text("x")
    generate_campaign(scene, target, seed=2, overwrite=True)
    assert not (target / "stale.vos").exists()  # replaced as a whole
    assert (target / "truth.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c", "d"]  # no temporaries left


def test_interrupted_generation_leaves_nothing(tmp_path):
    calls = []

    def stop(rec):
        calls.append(rec.file)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate_campaign(parse_scene(TINY), tmp_path / "c", progress=stop)
    assert list(tmp_path.iterdir()) == []


def test_the_truth_says_what_its_stick_fraction_counts(small):
    """A set-valued law rests exactly; a smooth law's stick fraction is the simulator's
    convention, and truth.csv says which (the accuracy script scores only rests)."""
    import importlib.util

    from fdlab.friction import Coulomb, Stribeck
    from fdlab.friction.laws import Arctan, LuGre
    from fdlab.synth.truth import REST, stick_definition

    _, _, truth = small
    assert set(truth["stick_definition"]) == {REST}
    assert stick_definition(Coulomb(Fs=0.5)) == stick_definition(Stribeck(Fs=0.5)) == REST
    for law in (Arctan(Fd=0.5), LuGre(Fs=0.5)):
        text = stick_definition(law)
        assert text != REST and "1 % v0" in text and "1 % F0/m" in text
    path = Path(__file__).resolve().parents[1] / "scripts" / "threshold_accuracy.py"
    spec = importlib.util.spec_from_file_location("threshold_accuracy", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mixed = pd.DataFrame({"stick_definition": [REST, stick_definition(LuGre(Fs=0.5)), REST]})
    assert mod.is_rest(mixed).tolist() == [True, False, True]
    assert mod.is_rest(pd.DataFrame({"file": ["a"]})).tolist() == [True]  # older campaigns
