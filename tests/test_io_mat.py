"""The .vos/.mat reader (MAT Level 5 and 4) against closed-form records written by the writer."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from fdlab.errors import FdlabInputError
from fdlab.io import formats, read_record, resolve
from fdlab.io.mat_vos import is_vos, read_vos
from fdlab.io.siglab_write import (
    ChannelSpec,
    save_mat,
    vos2_variables,
    vos_variables,
    write_txt,
    write_vos,
)


@pytest.mark.parametrize("level", [5, 4])
def test_round_trip_si_samples_and_metadata(tmp_path, rawdata, level):
    volts = rawdata.volts()
    path = write_vos(tmp_path / "r.vos", rawdata.channels(volts), rawdata.fs, rawdata.trig,
                     level=level, out_f1=13.0)
    rec = read_vos(path)
    key = "DSPt vos_2 file" if level == 5 else "DSPt vos_1 file"  # v2 needs Level 5
    assert rec.format_detail == f"MAT level {level}, {key}"
    assert [c.label for c in rec.channels] == ["Force", "Accel", "LDV vel", "LDV disp"]
    assert [c.unit for c in rec.channels] == ["N", "m/s^2", "m/s", "m"]
    assert [c.source_unit for c in rec.channels] == ["N", "g", "mm/s", "um"]
    for ch, v, k in zip(rec.channels, volts, rawdata.si_per_volt, strict=True):
        # one or two roundings of a double product: 4 ulp
        np.testing.assert_allclose(ch.data, v * k, rtol=4 * np.finfo(float).eps, atol=0)
        assert ch.vrng == 1.0 and not ch.overload and not ch.clipping.clipped
    assert rec.sample_rate == rawdata.fs
    assert rec.trig_delay == rawdata.trig and rec.t0 == rawdata.trig / rawdata.fs < 0
    assert rec.n_samples == rawdata.n
    assert rec.out_f1 == 13.0 and rec.out_function == "sine1"
    assert rec.acquired == "2007-03-14T15:41:07"
    assert len(rec.sha256) == 64


def test_unit_factors_against_definitions(tmp_path, rawdata):
    """kN, lbf, Gs, um/s, in/s, m/s2, in, mm: factors from the unit definitions (NIST SP 811)."""
    v = np.linspace(-0.5, 0.5, rawdata.n)
    cases = {"kN": 1e3, "lbf": 4.4482216152605, "Gs": 9.80665, "m/s2": 1.0, "um/s": 1e-6,
             "in/s": 0.0254, "in": 0.0254, "mm": 1e-3}
    specs = [ChannelSpec(f"c{i}", u, eu_value=2.0, volts=v) for i, u in enumerate(cases)]
    rec = read_vos(write_vos(tmp_path / "u.vos", specs, rawdata.fs))
    for ch, k in zip(rec.channels, cases.values(), strict=True):
        np.testing.assert_allclose(ch.data, v * 2.0 * k, rtol=1e-13)  # 13 digits of the literal


def test_eu_off_channel_stays_in_volts(tmp_path, rawdata):
    v = rawdata.volts()
    specs = rawdata.channels(v, Accel=ChannelSpec("Accel", "Volts", eu_on=False, volts=v[1]))
    ch = read_vos(write_vos(tmp_path / "r.vos", specs, rawdata.fs)).channel("Accel")
    assert ch.quantity == "voltage" and not ch.eu_on and ch.sensitivity_source == "none"
    np.testing.assert_array_equal(ch.data, v[1])


def test_overload_flag_and_clipping_runs(tmp_path, rawdata):
    n = rawdata.n
    force = np.zeros(n)
    force[100:110] = 1.0  # 10 samples at +Vrng
    force[500:503] = -1.0  # 3 at -Vrng
    force[900] = 0.99995  # within the 1e-4 tolerance
    accel = 0.999 * np.sin(np.arange(n) * 0.05)  # peaks at 99.9 % of range: not clipped
    specs = rawdata.channels([force, accel, *rawdata.volts()[2:]])
    specs[1] = ChannelSpec("Accel", "g", vrng=1.0, overload=True, volts=accel)
    rec = read_vos(write_vos(tmp_path / "c.vos", specs, rawdata.fs))
    f, a = rec.channel("Force"), rec.channel("Accel")
    assert (f.clipping.samples, f.clipping.runs, f.clipping.method) == (14, 3, "vrng")
    assert not a.clipping.clipped
    assert a.overload and not f.overload


def test_clipping_only_at_the_negative_rail(tmp_path, rawdata):
    # the reader's per-column peak max|v| must see a channel clipped at -Vrng only
    accel = 0.5 * np.sin(np.arange(rawdata.n) * 0.05)
    accel[200:204] = -1.0
    specs = rawdata.channels([rawdata.volts()[0], accel, *rawdata.volts()[2:]])
    c = read_vos(write_vos(tmp_path / "n.vos", specs, rawdata.fs)).channel("Accel").clipping
    assert (c.samples, c.runs) == (4, 1)


def test_is_vos_never_raises(tmp_path, rawdata):
    good = write_vos(tmp_path / "g.vos", rawdata.channels(), rawdata.fs)
    old = write_vos(tmp_path / "g4.mat", rawdata.channels(), rawdata.fs, level=4)
    txt = write_txt(tmp_path / "g.txt", rawdata.channels(), rawdata.fs)
    junk = tmp_path / "junk.vos"
    junk.write_bytes(b"\x00\x01garbage" * 10)
    empty = tmp_path / "empty.vos"
    empty.write_bytes(b"")
    other_mat = tmp_path / "other.mat"
    scipy.io.savemat(other_mat, {"x": np.ones(3)})
    assert is_vos(good) and is_vos(old)
    for p in (txt, junk, empty, other_mat, tmp_path / "missing.vos", tmp_path):
        assert is_vos(p) is False


def test_registry_selects_by_extension_and_names_supported(tmp_path, rawdata):
    assert {"vos", "siglab-txt"} <= set(formats())
    p = write_vos(tmp_path / "r.MAT", rawdata.channels(), rawdata.fs)
    assert resolve(p).name == "vos" and read_record(p).n_samples == rawdata.n
    (tmp_path / "r.xyz").write_bytes(b"\x00\x01 no record")
    with pytest.raises(FdlabInputError, match=r"r\.xyz.*vos \(\.vos, \.vna, \.vsa, \.mat\)"):
        resolve(tmp_path / "r.xyz")
    with pytest.raises(FdlabInputError, match="allowed values are vos, siglab-txt"):
        read_record(p, format="uff")


# ---- bad input: each a one-line FdlabInputError naming the file and the variable -----------

def _bad(tmp_path, rawdata, change, level=5):
    d = vos_variables(rawdata.channels(), rawdata.fs, rawdata.trig, level=level)
    change(d)
    return save_mat(tmp_path / "bad.vos", d, level)


def _refused(path, *words):
    with pytest.raises(FdlabInputError) as info:
        read_vos(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    for w in words:
        assert w in msg, msg
    return msg


def test_truncated_file(tmp_path, rawdata):
    good = write_vos(tmp_path / "g.vos", rawdata.channels(), rawdata.fs)
    cut = tmp_path / "cut.vos"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    _refused(cut, "truncated")


def test_not_a_mat_file(tmp_path):
    p = tmp_path / "text.vos"
    p.write_text("this is not a MAT-file\n" * 20)
    _refused(p, "not a readable MAT-file")


@pytest.mark.parametrize("key", ["DSPt vfs_2 file", "hello"])
def test_wrong_key(tmp_path, rawdata, key):
    _refused(_bad(tmp_path, rawdata, lambda d: d.update(key=np.array([key]))), "key", key)


@pytest.mark.parametrize("name", ["key", "TimeDat", "SampleRate", "ChanStat", "ChanLabel",
                                  "EULabel", "TimeMap", "TrigDelay"])
def test_missing_variable(tmp_path, rawdata, name):
    _refused(_bad(tmp_path, rawdata, lambda d: d.pop(name)), repr(name), "missing")


def test_zoom_center_freq(tmp_path, rawdata):
    _refused(_bad(tmp_path, rawdata, lambda d: d.update(CenterFreq=np.array([[200.0]]))),
             "CenterFreq", "zoom")


def test_complex_timedat(tmp_path, rawdata):
    _refused(_bad(tmp_path, rawdata, lambda d: d.update(TimeDat=d["TimeDat"] * (1 + 1j))),
             "TimeDat", "complex")


@pytest.mark.parametrize("change", [
    lambda d: d.update(Tvec=d["Tvec"] + 0.5 / 2560),  # half a sample late
    lambda d: d.update(Tvec=d["Tvec"][:-1]),  # one instant short
    lambda d: d.update(SampleRate=np.array([[5120.0]])),  # rate that Tvec does not follow
    lambda d: d.update(TrigDelay=np.array([[-21.0]])),  # delay that Tvec does not follow
])
def test_tvec_mismatch(tmp_path, rawdata, change):
    _refused(_bad(tmp_path, rawdata, change), "Tvec")


@pytest.mark.parametrize("level", [5, 4])
@pytest.mark.parametrize("change", [
    lambda d: d.update(ChanStat=np.vstack([d["ChanStat"], [5, 1, 1, 0, 1]])),
    lambda d: d.update(ChanLabel=np.append(d["ChanLabel"], "Extra~".ljust(20))),
    lambda d: d.update(TimeMap=d["TimeMap"][:3]),
    lambda d: d.update(TimeDat=np.column_stack([d["TimeDat"], d["TimeDat"][:, 0]])),
])
def test_channel_counts_disagree(tmp_path, rawdata, change, level):
    _refused(_bad(tmp_path, rawdata, change, level), "channel counts disagree")


def test_timemap_names_unknown_channel(tmp_path, rawdata):
    _refused(_bad(tmp_path, rawdata, lambda d: d["TimeMap"].__setitem__((3, 0), 9.0)),
             "TimeMap", "channel 9")


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_nan_inf_samples(tmp_path, rawdata, value):
    _refused(_bad(tmp_path, rawdata, lambda d: d["TimeDat"].__setitem__((7, 2), value)),
             "TimeDat", "NaN/Inf", "'LDV vel'")


@pytest.mark.parametrize("unit", ["furlong", "Volts", ""])
def test_unknown_eulabel(tmp_path, rawdata, unit):
    specs = rawdata.channels()
    specs[2] = ChannelSpec("LDV vel", unit, eu_value=100.0, volts=specs[2].volts)
    path = write_vos(tmp_path / "u.vos", specs, rawdata.fs, version=1)
    _refused(path, "EULabel", "'LDV vel'", "known units are")


def test_sample_rate_not_a_decimation(tmp_path, rawdata):
    def change(d):
        d.update(SampleRate=np.array([[3000.0]]), Tvec=d["Tvec"] * 2560 / 3000)
    _refused(_bad(tmp_path, rawdata, change), "SampleRate", "SystemClk")


def test_duplicate_labels(tmp_path, rawdata):
    specs = rawdata.channels()
    specs[3] = ChannelSpec("LDV vel", "um", eu_value=1000.0, volts=specs[3].volts)
    _refused(write_vos(tmp_path / "d.vos", specs, rawdata.fs), "ChanLabel", "'LDV vel'")


@pytest.mark.parametrize("n", [1, 2, 64])
@pytest.mark.parametrize("how", [dict(version=2), dict(version=1), dict(level=4)])
def test_one_channel_and_tiny_records_survive_squeezing(tmp_path, n, how):
    """loadmat(squeeze_me=True) turns a 1 x 1 struct array (scmeas of channel 1 alone)
    into the struct and 1-element arrays into scalars; the reader reshapes by size."""
    v = np.linspace(-0.1, 0.1, n)
    rec = read_vos(write_vos(tmp_path / "one.vos", [ChannelSpec("Force", "N", eu_value=10.0,
                                                                volts=v)], 2560.0, -1, **how))
    assert rec.n_samples == n and rec.trig_delay == -1 and rec.channels[0].number == 1
    np.testing.assert_allclose(rec.channels[0].data, 10.0 * v, rtol=1e-15)


# ---- the same catalogue for version 2 (key DSPt vos_2 file, struct SLm) ----------------------

def _bad2(tmp_path, rawdata, change):
    d = vos2_variables(rawdata.channels(), rawdata.fs, rawdata.trig)
    change(d)
    return save_mat(tmp_path / "bad2.vos", d, 5)


def _entry(d, n):
    return d["SLm"]["scmeas"][0, n - 1]


def _drop_scmeas_field(name):
    from numpy.lib import recfunctions

    def change(d):
        d["SLm"]["scmeas"] = recfunctions.drop_fields(d["SLm"]["scmeas"], name, usemask=False)
    return change


@pytest.mark.parametrize("version", [1, 2])
def test_truncated_file_both_versions(tmp_path, rawdata, version):
    good = write_vos(tmp_path / "g.vos", rawdata.channels(), rawdata.fs, version=version)
    cut = tmp_path / "cut.vos"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    _refused(cut, "truncated")


@pytest.mark.parametrize("key", ["DSPt vfs_2 file", "DSPt vos_3 file", "hello"])
def test_wrong_key_v2(tmp_path, rawdata, key):
    _refused(_bad2(tmp_path, rawdata, lambda d: d.update(key=np.array([key]))), "key", key)


@pytest.mark.parametrize("name", ["key", "SampleRate", "SLm"])
def test_missing_variable_v2(tmp_path, rawdata, name):
    _refused(_bad2(tmp_path, rawdata, lambda d: d.pop(name)), repr(name), "missing")


@pytest.mark.parametrize("name", ["clist", "scmeas", "tdxvec"])
def test_missing_slm_field(tmp_path, rawdata, name):
    _refused(_bad2(tmp_path, rawdata, lambda d: d["SLm"].pop(name)), f"SLm.{name}", "missing")


@pytest.mark.parametrize("name", ["tdmeas", "eu_on_off", "eu_val", "fs_val"])
def test_missing_scmeas_field(tmp_path, rawdata, name):
    _refused(_bad2(tmp_path, rawdata, _drop_scmeas_field(name)), f"SLm.scmeas(1).{name}",
             "missing")


@pytest.mark.parametrize("change, field", [
    (lambda d: d.update(CenterFreq=np.array([[200.0]])), "CenterFreq"),
    (lambda d: d["SLm"].update(zoomcf=200.0), "SLm.zoomcf"),
    (lambda d: _entry(d, 2).__setitem__("tdmeas", _entry(d, 2)["tdmeas"] * (1 + 1j)),
     "SLm.scmeas(2).tdmeas"),
])
def test_zoom_v2(tmp_path, rawdata, change, field):
    _refused(_bad2(tmp_path, rawdata, change), field, "zoom")


@pytest.mark.parametrize("change", [
    lambda d: d["SLm"].update(tdxvec=d["SLm"]["tdxvec"] + 0.5 / 2560),  # half a sample late
    lambda d: d.update(SampleRate=np.array([[5120.0]])),  # a rate tdxvec does not follow
])
def test_tdxvec_mismatch(tmp_path, rawdata, change):
    _refused(_bad2(tmp_path, rawdata, change), "SLm.tdxvec")


def test_clist_names_a_channel_scmeas_lacks(tmp_path, rawdata):
    _refused(_bad2(tmp_path, rawdata, lambda d: d["SLm"].update(clist=np.array([[1.0, 2, 3, 9]]))),
             "SLm.scmeas has 4 entries", "channel 9")


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_nan_inf_samples_v2(tmp_path, rawdata, value):
    _refused(_bad2(tmp_path, rawdata, lambda d: _entry(d, 3)["tdmeas"].__setitem__((0, 7), value)),
             "tdmeas", "NaN/Inf", "'LDV vel'")


@pytest.mark.parametrize("unit", ["furlong", "Volts", ""])
def test_unknown_eu_string(tmp_path, rawdata, unit):
    def change(d):
        _entry(d, 3)["eu_string"] = unit
        d["EULabel"][2] = (unit + "~").ljust(20)
    _refused(_bad2(tmp_path, rawdata, change), "SLm.scmeas(3).eu_string", "'LDV vel'",
             "known units are")


def test_sample_rate_not_a_decimation_v2(tmp_path, rawdata):
    def change(d):
        d.update(SampleRate=np.array([[3000.0]]))
        d["SLm"]["tdxvec"] = d["SLm"]["tdxvec"] * 2560 / 3000
    _refused(_bad2(tmp_path, rawdata, change), "SampleRate", "SystemClk")


def test_duplicate_labels_v2(tmp_path, rawdata):
    specs = rawdata.channels()
    specs[3] = ChannelSpec("LDV vel", "um", eu_value=1000.0, volts=specs[3].volts)
    _refused(write_vos(tmp_path / "d.vos", specs, rawdata.fs), "ChanLabel", "'LDV vel'")


def test_overload_from_ovld_or_the_flat_table(tmp_path, rawdata):
    """SLm.ovld is the overload status; when a VI leaves it empty (not reported), the
    flags of ChanStat column 4 are taken."""
    specs = rawdata.channels()
    specs[1] = ChannelSpec("Accel", "g", vrng=1.0, overload=True, volts=specs[1].volts)
    for reported in (True, False):
        d = vos2_variables(specs, rawdata.fs, rawdata.trig, ovld_reported=reported)
        assert (np.size(d["SLm"]["ovld"]) > 0) == reported
        rec = read_vos(save_mat(tmp_path / f"o{reported}.vos", d))
        assert [c.overload for c in rec.channels] == [False, True, False, False]
    d = vos2_variables(specs, rawdata.fs, rawdata.trig)
    d["SLm"]["ovld"] = 0.0  # reported: none, even though ChanStat column 4 says otherwise
    rec = read_vos(save_mat(tmp_path / "o0.vos", d))
    assert not any(c.overload for c in rec.channels)
