"""rig.toml, manifest.csv, folder cross-checks and role mapping."""

from __future__ import annotations

import numpy as np
import pytest

from fdlab.campaign import (
    CampaignBlanks,
    assign_roles,
    check_against_manifest,
    load_manifest,
    load_rig,
    open_campaign,
)
from fdlab.errors import FdlabInputError
from fdlab.io import read_record
from fdlab.io.siglab_write import ChannelSpec, write_vos

MANIFEST_HEAD = "file,series,excitation_hz,drive_v,direction,sequence\n"


def _one_line(info, *words):
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_rig_good(tmp_path, rawdata):
    p = tmp_path / "rig.toml"
    p.write_text(rawdata.rig + '\n[sensitivity]\nacceleration = { value = 0.1, unit = "g" }\n')
    rig = load_rig(p)
    assert rig.mass_kg == 1.32
    assert rig.roles == {"force": "Force", "acceleration": "Accel", "velocity": "LDV vel",
                         "displacement": "LDV disp"}
    assert rig.sensitivity["acceleration"].value == 0.1


@pytest.mark.parametrize("text, words", [
    ("[channels]\nforce='F'\n", ["sledge_mass_kg", "missing"]),
    ("[rig]\nsledge_mass_kg = 0\n", ["sledge_mass_kg", "must lie in [1e-09, 1e+06] kg"]),
    ("[rig]\nsledge_mass_kg = -1.3\n", ["sledge_mass_kg", "must lie in", "got -1.3 kg"]),
    ("[rig]\nsledge_mass_kg = 'heavy'\n", ["sledge_mass_kg", "must be a number", "'heavy'"]),
    ("[rig]\nsledge_mass_kg = nan\n", ["sledge_mass_kg", "finite"]),
    ("[rig\nsledge_mass_kg = 1\n", ["not valid TOML"]),
    ("[rig]\nsledge_mass_kg = 1\n", ["[channels]"]),
    ("[rig]\nsledge_mass_kg = 1\n[channels]\nforce='F'\nacceleration='A'\n",
     ["[channels] velocity", "missing"]),
    ("[rig]\nsledge_mass_kg = 1\n[channels]\nforce='F'\nacceleration='A'\nvelocity='V'\n"
     "jerk='J'\n", ["jerk", "unknown role"]),
    ("[rig]\nsledge_mass_kg = 1\n[channels]\nforce='F'\nacceleration='F'\nvelocity='V'\n",
     ["'F'", "each role needs its own channel"]),
    ("[rig]\nsledge_mass_kg = 1\n[channels]\nforce='F'\nacceleration='A'\nvelocity='V'\n"
     "[sensitivity]\nforce = { value = 2, unit = 'g' }\n", ["[sensitivity] force", "'g'"]),
    ("[rig]\nsledge_mass_kg = 1\n[channels]\nforce='F'\nacceleration='A'\nvelocity='V'\n"
     "[sensitivity]\nforce = { value = -2, unit = 'N' }\n", ["force.value", "must lie in"]),
])
def test_rig_bad(tmp_path, text, words):
    p = tmp_path / "rig.toml"
    p.write_text(text)
    with pytest.raises(FdlabInputError) as info:
        load_rig(p)
    _one_line(info, str(p), *words)


def test_rig_missing(tmp_path):
    with pytest.raises(FdlabInputError) as info:
        load_rig(tmp_path / "rig.toml")
    _one_line(info, "rig.toml", "missing")


def test_manifest_good(tmp_path):
    p = tmp_path / "manifest.csv"
    p.write_text(MANIFEST_HEAD + "a.vos,B,13,0.060,up,1\nb.txt, B ,13.5,0.065,down,2\n")
    rows = load_manifest(p).rows
    assert [(r.file, r.series, r.excitation_hz, r.drive_v, r.direction, r.sequence, r.line)
            for r in rows] == [("a.vos", "B", 13.0, 0.06, "up", 1, 2),
                               ("b.txt", "B", 13.5, 0.065, "down", 2, 3)]


