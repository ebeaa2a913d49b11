"""The same samples in every layout (MAT version 1 Level 5 and 4, version 2, the exact
text export) ingest and process to the same E_d and F0 (issue 11, "Done when"); the
synthetic campaign's ``mat_version`` switch writes the two MAT layouts of one record."""

from __future__ import annotations

import h5py
import pandas as pd
import scipy.io
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.io import read_record
from fdlab.io.siglab_write import write_txt, write_vos
from fdlab.synth.generate import generate_campaign
from fdlab.synth.scene_file import parse_scene

#: name -> how it is written
LAYOUTS = {"B13_001.vos": dict(level=5, version=1), "B13_002.vos": dict(level=5, version=2),
           "B13_003.mat": dict(level=4, version=1), "B13_004.txt": None,
           "B13_005.vna": dict(level=5, version=2, instrument="vna")}


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_every_layout_processes_to_the_same_ed_and_f0(tmp_path, rawdata):
    camp = tmp_path / "c"
    camp.mkdir()
    specs = rawdata.channels(rawdata.volts(13.0))
    rows = ["file,series,excitation_hz,drive_v,direction,sequence"]
    for i, (name, how) in enumerate(LAYOUTS.items()):
        if how is None:
            write_txt(camp / name, specs, rawdata.fs, rawdata.trig)
        else:
            write_vos(camp / name, specs, rawdata.fs, rawdata.trig, out_f1=13.0, **how)
        rows.append(f"{name},B,13,0.06,up,{i + 1}")
    (camp / "manifest.csv").write_text("\n".join(rows) + "\n")
    (camp / "rig.toml").write_text(rawdata.rig)
    assert scipy.io.loadmat(camp / "B13_002.vos")["key"][0] == "DSPt vos_2 file"
    assert (camp / "B13_004.txt").read_bytes().count(b"\r\n") == 12 + rawdata.n

    r = _run("ingest", camp, "-o", tmp_path / "run.h5", "--no-progress")
    assert r.exit_code == 0 and "5 records" in r.output, r.output
    r = _run("process", tmp_path / "run.h5", "-o", tmp_path / "out", "-q", "--no-plots")
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "out" / "results.h5") as f:  # full precision, not the CSV's
        table = pd.DataFrame({k: f["records"][k][()] for k in ("file", "status", "Ed_J",
                                                                "F0_N", "e_d")})
    table = table.map(lambda v: v.decode() if isinstance(v, bytes) else v).set_index("file")
    assert (table["status"] == "ok").all(), table["status"]
    ref = table.loc["B13_001.vos"]
    for name in ("B13_002.vos", "B13_003.mat", "B13_005.vna"):
        # the same doubles in another MAT layout: the same numbers, bit for bit
        assert all(table.loc[name, c] == ref[c] for c in ("Ed_J", "F0_N", "e_d")), name
    # the text export rounds every engineering value to 5e-9 (%6.8f): relative to the
    # amplitudes (5 N, 0.3 g, 20 mm/s, 100 um) at most 1.7e-8 per sample (the 0.3 g
    # acceleration). E_d, F0 and e_d are sums of products of at most two such channels,
    # so even with every rounding aligned they move by < 4e-8 relative; 1e-7 bounds that
    # (4e-11 is measured, the roundings average out) while a misread unit, scale or
    # time base would be off by far more
    txt = table.loc["B13_004.txt"]
    for col in ("Ed_J", "F0_N", "e_d"):
        assert abs(txt[col] - ref[col]) <= 1e-7 * abs(ref[col]), (col, txt[col], ref[col])


TINY = {
    "campaign": {"txt_every": 0},
    "acquisition": {"decimation": 40, "frame_length": 1024, "pretrigger": 16},
    "sweep": {"levels": 3},
    "series": [{"name": "T", "Fs": 0.5, "frequencies_hz": [40]}],
}


def test_synth_mat_version_switch(tmp_path):
    """mat_version 1 and 2 write the same samples of each record, in the two layouts."""
    folders = {}
    for version in (1, 2):
        doc = {**TINY, "campaign": {**TINY["campaign"], "mat_version": version}}
        folders[version] = generate_campaign(parse_scene(doc, tmp_path / "tiny.toml"),
                                             tmp_path / f"v{version}").folder
    names = sorted(p.name for p in folders[2].glob("*.vos"))
    assert len(names) == 6
    for name in names:
        keys = {v: str(scipy.io.loadmat(folders[v] / name)["key"][0]) for v in (1, 2)}
        assert keys == {1: "DSPt vos_1 file", 2: "DSPt vos_2 file"}
        a, b = (read_record(folders[v] / name) for v in (1, 2))
        assert (a.sample_rate, a.trig_delay) == (b.sample_rate, b.trig_delay)
        for ca, cb in zip(a.channels, b.channels, strict=True):
            assert ca.label == cb.label and (ca.data == cb.data).all()
