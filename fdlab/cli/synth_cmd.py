"""``fdlab synth SCENE.toml -o CAMPAIGN_DIR``: a synthetic SigLab campaign with ground truth."""

from __future__ import annotations

from pathlib import Path

import click

from fdlab.cli.common import progress_bar, user_errors


def _print_keys(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if not value or ctx.resilient_parsing:
        return
    from fdlab.synth.scene_file import describe_keys

    click.echo(describe_keys())
    ctx.exit()


@click.command("synth")
@click.argument("scene_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out_dir", required=True,
              type=click.Path(file_okay=False, path_type=Path),
              help="Campaign folder to create (records, rig.toml, manifest.csv, truth.csv).")
@click.option("--seed", type=click.IntRange(min=0), default=None,
              help="Seed of the random numbers; overrides [campaign] seed of the scene.")
@click.option("--overwrite", is_flag=True, help="Replace an existing campaign folder.")
@click.option("--no-progress", is_flag=True, help="No progress bar on stderr.")
@click.option("--keys", is_flag=True, is_eager=True, expose_value=False, callback=_print_keys,
              help="Print the scene keys with their defaults and exit.")
@user_errors
def synth(scene_file: Path, out_dir: Path, seed: int | None, overwrite: bool,
          no_progress: bool) -> None:
    """Generate a synthetic SigLab campaign from SCENE_FILE (see synthetic/*.toml); a
    [damper] scene (synthetic/damper.toml) gives a displacement-driven loop campaign."""
    from fdlab.synth.damper import is_damper_scene, load_damper_scene
    from fdlab.synth.generate import generate_campaign, plan_campaign
    from fdlab.synth.scene_file import load_scene
    from fdlab.tomlfile import read_toml

    if scene_file.is_file() and is_damper_scene(read_toml(scene_file, "scene file")):
        from fdlab.synth.damper import generate_damper_campaign

        n = generate_damper_campaign(load_damper_scene(scene_file), out_dir, seed,
                                     overwrite=overwrite)
        click.echo(f"wrote {n} loop records (displacement-driven damper) to {out_dir}; "
                   f"ground truth: {out_dir / 'truth.csv'}")
        return

    scene = load_scene(scene_file)
    n = len(plan_campaign(scene))
    with progress_bar(n, f"synth {scene.name}", enabled=not no_progress) as bar:
        summary = generate_campaign(scene, out_dir, seed, overwrite=overwrite,
                                    progress=lambda _rec: bar.update(1))
    per = summary.seconds / max(summary.records, 1)
    click.echo(f"wrote {summary.records} records ({summary.vos} .vos, {summary.txt} .txt, "
               f"{summary.overloaded} overloaded) to {summary.folder} in "
               f"{summary.seconds:.1f} s ({per * 1e3:.0f} ms per record); "
               f"ground truth: {summary.folder / 'truth.csv'}")
