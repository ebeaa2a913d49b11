"""``fdlab response``: the frequency response curve of a scene by pseudo-arclength
continuation (amplitude, e_d and phase against the excitation frequency)."""

from __future__ import annotations

from pathlib import Path

import click

from fdlab.cli.common import progress_bar, user_errors
from fdlab.cli.simulate_cmd import _solver_opts, curve_outputs, scene_builder, scene_options
from fdlab.errors import FdlabInputError

#: Most frequencies of one response curve (COUNT of --w): the curve has at least COUNT
#: points, about 0.1 s each.
MAX_COUNT = 10_000


def parse_frequencies(text: str) -> tuple[float, float, int]:
    """``--w START:STOP:COUNT`` [rad/s] -> ``(start, stop, count)``, checked before any work."""
    from fdlab.checks import require_physical, require_start_stop_count

    where = f"--w {text!r}"
    start, stop, count = require_start_stop_count(text, where, "0.2:3:400 (rad/s)", MAX_COUNT)
    start = require_physical("excitation_rad_s", start, where, "START")
    stop = require_physical("excitation_rad_s", stop, where, "STOP")
    if start == stop or count < 2:
        raise FdlabInputError(f"{where}: give two different frequencies and COUNT >= 2, e.g. 0.2:3:400")
    return start, stop, count


@click.command("response")
@scene_options
@click.option("--fr", type=float, default=None,
              help="Normalised (static) friction force Fs/F0 (default 0.5 or the scene file's).")
@click.option("--w", "w_range", required=True,
              help="Excitation frequencies START:STOP:COUNT [rad/s]; a step changes w0 by at "
                   "most (STOP-START)/(COUNT-1), less near resonances and folds.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="response.csv",
              show_default=True, help="CSV to write; the PNG is written beside it.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@user_errors
def response(fr, w_range, output, no_progress, **opts):
    """Frequency response curve by pseudo-arclength continuation of the periodic solution.

    Follows the periodic solution from the first frequency to the last through folds,
    with its stability from the Floquet multipliers. Writes the CSV (one row per
    continuation point: w0, amplitude, e_d, E_d, phase, stable, branch, event, ...)
    and a PNG beside it (stable branches solid, unstable dashed).
    """
    from fdlab.atomic import OutputLock, check_target, file_set

    w_start, w_stop, count = parse_frequencies(w_range)
    if opts.get("w0") is not None:
        raise FdlabInputError("--w0: the response runs over --w START:STOP:COUNT; leave --w0 out")
    out, png = curve_outputs(Path(output))
    for target in (out, png):  # before any work: a refused output costs nothing
        check_target(target, [opts["scene_file"]] if opts.get("scene_file") else [],
                     what="response output")
    opts["w0"] = w_start
    at, base = scene_builder(opts, fr)
    scene = base if base is not None else at(0.5)

    from fdlab.plots.response_plot import plot_response
    from fdlab.simulation.continuation import frequency_response

    steps = 1000
    with progress_bar(steps, f"{scene.law.name} response", enabled=not no_progress) as bar:
        done = [0]

        def progress(fraction: float) -> None:
            now = int(fraction * steps)
            if now > done[0]:
                bar.update(now - done[0])
                done[0] = now

        branch, table = frequency_response(scene, w_start, w_stop, count, progress=progress,
                                           **_solver_opts(opts))
    reference = _den_hartog_reference(scene, table)
    title = _title(scene)
    with OutputLock(out), file_set([out, png]) as (tmp_csv, tmp_png):
        table.to_csv(tmp_csv, index=False, float_format="%.12g")
        plot_response(table, tmp_png, title=title, reference=reference, fmt="png")
    n_unstable = int((~table["stable"]).sum())
    folds = table[table["event"].str.contains("fold")]
    line = (f"wrote {out} and {png}: {len(table)} points from w0 = {w_start:g} to "
            f"{float(table['w0'].iloc[-1]):g} rad/s, {len(table) - n_unstable} stable, "
            f"{n_unstable} unstable, {len(folds)} fold(s)")
    if table["amplitude"].notna().any():
        i = int(table["amplitude"].idxmax())
        line += (f"; peak amplitude {table['amplitude'][i]:.6g} m at w0 = "
                 f"{table['w0'][i]:.6g} rad/s")
    click.echo(line)
    bad = int((~table["converged"]).sum())
    if not branch.complete or bad:
        why = [] if branch.complete else [f"the continuation stopped early: {branch.stop_reason}"]
        if bad:
            why.append(f"{bad} point(s) not confirmed by shooting (NaN in the CSV)")
        click.echo("warning: " + "; ".join(why), err=True)
        raise click.exceptions.Exit(2)


def _title(scene) -> str:
    params = ", ".join(f"{k}={v:g}" for k, v in scene.law.describe().items()
                       if k not in ("law",))
    text = f"{scene.law.name} friction ({params})\nm={scene.m:g} kg"
    if scene.k is not None:
        text += f", k={scene.stiffness:g} N/m"
    if scene.c is not None:
        text += f", c={scene.damping:g} N s/m"
    return text + f", F0={scene.F0:g} N"


def _den_hartog_reference(scene, table):
    """Den Hartog's exact amplitude (continuous sliding) for a sine-forced spring-mass
    (-damper) with classical Coulomb friction; None for other scenes."""
    import math

    import numpy as np
    import pandas as pd

    law = scene.law
    if not (law.name == "coulomb" and law.monotone and scene.k is not None
            and scene.excitation.is_sine and scene.damping < 2 * math.sqrt(scene.k * scene.m)):
        return None
    from fdlab.den_hartog import steady_state

    w = np.linspace(float(table["w0"].min()), float(table["w0"].max()), 600)
    amp = [steady_state(wi, scene.m, scene.k, scene.damping, scene.F0, law.Fd).amplitude for wi in w]
    return pd.DataFrame({"w0": w, "amplitude": amp})


COMMANDS = [response]
