"""run.h5: ingest -> plain h5py gives the source numbers; the validator; the streaming reader."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from fdlab.errors import FdlabInputError
from fdlab.ingest import ingest
from fdlab.io import read_record
from fdlab.runfile import describe, load_schema, open_run, validate_run
from fdlab.runfile.validate import fast_validator, schema_problems

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def rawdata_run(tmp_path, rawdata_campaign):
    out = tmp_path / "out" / "run.h5"
    out.parent.mkdir()
    report = ingest(rawdata_campaign, out)
    assert report.ok and report.n_records == 3
    return out


def test_plain_h5py_gives_the_source_numbers_and_metadata(rawdata_run, rawdata_campaign, rawdata):
    with h5py.File(rawdata_run, "r") as f:
        assert f.attrs["format"] == "fdlab-run"
        assert f["campaign"].attrs["sledge_mass_kg"] == 1.32
        assert f["campaign"].attrs["source_folder"] == str(rawdata_campaign.resolve())
        assert list(f["records"]) == ["B13_001.vos", "B14_002.vos", "B13_003.txt"]
        for name, freq, direction in (("B13_001.vos", 13.0, "up"), ("B14_002.vos", 14.0, "up"),
                                      ("B13_003.txt", 13.0, "down")):
            g = f["records"][name]
            src = read_record(rawdata_campaign / name)
            assert g.attrs["source_sha256"] == src.sha256
            assert (g.attrs["excitation_hz"], g.attrs["direction"], g.attrs["series"]) == \
                (freq, direction, "B")
            assert g.attrs["record"]["t0_s"] == rawdata.trig / rawdata.fs
            volts = rawdata.volts(freq)
            for role, v, k, label in zip(
                    ("force", "acceleration", "velocity", "displacement"), volts,
                    rawdata.si_per_volt, ("Force", "Accel", "LDV vel", "LDV disp"), strict=True):
                ds = g[role]
                assert ds.dtype == np.float64 and ds.attrs["calibration"]["label"] == label.encode()
                # lossless: exactly the reader's samples (offsets and drift kept)
                np.testing.assert_array_equal(ds[()], src.channel(label).data)
                tol = 5e-9 * k if name.endswith(".txt") else 0  # %6.8f for the text export
                np.testing.assert_allclose(ds[()], v * k, rtol=4e-16, atol=tol)


def test_validator_accepts_the_writer_output(rawdata_run):
    assert validate_run(rawdata_run) == []


def _set_field(obj, attr, field, value):
    """Change one field of a compound attribute."""
    a = np.array(obj.attrs[attr])
    a[field] = value
    obj.attrs[attr] = a


def _broken(tmp_path, run, fn):
    bad = tmp_path / "bad.h5"
    shutil.copy(run, bad)
    with h5py.File(bad, "r+") as f:
        fn(f)
    return bad


@pytest.mark.parametrize("fn, words", [
    (lambda f: f["records/B13_001.vos/force"].attrs.__delitem__("unit"),
     ["/records/B13_001.vos/force", "'unit' is a required property"]),
    (lambda f: f["records/B13_001.vos/force"].attrs.__setitem__("unit", "kN"),
     ["/records/B13_001.vos/force/unit", "'kN'"]),
    (lambda f: f["records/B13_001.vos"].attrs.__setitem__("direction", "sideways"),
     ["/records/B13_001.vos/direction"]),
    (lambda f: f["campaign"].attrs.__setitem__("sledge_mass_kg", -1.0),
     ["/campaign/sledge_mass_kg"]),
    (lambda f: f.attrs.__setitem__("format_version", "9.0"), ["/format_version"]),
    (lambda f: _set_field(f["records/B14_002.vos"], "record", "n_samples", 100),
     ["/records/B14_002.vos/force", "n_samples"]),
    (lambda f: _set_field(f["records/B14_002.vos"], "record", "t0_s", 0.0), ["t0_s"]),
    # any registered format name is valid (entry points add names): an empty one is not
    (lambda f: _set_field(f["records/B14_002.vos"], "record", "source_format", ""),
     ["/records/B14_002.vos/record/source_format"]),
    (lambda f: _set_field(f["records/B13_001.vos/force"], "calibration", "eu_on", 2),
     ["/records/B13_001.vos/force/calibration/eu_on"]),
    (lambda f: f["records/B14_002.vos"].attrs.__setitem__("colour", "red"), ["colour"]),
    (lambda f: f["records/B13_003.txt"].__delitem__("velocity"), ["'velocity' is a required"]),
    (lambda f: f["campaign"].attrs.__setitem__("n_records", 7), ["n_records"]),
    (lambda f: _set_field(f["records/B13_003.txt/force"], "calibration", "clipped", 1),
     ["clipped"]),
    (lambda f: f["records/B13_003.txt/force"].attrs.__setitem__("calibration", 1.0),
     ["/records/B13_003.txt/force/calibration", "not of type 'object'"]),
])
def test_validator_rejects_hand_broken_files(tmp_path, rawdata_run, fn, words):
    bad = _broken(tmp_path, rawdata_run, fn)
    problems = validate_run(bad)
    assert problems, "the validator accepted a broken file"
    text = "\n".join(problems)
    for w in words:
        assert w in text, text
    # the writer's quick check (jsonschema_rs) says yes/no exactly where jsonschema does
    with h5py.File(bad, "r") as f:
        description = describe(f)
    assert fast_validator().is_valid(description) == (schema_problems(description) == [])


def test_fast_schema_check_accepts_the_writer_output(rawdata_run):
    assert fast_validator() is not None, "jsonschema-rs is missing: pip install jsonschema-rs"
    with h5py.File(rawdata_run, "r") as f:
        description = describe(f)
    assert fast_validator().is_valid(description) and schema_problems(description) == []


def test_validator_on_float32_channel(tmp_path, rawdata_run):
    def fn(f):
        g = f["records/B13_001.vos"]
        attrs = dict(g["force"].attrs)
        data = g["force"][()]
        del g["force"]
        g.create_dataset("force", data=data.astype(np.float32)).attrs.update(attrs)
    assert any("float64" in p for p in validate_run(_broken(tmp_path, rawdata_run, fn)))


def test_validator_on_non_hdf5(tmp_path):
    p = tmp_path / "x.h5"
    p.write_text("no")
    (problem,) = validate_run(p)
    assert "not a readable HDF5 file" in problem


def test_schema_in_raw_data_schema_is_the_packaged_one():
    public = REPO / "raw_data_schema" / "run_file.schema.json"
    assert json.loads(public.read_text()) == load_schema()
    assert (REPO / "raw_data_schema" / "README.md").is_file()


def test_open_run_streams_records_in_manifest_order(rawdata_run, rawdata):
    with open_run(rawdata_run) as run:
        assert run.campaign.sledge_mass_kg == 1.32
        assert run.campaign.roles["velocity"] == "LDV vel"
        assert run.campaign.refused == () and len(run) == 3
        recs = run.iter_records()
        first = next(recs)
        assert (first.name, first.series, first.excitation_hz, first.drive_v, first.direction,
                first.sequence) == ("B13_001.vos", "B", 13.0, 0.06, "up", 1)
        assert first.sample_rate == rawdata.fs and first.t0 == rawdata.trig / rawdata.fs
        np.testing.assert_allclose(first.time()[:2], (rawdata.trig + np.arange(2)) / rawdata.fs,
                                   rtol=1e-15)
        np.testing.assert_allclose(first.force, rawdata.volts(13.0)[0] * 10.0, rtol=4e-16)
        assert first.displacement is not None and not first.flagged
        assert first.overload == {r: False for r in ("force", "acceleration", "velocity",
                                                     "displacement")}
        assert [r.name for r in recs] == ["B14_002.vos", "B13_003.txt"]
        assert [r.name for r in run.iter_records(excitation_hz=14.0)] == ["B14_002.vos"]


def test_open_run_refuses_other_files(tmp_path):
    p = tmp_path / "other.h5"
    with h5py.File(p, "w") as f:
        f.attrs["format"] = "something"
    with pytest.raises(FdlabInputError, match="not an fdlab run file"), open_run(p):
        pass


def test_no_displacement_role(tmp_path, rawdata):
    rig = rawdata.rig.replace('displacement = "LDV disp"\n', "")
    camp = rawdata.make_campaign(tmp_path / "c", rig=rig)
    out = tmp_path / "run.h5"
    ingest(camp, out)
    assert validate_run(out) == []
    with open_run(out) as run:
        rec = next(run.iter_records())
        assert rec.displacement is None
    with h5py.File(out) as f:  # the unmapped channel is kept, in volts-free SI
        extra = f["records/B13_001.vos/extra/LDV disp"]
        assert extra.attrs["calibration"]["quantity"] == b"displacement"
        np.testing.assert_allclose(extra[()], rawdata.volts(13.0)[3] * 1e-3, rtol=4e-16)


def test_interrupted_ingest_leaves_no_file(tmp_path, rawdata_campaign):
    out = tmp_path / "run.h5"

    def boom(name):
        if name == "B14_002.vos":
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ingest(rawdata_campaign, out, on_record=boom)
    assert list(tmp_path.glob("*.h5")) == [] and list(tmp_path.glob(".run.h5.*")) == []


def test_non_ascii_file_name(tmp_path, rawdata):
    # group and dataset names are written as UTF-8 links (low-level writer calls)
    camp = rawdata.make_campaign(tmp_path / "c", formats=("vos5",), freqs=(13.0,))
    (camp / "B13_001.vos").rename(camp / "Messung_ü.vos")
    manifest = camp / "manifest.csv"
    manifest.write_text(manifest.read_text().replace("B13_001.vos", "Messung_ü.vos"))
    rig = rawdata.rig.replace('displacement = "LDV disp"\n', "")
    (camp / "rig.toml").write_text(rig)
    out = tmp_path / "run.h5"
    assert ingest(camp, out).ok and validate_run(out) == []
    with h5py.File(out) as f:
        assert list(f["records"]) == ["Messung_ü.vos"]
        assert list(f["records/Messung_ü.vos/extra"]) == ["LDV disp"]
        assert f["records/Messung_ü.vos"].attrs["source_file"] == "Messung_ü.vos"
