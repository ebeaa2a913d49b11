"""``fdlab sweep`` (a map over a parameter grid, on Dask) and ``fdlab plot-sweep``.

dask, xarray and zarr are imported inside the commands only: ``fdlab --help`` and the
other commands never load them.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import click

from fdlab.cli.common import _Terminated, user_errors
from fdlab.errors import FdlabInputError


def _output(sweep_file: str, output: str | None) -> Path:
    out = Path(output) if output else Path(sweep_file).with_suffix(".zarr")
    if out.suffix.lower() == ".nc":
        raise FdlabInputError(
            f"-o {out}: a sweep is written to a Zarr store (it takes the results chunk by "
            "chunk as they arrive, and resumes by chunk; NetCDF cannot); write map.zarr and "
            "convert it with xarray.open_zarr('map.zarr').to_netcdf('map.nc')")
    if out.suffix.lower() != ".zarr":
        raise FdlabInputError(f"-o {out}: the map is a Zarr store; give a name ending in .zarr")
    return out


def _mode(serial: bool, workers: int | None, scheduler: str | None) -> str:
    if serial and (workers is not None or scheduler is not None):
        raise FdlabInputError("--serial runs in this process: it takes neither --workers nor "
                              "--scheduler; give one of the three")
    if workers is not None and scheduler is not None:
        raise FdlabInputError("--workers starts a local cluster, --scheduler uses an existing "
                              "one; give one of them")
    return "serial" if serial else "dask"


class _Progress:
    """The progress bar: points done, rate, ETA (click's bar on stderr)."""

    def __init__(self, total: int, enabled: bool) -> None:
        from fdlab.cli.common import progress_bar

        self.bar = progress_bar(total, "points", enabled=enabled)
        self.bar.item_show_func = lambda item: item
        self.t0 = time.perf_counter()
        self.n = 0

    def __enter__(self):
        self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.bar.__exit__(*exc)

    def update(self, n: int) -> None:
        self.n += n
        rate = self.n / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.update(n, f"{rate:.3g} points/s")


@click.command("sweep")
@click.argument("sweep_file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(), default=None,
              help="Zarr store to write (default: the sweep file's name with .zarr).")
@click.option("--workers", type=click.IntRange(1, 1024), default=None,
              help="Start a local Dask cluster of N worker processes (default: the machine's cores).")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
              help="Run on the existing Dask cluster of this scheduler.")
@click.option("--serial", is_flag=True, help="Run in this process (no Dask), for debugging.")
@click.option("--restart", is_flag=True,
              help="Begin anew: replace the store instead of resuming it.")
@click.option("--points-per-task", type=click.IntRange(1, 10**6), default=None,
              help="Points per task (default: about --task-seconds of work, from probe points).")
@click.option("--task-seconds", type=click.FloatRange(0.01, 3600), default=1.0, show_default=True,
              help="Work per task the default task size aims at [CPU s].")
