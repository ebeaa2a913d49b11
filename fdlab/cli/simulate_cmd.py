"""``fdlab simulate`` (one scene) and ``fdlab curve`` (e_d against f_r), over the library."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from fdlab.checks import require_choice
from fdlab.cli.common import progress_bar, user_errors
from fdlab.errors import FdlabInputError
from fdlab.friction import LAWS
from fdlab.jsontext import dumps

# flag name -> law parameter name (SI); a flag the chosen law does not use is an error
_LAW_FLAGS = {
    "gamma": "gamma", "vs": "vs", "delta": "delta", "d": "d", "eta": "eta", "eps": "eps",
    "alpha": "alpha", "sigma0": "sigma0", "sigma1": "sigma1", "sigma2": "sigma2",
}


def scene_options(func):
    """The scene flags shared by ``simulate`` and ``curve``."""
    opts = [
        click.option("--scene", "scene_file", type=click.Path(dir_okay=False),
                     help="Scene TOML file ([scene], [excitation], [friction]); flags override it."),
        click.option("--law", type=click.Choice(list(LAWS)), default=None,
                     help="Friction law (default coulomb)."),
        click.option("--gamma", type=float, help="Fd/Fs (coulomb, stribeck*, lugre)."),
        click.option("--vs", type=float, help="Stribeck velocity [m/s] (default 0.01)."),
        click.option("--delta", type=float, help="Stribeck shape exponent (default 1)."),
        click.option("--d", type=float, help="Viscous coefficient of Eq. 17 [N s/m] (default 0.01)."),
        click.option("--eta", type=float, help="Zero-velocity band [m/s] (viscous, switch; default 1e-3)."),
        click.option("--eps", type=float, help="Arctan steepness [s/m] (default 1e3)."),
        click.option("--alpha", type=float, help="Switch-model coefficient [N s/m] (default 10)."),
        click.option("--sigma0", type=float, help="LuGre bristle stiffness [N/m] (default 1e5)."),
        click.option("--sigma1", type=float, help="LuGre bristle damping [N s/m] (default 300)."),
        click.option("--sigma2", type=float, help="LuGre viscous term [N s/m] (default 0)."),
        click.option("--m", type=float, help="Mass [kg] (default 1)."),
        click.option("--k", type=float, help="Spring [N/m] (default: none, free mass)."),
        click.option("--c", type=float, help="Damper [N s/m] (default: none)."),
        click.option("--F0", "F0", type=float, help="Force amplitude [N] (default 1)."),
        click.option("--w0", type=float, help="Excitation frequency [rad/s] (default 1)."),
        click.option("--rtol", type=float, default=None, help="Integrator tolerance (default 1e-12 event-driven; 1e-11 LSODA, 1e-9 Radau/BDF)."),
        click.option("--method", type=click.Choice(["Radau", "BDF", "LSODA"]), default=None,
                     help="Stiff solver for smooth laws (default LSODA; Radau for the switch model)."),
    ]
    for opt in reversed(opts):
        func = opt(func)
    return func


def scene_builder(opts: dict, fr: float | None):
    """A function ``f_r -> Scene`` from the CLI flags (and the scene file they override)."""
    from fdlab.scene import build_scene, read_scene_tables

    where = opts.get("scene_file") or "command line"
    scene, exc, fric = read_scene_tables(opts["scene_file"]) if opts.get("scene_file") else ({}, {}, {})
    for key in ("m", "k", "c"):
        if opts.get(key) is not None:
            scene[key] = opts[key]
    if opts.get("F0") is not None:
        exc["F0"] = opts["F0"]
    if opts.get("w0") is not None:
        exc.pop("f_hz", None)
        exc["w0"] = opts["w0"]
    if opts.get("law"):
        if fric.get("law", opts["law"]) != opts["law"]:
            fric = {}
        fric["law"] = opts["law"]
    fric.setdefault("law", "coulomb")
    require_choice(fric["law"], f"{where} [friction]", "law", tuple(LAWS))
    for flag, param in _LAW_FLAGS.items():
        if opts.get(flag) is not None:
            fric[param] = opts[flag]
    if fr is not None:
        fric.pop("Fs", None)
        fric.pop("Fd", None)
        fric["fr"] = fr
    unknown = set(fric) - {"law", "fr", "Fs", "Fd", "gamma"} - _allowed(fric["law"])
    if unknown:
        raise FdlabInputError(
            f"{where}: law {fric['law']!r} does not use {', '.join('--' + u for u in sorted(unknown))}; "
            f"it takes {', '.join(sorted(_allowed(fric['law'])))}"
        )

    def at(fr_value: float):
        f = dict(fric)
        f.pop("Fs", None)
        f.pop("Fd", None)
        f["fr"] = fr_value
        return build_scene(scene, exc, f, where=where)

    base = build_scene(scene, exc, fric, where=where) if ("fr" in fric or "Fs" in fric or "Fd" in fric) else None
    return at, base


def _allowed(law: str) -> set[str]:
    import dataclasses

    names = {f.name for f in dataclasses.fields(LAWS[law])} - {"Fs", "Fd"}
    if law == "coulomb":
        names.add("gamma")
    return names


def _solver_opts(opts):
    out = {}
    if opts.get("rtol") is not None:
        out["rtol"] = opts["rtol"]
    if opts.get("method") is not None:
        out["method"] = opts["method"]
    return out


@click.command("simulate")
@scene_options
@click.option("--fr", type=float, default=None, help="Normalised (static) friction force Fs/F0 (default 0.5 or the scene file's).")
@click.option("--start", type=str, default=None, help="Start state 'x,v' at t = 0 (picks a solution where several exist).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@user_errors
def simulate(fr, start, as_json, **opts):
    """Find the stable periodic solution of one scene and print its energy balance."""
    from fdlab.simulation import find_periodic_solution

    at, base = scene_builder(opts, fr)
    scene = base if base is not None else at(0.5)
    start_state = None
    if start:
        try:
            start_state = [float(s) for s in start.split(",")]
        except ValueError:
            raise FdlabInputError(f"--start {start!r}: expected numbers like '0,-1'") from None
    sol = find_periodic_solution(scene, start=start_state, check_alternatives=start_state is None,
                                 **_solver_opts(opts))
    d = sol.to_dict()
    if as_json:
        click.echo(dumps(d))
        if not sol.converged:
            raise click.exceptions.Exit(2)
        return
    fl = ", ".join(f"{abs(complex(m)):.4g}" for m in sol.floquet)
    lines = [
        f"law            {scene.law.name}  ({', '.join(f'{k}={v:g}' for k, v in scene.law.describe().items() if k != 'law')})",
        f"scene          m={scene.m:g} kg, k={scene.stiffness:g} N/m, c={scene.damping:g} N s/m, F0={scene.F0:g} N, w0={scene.w0:g} rad/s, v0={scene.v0:g} m/s",
        f"f_r            {sol.f_r:.6f}",
        f"e_d            {sol.e_d:.10f}   (E_d = {sol.E_d:.6g} J per period, Eq. 7)",
        f"regime         {sol.regime}   stick fraction {sol.stick_fraction:.4f}",
        f"phase shift    {sol.phase_lag:.4f} rad (force to velocity zero crossing)",
        f"energy check   input work {sol.W_in:.6g} J, mismatch {sol.energy_mismatch:.2e} (relative)",
        f"floquet        |mu| = {fl}",
        f"shooting       {'converged' if sol.converged else 'NOT CONVERGED'} in {sol.iterations} iterations, residual {sol.residual:.2e}; {sol.method}",
    ]
    if scene.position_neutral:
        lines.append(f"position drift {sol.drift:.3e} m per period (no spring: the position is neutral)")
    for alt in sol.alternatives:
        lines.append(f"ANOTHER stable periodic solution from start {alt['start']}: e_d = {alt['e_d']:.6f}, {alt['regime']}; "
                     f"pick it with --start {alt['start'][0]:g},{alt['start'][1]:g}")
    click.echo("\n".join(lines))
    if not sol.converged:
        raise click.exceptions.Exit(2)


@click.command("curve")
@scene_options
@click.option("--fr", "fr_range", default="0.01:0.99:50", show_default=True,
              help="Friction levels START:STOP:COUNT of f_r = Fs/F0.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="curve.csv", show_default=True,
              help="CSV to write; the PNG is written beside it.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@user_errors
def curve(fr_range, output, no_progress, **opts):
    """e_d against f_r for any law, beside the analytical Coulomb curve.

    One periodic solution per friction level, as in Figs. 2-6 of the paper; writes the
    CSV and a PNG beside it.
    """
    from fdlab.atomic import OutputLock, check_target, file_set
    from fdlab.plots.curve_plot import plot_curve
    from fdlab.simulation.curve import energy_curve, parse_range, theory_gamma

    levels = parse_range(fr_range)
    out, png = curve_outputs(Path(output))
    for target in (out, png):  # before any work: a refused output costs nothing
        check_target(target, [opts["scene_file"]] if opts.get("scene_file") else [],
                     what="curve output")
    at, _ = scene_builder(opts, None)
    probe = at(float(levels[0]))
    with progress_bar(len(levels), f"{probe.law.name} curve", enabled=not no_progress) as bar:
        table = energy_curve(at, levels, progress=bar.update, **_solver_opts(opts))
    params = ", ".join(f"{k}={v:g}" for k, v in probe.law.describe().items()
                       if k not in ("law", "Fs", "Fd"))
    title = f"{probe.law.name} friction" + (f": {params}" if params else " (Fs = Fd)")
    if not probe.free_mass:
        title += f"; k={probe.stiffness:g} N/m, c={probe.damping:g} N s/m"
    # the CSV and its PNG are one set: both written, then both renamed
    with OutputLock(out), file_set([out, png]) as (tmp_csv, tmp_png):
        table.to_csv(tmp_csv, index=False, float_format="%.12g")
        plot_curve(table, tmp_png, title=title, gamma=theory_gamma(probe.law), fmt="png")
    ok = int(table["converged"].sum())
    err = np.nanmax(np.abs(table["e_d"] - table["e_d_theory"])) if table["e_d_theory"].notna().any() else float("nan")
    line = f"wrote {out} and {png}: {len(table)} levels, {ok} converged"
    if table["e_d"].notna().any():
        imax = int(table["e_d"].idxmax())
        line += (f"; max e_d {table['e_d'][imax]:.4f} at f_r {table['f_r'][imax]:.4f} "
                 f"(Coulomb theory 4/pi = 1.2732 at sqrt(2)/pi = 0.4502); "
                 f"max |e_d - Coulomb theory| {err:.2e}")
    click.echo(line)
    if ok < len(table):
        bad = ", ".join(f"{f:g}" for f in table.loc[~table["converged"], "f_r"])
        click.echo(f"warning: shooting did not converge at f_r = {bad}; their e_d is NaN in the CSV",
                   err=True)
        raise click.exceptions.Exit(2)


def curve_outputs(output: Path) -> tuple[Path, Path]:
    """The CSV and the PNG of ``curve -o OUTPUT``: ``c.csv`` -> (c.csv, c.png); a PNG name
    ``c.png`` -> (c.csv, c.png); any other name is the CSV and the PNG goes beside it."""
    if output.suffix.lower() == ".png":
        return output.with_suffix(".csv"), output
    return output, output.with_suffix(".png")


COMMANDS = [simulate, curve]
