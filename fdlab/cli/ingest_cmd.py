"""``fdlab ingest``, ``fdlab validate`` and ``fdlab info``: thin layers over the library."""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import click

from fdlab.cli.common import FormatChoice, progress_bar, user_errors
from fdlab.errors import FdlabInputError


@click.command("ingest")
@click.argument("campaign_dir", type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="run file to write (HDF5), outside the campaign folder")
@click.option("--strict", is_flag=True,
              help="refuse records with overload or clipping instead of flagging them")
@click.option("--partial", is_flag=True,
              help="when records are refused, replace an existing run file anyway with the "
                   "records that passed (without it the existing file is kept)")
@click.option("--format", "format_", type=FormatChoice(), default=None,
              help="read every record as this format [default: each file's format, "
                   "recognised from its content]")
@click.option("--no-progress", is_flag=True, help="no progress bar")
@user_errors
def ingest_cmd(campaign_dir: Path, output: Path, strict: bool, partial: bool,
               format_: str | None, no_progress: bool) -> None:
    """Read a campaign folder (SigLab, UFF58, TDMS or CSV records) into one HDF5 run file.

    \b
    The folder's format: docs/campaign-format.md
    (`fdlab init` drafts its rig.toml and manifest.csv from the records).
    """
    from fdlab.ingest import ingest, plan

    campaign = plan(campaign_dir, format_)
    with progress_bar(len(campaign.present), "ingest", enabled=not no_progress) as bar:
        report = ingest(campaign, output, strict=strict, partial=partial,
                        on_record=lambda _: bar.update(1), format=format_)
    for line in report.notes:
        click.echo(f"note: {line}", err=True)
    for line in report.warnings:
        click.echo(f"warning: {line}", err=True)
    for line in report.refused:
        click.echo(f"refused: {line}", err=True)
    roles = ", ".join(f"{r}={lab!r}" for r, lab in report.channels.items())
    freqs = ", ".join(f"{f:g}" for f in sorted(report.frequencies))
    if not report.written:
        click.echo(f"{output}: kept as it was: {len(report.refused)} record(s) refused, so the "
                   f"new run ({report.n_records} records) was not written; fix the refused "
                   "records, or pass --partial to replace the file with the records that passed",
                   err=True)
        sys.exit(1)
    click.echo(f"{output}: {report.n_records} records, channels {roles}")
    click.echo(f"series {', '.join(report.series)}; frequencies {freqs} Hz")
    click.echo(f"problems: {len(report.refused)} refused, {len(report.warnings)} warnings "
               f"(flagged records kept{'' if not strict else '; --strict: none kept'})")
    if not report.ok:
        sys.exit(1)


@click.command("validate")
@click.argument("run_file", type=click.Path(path_type=Path))
@user_errors
def validate_cmd(run_file: Path) -> None:
    """Check a run file against raw_data_schema; list what is wrong."""
    _require_file(run_file)
    from fdlab.runfile import validate_run

    problems = validate_run(run_file)
    for line in problems:
        click.echo(f"{run_file}: {line}")
    if problems:
        click.echo(f"{run_file}: INVALID ({len(problems)} problems)", err=True)
        sys.exit(1)
    click.echo(f"{run_file}: valid")


@click.command("info")
@click.argument("run_file", type=click.Path(path_type=Path))
@user_errors
def info_cmd(run_file: Path) -> None:
    """Summary of a run file: series x frequency x direction, rates, lengths, flags."""
    _require_file(run_file)
    from fdlab.runfile import open_run

    with open_run(run_file) as run:
        c = run.campaign
        rows = run.overview()
    click.echo(f"{run_file}: {len(rows)} records from {c.source_folder}")
    click.echo(f"fdlab {c.fdlab_version}, format {c.format_version}, ingested {c.created_utc}"
               f"{' (strict)' if c.strict else ''}; sledge mass {c.sledge_mass_kg:g} kg")
    click.echo("roles: " + ", ".join(f"{r}={lab!r}" for r, lab in c.roles.items()))
    table = Counter((r["series"], r["excitation_hz"], r["direction"]) for r in rows)
    click.echo(f"{'series':<8}{'f [Hz]':>8}{'up':>6}{'down':>6}")
    for s, f in sorted({(s, f) for s, f, _ in table}):
        click.echo(f"{s:<8}{f:>8g}{table[(s, f, 'up')]:>6}{table[(s, f, 'down')]:>6}")
    rates = Counter(r["sample_rate_hz"] for r in rows)
    lengths = Counter(r["n_samples"] for r in rows)
    click.echo("sample rates: " + ", ".join(f"{k:g} Hz x{v}" for k, v in sorted(rates.items())))
    click.echo("lengths: " + ", ".join(f"{k} samples x{v}" for k, v in sorted(lengths.items())))
    flagged = [r for r in rows if r["flagged"]]
    click.echo(f"flagged: {len(flagged)} (overload {sum(r['overload'] for r in rows)}, "
               f"clipped {sum(r['clipped'] for r in rows)})")
    for r in flagged:
        what = " ".join(k for k in ("overload", "clipped") if r[k])
        click.echo(f"  {r['source_file']}: {what}")
    if c.refused:
        click.echo(f"refused at ingest: {len(c.refused)}")
        for line in c.refused:
            click.echo(f"  {line}")


def _require_file(run_file: Path) -> None:
    if not run_file.exists():
        raise FdlabInputError(f"{run_file}: no such run file")
    if run_file.is_dir():
        raise FdlabInputError(f"{run_file}: is a folder, not a run file; give the .h5 file that "
                              "`fdlab ingest` wrote")
