"""Rewrite the README's benchmark table from the benchmarks' own saved output.

Every benchmark run with ``--save`` writes ``docs/benchmarks/<name>.json`` (see
``scripts/benchkit.py``). This script puts their rows, with the command that printed
them, the date and the machine, between the README's markers

    <!-- benchmarks:begin -->  ...  <!-- benchmarks:end -->

so that a figure in the README is always one a command printed.

    python scripts/benchmark_table.py           # rewrite README.md
    python scripts/benchmark_table.py --check   # exit 1 if README.md is not up to date
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "benchmarks"
BEGIN, END = "<!-- benchmarks:begin -->", "<!-- benchmarks:end -->"
COLUMNS = ("benchmark", "baseline", "fdlab", "ratio", "target")
#: the order of the benchmarks in the table (others follow by name)
ORDER = ("simulate", "ingest", "process", "process_plots", "process_memory", "synth", "sweep")


def table(results: Path = RESULTS) -> str:
    """The Markdown table (and its provenance lines) from the saved benchmark files."""
    docs = {p.stem: json.loads(p.read_text()) for p in sorted(results.glob("*.json"))}
    names = [n for n in ORDER if n in docs] + sorted(n for n in docs if n not in ORDER)
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    notes = []
    for name in names:
        doc = docs[name]
        for row in doc["rows"]:
            lines.append("| " + " | ".join(str(row.get(c, "")).replace("|", "/")
                                           for c in COLUMNS) + " |")
        note = f"- `{doc['command']}` ({doc['date']}, {doc['machine']})"
        if note not in notes:  # two tables of one run (process, process_plots): one line
            notes.append(note)
    return "\n".join([*lines, "", "Printed by:", *notes])


def rewrite(readme: str, body: str) -> str:
    """``readme`` with the text between the markers replaced by ``body``."""
    try:
        head, rest = readme.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
    except ValueError:
        raise SystemExit(f"README.md has no {BEGIN} ... {END} markers") from None
    return f"{head}{BEGIN}\n{body}\n{END}{tail}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that README.md is current")
    args = ap.parse_args()
    path = ROOT / "README.md"
    old = path.read_text()
    new = rewrite(old, table())
    if args.check:
        if new != old:
            print("README.md's benchmark table is not the saved benchmarks' output; run "
                  "python scripts/benchmark_table.py", file=sys.stderr)
            return 1
        return 0
    if new != old:
        path.write_text(new)
        print("README.md: benchmark table rewritten")
    else:
        print("README.md: benchmark table already current")
    return 0


if __name__ == "__main__":
    sys.exit(main())
