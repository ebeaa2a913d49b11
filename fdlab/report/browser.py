"""A headless Chromium for ``report.html``: check it as a browser renders it, screenshot it.

Used by the browser test (``tests/test_report_html.py``) and ``scripts/report_screenshot.py``;
nothing in ``fdlab process`` needs a browser. Chromium runs as a subprocess with
``--headless``; :func:`browser_check` loads a copy of the page with a small script added
that records, once the page has loaded, every image's ``naturalWidth``, every table's
id and row count and every error (``window.onerror``, resource load failures,
``console.error``/``console.warn``) into the DOM, which ``--dump-dom`` then returns.
Console messages the page itself logs also appear on Chromium's stderr
(``--enable-logging=stderr``): they are returned too.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: names and places where a Chromium is looked for, in order
CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "/usr/bin/chromium")
_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
          "--disable-extensions", "--disable-background-networking", "--hide-scrollbars")

_CHECK_SCRIPT = """<script>
(function () {
  var errors = [];
  window.addEventListener("error", function (e) {
    var t = e.target;
    errors.push(t && t !== window ? "failed to load <" + t.tagName.toLowerCase() + ">"
                                  : String(e.message));
  }, true);
  ["error", "warn"].forEach(function (k) {
    var orig = console[k];
    console[k] = function () { errors.push(k + ": " + Array.prototype.join.call(arguments, " "));
                               return orig.apply(console, arguments); };
  });
  window.addEventListener("load", function () {
    var out = {
      images: Array.prototype.map.call(document.images, function (i) {
        return {alt: i.alt, complete: i.complete, naturalWidth: i.naturalWidth,
                naturalHeight: i.naturalHeight}; }),
      tables: Array.prototype.map.call(document.querySelectorAll("table"), function (t) {
        return {id: t.id, rows: t.tBodies.length ? t.tBodies[0].rows.length : t.rows.length,
                header: Array.prototype.map.call(t.querySelectorAll("thead th"),
                                                 function (h) { return h.textContent; })}; }),
      title: document.title,
      errors: errors
    };
    var pre = document.createElement("pre");
    pre.id = "fdlab-browser-check";
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  });
})();
</script>"""

_RESULT = re.compile(r'<pre id="fdlab-browser-check">(.*?)</pre>', re.S)
_CONSOLE = re.compile(r":CONSOLE[:(]")


def find_chromium() -> str | None:
    """The path of a Chromium (see :data:`CANDIDATES`), or None."""
    for name in CANDIDATES:
        found = shutil.which(name) if "/" not in name else (name if os.access(name, os.X_OK) else None)
        if found:
            return found
    return None


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="fdlab-chromium-") as profile:
        return subprocess.run([*args, f"--user-data-dir={profile}"], capture_output=True,
                              text=True, timeout=timeout, check=False)


def browser_check(html: str | Path, chromium: str | None = None, timeout: float = 120.0) -> dict:
    """Load ``html`` in headless Chromium; what the page showed and what went wrong.

    Returns a dict with ``images`` (alt, complete, naturalWidth, naturalHeight of each),
    ``tables`` (id, number of body rows, header cells), ``title``, ``errors`` (seen by the
    page: script errors, failed loads, console errors and warnings) and ``console``
    (console lines on Chromium's stderr).
    """
    chromium = chromium or find_chromium()
    if chromium is None:
        raise FileNotFoundError("no Chromium found (tried " + ", ".join(CANDIDATES) + ")")
    text = Path(html).read_text(encoding="utf-8")
    head = text.find("<head>")
    if head < 0:
        raise ValueError(f"{html}: no <head> element")
    probe = text[: head + len("<head>")] + _CHECK_SCRIPT + text[head + len("<head>"):]
    with tempfile.TemporaryDirectory(prefix="fdlab-report-check-") as tmp:
        page = Path(tmp) / "report.html"
        page.write_text(probe, encoding="utf-8")
        done = _run([chromium, *_FLAGS, "--enable-logging=stderr", "--v=0",
                     "--virtual-time-budget=10000", "--dump-dom", page.as_uri()], timeout)
    m = _RESULT.search(done.stdout)
    if m is None:
        raise RuntimeError(f"Chromium did not render the page (exit {done.returncode}): "
                           + done.stderr.strip()[-500:])
    import html as _html

    result = json.loads(_html.unescape(m.group(1)))
    result["console"] = [ln for ln in done.stderr.splitlines() if _CONSOLE.search(ln)]
    return result


def screenshot(html: str | Path, png: str | Path, width: int = 1300, height: int = 2400,
               chromium: str | None = None, timeout: float = 120.0) -> Path:
    """A PNG of the top ``width`` x ``height`` pixels of the page ``html``."""
    from fdlab.atomic import atomic_path

    chromium = chromium or find_chromium()
    if chromium is None:
        raise FileNotFoundError("no Chromium found (tried " + ", ".join(CANDIDATES) + ")")
    png = Path(png)
    with tempfile.TemporaryDirectory(prefix="fdlab-shot-") as d:
        shot = Path(d) / "shot.png"  # Chromium picks the format from the suffix
        done = _run([chromium, *_FLAGS, f"--window-size={width},{height}",
                     f"--screenshot={shot}", Path(html).resolve().as_uri()], timeout)
        if not shot.is_file() or shot.stat().st_size == 0:
            raise RuntimeError(f"Chromium wrote no screenshot (exit {done.returncode}): "
                               + done.stderr.strip()[-500:])
        with atomic_path(png) as tmp:
            shutil.copyfile(shot, tmp)
    return png
