"""The ``fdlab`` command line: a thin layer over the library.

Each command group lives in its own module and is registered here, in one place.
"""

from __future__ import annotations

import click

from fdlab import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fdlab")
@click.pass_context
def main(ctx: click.Context) -> None:
    """fdlab: friction-damper simulation, theory and rig-data processing."""
    from fdlab.cli.common import install_cli_handlers

    install_cli_handlers(ctx)


def _register() -> None:
    from fdlab.cli import (
        ingest_cmd,  # noqa: F401
        init_cmd,  # noqa: F401
        process_cmd,  # noqa: F401
        simulate_cmd,  # noqa: F401  (one import line per command module)
        sweep_cmd,  # noqa: F401
        synth_cmd,  # noqa: F401
    )

    for module in (simulate_cmd, init_cmd, ingest_cmd, synth_cmd, process_cmd, sweep_cmd):
        for command in module.COMMANDS:
            main.add_command(command)


_register()
