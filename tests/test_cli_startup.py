"""Start-up of the command line: ``fdlab --help`` loads no heavy module, and the command
table that lists the commands without importing them agrees with the commands.

These are assertions on what is imported (in a fresh interpreter), not timings.
"""

import json
import os
import subprocess
import sys

import click

from fdlab.cli import COMMANDS, main

#: Modules that ``fdlab --help`` must not import: the heavy libraries and fdlab's own
#: command bodies (each command module is imported only when its command runs).
HEAVY = ("numpy", "scipy", "scipy.io", "pandas", "matplotlib", "h5py", "jsonschema", "numba",
         "fdlab.ingest", "fdlab.simulation", "fdlab.friction", "fdlab.processing",
         "fdlab.cli.simulate_cmd", "fdlab.cli.ingest_cmd", "fdlab.cli.process_cmd")


def _loaded_after(code: str) -> list[str]:
    """The HEAVY modules in sys.modules after running ``code`` in a new interpreter."""
    probe = (f"import sys, json\n{code}\n"
             f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env=dict(os.environ), timeout=120, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_importing_the_cli_loads_no_heavy_module():
    assert _loaded_after("import fdlab.cli") == []


def test_top_level_help_loads_no_heavy_module():
    code = ("from fdlab.cli import main\n"
            "try:\n    main(['--help'], prog_name='fdlab')\nexcept SystemExit as e:\n"
            "    assert e.code == 0, e.code")
    assert _loaded_after(code) == []


def test_simulate_loads_no_scipy_pandas_numba_or_plotting_for_a_coulomb_scene():
    # the event-driven Coulomb scene needs numpy only: scipy (solve_ivp, brentq) is
    # imported where a smooth law or a bracket search uses it, and a single solution
    # stays in Python (numba and its cache cost more than the solution: 1.6 s)
    code = ("import os\nos.environ.pop('FDLAB_NO_JIT', None)\nfrom fdlab.cli import main\n"
            "try:\n    main(['simulate', '--fr', '0.45'], prog_name='fdlab')\n"
            "except SystemExit as e:\n    assert e.code == 0, e.code")
    loaded = _loaded_after(code)
    assert "numpy" in loaded and "fdlab.simulation" in loaded  # the probe sees imports
    assert not {"scipy", "pandas", "matplotlib", "h5py", "numba", "fdlab.ingest"} & set(loaded)


def test_short_curve_without_plot_loads_no_pandas_matplotlib_or_numba(tmp_path):
    # the CSV is written without pandas, the PNG only with the plot; a short curve is
    # quicker in Python than loading numba (curve.worth_loading), so it stays there (the
    # compiled path adds numba only: test_simulation_jit checks it has no scipy.integrate)
    out = tmp_path / "c.csv"
    code = ("import os\nos.environ.pop('FDLAB_NO_JIT', None)\nfrom fdlab.cli import main\n"
            f"try:\n    main(['curve', '--fr', '0.2:0.8:4', '--no-plot', '--no-progress', '-o', {str(out)!r}],"
            " prog_name='fdlab')\n"
            "except SystemExit as e:\n    assert e.code == 0, e.code")
    loaded = _loaded_after(code)
    assert "fdlab.simulation" in loaded and out.exists() and not out.with_suffix(".png").exists()
    assert not {"scipy", "pandas", "matplotlib", "h5py", "numba"} & set(loaded)


def test_the_command_table_matches_the_commands():
    """Each table row names a command whose own one-line help is the table's."""
    ctx = click.Context(main)
    for name, (_module, _attr, short) in COMMANDS.items():
        cmd = main.get_command(ctx, name)
        assert cmd is not None and cmd.name == name
        assert cmd.get_short_help_str(limit=1000) == short, name


def test_top_level_help_lists_every_command():
    res = subprocess.run([sys.executable, "-m", "fdlab", "--help"], capture_output=True,
                         text=True, env=dict(os.environ), timeout=120)
    assert res.returncode == 0
    listed = res.stdout.split("Commands:")[1].split()
    for name in COMMANDS:
        assert name in listed


def _blas_threads_after(code: str, **env: str) -> str | None:
    """OPENBLAS_NUM_THREADS in a new interpreter after ``code``, with the BLAS thread
    variables unset except ``env``."""
    from fdlab.cli import BLAS_THREAD_VARIABLES

    clean = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    probe = (f"import os, json\n{code}\n"
             "print(json.dumps(os.environ.get('OPENBLAS_NUM_THREADS')))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env={**clean, **env}, timeout=120, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


RUN_SIMULATE_HELP = ("from fdlab.cli import main\n"
                     "try:\n    main(['simulate', '--help'], prog_name='fdlab')\n"
                     "except SystemExit as e:\n    assert e.code == 0, e.code")


def test_a_command_starts_blas_single_threaded_unless_the_user_chose():
    # a command's module (and numpy) is imported with one OpenBLAS thread ...
    assert _blas_threads_after(RUN_SIMULATE_HELP) == "1"
    # ... unless the user set a count by any of OpenBLAS's variables ...
    assert _blas_threads_after(RUN_SIMULATE_HELP, OPENBLAS_NUM_THREADS="2") == "2"
    assert _blas_threads_after(RUN_SIMULATE_HELP, OMP_NUM_THREADS="2") is None
    # ... or numpy is loaded already (a notebook): then nothing is changed
    assert _blas_threads_after("import numpy\n" + RUN_SIMULATE_HELP) is None
    # fdlab --help imports no command, and sets nothing
    assert _blas_threads_after("from fdlab.cli import main\ntry:\n    main(['--help'])\n"
                               "except SystemExit:\n    pass") is None
