"""``fdlab demo``, ``fdlab process`` and ``fdlab report`` through click's CliRunner."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from fdlab.cli import main


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    result = CliRunner().invoke(main, ["demo", "-o", str(out), "-q"])
    assert result.exit_code == 0, result.output
    return out, result.output


def test_demo_runs_the_whole_chain(demo):
    out, text = demo
    assert (out / "campaign" / "truth.csv").is_file()
    assert (out / "run.h5").is_file()
    processed = out / "run.results"
    for name in ("records.csv", "results.h5", "threshold.json", "threshold.md"):
        assert (processed / name).is_file()
    pngs = sorted(p.name for p in (processed / "plots").glob("*.png"))
    # one series, two frequencies: per frequency e_d, time signals and loops; the series
    # overview (Fig. 12) and the calibration (Fig. 8); no all-series composite (one series);
    # the demo passes its scene, so per frequency also the measured and simulated loops
    assert pngs == ["calibration.png", "ed_S_13Hz.png", "ed_S_15Hz.png", "ed_S_all.png",
                    "loops_S_13Hz.png", "loops_S_15Hz.png", "loops_simulated_S_13Hz.png",
                    "loops_simulated_S_15Hz.png", "time_S_13Hz.png", "time_S_15Hz.png"]
    assert all((processed / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert f"report: {processed / 'threshold.md'}" in text
    assert "series S, 13 Hz, up: threshold between" in text


def test_report_reprints_the_summary(demo):
    out, text = demo
    result = CliRunner().invoke(main, ["report", str(out / "run.results")])
    assert result.exit_code == 0, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 5 and all(line in text for line in lines)
    md = CliRunner().invoke(main, ["report", str(out / "run.results"), "--markdown"])
    assert md.output == (out / "run.results" / "threshold.md").read_text()


def test_process_with_options(demo, tmp_path):
    out, _ = demo
    target = tmp_path / "p"
    result = CliRunner().invoke(main, ["process", str(out / "run.h5"), "-o", str(target), "--pdf",
                                       "--periods-per-block", "20", "-q"])
    assert result.exit_code == 0, result.output
    assert len(list((target / "plots").glob("*.pdf"))) == 8
    import pandas as pd

    table = pd.read_csv(target / "records.csv")
    # 41.6 periods at 13 Hz, 48 at 15 Hz: two blocks of 20 periods each
    assert (table["n_periods"] == 40).all()


def test_user_errors_are_one_line(tmp_path):
    result = CliRunner().invoke(main, ["process", str(tmp_path / "missing.h5")])
    assert result.exit_code == 1
    assert "missing.h5: no such run file" in result.output
    assert "Traceback" not in result.output
    result = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert result.exit_code == 1 and "threshold.json: not found" in result.output
    result = CliRunner().invoke(main, ["process", str(tmp_path / "x.h5"), "--periods-per-block", "0"])
    assert result.exit_code == 1


SMALL_OVERLOAD = """
[campaign]
seed = 3
[acquisition]
decimation = 40
frame_length = 4096
[sweep]
levels = 6
[channels.force]
vrng = 0.013
[[series]]
name = "O"
Fs = 0.7
frequencies_hz = [13]
"""


def test_flagged_records_are_rejected_with_reason_not_a_crash(tmp_path):
    """Records whose force channel overloads are kept out of the results with their reason
    in records.csv (review finding: a rejected row used to crash the results.h5 writer)."""
    import pandas as pd

    scene = tmp_path / "ovl.toml"
    scene.write_text(SMALL_OVERLOAD)
    run = CliRunner()
    assert run.invoke(main, ["synth", str(scene), "-o", str(tmp_path / "c"), "--no-progress"]).exit_code == 0
    truth = pd.read_csv(tmp_path / "c" / "truth.csv")
    assert truth["overload"].any() and not truth["overload"].all()
    r = run.invoke(main, ["ingest", str(tmp_path / "c"), "-o", str(tmp_path / "r.h5"), "--no-progress"])
    assert r.exit_code == 0, r.output
    r = run.invoke(main, ["process", str(tmp_path / "r.h5"), "-o", str(tmp_path / "p"), "--no-plots", "-q"])
    assert r.exit_code == 0, r.output
    rec = pd.read_csv(tmp_path / "p" / "records.csv")
    flagged = set(truth.loc[truth["overload"], "file"])
    rejected = set(rec.loc[rec["status"] != "ok", "file"])
    assert rejected == flagged
    assert all("overload" in s for s in rec.loc[rec["status"] != "ok", "status"])
    assert (tmp_path / "p" / "results.h5").is_file()


def test_process_fails_when_no_record_can_be_processed(demo, tmp_path):
    out, _ = demo
    r = CliRunner().invoke(main, ["process", str(out / "run.h5"), "-o", str(tmp_path / "p"),
                                  "--periods-per-block", "100", "--no-plots", "-q"])
    assert r.exit_code == 1 and "no record could be processed" in r.output


def test_report_on_a_folder_that_is_not_a_summary(tmp_path):
    (tmp_path / "threshold.json").write_text("{}")
    r = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert r.exit_code == 1 and "not a threshold summary" in r.output and "Traceback" not in r.output


def test_report_warns_when_eq21_and_direct_friction_disagree(demo):
    out, _ = demo
    md = (out / "run.results" / "threshold.md").read_text()
    # the synthetic rig's force is not a sine: Eq. 21 reads ~3-4 % low (see the note)
    assert "differs by" in md and "f_r_direct" in md
