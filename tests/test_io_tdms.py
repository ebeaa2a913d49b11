"""Issue 15 section 2: TDMS records, written here with npTDMS (not by fdlab): groups and
channels, the time axis from wf_increment and wf_start_offset, units from unit_string."""

from __future__ import annotations

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, TdmsWriter

from fdlab.io import read_record, resolve

FS = 5000.0
N = 1000


def wave(unit, inc=1 / FS, start=-0.002, **extra):
    return {"wf_increment": inc, "wf_start_offset": start, "unit_string": unit, **extra}


def write(path, channels, groups=("rig",)):
    with TdmsWriter(str(path)) as w:
        w.write_segment([GroupObject(g) for g in groups] + channels)
    return path


def signals():
    t = np.arange(N) / FS
    return 3.0 * np.sin(2 * np.pi * 25 * t), 0.4 * np.cos(2 * np.pi * 25 * t)


def test_tdms_channels_units_and_time_axis(tmp_path):
    force, disp = signals()
    p = write(tmp_path / "r.tdms", [
        ChannelObject("rig", "Force", force, properties=wave("kN")),
        ChannelObject("rig", "Disp", disp, properties=wave("mm")),
        ChannelObject("rig", "Drive", np.full(N, 0.5), properties=wave("V")),
    ])
    assert resolve(p).name == "tdms"
    rec = read_record(p)
    # wf_increment is one double, 1/FS: its inverse is FS within an ulp
    assert rec.sample_rate == pytest.approx(FS, rel=1e-15)
    assert rec.trig_delay == -10 and rec.t0 == pytest.approx(-0.002, rel=1e-12)
    f, x, v = rec.channels
    assert (f.label, f.quantity, f.source_unit) == ("Force", "force", "kN")
    np.testing.assert_array_equal(f.data, force * 1e3)  # kN -> N
    np.testing.assert_array_equal(x.data, disp * 1e-3)  # mm -> m
    assert v.quantity == "voltage"


def test_same_channel_name_in_two_groups_is_labelled_group_slash_channel(tmp_path):
    force, disp = signals()
    p = write(tmp_path / "r.tdms", [
        ChannelObject("damper", "x", disp, properties=wave("mm")),
        ChannelObject("actuator", "x", disp * 2, properties=wave("mm")),
        ChannelObject("damper", "F", force, properties=wave("N")),
    ], groups=("damper", "actuator"))
    labels = [c.label for c in read_record(p).channels]
    assert labels == ["damper/x", "F", "actuator/x"]  # group by group, as npTDMS lists them


@pytest.mark.parametrize("props, words", [
    ({"wf_start_offset": 0.0, "unit_string": "N"}, ["'Force'", "no wf_increment"]),
    ({"wf_increment": 1 / FS, "wf_start_offset": 0.0}, ["'Force'", "no unit_string"]),
    (wave("furlong"), ["'Force'", "unknown unit 'furlong'", "unit_string"]),
    (wave("N", inc=-1.0), ["'Force'", "positive sample period"]),
    (wave("N", inc=2 / FS), ["'Force'", "differs from the first channel"]),
    (wave("N", start=1.0), ["'Force'", "wf_start_offset", "start together"]),
])
def test_bad_channel_properties_are_refused_naming_the_channel(tmp_path, io_refused, props, words):
    force, disp = signals()
    p = write(tmp_path / "r.tdms", [
        ChannelObject("rig", "Disp", disp, properties=wave("mm")),
        ChannelObject("rig", "Force", force, properties=props),
    ])
    io_refused(p, *words)


def test_campaign_mixing_siglab_and_tdms_is_ingested(tmp_path, rawdata):
    from click.testing import CliRunner

    from fdlab.cli import main

    camp = rawdata.make_campaign(tmp_path / "c", formats=("vos5",), freqs=(13.0,))
    si = [v * k for v, k in zip(rawdata.volts(14.0), rawdata.si_per_volt, strict=True)]
    names = ("Force", "Accel", "LDV vel", "LDV disp")
    units, back = ("N", "g", "mm/s", "um"), (1.0, 1 / 9.80665, 1e3, 1e6)
    write(camp / "B14_002.tdms", [
        ChannelObject("rig", n, x * b, properties=wave(u, inc=1 / rawdata.fs,
                                                       start=rawdata.trig / rawdata.fs))
        for n, x, u, b in zip(names, si, units, back, strict=True)])
    with open(camp / "manifest.csv", "a") as fh:
        fh.write("B14_002.tdms,B,14,0.07,up,2\n")
    out = tmp_path / "run.h5"
    res = CliRunner().invoke(main, ["ingest", str(camp), "-o", str(out), "--no-progress"])
    assert res.exit_code == 0 and "2 records" in res.output, res.output
    import h5py

    with h5py.File(out) as f:
        g = f["records/B14_002.tdms"]
        assert g.attrs["record"]["trig_delay_samples"] == rawdata.trig
        # x * b / b: within two ulps
        np.testing.assert_allclose(g["acceleration"][()], si[1], rtol=1e-15)