@pytest.mark.parametrize("body, words", [
    ("a.vos,B,13,0.06,sideways,1\n", ["line 2 (a.vos)", "direction", "'sideways'", "'up', 'down'"]),
    ("a.vos,B,thirteen,0.06,up,1\n", ["line 2", "excitation_hz", "must be a number"]),
    ("a.vos,B,-13,0.06,up,1\n", ["excitation_hz", "must lie in [1e-06, 1e+06] Hz"]),
    ("a.vos,B,13,lots,up,1\n", ["drive_v", "must be a number", "'lots'"]),
    ("a.vos,B,13,-0.06,up,1\n", ["drive_v", "must lie in [0, 10000] V"]),
    ("a.vos,B,13,0.06,up,first\n", ["sequence", "must be a whole number", "'first'"]),
    ("a.vos,B,13,0.06,up,1.5\n", ["sequence", "must be a whole number", "1.5"]),
])
def test_manifest_bad_row_is_refused_alone(tmp_path, body, words):
    # a bad value refuses its own row only; the good row after it is kept
    p = tmp_path / "manifest.csv"
    p.write_text(MANIFEST_HEAD + body + "b.vos,B,13,0.06,up,2\n")
    m = load_manifest(p)
    assert [r.file for r in m.rows] == ["b.vos"]
    [(name, msg)] = m.refused
    assert name == "a.vos" and "\n" not in msg and str(p) in msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("body, words", [
    ("a.vos,B,13,0.06,up,1\na.vos,B,13,0.07,up,2\n", ["line 3", "'a.vos'", "listed twice"]),
    ("", ["no rows"]),
])
def test_manifest_bad(tmp_path, body, words):
    p = tmp_path / "manifest.csv"
    p.write_text(MANIFEST_HEAD + body)
    with pytest.raises(FdlabInputError) as info:
        load_manifest(p)
    _one_line(info, str(p), *words)


def test_manifest_missing_column(tmp_path):
    p = tmp_path / "manifest.csv"
    p.write_text("file,series,excitation_hz,drive_v,sequence\na.vos,B,13,0.06,1\n")
    with pytest.raises(FdlabInputError) as info:
        load_manifest(p)
    _one_line(info, "line 1", "direction")


def test_missing_and_unlisted_files_are_named(rawdata_campaign):
    (rawdata_campaign / "B13_001.vos").rename(rawdata_campaign / "B13_099.vos")
    (rawdata_campaign / "README").write_text("notes\n")
    c = open_campaign(rawdata_campaign)
    assert len(c.problems) == 2
    assert "B13_001.vos" in c.problems[0] and "missing" in c.problems[0]
    assert "B13_099.vos" in c.problems[1] and "not listed" in c.problems[1]
    assert [r.file for r in c.present] == ["B14_002.vos", "B13_003.txt"]
    assert len(c.notes) == 1 and "README" in c.notes[0]


def test_roles_and_eu_off_sensitivity(tmp_path, rawdata):
    v = rawdata.volts()
    specs = rawdata.channels(v, Accel=ChannelSpec("Accel", "Volts", eu_on=False, volts=v[1]))
    rec = read_record(write_vos(tmp_path / "r.vos", specs, rawdata.fs))
    rig_path = tmp_path / "rig.toml"
    rig_path.write_text(rawdata.rig)
    with pytest.raises(FdlabInputError) as info:
        assign_roles(rec, load_rig(rig_path))
    _one_line(info, "'Accel'", "EU off", "[sensitivity] acceleration")
    rig_path.write_text(rawdata.rig + '[sensitivity]\nacceleration = { value = 0.5, unit = "g" }\n')
    roles = assign_roles(rec, load_rig(rig_path))
    a = roles["acceleration"]
    np.testing.assert_allclose(a.data, v[1] * 0.5 * 9.80665, rtol=4e-16)
    assert (a.quantity, a.unit, a.source_unit, a.sensitivity_source) == \
        ("acceleration", "m/s^2", "g", "rig.toml")
    assert set(roles) == {"force", "acceleration", "velocity", "displacement"}


