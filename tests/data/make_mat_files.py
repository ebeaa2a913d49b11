"""Build the MAT-file records of ``tests/data`` independently of fdlab's writer.

Only numpy and ``scipy.io.savemat`` are used: each file is the dict of variables that
SigLab's storage code writes (``docs/campaign-format.md``, "Binary records"), built here
field by field. The committed files are this script's output; run it from the
repository root to rebuild them (``python tests/data/make_mat_files.py``). The
conformance test (``tests/test_io_conformance.py``) takes its expected values from the
inputs below (:data:`GOOD`), never from what fdlab reads.

Every channel's volts are ``amp * sin(2 pi f_sig t + phase) + offset`` at the
instants ``t = (trig + k) / fs``, ``k = 0 .. tdl-1`` (:func:`volts`).
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse

HERE = Path(__file__).resolve().parent

#: one channel: number, label, EU on, EU value (units per volt), EU text, range Vrng (V),
#: and the signal in volts: amplitude, frequency (Hz), phase (rad), offset (V)
def chan(number, label, eu_on, eu_val, eu_string, vrng, amp, f_sig, phase=0.0, offset=0.0):
    return dict(number=number, label=label, eu_on=eu_on, eu_val=eu_val, eu_string=eu_string,
                vrng=vrng, amp=amp, f_sig=f_sig, phase=phase, offset=offset)


#: the good records: name -> inputs. ``overload`` is the set of overloaded channel
#: numbers as the file reports it; ``ovld`` how version 2 writes it (None: empty, not
#: reported, and the flags are in ChanStat column 4).
GOOD = {
    "v1_level5.vos": dict(
        version=1, level=5, vi="vos", fs=2560.0, clk=51200.0, tdl=200, trig=-8, out_f1=13.0,
        channels=[chan(1, "Force", 1, 10.0, "N", 1.0, 0.5, 13.0, 0.0, 0.02),
                  chan(2, "Accel", 1, 1.0, "g", 1.0, 0.3, 13.0, 1.0, -0.01),
                  chan(3, "LDV vel", 1, 100.0, "mm/s", 1.0, 0.2, 13.0, -0.7),
                  chan(4, "LDV disp", 1, 1000.0, "um", 1.0, 0.1, 13.0, 0.3)],
        overload=set()),
    "v1_level4.mat": dict(
        version=1, level=4, vi="vos", fs=1280.0, clk=51200.0, tdl=160, trig=0, out_f1=None,
        channels=[chan(1, "Force", 1, 2.0, "lbf", 2.0, 0.8, 20.0),
                  chan(2, "Accel", 0, 1.0, "Gs", 0.5, 0.25, 20.0, 0.5)],
        overload={2}),
    "v2_vos.vos": dict(
        version=2, level=5, vi="vos", fs=1280.0, clk=51200.0, tdl=160, trig=-16, out_f1=15.0,
        channels=[chan(1, "Force", 1, 0.5, "kip", 1.0, 0.4, 15.0, 0.2, 0.01),
                  chan(2, "Accel", 1, 3.0, "m/s\u00b2", 0.5, 0.3, 15.0, 1.1),
                  chan(4, "LDV vel", 1, 25.0, "\u00b5m/s", 2.0, 0.9, 15.0, -0.4)],
        scmeas_len=4, tdmeas="row", ovld=0.0, overload=set()),
    "v2_vna.vna": dict(
        version=2, level=5, vi="vna", fs=6400.0, clk=128000.0, tdl=128, trig=-4, out_f1=None,
        channels=[chan(1, "Force", 1, 88.968, "N", 0.1, 0.05, 40.0),
                  chan(2, "Accel", 0, 1.0, "Volts", 0.5, 0.2, 40.0, 0.9),
                  chan(3, "LDV disp", 1, 200.0, "\u00b5m", 5.0, 1.5, 40.0, 2.0)],
        scmeas_len=16, tdmeas="column", ovld=[2.0], overload={2}),
    "v2_vsa.vsa": dict(
        version=2, level=5, vi="vsa", fs=51.2, clk=51200.0, tdl=64, trig=0, out_f1=None,
        channels=[chan(1, "Force", 1, 10.0, "kN", 1.0, 0.6, 1.0),
                  chan(2, "LDV vel", 1, 0.01, "in/s", 1.0, 0.7, 1.0, 0.4)],
        scmeas_len=2, tdmeas="row", ovld=None, overload={1}),
    "v2_one_channel.mat": dict(
        version=2, level=5, vi="vos", fs=2560.0, clk=51200.0, tdl=100, trig=-3, out_f1=None,
        channels=[chan(3, "Force", 1, 10.0, "N", 1.0, 0.5, 25.0)],
        scmeas_len=3, tdmeas="row", ovld=0.0, overload=set()),
}


def volts(spec: dict, ch: dict) -> np.ndarray:
    """The samples of a channel in volts (the generator's formula)."""
    t = (spec["trig"] + np.arange(spec["tdl"])) / spec["fs"]
    return ch["amp"] * np.sin(2 * np.pi * ch["f_sig"] * t + ch["phase"]) + ch["offset"]


def _chars(texts) -> np.ndarray:
    """NCH x 20 char matrix, each text ended by '~' and padded with '~' as SigLab does."""
    return np.array([(t + "~").ljust(20, "~") for t in texts])


def _flat_common(spec: dict) -> dict:
    chs = spec["channels"]
    over = spec["overload"]
    stat = [[c["number"], c["eu_on"], c["eu_val"], float(c["number"] in over), c["vrng"]]
            for c in chs]
    if spec["version"] == 2:
        stat = [row + [1.0] for row in stat]  # 6th column: 0 dB reference
    out = {
        "key": f"DSPt {spec['vi']}_{spec['version']} file",
        "SystemClk": np.array([[spec["clk"]]]),
        "SampleRate": np.array([[spec["fs"]]]),
        "CenterFreq": np.array([[0.0]]),
        "ChanStat": np.array(stat, dtype=float),
        "ChanLabel": _chars([c["label"] for c in chs]),
        # EU text for EU-off channels is SigLab's default 'Gs' (meaningless when off)
        "EULabel": _chars([c["eu_string"] if c["eu_on"] else "Gs" for c in chs]),
        "vi_timestamp": np.array([[2007.0, 3, 14, 15, 41, 7.203125]]),
    }
    if spec.get("out_f1") is not None:
        out["OutFunction"] = "sine1"
        out["OutF1"] = np.array([[spec["out_f1"]]])
    return out


def v1_variables(spec: dict) -> dict:
    chs = spec["channels"]
    out = _flat_common(spec)
    out.update({
        "Navg": np.array([[0.0]]),
        "TrigDelay": np.array([[float(spec["trig"])]]),
        "Tvec": ((spec["trig"] + np.arange(spec["tdl"])) / spec["fs"]).reshape(-1, 1),
        "TimeMap": np.array([[float(c["number"])] for c in chs]),
        "TimeDat": np.column_stack([volts(spec, c) for c in chs]),
    })
    return out


SC_FIELDS = ("tdmeas", "label", "eu_on_off", "eu_val", "eu_string", "fs_val", "euscale_fac",
             "db_ref", "aspec")


def scmeas_array(spec: dict) -> np.ndarray:
    """``SLm.scmeas``: a 1 x N struct array indexed by channel number; empty entries."""
    sc = np.zeros((1, spec["scmeas_len"]), dtype=[(f, object) for f in SC_FIELDS])
    for entry in sc.flat:
        for f in SC_FIELDS:
            entry[f] = np.zeros((0, 0))
    for c in spec["channels"]:
        v = volts(spec, c)
        v = v.reshape(1, -1) if spec["tdmeas"] == "row" else v.reshape(-1, 1)
        e = sc[0, c["number"] - 1]
        e["tdmeas"] = v
        e["label"] = c["label"]
        e["eu_on_off"] = float(c["eu_on"])
        e["eu_val"] = c["eu_val"]
        e["eu_string"] = c["eu_string"]
        e["fs_val"] = c["vrng"]
        e["euscale_fac"] = c["eu_val"] if c["eu_on"] else 1.0
        e["db_ref"] = 1.0
        e["aspec"] = np.zeros((1, 4))  # a spectrum stub: not needed for time processing
    return sc


def v2_variables(spec: dict) -> dict:
    chs = spec["channels"]
    out = _flat_common(spec)
    ovld = spec["ovld"]
    slm = {
        "clist": np.array([[float(c["number"]) for c in chs]]),
        "tdxvec": ((spec["trig"] + np.arange(spec["tdl"])) / spec["fs"]).reshape(1, -1),
        "scmeas": scmeas_array(spec),
        "navg": 0.0,
        "ovld": np.zeros((0, 0)) if ovld is None else np.array([ovld], dtype=float)
        if isinstance(ovld, list) else ovld,
        "zoomcf": 0.0,
        "numin": float(len(chs)),
        "wincor": 1.0,
        "rbw": 10.0,
        "fdxvec": np.zeros((1, 4)),
    }
    out.update({"UniformFlg": np.array([[1.0]]), "SLm": slm,
                "vdlg1_s1": {"state": "ignored dialog state"}})
    return out


def variables(spec: dict) -> dict:
    return v1_variables(spec) if spec["version"] == 1 else v2_variables(spec)


def _with(name: str, change) -> dict:
    """The variables of good record ``name``, changed by ``change(variables)``."""
    d = copy.deepcopy(variables(GOOD[name]))
    change(d)
    return d


def _set(path: str, value):
    """A change that sets SLm or scmeas entry fields: ``"SLm.zoomcf"``,
    ``"sc2.euscale_fac"`` (scmeas entry of channel 2) or a flat variable name."""
    def change(d):
        if path.startswith("SLm."):
            d["SLm"][path[4:]] = value
        elif path.startswith("sc"):
            n, field = path[2:].split(".")
            d["SLm"]["scmeas"][0, int(n) - 1][field] = value
        else:
            d[path] = value
    return change


def _all_tdmeas_empty(d):
    for entry in d["SLm"]["scmeas"].flat:
        entry["tdmeas"] = np.zeros((0, 0))


def _pop(name):
    return lambda d: d.pop(name)


#: the bad records: name -> (variables, MAT level, words the refusal must contain)
BAD = {
    "key_unknown.vos": (_with("v2_vos.vos", _set("key", "DSPt vfs_2 file")), 5,
                        ["key", "'DSPt vfs_2 file'"]),
    "key_missing.mat": (_with("v1_level5.vos", _pop("key")), 5, ["'key'", "missing"]),
    "v2_spectrum_only.vna": (_with("v2_vna.vna", _all_tdmeas_empty), 5,
                             ["tdmeas", "spectrum"]),
    "v2_zoom.vos": (_with("v2_vos.vos", _set("SLm.zoomcf", 200.0)), 5, ["SLm.zoomcf", "zoom"]),
    "v2_centerfreq.vos": (_with("v2_vos.vos", _set("CenterFreq", np.array([[50.0]]))), 5,
                          ["CenterFreq", "zoom"]),
    "v2_eu_value_disagrees.vos": (
        _with("v2_vos.vos", lambda d: d["ChanStat"].__setitem__((1, 2), 4.0)), 5,
        ["channel 2", "eu_val 3", "ChanStat EU value 4"]),
    "v2_eu_state_disagrees.vna": (
        _with("v2_vna.vna", lambda d: d["ChanStat"].__setitem__((1, 1), 1.0)), 5,
        ["channel 2", "eu_on_off 0", "ChanStat EU on 1"]),
    "v2_label_disagrees.vos": (
        _with("v2_vos.vos", _set("ChanLabel", _chars(["Force", "Accel", "Velocity"]))), 5,
        ["channel 4", "'LDV vel'", "'Velocity'"]),
    "v2_euscale_fac_on.vos": (_with("v2_vos.vos", _set("sc2.euscale_fac", 2.0)), 5,
                              ["SLm.scmeas(2).euscale_fac", "channel 2"]),
    "v2_euscale_fac_off.vna": (_with("v2_vna.vna", _set("sc2.euscale_fac", 5.0)), 5,
                               ["SLm.scmeas(2).euscale_fac", "channel 2"]),
    "v2_tdmeas_length.vos": (
        _with("v2_vos.vos", _set("sc4.tdmeas", np.zeros((1, 159)))), 5,
        ["SLm.scmeas(4).tdmeas", "159", "160"]),
    "v2_channel_not_in_scmeas.vos": (
        _with("v2_vos.vos", _set("SLm.clist", np.array([[1.0, 2.0, 5.0]]))), 5,
        ["SLm.scmeas", "channel 5"]),
    "v2_channel_empty.vos": (_with("v2_vos.vos", _set("sc2.tdmeas", np.zeros((0, 0)))), 5,
                             ["SLm.scmeas(2).tdmeas", "empty"]),
    "v2_slm_not_struct.vos": (_with("v2_vos.vos", _set("SLm", np.array([[3.0]]))), 5,
                              ["SLm", "struct"]),
    "v2_scmeas_wrong_type.vos": (_with("v2_vos.vos", _set("SLm.scmeas", np.ones((1, 4)))), 5,
                                 ["SLm.scmeas", "struct"]),
    "v2_scmeas_text.vos": (_with("v2_vos.vos", _set("SLm.scmeas", "scmeas")), 5,
                           ["SLm.scmeas", "struct"]),
    "v2_clist_nan.vos": (_with("v2_vos.vos", _set("SLm.clist", np.array([[1.0, np.nan, 4]]))),
                         5, ["SLm.clist", "whole number"]),
    "v2_clist_inf.vos": (_with("v2_vos.vos", _set("SLm.clist", np.array([[1.0, 2, np.inf]]))),
                         5, ["SLm.clist", "whole number"]),
    "v2_ovld_text.vos": (_with("v2_vos.vos", _set("SLm.ovld", "none")), 5, ["SLm.ovld"]),
    "v2_slm_missing.vos": (_with("v2_vos.vos", _pop("SLm")), 5, ["'SLm'", "missing"]),
    "v2_tdxvec_off_rate.vos": (
        _with("v2_vos.vos", _set("SLm.tdxvec", (np.arange(160.0) - 16).reshape(1, -1) / 2560)),
        5, ["SLm.tdxvec", "1280"]),
    "v1_timestamp_text.vos": (_with("v1_level5.vos", _set("vi_timestamp", "14-Mar-2007")), 5,
                              ["vi_timestamp", "text"]),
    "v1_chanstat_text.vos": (_with("v1_level5.vos", _set("ChanStat", "1 1 10 0 1")), 5,
                             ["ChanStat", "text"]),
    "v1_chanstat_cell.vos": (
        _with("v1_level5.vos", _set("ChanStat", np.array([[1.0, "a"]], dtype=object))), 5,
        ["ChanStat", "cell"]),
    "v1_chanstat_sparse.vos": (
        _with("v1_level5.vos", lambda d: d.update(ChanStat=scipy.sparse.csc_matrix(
            d["ChanStat"]))), 5, ["ChanStat", "sparse"]),
    "v1_timemap_sparse.vos": (
        _with("v1_level5.vos", lambda d: d.update(TimeMap=scipy.sparse.csc_matrix(
            d["TimeMap"]))), 5, ["TimeMap", "sparse"]),
    "v1_trigdelay_nan.vos": (_with("v1_level5.vos", _set("TrigDelay", np.array([[np.nan]]))),
                             5, ["TrigDelay", "nan"]),
    "v1_channel_inf.vos": (
        _with("v1_level5.vos", lambda d: d["ChanStat"].__setitem__((2, 0), np.inf)), 5,
        ["ChanStat"]),
    "v1_timemap_inf.mat": (
        _with("v1_level4.mat", lambda d: d["TimeMap"].__setitem__((1, 0), np.inf)), 4,
        ["TimeMap", "whole number"]),
}


def write(folder: Path = HERE) -> list[Path]:
    """Write every good and bad record; returns the paths written."""
    written = []
    # the good files uncompressed, as SigLab writes them; the bad ones compressed (MAT 5
    # allows it, MATLAB 7 writes it) to keep the repository small
    for sub, table in (("good", {n: (variables(s), s["level"]) for n, s in GOOD.items()}),
                       ("bad", {n: (v, lvl) for n, (v, lvl, _) in BAD.items()})):
        (folder / sub).mkdir(parents=True, exist_ok=True)
        for name, (var, level) in table.items():
            path = folder / sub / name
            with open(path, "wb") as fh:
                scipy.io.savemat(fh, var, format=str(level), oned_as="row",
                                 do_compression=sub == "bad" and level == 5)
            # savemat puts the wall-clock time into the Level 5 text header: a fixed one
            # keeps the committed bytes reproducible
            if level == 5:
                with open(path, "r+b") as fh:
                    fh.write(b"MATLAB 5.0 MAT-file, Platform: PCWIN, Created on: Wed Mar 14 "
                             b"15:41:07 2007".ljust(116, b" "))
            written.append(path)
    return written


if __name__ == "__main__":
    for p in write(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE):
        print(p, p.stat().st_size)
