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


def parse_along(text: str) -> tuple[str, float, float, int]:
    """``--along NAME=START:STOP:COUNT`` -> ``(NAME, start, stop, count)``; NAME and the
    ends are checked against the scene by :func:`_scene_family` (before any work)."""
    from fdlab.checks import require_start_stop_count

    where = f"--along {text!r}"
    name, sep, rng = text.partition("=")
    name = name.strip().lstrip("-")
    if not sep or not name:
        raise FdlabInputError(f"{where}: expected NAME=START:STOP:COUNT, e.g. k=0.5:2:100 or vs=0.1:1:50")
    start, stop, count = require_start_stop_count(rng, where, f"{name}=0.5:2:100", MAX_COUNT)
    if start == stop or count < 2:
        raise FdlabInputError(f"{where}: give two different values and COUNT >= 2, e.g. {name}=0.5:2:100")
    return name, start, stop, count


def _scene_family(opts: dict, fr: float | None, name: str, start: float, stop: float, where: str):
    """``(scene_at, scene at START)`` of the continuation in ``name`` from the CLI flags,
    both ends checked (one line naming ``where``)."""
    from fdlab.simulation.continuation import scene_family

    given = fr if name == "fr" else opts.get(name)
    if given is not None:
        raise FdlabInputError(f"{where}: --{name} is given too; the response runs over "
                              f"{name}, leave --{name} out")
    flags = dict(opts)
    if name in ("w0", "k", "c", "m", "F0"):  # the flag at START: e.g. a spring where none is
        flags[name] = start
    at, base = scene_builder(flags, start if name == "fr" else fr)
    scene = base if base is not None else at(0.5)
    try:
        scene_at = scene_family(scene, name)
        first = scene_at(start)
        scene_at(stop)
    except FdlabInputError as exc:
        raise FdlabInputError(f"{where}: {exc}") from None
    return scene_at, first


@click.command("response")
@scene_options
@click.option("--fr", type=float, default=None,
              help="Normalised (static) friction force Fs/F0 (default 0.5 or the scene file's).")
@click.option("--w", "w_range", default=None,
              help="Excitation frequencies START:STOP:COUNT [rad/s]; a step changes w0 by at "
                   "most (STOP-START)/(COUNT-1), less near resonances and folds.")
