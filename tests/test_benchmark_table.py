"""The README's benchmark table is what ``scripts/benchmark_table.py`` makes of the
benchmarks' saved output (``docs/benchmarks/*.json``), so that every figure in it is one
a benchmark printed; and the script puts each saved row and its command in the table."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("benchmark_table_under_test",
                                                  ROOT / "scripts" / "benchmark_table.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_table_is_the_saved_benchmarks():
    bt = _script()
    readme = (ROOT / "README.md").read_text()
    assert bt.BEGIN in readme and bt.END in readme
    assert list((ROOT / "docs" / "benchmarks").glob("*.json")), "no saved benchmark rows"
    assert bt.rewrite(readme, bt.table()) == readme, (
        "README.md's benchmark table is not what the saved benchmarks give: run "
        "python scripts/benchmark_table.py")


def test_table_shows_every_saved_row_and_its_command(tmp_path):
    bt = _script()
    row = {"benchmark": "b1", "baseline": "x 1.00 s", "fdlab": "y 2.00 s", "ratio": "2.00x",
           "target": "<= 3x"}
    doc = {"command": "python scripts/bench_b.py --save", "machine": "m", "date": "d",
           "rows": [row, {**row, "benchmark": "b2"}]}
    (tmp_path / "b.json").write_text(json.dumps(doc))
    (tmp_path / "process.json").write_text(json.dumps({**doc, "command": "c2",
                                                        "rows": [{**row, "benchmark": "p"}]}))
    text = bt.table(tmp_path)
    lines = text.splitlines()
    # the ORDER names come first (process), the others by name after
    assert lines[2:5] == ["| p | x 1.00 s | y 2.00 s | 2.00x | <= 3x |",
                          "| b1 | x 1.00 s | y 2.00 s | 2.00x | <= 3x |",
                          "| b2 | x 1.00 s | y 2.00 s | 2.00x | <= 3x |"]
    assert "- `c2` (d, m)" in lines and "- `python scripts/bench_b.py --save` (d, m)" in lines
    readme = f"head\n{bt.BEGIN}\nold\n{bt.END}\ntail\n"
    assert bt.rewrite(readme, text) == f"head\n{bt.BEGIN}\n{text}\n{bt.END}\ntail\n"
