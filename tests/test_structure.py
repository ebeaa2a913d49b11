"""Module structure: the plots leave the user's matplotlib backend alone, the pipeline and
the plots do not import each other, and ``fdlab.processing`` imports its entry points
lazily (issue 12, section 4)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap


def _python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (this checkout first on the path)."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=dict(os.environ),
                          capture_output=True, text=True, timeout=120)


def test_plots_keep_the_users_backend(tmp_path):
    """A notebook's backend (here svg, set before the import) is still the backend after
    importing the plots and drawing a figure to a file; pyplot is never imported."""
    res = _python(f"""
        import sys
        import matplotlib
        matplotlib.use("svg")
        import pandas as pd
        import fdlab.plots
        import fdlab.plots.curve_plot as curve
        import fdlab.plots.process_plots  # noqa: F401
        assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
        table = pd.DataFrame({{"f_r": [0.2, 0.5, 0.9], "e_d": [0.6, 1.2, 0.9],
                              "regime": ["continuous", "continuous", "stick-slip"]}})
        path = curve.plot_curve(table, {str(tmp_path / "c.png")!r})
        assert open(path, "rb").read(8) == b"\\x89PNG\\r\\n\\x1a\\n"
        assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
        assert "matplotlib.pyplot" not in sys.modules
        print("ok")
    """)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def test_pipeline_and_plots_are_independent():
    """The pipeline imports no plot module, the plots no pipeline module."""
    res = _python("""
        import sys
        import fdlab.processing.pipeline  # noqa: F401
        assert not [m for m in sys.modules if m.startswith("fdlab.plots")]
        assert "matplotlib" not in sys.modules
        for m in [m for m in sys.modules if m.startswith("fdlab")]:
            del sys.modules[m]
        import fdlab.plots.process_plots  # noqa: F401
        assert "fdlab.processing.pipeline" not in sys.modules
        print("ok")
    """)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def test_process_run_from_the_package_lazily():
    """``from fdlab.processing import process_run`` is the pipeline's function, and
    importing ``fdlab.processing`` alone loads neither the pipeline nor pandas."""
    res = _python("""
        import sys
        import fdlab.processing
        assert "fdlab.processing.pipeline" not in sys.modules and "pandas" not in sys.modules
        from fdlab.processing import ProcessParams, process_run
        from fdlab.processing.pipeline import process_run as direct
        from fdlab.processing.record import ProcessParams as params
        assert process_run is direct and ProcessParams is params
        print("ok")
    """)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
