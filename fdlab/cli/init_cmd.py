"""``fdlab init DIR``: scaffold rig.toml and manifest.csv from a folder of records."""

from __future__ import annotations

from pathlib import Path

import click

from fdlab.cli.common import user_errors


@click.command("init")
@click.argument("folder", type=click.Path(path_type=Path))
@click.option("--write", is_flag=True,
              help="Write rig.toml and manifest.csv beside the records (never over existing "
                   "ones) instead of printing them.")
@user_errors
def init_cmd(folder: Path, write: bool) -> None:
    """Read every record in FOLDER and draft its rig.toml and manifest.csv.

    Labels, EU state and unit, sample rate, the generator frequency (OutF1) and the
    acquisition time come from the records; what they cannot tell (the sledge mass, the
    sensitivities of EU-off channels, drive_v, direction, the frequency of a text export)
    is left blank to fill in. `fdlab ingest` names every blank still left.

    \b
    The format: docs/campaign-format.md
    """
    from fdlab.campaign import MANIFEST_FILE, RIG_FILE
    from fdlab.scaffold import scaffold

    result = scaffold(folder, write=write)
    for line in result.notes:
        click.echo(f"note: {line}", err=True)
    if write:
        for path in result.written:
            click.echo(f"wrote {path}")
        click.echo(f"next: fill in the blanks, then fdlab ingest {folder} -o run.h5")
        return
    click.echo(f"==> {RIG_FILE} <==")
    click.echo(result.rig_toml, nl=False)
    click.echo(f"\n==> {MANIFEST_FILE} <==")
    click.echo(result.manifest_csv, nl=False)