def test_role_without_channel_and_wrong_quantity(tmp_path, rawdata):
    rec = read_record(write_vos(tmp_path / "r.vos", rawdata.channels(), rawdata.fs))
    rig_path = tmp_path / "rig.toml"
    rig_path.write_text(rawdata.rig.replace('"LDV vel"', '"Laser"'))
    with pytest.raises(FdlabInputError) as info:
        assign_roles(rec, load_rig(rig_path))
    _one_line(info, "no channel labelled 'Laser'", "'LDV vel'", str(rig_path), "velocity")
    rig_path.write_text(rawdata.rig.replace('velocity = "LDV vel"\ndisplacement = "LDV disp"',
                                            'velocity = "LDV disp"\ndisplacement = "LDV vel"'))
    with pytest.raises(FdlabInputError) as info:
        assign_roles(rec, load_rig(rig_path))
    _one_line(info, "'LDV disp'", "velocity", "displacement")


def _row(tmp_path, f):
    p = tmp_path / "manifest.csv"
    p.write_text(MANIFEST_HEAD + f"r.vos,B,{f},0.06,up,1\n")
    return load_manifest(p).rows[0]


def test_outf1_must_agree_with_manifest(tmp_path, rawdata):
    rec = read_record(write_vos(tmp_path / "r.vos", rawdata.channels(), rawdata.fs, out_f1=13.0))
    check_against_manifest(rec, _row(tmp_path, 13))  # agrees: no error
    check_against_manifest(rec, _row(tmp_path, 13.0005))  # 3.8e-5 relative: within 1e-4
    with pytest.raises(FdlabInputError) as info:
        check_against_manifest(rec, _row(tmp_path, 14))
    _one_line(info, "r.vos", "OutF1", "13 Hz", "14 Hz", "line 2")


def test_record_shorter_than_25_periods_is_not_refused_at_ingest(tmp_path, rawdata):
    # 25 periods of 13 Hz at 2560 Hz = 4923.08 samples: 4923 is fewer, but such a record
    # is stored; process rejects it when it is shorter than one block (tests/test_io_short.py)
    v = [x[:4923] for x in rawdata.volts()]
    rec = read_record(write_vos(tmp_path / "r.vos", rawdata.channels(v), rawdata.fs))
    assert rec.duration * 13 < 25
    check_against_manifest(rec, _row(tmp_path, 13))  # no error


def test_blanks_of_both_files_are_named_together(rawdata_campaign):
    rig, man = rawdata_campaign / "rig.toml", rawdata_campaign / "manifest.csv"
    rig.write_text(rig.read_text().replace('"LDV vel"', '""'))
    man.write_text(man.read_text().replace("B14_002.vos,B,14,0.065,up,2",
                                           "B14_002.vos,,14,0.065,up,"))
    with pytest.raises(CampaignBlanks) as info:
        open_campaign(rawdata_campaign)
    assert info.value.lines == (
        f"{rig}: [channels] velocity is blank: the label of the velocity channel as written "
        "in the records",
        f"{man}: series is blank in 1 row, line 3 (B14_002.vos): the measurement series "
        "(e.g. A to D)",
        f"{man}: sequence is blank in 1 row, line 3 (B14_002.vos): the acquisition order "
        "within the series, 1, 2, ...",
    )
    assert str(info.value).count("\n") == 3  # a heading and one line per kind


def test_manifest_with_byte_order_mark(tmp_path):
    # spreadsheet programs save "CSV UTF-8" with a BOM and CRLF line ends
    p = tmp_path / "manifest.csv"
    p.write_bytes(b"\xef\xbb\xbf" + (MANIFEST_HEAD + "a.vos,B,13,0.06,up,1\n").replace(
        "\n", "\r\n").encode())
    (row,) = load_manifest(p).rows
    assert (row.file, row.sequence) == ("a.vos", 1)
