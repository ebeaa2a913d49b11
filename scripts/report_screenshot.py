"""Screenshot of a ``report.html`` in headless Chromium (the picture in the README).

    python scripts/report_screenshot.py [REPORT_HTML] [-o docs/report_screenshot.png]
                                        [--width 1300] [--height 2400]

Without REPORT_HTML it runs ``fdlab demo`` (the small synthetic campaign) in a temporary
folder and shoots its ``run.results/report.html``. Needs Chromium
(:func:`fdlab.report.browser.find_chromium`).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from fdlab.report.browser import CANDIDATES, find_chromium, screenshot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", nargs="?", type=Path, help="report.html (default: of a fresh demo)")
    ap.add_argument("-o", "--output", type=Path, default=Path("docs/report_screenshot.png"))
    ap.add_argument("--width", type=int, default=1300)
    ap.add_argument("--height", type=int, default=2400)
    args = ap.parse_args()
    chromium = find_chromium()
    if chromium is None:
        sys.exit("report_screenshot: no Chromium found (tried " + ", ".join(CANDIDATES)
                 + "); install Debian's chromium package")
    with tempfile.TemporaryDirectory() as tmp:
        report = args.report
        if report is None:
            env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
            subprocess.run([sys.executable, "-m", "fdlab", "demo", "-o", str(Path(tmp) / "demo"),
                            "-q"], check=True, env=env, stdout=subprocess.DEVNULL)
            report = Path(tmp) / "demo" / "run.results" / "report.html"
        out = screenshot(report, args.output, args.width, args.height, chromium)
    print(f"wrote {out} ({out.stat().st_size / 1e3:.0f} kB) from {args.report or 'the demo'}")


if __name__ == "__main__":
    main()
