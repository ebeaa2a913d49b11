"""``report.html`` of ``fdlab process``: self-contained, its numbers those of threshold.json
in the fixed formats, and rendered by a real headless Chromium without errors."""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
from click.testing import CliRunner

from fdlab.cli import main
from fdlab.report.browser import CANDIDATES, browser_check, find_chromium


@pytest.fixture(scope="module")
def processed(reliability_run, tmp_path_factory) -> Path:
    """``fdlab process`` of the 8-record reliability campaign, with its plots and, from
    the campaign's own scene file, the simulated loops."""
    out = tmp_path_factory.mktemp("report") / "run.results"
    result = CliRunner().invoke(main, ["process", str(reliability_run), "-o", str(out), "-q",
                                       "--scene", str(reliability_run.parent / "scene.toml")])
    assert result.exit_code == 0, result.output
    assert f"html:   {out / 'report.html'}" in result.output
    return out


class _Elements(HTMLParser):
    """Every start tag with its attributes, and the text of each table cell by table id."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.tables: dict[str, list[list[str]]] = {}
        self._table: str | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "table":
            self._table = a.get("id") or f"table{len(self.tables)}"
            self.tables[self._table] = []
        elif tag == "tr" and self._table:
            self.tables[self._table].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._table:
            self.tables[self._table][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(path: Path) -> _Elements:
    p = _Elements()
    p.feed(path.read_text(encoding="utf-8"))
    return p


def test_report_is_one_self_contained_file(processed):
    page = _parse(processed / "report.html")
    imgs = [a for t, a in page.tags if t == "img"]
    pngs = sorted((processed / "plots").glob("*.png"))
    assert len(imgs) == len(pngs) >= 3
    embedded = set()
    for a in imgs:
        assert a["src"].startswith("data:image/png;base64,"), a["src"][:40]
        embedded.add(base64.b64decode(a["src"].split(",", 1)[1]))
    # each plot file is embedded byte for byte
    assert embedded == {p.read_bytes() for p in pngs}
    # nothing that would load another file or go to the network
    for tag, a in page.tags:
        assert tag not in ("link", "script", "iframe", "object", "embed"), tag
        for key in ("src", "href"):
            v = a.get(key, "")
            assert v.startswith(("data:", "#")) or not v, (tag, key, v[:60])
    assert "@import" not in (processed / "report.html").read_text()


def test_report_tables_hold_the_summary_in_fixed_formats(processed):
    summary = json.loads((processed / "threshold.json").read_text())
    page = _parse(processed / "report.html")
    rows = page.tables["threshold-table"]
    assert rows[0][:3] == ["sweep", "status", "records"]
    assert len(rows) - 1 == len(summary["sweeps"]) == 2
    for row, sw in zip(rows[1:], summary["sweeps"], strict=True):
        assert row[0] == f"series {sw['series']}, {sw['excitation_hz']:g} Hz, {sw['direction']}"
        if sw["status"] != "transition":
            continue
        # independent of fdlab.report.numbers: the decimals stated in its table
        assert row[3] == f"{sw['drive_low']:.4f} - {sw['drive_high']:.4f}"
        assert row[4] == f"{sw['F0_low']:.3f} - {sw['F0_high']:.3f}"
        assert row[5].split(" [")[0] == f"{sw['F0_threshold']:.3f}"
        assert row[8] == f"{sw['optimum']['e_d_max']:.3f}"
        pct = f"{sw['optimum']['e_d_max_error_pct']:+.1f}"
        assert row[9] == ("+0.0" if pct == "-0.0" else pct) + " %"
    prov = dict(r for r in page.tables["table0"] if len(r) == 2)
    from fdlab import __version__
    from fdlab.processing.pipeline import file_sha256

    assert prov["fdlab version"] == __version__
    assert prov["input SHA-256"] == file_sha256(Path(summary["input"]["path"]))
    scene = Path(summary["input"]["path"]).parent / "scene.toml"
    assert prov["command"] == f"fdlab process {summary['input']['path']} -o {processed} " \
                              f"--scene {scene}"
    assert prov["scene of the simulated loops"].startswith(f"{scene}, SHA-256 ")
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", prov["processed (UTC)"])


def test_simulated_loops_are_shown_in_their_sweep(processed):
    """With --scene, each sweep's section holds the measured-against-simulated loops
    (one per series and frequency: the reliability campaign has one)."""
    text = (processed / "report.html").read_text(encoding="utf-8")
    assert (processed / "plots" / "loops_simulated_S_13Hz.png").is_file()
    section = text.split('id="sweep-S-13Hz"', 1)[1].split("<h2", 1)[0]
    assert "<code>plots/loops_simulated_S_13Hz.png</code>" in section
    assert "simulates at their drive levels" in section


def test_rejected_records_are_listed_with_their_reason(processed, tmp_path):
    """A record rejected by the processing appears in the report's rejected table with its
    status code and meaning (the table is built from records.csv, not from the drop log)."""
    import pandas as pd

    from fdlab.report.html import render_html

    summary = json.loads((processed / "threshold.json").read_text())
    records = pd.read_csv(processed / "records.csv", keep_default_na=False)
    records.loc[0, "status"] = "rejected: no_signal:force"
    page_path = tmp_path / "r.html"
    page_path.write_text(render_html(summary, records, [], command="fdlab process x"))
    page = _parse(page_path)
    rows = page.tables["rejected-table"]
    assert len(rows) == 2
    assert rows[1][0] == records.loc[0, "file"]
    assert rows[1][3] == "rejected: no_signal:force"
    assert "no signal at the excitation frequency" in rows[1][4]


def test_no_plots_report_says_so(reliability_run, tmp_path):
    out = tmp_path / "np"
    result = CliRunner().invoke(main, ["process", str(reliability_run), "-o", str(out), "-q",
                                       "--no-plots"])
    assert result.exit_code == 0, result.output
    text = (out / "report.html").read_text()
    assert "<img" not in text and "processed with --no-plots" in text
    assert not (out / "plots").exists()


def _chromium() -> str:
    found = find_chromium()
    if found is None:
        pytest.skip("browser test needs Chromium: none of " + ", ".join(CANDIDATES)
                    + " found (Debian: apt-get install chromium; .ci/run installs it)")
    return found


def test_report_renders_in_a_headless_browser(processed):
    seen = browser_check(processed / "report.html", _chromium())
    assert seen["errors"] == [] and seen["console"] == [], (seen["errors"], seen["console"])
    n_png = len(list((processed / "plots").glob("*.png")))
    assert len(seen["images"]) == n_png >= 3
    for img in seen["images"]:  # every figure decoded, at its pixel size
        assert img["complete"] and img["naturalWidth"] > 300 and img["naturalHeight"] > 200, img
    tables = {t["id"]: t for t in seen["tables"] if t["id"]}
    assert tables["threshold-table"]["rows"] == 2
    assert tables["threshold-table"]["header"][5] == "F0|threshold (N)"
    assert tables["status-table"]["rows"] >= 1


def test_browser_check_sees_a_broken_image_and_a_console_error(tmp_path):
    """The check itself can fail: a PNG that does not decode and a script error are seen."""
    bad = tmp_path / "bad.html"
    bad.write_text('<!DOCTYPE html><html><head><meta charset="utf-8"><title>b</title></head>'
                   '<body><img alt="x" src="data:image/png;base64,iVBORw0KGgoAAAAN">'
                   "<script>console.error('broken'); undefined_function();</script></body></html>")
    seen = browser_check(bad, _chromium())
    assert seen["images"][0]["naturalWidth"] == 0
    assert any("broken" in e for e in seen["errors"])
    assert any("undefined_function" in e for e in seen["errors"])
