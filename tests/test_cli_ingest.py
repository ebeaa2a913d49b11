"""fdlab ingest / validate / info through click's CliRunner."""

from __future__ import annotations

import hashlib
from pathlib import Path

import h5py
import numpy as np
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.io.siglab_write import ChannelSpec, write_vos


def _tree_hash(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_ingest_validate_info(tmp_path, rawdata_campaign):
    before = _tree_hash(rawdata_campaign)
    out = tmp_path / "run.h5"
    r = _run("ingest", rawdata_campaign, "-o", out, "--no-progress")
    assert r.exit_code == 0, r.output
    assert "3 records" in r.output and "series B" in r.output and "13, 14 Hz" in r.output
    assert "0 refused" in r.output
    assert _tree_hash(rawdata_campaign) == before  # the source folder is never written to
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp left
    r = _run("validate", out)
    assert r.exit_code == 0 and "valid" in r.output
    r = _run("info", out)
    assert r.exit_code == 0, r.output
    assert "3 records" in r.output and "1.32 kg" in r.output
    lines = r.output.splitlines()
    assert any(line.split() == ["B", "13", "1", "1"] for line in lines), r.output
    assert any(line.split() == ["B", "14", "1", "0"] for line in lines), r.output
    assert "2560 Hz x3" in r.output and "8192 samples x3" in r.output


def test_refused_record_gives_nonzero_exit_and_is_recorded(tmp_path, rawdata_campaign):
    (rawdata_campaign / "B14_002.vos").write_bytes(b"broken")
    out = tmp_path / "run.h5"
    r = _run("ingest", rawdata_campaign, "-o", out, "--no-progress")
    assert r.exit_code == 1
    assert "refused:" in r.output and "B14_002.vos" in r.output and "Traceback" not in r.output
    with h5py.File(out) as f:
        assert list(f["records"]) == ["B13_001.vos", "B13_003.txt"]
        (line,) = [s.decode() for s in f["campaign/refused"][()]]
        assert "B14_002.vos" in line and "not a readable MAT-file" in line


def _overloaded_campaign(rawdata, folder: Path) -> Path:
    camp = rawdata.make_campaign(folder)
    v = rawdata.volts(13.0)
    specs = rawdata.channels(v, Force=ChannelSpec("Force", "N", eu_value=10.0, vrng=1.0,
                                                  overload=True, volts=v[0]))
    write_vos(camp / "B13_001.vos", specs, rawdata.fs, rawdata.trig, out_f1=13.0)
    return camp


def test_overload_flagged_without_strict_refused_with(tmp_path, rawdata):
    camp = _overloaded_campaign(rawdata, tmp_path / "c")
    out = tmp_path / "run.h5"
    r = _run("ingest", camp, "-o", out, "--no-progress")
    assert r.exit_code == 0, r.output
    assert "warning:" in r.output and "overload" in r.output
    with h5py.File(out) as f:
        g = f["records/B13_001.vos"]
        assert g.attrs["record"]["flagged"] == 1 and g["force"].attrs["calibration"]["overload"] == 1
        assert f["records/B14_002.vos"].attrs["record"]["flagged"] == 0
    assert "B13_001.vos: overload" in _run("info", out).output
    strict = tmp_path / "strict.h5"
    r = _run("ingest", camp, "-o", strict, "--strict", "--no-progress")
    assert r.exit_code == 1 and "--strict" in r.output
    with h5py.File(strict) as f:
        assert "B13_001.vos" not in f["records"] and f["campaign"].attrs["strict"] == 1


def test_clipped_channel_flagged(tmp_path, rawdata):
    camp = rawdata.make_campaign(tmp_path / "c")
    v = rawdata.volts(14.0)
    v[2] = np.clip(5 * v[2], -1.0, 1.0)  # velocity driven into its 1 V range
    write_vos(camp / "B14_002.vos", rawdata.channels(v), rawdata.fs, rawdata.trig, out_f1=14.0)
    out = tmp_path / "run.h5"
    r = _run("ingest", camp, "-o", out, "--no-progress")
    assert r.exit_code == 0 and "clipped" in r.output
    with h5py.File(out) as f:
        cal = f["records/B14_002.vos/velocity"].attrs["calibration"]
        assert cal["clipped"] == 1 and cal["clipped_samples"] > 0


def test_campaign_errors_are_one_line(tmp_path, rawdata_campaign):
    (rawdata_campaign / "rig.toml").write_text("[rig]\nsledge_mass_kg = -1\n")
    out = tmp_path / "run.h5"
    r = _run("ingest", rawdata_campaign, "-o", out, "--no-progress")
    assert r.exit_code == 1 and "Traceback" not in r.output
    (msg,) = [line for line in r.output.splitlines() if line.startswith("Error:")]
    assert "rig.toml" in msg and "sledge_mass_kg" in msg
    assert not out.exists()
    (rawdata_campaign / "rig.toml").unlink()
    r = _run("ingest", rawdata_campaign, "-o", out, "--no-progress")
    assert r.exit_code == 1 and "rig.toml is missing" in r.output


def test_output_inside_campaign_refused(rawdata_campaign):
    before = _tree_hash(rawdata_campaign)
    r = _run("ingest", rawdata_campaign, "-o", rawdata_campaign / "run.h5", "--no-progress")
    assert r.exit_code == 1 and "never writes to" in r.output
    assert _tree_hash(rawdata_campaign) == before


def test_all_refused_writes_nothing(tmp_path, rawdata_campaign):
    for p in rawdata_campaign.glob("B*"):
        p.write_bytes(b"x")
    out = tmp_path / "run.h5"
    r = _run("ingest", rawdata_campaign, "-o", out, "--no-progress")
    assert r.exit_code == 1 and "no record could be stored" in r.output
    assert not out.exists()


def test_validate_reports_problems(tmp_path, rawdata_campaign):
    out = tmp_path / "run.h5"
    assert _run("ingest", rawdata_campaign, "-o", out, "--no-progress").exit_code == 0
    with h5py.File(out, "r+") as f:
        del f["records/B13_001.vos/force"].attrs["unit"]
    r = _run("validate", out)
    assert r.exit_code == 1
    assert "/records/B13_001.vos/force: 'unit' is a required property" in r.output


def test_output_that_is_a_folder_and_folders_given_as_run_files(tmp_path, rawdata_campaign):
    target = tmp_path / "out.h5"
    target.mkdir()
    r = _run("ingest", rawdata_campaign, "-o", target, "--no-progress")
    assert r.exit_code == 1 and "is a folder" in r.output and "Traceback" not in r.output
    for cmd in ("info", "validate"):
        r = _run(cmd, target)
        assert r.exit_code == 1 and "is a folder, not a run file" in r.output
        r = _run(cmd, tmp_path / "missing.h5")
        assert r.exit_code == 1 and "no such run file" in r.output
