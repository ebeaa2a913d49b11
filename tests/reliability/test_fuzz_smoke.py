"""The input fuzzer, ``scripts/fuzz_inputs.py`` (issue 10), kept honest and kept passing.

Two parts: the fuzzer's own classifier recognises each bad outcome (so a clean fuzz run
means something), and a small fixed-seed run of a few families finds no traceback, hang
or silent wrong result on the current code.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "scripts" / "fuzz_inputs.py"
#: the families and case count of the smoke run: small enough for ~30 s on 2 cores
SMOKE_FAMILIES = "control,rig"
SMOKE_CASES = 6


def _fuzz():
    spec = importlib.util.spec_from_file_location("fuzz_inputs_under_test", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_classifier_recognises_every_bad_outcome(tmp_path):
    fz = _fuzz()
    case = fz.Case("mat", "mat:x.vos:SampleRate=nan", "campaign", "m_none", names=("x.vos",))
    tb = ('Traceback (most recent call last):\n  File "/s/fdlab/io/mat_vos.py", line 9, in '
          "read_vos\n    x = y\nValueError: bad value 12\n")

    def outcome(rc, err, problems=()):
        return fz.classify(case, "ingest", [], rc, "", err, 1.0, lambda: list(problems))

    c = outcome(1, tb)
    assert c.outcome == "traceback"
    assert c.signature == "ingest: ValueError: bad value N @ fdlab/io/mat_vos.py:read_vos"
    assert outcome(-11, "").outcome == "traceback"          # a segfault
    assert outcome(None, "").outcome == "hang"
    assert outcome(0, "", ["ok-nonfinite: F0_N nan"]).outcome == "silent_wrong"
    assert outcome(0, "").outcome == "accepted"
    assert outcome(1, "Error: x.vos: SampleRate must be finite").outcome == "refused"
    assert outcome(1, "Error: something went wrong").outcome == "unclear"   # no file named
    assert outcome(1, "\n".join(["Error: x.vos: bad"] * 20)).outcome == "unclear"  # a flood

    # the output checks: status ok with a non-finite or negative E_d, bare NaN in JSON
    out = tmp_path / "out"
    out.mkdir()
    (out / "records.csv").write_text(
        "file,F0_N,Ed_J,e_d,f_r,samples_per_period,status\n"
        "a.vos,1.0,nan,0.5,0.5,40,ok\nb.vos,1.0,-1e-5,0.5,0.5,40,ok\n"
        "c.vos,1.0,1e-5,0.5,0.5,3.9,ok\nd.vos,nan,nan,nan,nan,40,no signal\n", encoding="utf-8")
    (out / "threshold.json").write_text('{"x": NaN}', encoding="utf-8")
    ids = sorted(p.split(":")[0] for p in fz.process_problems(out))
    assert ids == ["invalid-json", "ok-nonfinite", "ok-nonpositive", "ok-undersampled"]


def test_same_data_check_sees_a_changed_sample(tmp_path):
    import h5py
    import numpy as np

    fz = _fuzz()
    x = np.sin(np.linspace(0, 20, 512))
    for name, data in (("base.h5", x), ("same.h5", x.copy()), ("other.h5", x * (1 + 1e-6))):
        with h5py.File(tmp_path / name, "w") as f:
            f["records/a.vos/force"] = data
    assert fz.same_data_problems(tmp_path / "same.h5", tmp_path / "base.h5") == []
    probs = fz.same_data_problems(tmp_path / "other.h5", tmp_path / "base.h5")
    assert [p.split(":")[0] for p in probs] == ["data-differs"]


def test_quick_fuzz_run_is_clean(tmp_path):
    report = tmp_path / "report.json"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--only", SMOKE_FAMILIES, "--cases", str(SMOKE_CASES),
         "--seed", "0", "--jobs", "2", "--report", str(report)],
        env=dict(os.environ), capture_output=True, text=True, timeout=600)
    assert report.is_file(), proc.stderr[-2000:]
    rep = json.loads(report.read_text(encoding="utf-8"))
    failing = [(r["mutation"], r["outcome"], [c["reason"] for c in r["calls"]])
               for r in rep["non_clean"] if r["outcome"] in ("traceback", "hang", "silent_wrong")]
    assert failing == [], failing
    assert rep["n_cases"] >= SMOKE_CASES - 1
    assert proc.returncode == 0, proc.stdout[-2000:]
