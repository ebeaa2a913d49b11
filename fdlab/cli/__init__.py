"""The ``fdlab`` command line: a thin layer over the library.

Each command lives in its own module, registered here in one table, :data:`COMMANDS`:
its name, the module and attribute that hold it, and its one-line help. A command's
module is imported only when that command runs (or its own ``--help`` is asked), so
``fdlab --help`` and each command load only what they use (no numpy, scipy, pandas,
h5py, matplotlib or numba at start).
"""

from __future__ import annotations

import importlib
import os
import sys

import click

from fdlab import __version__

#: command -> (module, attribute, one-line help shown by ``fdlab --help``). The help is
#: the first sentence of the command's own docstring (a test keeps them equal).
COMMANDS: dict[str, tuple[str, str, str]] = {
    "curve": ("fdlab.cli.simulate_cmd", "curve",
              "e_d against f_r for any law, beside the analytical Coulomb curve."),
    "demo": ("fdlab.cli.process_cmd", "demo_cmd",
             "The main job on the bundled default: synth the small campaign, ingest it, process it."),
    "info": ("fdlab.cli.ingest_cmd", "info_cmd",
             "Summary of a run file: series x frequency x direction, rates, lengths, flags."),
    "ingest": ("fdlab.cli.ingest_cmd", "ingest_cmd",
               "Read a campaign folder (SigLab, UFF58, TDMS or CSV records) into one HDF5 run file."),
    "init": ("fdlab.cli.init_cmd", "init_cmd",
             "Read every record in FOLDER and draft its rig.toml and manifest.csv."),
    "plot-sweep": ("fdlab.cli.sweep_cmd", "plot_sweep_cmd",
                   "Heat map of e_d over two axes of a sweep map (regime boundaries, line of "
                   "optima) and the family of e_d curves over one axis."),
    "process": ("fdlab.cli.process_cmd", "process_cmd",
                "Process RUN_FILE (from `fdlab ingest`): E_d, F0, regime, threshold, e_d against "
                "f_r; with --mode loop (or rig.toml mode = \"loop\"), the force-displacement loops."),
    "report": ("fdlab.cli.process_cmd", "report_cmd",
               "Print the summary of a folder written by `fdlab process`, without reprocessing "
               "(a loop-mode folder: its loop.md)."),
    "response": ("fdlab.cli.response_cmd", "response",
                 "Frequency response curve by pseudo-arclength continuation of the periodic solution."),
    "simulate": ("fdlab.cli.simulate_cmd", "simulate",
                 "Find the stable periodic solution of one scene and print its energy balance."),
    "sweep": ("fdlab.cli.sweep_cmd", "sweep",
              "Periodic solutions over a parameter grid: a map of e_d, regime, stability."),
    "synth": ("fdlab.cli.synth_cmd", "synth",
              "Generate a synthetic SigLab campaign from SCENE_FILE (see synthetic/*.toml); a "
              "[damper] scene (synthetic/damper.toml) gives a displacement-driven loop campaign."),
    "validate": ("fdlab.cli.ingest_cmd", "validate_cmd",
                 "Check a run file against raw_data_schema; list what is wrong."),
}


#: Variables by which a user chooses OpenBLAS's thread count (it reads them in this order).
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def single_threaded_blas() -> None:
    """Start numpy's (and scipy's) OpenBLAS with one thread, unless the user chose a count.

    fdlab's commands do their linear algebra on small arrays, one record or one level at a
    time, and spread big work over processes (the plot pool, ``sweep --workers``), never
    over BLAS threads. OpenBLAS starts one thread per core when it loads, and that costs
    CPU at every start for nothing: ``fdlab simulate --fr 0.45`` 0.52 -> 0.39 s CPU,
    ``import numpy`` alone 0.40 -> 0.25 s, on the 2-core machine of issue 13 (the
    processing and ingest of ``synthetic/small.toml`` are no slower). Only before numpy is
    imported: in a process that already has it (a notebook, a test) nothing changes.
    """
    if "numpy" not in sys.modules and not any(os.environ.get(v) for v in BLAS_THREAD_VARIABLES):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"


class LazyGroup(click.Group):
    """A click group whose commands are imported from :data:`COMMANDS` when used."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(COMMANDS) | set(self.commands))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands and cmd_name in COMMANDS:
            single_threaded_blas()
            module, attr, _ = COMMANDS[cmd_name]
            self.add_command(getattr(importlib.import_module(module), attr), cmd_name)
        return self.commands.get(cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list from the table (no command module is imported)."""
        names = self.list_commands(ctx)
        if not names:
            return
        limit = formatter.width - 6 - max(len(n) for n in names)
        rows = []
        for name in names:
            if name in COMMANDS:
                text = click.utils.make_default_short_help(COMMANDS[name][2], limit)
            else:
                text = self.commands[name].get_short_help_str(limit)
            rows.append((name, text))
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fdlab")
@click.pass_context
def main(ctx: click.Context) -> None:
    """fdlab: friction-damper simulation, theory and rig-data processing."""
    from fdlab.cli.common import install_cli_handlers

    install_cli_handlers(ctx)