@click.option("--point-timeout", type=click.FloatRange(0, None), default=120.0, show_default=True,
              help="Seconds one point may take; a point still running then is recorded as "
                   "failed (reason 'timeout') and the sweep goes on. 0: no limit.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@user_errors
def sweep(sweep_file, output, workers, scheduler, serial, restart, points_per_task,
          task_seconds, point_timeout, no_progress):
    """Periodic solutions over a parameter grid: a map of e_d, regime, stability.

    SWEEP_FILE is a scene file with a [sweep] table of axes (see fdlab.sweep.spec). The
    results go into a Zarr store, chunk by chunk as they arrive; an interrupted sweep
    rerun with the same command computes only the missing chunks.
    """
    from fdlab.atomic import OutputLock, check_target
    from fdlab.sweep.execute import plan_sweep, run_sweep
    from fdlab.sweep.spec import load_sweep

    mode = _mode(serial, workers, scheduler)
    out = _output(sweep_file, output)
    spec = load_sweep(sweep_file)
    check_target(out, [sweep_file], what="sweep store", is_dir=True)
    with OutputLock(out):
        plan = plan_sweep(spec, out, restart=restart, points_per_task=points_per_task,
                          task_seconds=task_seconds)
        per_task = math.prod(plan.chunk)
        todo_points = _todo_points(spec, plan)
        where = ("in this process" if mode == "serial" else f"on {scheduler}" if scheduler
                 else f"on a local Dask cluster of {workers or _cores()} workers")
        cost = f", ~{plan.probe_s * per_task:.2g} s each" if math.isfinite(plan.probe_s) else ""
        click.echo(f"sweep {spec.path}: {spec.n_points} points ({' x '.join(map(str, spec.shape))}), "
                   f"{plan.n_chunks} tasks of {per_task} points{cost}; {plan.n_done_before} "
                   f"complete before, {len(plan.todo)} to run {where}", err=True)
        progress = _Progress(todo_points, enabled=not no_progress)

        def started(outcome) -> None:
            if outcome.dashboard:
                click.echo(f"dashboard {outcome.dashboard}", err=True)
            progress.__enter__()

        try:
            try:
                outcome = run_sweep(spec, out, plan, mode=mode, workers=workers,
                                    scheduler=scheduler, point_timeout=point_timeout or None,
                                    on_start=started,
                                    on_block=progress.update)
            finally:
                progress.__exit__(None, None, None)
        except (KeyboardInterrupt, _Terminated) as exc:
            from fdlab.sweep.store import read_state

            state = read_state(out)
            click.echo(f"interrupted: {state.n_done} of {plan.n_chunks} chunks are complete in "
                       f"{out}; run the same command again to compute the rest", err=True)
            code = exc.code if isinstance(exc, _Terminated) else 130
            raise click.exceptions.Exit(code) from None
    _summary(spec, out, plan, outcome)


def _cores() -> int:
    import os

    return os.cpu_count() or 1


def _todo_points(spec, plan) -> int:
    from fdlab.sweep.store import block_of

    return sum(math.prod(b - a for a, b in block_of(cid, plan.chunk, spec.shape))
               for cid in plan.todo)


def _summary(spec, out: Path, plan, outcome) -> None:
    from fdlab.sweep.store import open_map

    ds = open_map(out)
    converged = int(ds["converged"].sum())
    line = (f"wrote {out}: {spec.n_points} points, {len(outcome.computed)} chunks computed, "
            f"{plan.n_done_before} were complete; {converged} converged")
    e_d = ds["e_d"].load()
    if converged:
        best = e_d.argmax(...)
        at = ", ".join(f"{k}={_fmt(ds[k].values[v])}" for k, v in
                       ((k, int(v.values)) for k, v in best.items()))
        line += f"; max e_d {float(e_d.isel(best)):.4f} at {at}"
    click.echo(line)
    code = 0
    if outcome.lost:
        click.echo(f"warning: {len(outcome.lost)} chunks were lost (their tasks failed: "
                   f"{next(iter(outcome.lost.values()))}); run the same command again to "
                   "compute them", err=True)
        code = 2
    if converged < spec.n_points and not outcome.lost:
        click.echo(f"warning: {spec.n_points - converged} points have no converged periodic "
                   f"solution; their e_d is NaN and the variable 'reason' says why", err=True)
        code = 2
    if code:
        sys.stdout.flush()
        raise click.exceptions.Exit(code)


def _fmt(v) -> str:
    return v if isinstance(v, str) else f"{float(v):g}"


@click.command("plot-sweep")
@click.argument("store", type=click.Path(file_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Figure to write (default: the store's name with .png).")
@click.option("--x", "x_axis", default=None, help="Axis along x (default fr, else the first).")
@click.option("--y", "y_axis", default=None, help="Axis along y (default the next axis).")
@click.option("--at", "at", multiple=True, metavar="AXIS=VALUE",
              help="Hold another axis at a value (nearest; default its first); repeatable.")
@user_errors
def plot_sweep_cmd(store, output, x_axis, y_axis, at):
    """Heat map of e_d over two axes of a sweep map (regime boundaries, line of optima)
    and the family of e_d curves over one axis."""
    from fdlab.plots.sweep_plot import plot_sweep
    from fdlab.sweep.store import open_map

    held = {}
    for item in at:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise FdlabInputError(f"--at {item!r}: expected AXIS=VALUE, e.g. --at gamma=0.7")
        held[name.strip()] = value.strip()
    ds = open_map(store)
    out = Path(output) if output else Path(store).with_suffix(".png")
    plot_sweep(ds, out, x=x_axis, y=y_axis, at=held)
    done = int(ds["chunk_done"].sum())
    total = int(ds["chunk_done"].size)
    note = "" if done == total else f" (the map is incomplete: {done} of {total} chunks)"
    click.echo(f"wrote {out}{note}")
