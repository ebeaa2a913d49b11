"""``fdlab process``, ``fdlab report`` and ``fdlab demo``: thin layers over the library."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import click

from fdlab.cli.common import progress_bar, user_errors
from fdlab.errors import FdlabInputError
from fdlab.processing.defaults import PERIODS_PER_BLOCK

#: the bundled default scene of ``fdlab demo``: package data (synthetic/small.toml in the
#: repository is a link to it), so the demo runs from any install
DEMO_SCENE = Path(__file__).resolve().parents[1] / "data" / "scenes" / "small.toml"


def _run_process(run_file: Path, out_dir: Path | None, pdf: bool, periods: int,
                 keep_flagged: bool, no_plots: bool, quiet: bool, scene: Path | None = None):
    from fdlab.processing.pipeline import process_run
    from fdlab.processing.record import ProcessParams

    params = ProcessParams(periods_per_block=periods, keep_flagged=keep_flagged)
    command = _command(run_file, out_dir, pdf, periods, keep_flagged, no_plots, scene)
    loop_scene = None
    if scene is not None:  # read (and refused) before any processing
        from fdlab.report.simulated import load_loop_scene

        loop_scene = load_loop_scene(scene)
    return _with_progress("process", quiet, lambda progress: process_run(
        run_file, out_dir, params, progress=progress,
        extra=_outputs(pdf, plots=not no_plots, command=command, quiet=quiet,
                       scene=loop_scene)))


def _with_progress(label: str, quiet: bool, run):
    """``run(progress)`` under a progress bar whose length the first call sets; the bar
    is closed at the last step, before what follows it (the plots' own bar)."""
    with contextlib.ExitStack() as stack:
        bar = stack.enter_context(progress_bar(1, label, enabled=not quiet))

        def progress(done: int, total: int) -> None:
            bar.length = total
            bar.update(1)
            if done == total:
                stack.close()

        return run(progress)


def _echo_plots(files: list[Path]) -> None:
    plots = [p for p in files if p.parent.name == "plots"]
    if plots:
        click.echo(f"plots:  {plots[0].parent}/ ({len(plots)} files)")


def _command(run_file: Path, out_dir: Path | None, pdf: bool, periods: int,
             keep_flagged: bool, no_plots: bool, scene: Path | None = None) -> str:
    """The ``fdlab process`` command line that makes this output (report.html's provenance;
    ``fdlab demo`` runs the same)."""
    import shlex

    args = ["fdlab", "process", str(run_file)]
    args += ["-o", str(out_dir)] if out_dir is not None else []
    args += ["--pdf"] if pdf else []
    args += ["--periods-per-block", str(periods)] if periods != PERIODS_PER_BLOCK else []
    args += ["--keep-flagged"] if keep_flagged else []
    args += ["--no-plots"] if no_plots else []
    args += ["--scene", str(scene)] if scene is not None else []
    return shlex.join(args)


def _outputs(pdf: bool, plots: bool, command: str, quiet: bool = True, scene=None):
    """The plots (unless ``plots`` is false) and ``report.html`` of a processed run, drawn
    into its output set (``process_run(extra=)``); the report embeds the plots. ``scene``
    (a loaded scene file) adds the simulated loops."""
    def draw(folder: Path, result) -> list[Path]:
        from fdlab.report.html import write_report

        files: list[Path] = []
        if plots:
            from fdlab.plots.process_plots import make_all_plots

            files = _with_progress("plots", quiet, lambda progress: make_all_plots(
                folder, result.records, folder / "results.h5", pdf=pdf, progress=progress,
                scene=scene))
        return [*files, write_report(folder, result.summary, result.records, files, command,
                                     scene=scene)]

    return draw


def _mode(run_file: Path, mode: str | None) -> str:
    """The processing mode: the one asked for, else the campaign's; free-mass processing
    of a loop campaign (no acceleration and velocity) is refused."""
    if not run_file.is_file():
        return mode or "free-mass"  # process_run names the missing file
    from fdlab.runfile import open_run

    with open_run(run_file) as run:
        campaign_mode = run.campaign.mode
    if mode == "free-mass" and campaign_mode == "loop":
        raise FdlabInputError(
            f"{run_file}: the campaign is a displacement-driven damper (rig.toml mode = "
            "\"loop\"): its records have no acceleration and velocity for the free-mass mode; "
            "process it with --mode loop")
    return mode or campaign_mode


def _process_loop(run_file: Path, out_dir: Path | None, pdf: bool, keep_flagged: bool,
                  no_plots: bool, quiet: bool) -> None:
    from fdlab.processing.loop_run import process_loop_run, summary_lines

    def plots(folder: Path, result) -> list[Path]:
        from fdlab.plots.loop_plots import make_loop_plots

        return make_loop_plots(folder, result, pdf=pdf)

    result = _with_progress("process --mode loop", quiet, lambda progress: process_loop_run(
        run_file, out_dir, keep_flagged=keep_flagged, extra=None if no_plots else plots,
        progress=progress))
    for line in summary_lines(result):
        click.echo(line)
    click.echo(f"report: {result.out_dir / 'loop.md'}")
    click.echo(f"tables: {result.out_dir / 'loops.csv'}, {result.out_dir / 'cycles.csv'}")
    _echo_plots(result.files)
    if result.n_ok == 0:
        click.echo("error: no record could be processed; see the status column of loops.csv",
                   err=True)
        raise SystemExit(1)


def _print_result(result) -> None:
    from fdlab.processing.report import summary_lines

    for line in summary_lines(result.summary):
        click.echo(line)
    click.echo(f"report: {result.out_dir / 'threshold.md'}")
    if any(p.name == "report.html" for p in result.files):
        click.echo(f"html:   {result.out_dir / 'report.html'} (tables, plots, provenance)")
    click.echo(f"table:  {result.out_dir / 'records.csv'} (and results.h5)")
    _echo_plots(result.files)


@click.command("process")
@click.argument("run_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Output folder [default: beside RUN_FILE, named after it].")
@click.option("--pdf", is_flag=True, help="Also write the plots as PDF.")
@click.option("--periods-per-block", type=int, default=PERIODS_PER_BLOCK, show_default=True,
              help="Whole excitation periods per block.")
@click.option("--keep-flagged", is_flag=True,
              help="Process records with an overloaded or clipped channel instead of rejecting them.")
@click.option("--no-plots", is_flag=True, help="Skip the plots (tables and report only).")
@click.option("--mode", type=click.Choice(["free-mass", "loop"]), default=None,
              help="free-mass: the shaker-driven sledge (threshold report); loop: the "
                   "force-displacement loops of a displacement-driven damper [default: the "
                   "campaign's rig.toml [rig] mode].")
@click.option("--scene", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="A scene file of `fdlab synth` (rig model and friction law per series): "
                   "the plots add each sweep's loops simulated at the records' drive levels "
                   "beside the measured ones (free-mass mode).")
@click.option("-q", "--quiet", "--no-progress", "quiet", is_flag=True, help="No progress bar.")
@user_errors
def process_cmd(run_file: Path, out_dir: Path | None, pdf: bool, periods_per_block: int,
                keep_flagged: bool, no_plots: bool, mode: str | None, scene: Path | None,
                quiet: bool) -> None:
    """Process RUN_FILE (from `fdlab ingest`): E_d, F0, regime, threshold, e_d against f_r;
    with --mode loop (or rig.toml mode = "loop"), the force-displacement loops."""
    mode = _mode(run_file, mode)
    if mode == "loop":
        if scene is not None:
            raise FdlabInputError(f"{scene}: --scene simulates the free-mass rig of fdlab synth; "
                                  "it does not apply to --mode loop (leave --scene out)")
        _process_loop(run_file, out_dir, pdf, keep_flagged, no_plots, quiet)
        return
    result = _run_process(run_file, out_dir, pdf, periods_per_block, keep_flagged, no_plots,
                          quiet, scene)
    _print_result(result)
    if result.summary["n_ok"] == 0:
        click.echo("error: no record could be processed; see the status column of records.csv",
                   err=True)
        raise SystemExit(1)


@click.command("report")
@click.argument("out_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--markdown", is_flag=True, help="Print the whole threshold.md instead of the summary.")
@user_errors
def report_cmd(out_dir: Path, markdown: bool) -> None:
    """Print the summary of a folder written by `fdlab process`, without reprocessing
    (a loop-mode folder: its loop.md)."""
    loop_md = out_dir / "loop.md"
    if loop_md.is_file() and not (out_dir / "threshold.json").exists():
        click.echo(loop_md.read_text(encoding="utf-8"), nl=False)
        return
    from fdlab.processing.report import report_text

    click.echo(report_text(out_dir, markdown), nl=False)


#: the writer named in the marker of a demo folder (fdlab.atomic.MARKER)
DEMO_WRITER = "fdlab demo"


@click.command("demo")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("fdlab-demo"), show_default=True, help="Folder for the demo's files.")
@click.option("--scene", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Synthetic scene [default: synthetic/small.toml].")
@click.option("--pdf", is_flag=True, help="Also write the plots as PDF.")
@click.option("--overwrite", is_flag=True,
              help="Replace the files of an earlier demo in the folder (only a folder that "
                   "fdlab demo wrote).")
@click.option("-q", "--quiet", "--no-progress", "quiet", is_flag=True, help="No progress bars.")
@user_errors
def demo_cmd(out_dir: Path, scene: Path | None, pdf: bool, overwrite: bool, quiet: bool) -> None:
    """The main job on the bundled default: synth the small campaign, ingest it, process it.

    The folder gets campaign/ (the synthetic records), run.h5 and run.results/. A folder
    that is not empty is refused unless it holds an earlier demo and --overwrite is
    given; then only the demo's own files are replaced, each one atomically.
    """
    from fdlab.atomic import OutputLock, check_replaceable, check_target, output_folder
    from fdlab.ingest import ingest, plan
    from fdlab.synth.generate import generate_campaign
    from fdlab.synth.scene_file import load_scene

    scene = DEMO_SCENE if scene is None else scene
    if not scene.is_file():
        raise FdlabInputError(f"{scene}: scene file not found; pass --scene with one of the "
                              "repository's synthetic/*.toml")
    started = time.perf_counter()
    check_target(out_dir, [scene], is_dir=True)
    campaign_dir, run_file = out_dir / "campaign", out_dir / "run.h5"
    with OutputLock(out_dir):
        check_replaceable(out_dir, DEMO_WRITER, flag="--overwrite", overwrite=overwrite)
        if not out_dir.is_dir() or not any(out_dir.iterdir()):
            # an empty marker folder first (swapped in), so that a demo interrupted later
            # can still be replaced with --overwrite
            with output_folder(out_dir, DEMO_WRITER, inputs=[scene], lock=False):
                pass
        click.echo(f"1/3 synth {scene} -> {campaign_dir}", err=True)
        generate_campaign(load_scene(scene), campaign_dir, overwrite=True)
        click.echo(f"2/3 ingest -> {run_file}", err=True)
        report = ingest(plan(campaign_dir), run_file, partial=True)
        if report.refused:
            raise FdlabInputError(f"{campaign_dir}: ingest refused {len(report.refused)} "
                                  f"record(s): {report.refused[0]}")
        from fdlab.processing.pipeline import default_out_dir

        results = default_out_dir(run_file)
        click.echo(f"3/3 process -> {results}", err=True)
        result = _run_process(run_file, results, pdf, PERIODS_PER_BLOCK, False, False, quiet,
                              scene)
    _print_result(result)
    click.echo(f"ground truth: {campaign_dir / 'truth.csv'}")
    click.echo(f"done in {time.perf_counter() - started:.1f} s")
