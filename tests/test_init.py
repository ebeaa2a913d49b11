"""``fdlab init``: a campaign scaffolded from a folder of records, and its blanks.

The records come from ``fdlab synth`` (whose own rig.toml and manifest.csv are the
independent truth the scaffold is compared with, and are then deleted), and from
fdlab's SigLab writer for the cases synth does not make (EU-off channels found by their
label, acquisition times out of file order, a label that needs TOML quoting).
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import sys
from pathlib import Path

import h5py
import pytest
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.io.siglab_write import ChannelSpec, save_mat, vos_variables, write_txt, write_vos
from fdlab.scaffold import guess_series

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: two series of 6 records at 512 Hz (2 s: 26 periods of 13 Hz), every 3rd a text export
SCENE = """
[campaign]
seed = 3
txt_every = 3
[acquisition]
decimation = 100
frame_length = 1024
pretrigger = 32
[sweep]
levels = 3
[[series]]
name = "A"
Fs = 0.7
frequencies_hz = [13]
[[series]]
name = "B"
Fs = 0.6
frequencies_hz = [13]
"""


def _run(*args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    return r


def _csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def _synth(tmp_path: Path, scene: str = SCENE) -> tuple[Path, str, str]:
    """A synth campaign without its rig.toml and manifest.csv (returned as text)."""
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text(scene)
    camp = tmp_path / "camp"
    r = _run("synth", scene_file, "-o", camp, "--no-progress")
    assert r.exit_code == 0, r.output
    rig, manifest = (camp / "rig.toml").read_text(), (camp / "manifest.csv").read_text()
    (camp / "rig.toml").unlink()
    (camp / "manifest.csv").unlink()
    return camp, rig, manifest


def _split(output: str) -> tuple[str, str]:
    head, manifest = output.split("\n==> manifest.csv <==\n")
    assert head.startswith("==> rig.toml <==\n")
    return head.removeprefix("==> rig.toml <==\n"), manifest


def test_init_prints_a_scaffold_that_matches_the_synth_campaign(tmp_path):
    camp, rig_true, manifest_true = _synth(tmp_path)
    before = sorted(p.name for p in camp.iterdir())
    r = _run("init", camp)
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in camp.iterdir()) == before  # without --write: nothing written
    rig_text, manifest_text = _split(r.output)
    rig = tomllib.loads(rig_text)
    truth = tomllib.loads(rig_true)
    assert rig["channels"] == truth["channels"]  # every role found from the units
    assert rig["rig"] == {"sledge_mass_kg": ""} and "sensitivity" not in rig
    rows, true_rows = _csv(manifest_text), _csv(manifest_true)
    assert len(rows) == len(true_rows) == 12
    by_file = {t["file"]: t for t in true_rows}
    for row in rows:
        t = by_file[row["file"]]
        # series from the name, sequence from the acquisition time: as synth planned them
        assert (row["series"], row["sequence"]) == (t["series"], t["sequence"])
        if row["file"].endswith(".vos"):  # OutF1 read back exactly (13 Hz)
            assert float(row["excitation_hz"]) == float(t["excitation_hz"])
        else:  # a text export has no generator frequency
            assert row["excitation_hz"] == ""
        assert row["drive_v"] == row["direction"] == ""
    assert [(r["series"], int(r["sequence"])) for r in rows] == \
        sorted((t["series"], int(t["sequence"])) for t in true_rows)


def test_init_write_then_ingest_names_the_blanks_then_runs(tmp_path):
    scene = SCENE.replace("[sweep]", "[channels.acceleration]\neu_on = false\n[sweep]")
    camp, rig_true, manifest_true = _synth(tmp_path, scene)
    r = _run("init", camp, "--write")
    assert r.exit_code == 0, r.output
    rig = tomllib.loads((camp / "rig.toml").read_text())
    assert rig["channels"]["acceleration"] == "Accel"  # EU off: found by its label
    assert rig["sensitivity"] == {"acceleration": {"value": "", "unit": ""}}

    out = tmp_path / "run.h5"
    r = _run("ingest", camp, "-o", out, "--no-progress")
    assert r.exit_code == 1 and not out.exists()
    lines = r.output.splitlines()
    assert lines[0] == f"Error: {camp}: 5 kinds of blank still to fill in (see " \
                       "docs/campaign-format.md):"
    rig_p, man_p = camp / "rig.toml", camp / "manifest.csv"
    assert lines[1:] == [
        f"  {rig_p}: [rig] sledge_mass_kg is blank: the moving mass m of Eq. 18 in kg "
        "(sledge + friction head + force-cell half)",
        f"  {rig_p}: [sensitivity] acceleration value and unit are blank: units per volt and "
        "the unit of the acceleration channel, recorded with EU off",
        # the text exports (every 3rd record of each series, rows 4, 7, 11, 14)
        f"  {man_p}: excitation_hz is blank in 4 rows, lines 4, 7, 10, 13 (A13_003.txt, "
        "A13_006.txt, B13_003.txt and 1 more): the generator frequency in Hz",
        f"  {man_p}: drive_v is blank in 12 rows, lines 2-13 (A13_001.vos, A13_002.vos, "
        "A13_003.txt and 9 more): the drive amplitude in V sent to the amplifier",
        f"  {man_p}: direction is blank in 12 rows, lines 2-13 (A13_001.vos, A13_002.vos, "
        "A13_003.txt and 9 more): up or down (amplitude increased or decreased)",
    ]

    # fill the blanks with synth's own values: the campaign then ingests as synth's does
    truth = {t["file"]: t for t in _csv(manifest_true)}
    rows = _csv(man_p.read_text())
    for row in rows:
        for col in ("excitation_hz", "drive_v", "direction"):
            row[col] = row[col] or truth[row["file"]][col]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    man_p.write_text(buf.getvalue())
    true_rig = tomllib.loads(rig_true)
    sens = true_rig["sensitivity"]["acceleration"]
    rig_p.write_text(rig_p.read_text()
                     .replace('sledge_mass_kg = ""', f'sledge_mass_kg = {true_rig["rig"]["sledge_mass_kg"]}')
                     .replace('value = ""', f'value = {sens["value"]}')
                     .replace('unit = ""', f'unit = "{sens["unit"]}"'))
    r = _run("ingest", camp, "-o", out, "--no-progress")
    assert r.exit_code == 0, r.output
    assert "12 records" in r.output and "0 refused" in r.output
    with h5py.File(out) as f:
        assert sorted(f["records"]) == sorted(truth)
        for name in truth:
            a = f["records"][name].attrs
            assert int(a["sequence"]) == int(truth[name]["sequence"])
            assert a["series"] == truth[name]["series"]


def test_init_never_overwrites(tmp_path):
    camp, _, _ = _synth(tmp_path)
    (camp / "manifest.csv").write_text("mine\n")
    r = _run("init", camp, "--write")
    assert r.exit_code == 1
    assert r.output.splitlines() == [f"Error: {camp / 'manifest.csv'}: already exists; fdlab "
                                     "init never overwrites it: move it away first (without "
                                     "--write, fdlab init only prints both files)"]
    assert (camp / "manifest.csv").read_text() == "mine\n"
    assert not (camp / "rig.toml").exists()  # nothing half-written either


def _chans(n=1024, **eu_off):
    import numpy as np

    t = np.arange(n) / 512.0
    v = np.sin(2 * np.pi * 13 * t)
    specs = [ChannelSpec("Force", "N", eu_value=10.0, vrng=2.0, volts=0.5 * v),
             ChannelSpec("Beschl.", "g", eu_value=1.0, vrng=2.0, volts=0.3 * v),
             ChannelSpec('LDV "vel" \\ 2', "mm/s", eu_value=100.0, vrng=2.0, volts=0.2 * v)]
    return [ChannelSpec(s.label, "Volts", eu_on=False, vrng=2.0, volts=s.volts)
            if s.label in eu_off.get("labels", ()) else s for s in specs]


def test_eu_off_roles_quoting_and_acquisition_order(tmp_path):
    camp = tmp_path / "recs"
    camp.mkdir()
    t0 = dt.datetime(2024, 5, 2, 9, 0, 0)
    # names in one order, acquisition times in the reverse order
    for i, name in enumerate(["X_1.vos", "X_2.vos", "X_3.vos"]):
        write_vos(camp / name, _chans(labels=("Beschl.", 'LDV "vel" \\ 2')), 512.0, -8,
                  acquired=t0 - dt.timedelta(minutes=i), out_f1=13.0)
    r = _run("init", camp)
    assert r.exit_code == 0, r.output
    rig_text, manifest_text = _split(r.output)
    rig = tomllib.loads(rig_text)  # the quote and the backslash are escaped by tomli-w
    # Force by its unit; 'Beschl.' and the velocity are EU off and their labels match no
    # role word of fdlab.scaffold.ROLE_WORDS except 'vel': acceleration is left blank
    assert rig["channels"] == {"force": "Force", "acceleration": "", "velocity": 'LDV "vel" \\ 2'}
    assert rig["sensitivity"] == {"velocity": {"value": "", "unit": ""}}
    listed = [" ".join(line.split()) for line in rig_text.splitlines()]
    assert "# 'Beschl.' EU off (volts), 3 records -> (no role)" in listed
    assert "# 'Force' EU on, N, 3 records -> force" in listed
    rows = _csv(manifest_text)
    assert [(r["file"], r["sequence"]) for r in rows] == \
        [("X_3.vos", "1"), ("X_2.vos", "2"), ("X_1.vos", "3")]
    assert {r["series"] for r in rows} == {"X"}


def test_records_without_acquisition_time_follow_file_order(tmp_path):
    camp = tmp_path / "recs"
    camp.mkdir()
    write_vos(camp / "a2.vos", _chans(), 512.0, acquired=dt.datetime(2024, 1, 1, 10))
    write_txt(camp / "a1.txt", _chans(), 512.0)  # the banner carries a time too
    variables = vos_variables(_chans(), 512.0)
    del variables["vi_timestamp"]  # a record without acquisition time
    save_mat(camp / "a3.vos", variables)
    (camp / "broken.vos").write_bytes(b"not a MAT-file")
    r = _run("init", camp)
    assert r.exit_code == 0, r.output
    rows = _csv(_split(r.stdout)[1])
    # a3 and broken have no time: series 'a' in file order, 'broken' alone
    assert [(r["file"], r["series"], r["sequence"]) for r in rows] == \
        [("a1.txt", "a", "1"), ("a2.vos", "a", "2"), ("a3.vos", "a", "3"),
         ("broken.vos", "broken", "1")]
    notes = [line for line in r.stderr.splitlines() if line.startswith("note:")]
    assert any("broken.vos" in n and "ingest will refuse it" in n for n in notes), notes
    assert any("series a: 1 of 3 records have no acquisition time" in n for n in notes), notes


@pytest.mark.parametrize("name, series", [
    ("B13_001.vos", "B"), ("AB_7.txt", "AB"), ("13Hz_001.vos", "13Hz"), ("0042.vos", ""),
])
def test_guess_series(name, series):
    assert guess_series(name) == series


def test_init_refuses_a_folder_without_records(tmp_path):
    (tmp_path / "notes.txt.bak").write_text("x")
    r = _run("init", tmp_path)
    assert r.exit_code == 1 and "no record files" in r.output and str(tmp_path) in r.output
    r = _run("init", tmp_path / "nope")
    assert r.exit_code == 1 and "not a folder" in r.output


def test_init_write_failure_is_one_line(tmp_path, monkeypatch):
    # a read-only folder, as the OS reports it (the tests run as root, which ignores modes)
    import errno
    import os

    import fdlab.scaffold

    def refuse(path, text):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))

    camp = tmp_path / "recs"
    camp.mkdir()
    write_vos(camp / "a1.vos", _chans(), 512.0, out_f1=13.0)
    monkeypatch.setattr(fdlab.scaffold, "write_text_atomic", refuse)
    r = _run("init", camp, "--write")
    assert r.exit_code == 1 and len(r.output.splitlines()) == 1, r.output
    assert f"{camp / 'rig.toml'}: cannot be written (Read-only file system)" in r.output
