"""What every benchmark in ``scripts/`` shares: timing a whole command as a user waits for
it, the two lines each benchmark prints, and the rows the README's table is made from.

Each benchmark prints

    kernel:        fdlab ... against the baseline ...: ratio
    whole command: fdlab ... against the baseline ...: ratio

the first timing the library call in this process, the second the command a user runs,
from process start to exit (imports, progress, plots, summary), as a child process
whose CPU time comes from ``wait4``'s resource usage (all CPU the child used, on every
core). With ``--save`` a benchmark also writes its rows to
``docs/benchmarks/<name>.json``; ``scripts/benchmark_table.py`` rewrites the README's
table from those files, so that every figure in it is one a benchmark printed.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "benchmarks"


@dataclass(frozen=True)
class ChildRun:
    """One finished child process: CPU seconds (user + system), wall seconds, peak RSS."""

    cpu_s: float
    wall_s: float
    peak_rss_mb: float
    returncode: int


def run_command(argv: list[str], *, env: dict | None = None, check: bool = True,
                cwd: str | None = None) -> ChildRun:
    """Run ``argv`` to its end, output discarded; its own CPU time and peak memory.

    ``os.wait4`` gives the resource usage of exactly this child (not of earlier ones, as
    ``RUSAGE_CHILDREN`` sums), including the CPU of its threads on every core. Bytecode
    caches may be written (``PYTHONDONTWRITEBYTECODE`` is dropped), as after ``pip
    install``: otherwise every module without a ``.pyc`` is compiled anew at each start
    (about 0.7 s for fdlab's in a source checkout run with that variable set).
    """
    base = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    t = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**base, **(env or {})}, cwd=cwd)
    err = proc.stderr.read() if proc.stderr else b""
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if check and proc.returncode != 0:
        tail = err.decode(errors="replace").strip().splitlines()[-3:]
        raise SystemExit(f"benchmark command failed ({proc.returncode}): {' '.join(argv)}\n"
                         + "\n".join(tail))
    return ChildRun(usage.ru_utime + usage.ru_stime, wall, usage.ru_maxrss / 1024,
                    proc.returncode)


def best_of(repeat: int, fn) -> float:
    """The quickest of ``repeat`` calls of ``fn() -> seconds``."""
    return min(fn() for _ in range(max(1, repeat)))


def fdlab_command(*args: str) -> list[str]:
    """``python -m fdlab ARGS`` with this interpreter (the code of this checkout)."""
    return [sys.executable, "-m", "fdlab", *args]


def print_pair(label: str, fdlab_s: float, base_s: float, what: str = "") -> float:
    """Print one of the two lines; returns the ratio fdlab / baseline."""
    ratio = fdlab_s / base_s if base_s > 0 else float("nan")
    extra = f" ({what})" if what else ""
    print(f"{label:<14} fdlab {fdlab_s:8.3f} s against the baseline {base_s:8.3f} s: "
          f"{ratio:6.2f}x{extra}")
    return ratio


def machine() -> str:
    """A short description of where a figure was measured (cores, load)."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{platform.machine()}, {os.cpu_count()} cores, load {load:.1f}"


def save_rows(name: str, command: str, rows: list[dict]) -> Path:
    """Write the benchmark's README rows to ``docs/benchmarks/<name>.json``.

    Each row has the keys of the README's table: ``benchmark``, ``baseline``, ``fdlab``,
    ``ratio``, ``target``, already formatted as the benchmark printed them.
    """
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    doc = {"command": command, "machine": machine(),
           "date": _dt.date.today().isoformat(), "rows": rows}
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(path)
    print(f"rows written to {path.relative_to(ROOT)}")
    return path