@click.option("--along", default=None, metavar="NAME=START:STOP:COUNT",
              help="Follow another parameter instead of the frequency: fr, k, c, m, F0 [N, "
                   "friction kept in N], w0 or a parameter of the law (e.g. vs=0.1:1:50, in "
                   "its flag's unit); the CSV's first column and the plot's axis are NAME.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="response.csv",
              show_default=True, help="CSV to write; the PNG is written beside it.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@user_errors
def response(fr, w_range, along, output, no_progress, **opts):
    """Frequency response curve by pseudo-arclength continuation of the periodic solution.

    Follows the periodic solution from the first frequency (or value of --along) to the
    last through folds, with its stability from the Floquet multipliers. Writes the CSV
    (one row per continuation point: the parameter, amplitude, e_d, E_d, phase, stable,
    branch, event, ...) and a PNG beside it (stable branches solid, unstable dashed).
    """
    from fdlab.atomic import OutputLock, check_target, file_set

    if (w_range is None) == (along is None):
        raise FdlabInputError("response: give the range as --w START:STOP:COUNT (frequency) or "
                              "--along NAME=START:STOP:COUNT (any other parameter), one of them")
    if w_range is not None:
        name, (p_start, p_stop, count), where = "w0", parse_frequencies(w_range), f"--w {w_range!r}"
        if opts.get("w0") is not None:
            raise FdlabInputError("--w0: the response runs over --w START:STOP:COUNT; leave --w0 out")
    else:
        name, p_start, p_stop, count = parse_along(along)
        where = f"--along {along!r}"
    out, png = curve_outputs(Path(output))
    for target in (out, png):  # before any work: a refused output costs nothing
        check_target(target, [opts["scene_file"]] if opts.get("scene_file") else [],
                     what="response output")
    scene_at, scene = _scene_family(opts, fr, name, p_start, p_stop, where)

    from fdlab.plots.response_plot import axis_label, plot_response
    from fdlab.simulation.continuation import parameter_response

    steps = 1000
    with progress_bar(steps, f"{scene.law.name} response", enabled=not no_progress) as bar:
        done = [0]

        def progress(fraction: float) -> None:
            now = int(fraction * steps)
            if now > done[0]:
                bar.update(now - done[0])
                done[0] = now

        branch, table = parameter_response(scene, name, p_start, p_stop, count, progress=progress,
                                           **_solver_opts(opts))
    reference = closed_form_reference(scene_at, table, name)
    label, unit = axis_label(name, scene.law)
    with OutputLock(out), file_set([out, png]) as (tmp_csv, tmp_png):
        table.to_csv(tmp_csv, index=False, float_format="%.12g")
        plot_response(table, tmp_png, parameter=name, title=_title(scene, name), reference=reference,
                      fmt="png", xlabel=label)
    n_unstable = int((~table["stable"]).sum())
    folds = table[table["event"].str.contains("fold")]
    unit = f" {unit}" if unit else ""
    line = (f"wrote {out} and {png}: {len(table)} points from {name} = {p_start:g} to "
            f"{float(table[name].iloc[-1]):g}{unit}, {len(table) - n_unstable} stable, "
            f"{n_unstable} unstable, {len(folds)} fold(s)")
    if table["amplitude"].notna().any():
        i = int(table["amplitude"].idxmax())
        line += (f"; peak amplitude {table['amplitude'][i]:.6g} m at {name} = "
                 f"{table[name][i]:.6g}{unit}")
    click.echo(line)
    bad = int((~table["converged"]).sum())
    if not branch.complete or bad:
        why = [] if branch.complete else [f"the continuation stopped early: {branch.stop_reason}"]
        if bad:
            why.append(f"{bad} point(s) not confirmed by shooting (NaN in the CSV)")
        click.echo("warning: " + "; ".join(why), err=True)
        raise click.exceptions.Exit(2)


def _title(scene, name: str) -> str:
    """The scene in one or two lines, the followed parameter left out."""
    hidden = {"law", name} | ({"Fs", "Fd"} if name == "fr" else set())
    params = ", ".join(f"{k}={v:g}" for k, v in scene.law.describe().items() if k not in hidden)
    text = f"{scene.law.name} friction" + (f" ({params})" if params else "") + "\n" + ", ".join(
        part for key, part in (("m", f"m={scene.m:g} kg"),
                               ("k", None if scene.k is None else f"k={scene.stiffness:g} N/m"),
                               ("c", None if scene.c is None else f"c={scene.damping:g} N s/m"),
                               ("F0", f"F0={scene.F0:g} N"),
                               ("w0", f"w0={scene.w0:g} rad/s"))
        if part is not None and key != name)
    return text


def closed_form_reference(scene_at, table, name: str):
    """The closed forms along the branch's parameter range, where they apply; None where
    none does.

    Columns ``name``, ``amplitude`` (Den Hartog's exact continuous sliding of a
    sine-forced, underdamped spring-mass(-damper) with classical Coulomb friction, NaN
    elsewhere) and ``e_d`` (the free mass with Coulomb friction, Fs = Fd: Eqs. 5-9,
    :func:`fdlab.theory.coulomb_ed`; NaN elsewhere).
    """
    import math

    import numpy as np
    import pandas as pd

    from fdlab.den_hartog import steady_state
    from fdlab.theory import coulomb_ed

    ps = np.linspace(float(table[name].min()), float(table[name].max()), 600)
    amp, ed = np.full(ps.size, np.nan), np.full(ps.size, np.nan)
    for i, p in enumerate(ps):
        sc = scene_at(float(p))
        law = sc.law
        if not (law.name == "coulomb" and law.monotone and sc.excitation.is_sine):
            continue
        if sc.free_mass:
            ed[i] = coulomb_ed(sc.f_r)
        elif sc.k is not None and sc.damping < 2 * math.sqrt(sc.k * sc.m):
            amp[i] = steady_state(sc.w0, sc.m, sc.k, sc.damping, sc.F0, law.Fd).amplitude
    if not (np.isfinite(amp).any() or np.isfinite(ed).any()):
        return None
    return pd.DataFrame({name: ps, "amplitude": amp, "e_d": ed})
