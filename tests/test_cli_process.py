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
    processed = out / "run"
    for name in ("records.csv", "results.h5", "threshold.json", "threshold.md"):
        assert (processed / name).is_file()
    pngs = sorted(p.name for p in (processed / "plots").glob("*.png"))
    assert pngs == ["ed_S_13Hz.png", "ed_S_15Hz.png", "ed_S_all.png",
                    "time_S_13Hz.png", "time_S_15Hz.png"]
    assert all((processed / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert f"report: {processed / 'threshold.md'}" in text
    assert "series S, 13 Hz, up: threshold between" in text


def test_report_reprints_the_summary(demo):
    out, text = demo
    result = CliRunner().invoke(main, ["report", str(out / "run")])
    assert result.exit_code == 0, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 5 and all(line in text for line in lines)
    md = CliRunner().invoke(main, ["report", str(out / "run"), "--markdown"])
    assert md.output == (out / "run" / "threshold.md").read_text()


def test_process_with_options(demo, tmp_path):
    out, _ = demo
    target = tmp_path / "p"
    result = CliRunner().invoke(main, ["process", str(out / "run.h5"), "-o", str(target), "--pdf",
                                       "--periods-per-block", "20", "-q"])
    assert result.exit_code == 0, result.output
    assert len(list((target / "plots").glob("*.pdf"))) == 5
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
