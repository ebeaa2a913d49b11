"""``fdlab simulate`` (one scene) and ``fdlab curve`` (e_d against f_r), over the library."""

from __future__ import annotations

from pathlib import Path

import click

from fdlab.checks import require_choice, require_physical
from fdlab.cli.common import progress_bar, user_errors
from fdlab.errors import FdlabInputError
from fdlab.friction import LAWS
from fdlab.friction.base import SMOOTH_METHODS, Parameter, SetValuedLaw
from fdlab.jsontext import dumps


def _fmt(value) -> str:
    return "none" if value is None else f"{value:g}"


def law_flags() -> dict[str, list[tuple[str, Parameter]]]:
    """Flag name -> the (law, declaration) pairs that take it, from the laws' own
    parameter declarations (:meth:`~fdlab.friction.FrictionLaw.accepted`)."""
    flags: dict[str, list[tuple[str, Parameter]]] = {}
    for name, cls in LAWS.items():
        for p in cls.accepted().values():
            if p.flag:
                flags.setdefault(p.name, []).append((name, p))
    return flags


def _flag_help(users: list[tuple[str, Parameter]]) -> str:
    first = users[0][1]
    unit = f" [{first.unit}]" if first.unit else ""
    same = len({p.range_text for _, p in users}) == 1
    laws = ", ".join(f"{law} {_fmt(p.default)}" + ("" if same else f" in {p.range_text}")
                     for law, p in users)
    where = f", in {first.range_text}" if same else ""
    return f"{first.help}{unit}{where}; default per law: {laws}."


def _rtol_help() -> str:
    smooth = ", ".join(f"{name} {cls.solver_help()}" for name, cls in LAWS.items()
                       if not cls.set_valued)
    return (f"Integrator tolerance (default {SetValuedLaw.rtol:g} for the event-driven laws' "
            f"numerical slip phases; the smooth laws' default per solver: {smooth}).")


def _method_help() -> str:
    smooth = ", ".join(f"{name} {cls.solver}" for name, cls in LAWS.items() if not cls.set_valued)
    return f"Stiff solver for smooth laws (default per law: {smooth}; see --rtol)."


def scene_options(func):
    """The scene flags shared by ``simulate`` and ``curve``; the law flags are generated
    from the laws' parameter declarations (:data:`fdlab.friction.LAWS`)."""
    laws = "; ".join(f"{name}: {cls.summary}" for name, cls in LAWS.items())
    opts = [
        click.option("--scene", "scene_file", type=click.Path(dir_okay=False),
                     help="Scene TOML file ([scene], [excitation], [friction]); flags override it."),
        click.option("--law", type=click.Choice(list(LAWS)), default=None,
                     help=f"Friction law (default coulomb). {laws}."),
        *[click.option(f"--{flag}", flag, type=float, help=_flag_help(users))
          for flag, users in law_flags().items()],
        click.option("--m", type=float, help="Mass [kg] (default 1)."),
        click.option("--k", type=float, help="Spring [N/m] (default: none, free mass)."),
        click.option("--c", type=float, help="Damper [N s/m] (default: none)."),
        click.option("--F0", "F0", type=float, help="Force amplitude [N] (default 1)."),
        click.option("--w0", type=float, help="Excitation frequency [rad/s] (default 1)."),
        click.option("--rtol", type=float, default=None, help=_rtol_help()),
        click.option("--method", type=click.Choice(list(SMOOTH_METHODS)), default=None,
                     help=_method_help()),
    ]
    for opt in reversed(opts):
        func = opt(func)
    return func


def scene_builder(opts: dict, fr: float | None):
    """A function ``f_r -> Scene`` from the CLI flags (and the scene file they override)."""
    from fdlab.scene import build_law, build_scene, read_scene_tables

    where = opts.get("scene_file") or "command line"
    for key, name in (("m", "mass_kg"), ("F0", "force_amplitude_n"), ("w0", "excitation_rad_s")):
        if opts.get(key) is not None:  # refused naming the flag, before any work
            require_physical(name, opts[key], "command line", f"--{key}")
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
    accepted = LAWS[fric["law"]].accepted()
    given = {flag: opts[flag] for flag in law_flags() if opts.get(flag) is not None}
    unknown = sorted(set(given) - set(accepted))
    if unknown:
        takes = sorted(p.name for p in accepted.values() if p.flag)
        raise FdlabInputError(
            f"{where}: law {fric['law']!r} does not use {', '.join('--' + u for u in unknown)}; "
            f"it takes {', '.join('--' + t for t in takes) or 'no law flag'}"
        )
    for flag, value in given.items():  # refused naming the flag, before any work
        fric[flag] = accepted[flag].check(value, "command line", f"--{flag}")
    if fr is not None:
        fric.pop("Fs", None)
        fric.pop("Fd", None)
        fric["fr"] = fr
    unknown = sorted(set(fric) - {"law", "fr", "Fs", "Fd"} - set(accepted))
    if unknown:
        raise FdlabInputError(
            f"{where}: law {fric['law']!r} does not use {', '.join(unknown)}; "
            f"it takes {', '.join(sorted(accepted))}"
        )

    built: list = []  # the first level's scene: later levels only swap its law

    def at(fr_value: float):
        f = dict(fric)
        f.pop("Fs", None)
        f.pop("Fd", None)
        f["fr"] = fr_value
        if not built:
            built.append(build_scene(scene, exc, f, where=where))
            return built[0]
        # the same law build_scene makes; the scene's own checks do not involve the law,
        # and its excitation (0.7 ms to build) is shared by every level
        return built[0].with_law(build_law(f, built[0].excitation.amplitude, where=f"{where} [friction]"))

    base = build_scene(scene, exc, fric, where=where) if ("fr" in fric or "Fs" in fric or "Fd" in fric) else None
    return at, base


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
@click.option("--param", "param", default=None, metavar="NAME=V1,V2,...",
              help="Overlay one curve per value of a scene or law flag (e.g. eps=1,10,100,1000 "
                   "as in Fig. 3b); the CSV gets a column NAME.")
@click.option("--no-plot", is_flag=True, help="Write the CSV only (no PNG; matplotlib is not loaded).")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@user_errors
def curve(fr_range, output, param, no_plot, no_progress, **opts):
    """e_d against f_r for any law, beside the analytical Coulomb curve.

    One periodic solution per friction level, as in Figs. 2-6 of the paper; writes the
    CSV and a PNG beside it.
    """
    import numpy as np

    from fdlab.atomic import OutputLock, check_target, file_set
    from fdlab.simulation.curve import CURVE_COLUMNS, curve_columns, parse_range, theory_gamma

    levels = parse_range(fr_range)
    out, png = curve_outputs(Path(output))
    targets = [out] if no_plot else [out, png]
    for target in targets:  # before any work: a refused output costs nothing
        check_target(target, [opts["scene_file"]] if opts.get("scene_file") else [],
                     what="curve output")
    name, values = _param_values(param, opts)
    builders = [scene_builder({**opts, **({name: v} if name else {})}, None)[0] for v in values]
    probe = builders[0](float(levels[0]))
    tables = []
    with progress_bar(len(levels) * len(values), f"{probe.law.name} curve",
                      enabled=not no_progress) as bar:
        for v, at in zip(values, builders, strict=True):
            t = curve_columns(at, levels, progress=bar.update, **_solver_opts(opts))
            if name:
                t = {name: np.full(len(levels), v), **t}
            tables.append((f"{name} = {v:g}" if name else "", t))
    header = ([name] if name else []) + list(CURVE_COLUMNS)
    table = {c: np.concatenate([t[c] for _, t in tables]) for c in header}
    params = ", ".join(f"{k}={v:g}" for k, v in probe.law.describe().items()
                       if k not in ("law", "Fs", "Fd") and k != name)
    title = f"{probe.law.name} friction" + (f": {params}" if params else " (Fs = Fd)")
    if not probe.free_mass:
        title += f"; k={probe.stiffness:g} N/m, c={probe.damping:g} N s/m"
    # the CSV and its PNG are one set: both written, then both renamed
    with OutputLock(out), file_set(targets) as tmp:
        write_csv(tmp[0], header, table)
        if not no_plot:
            from fdlab.plots.curve_plot import plot_curves

            plot_curves(tables, tmp[1], title=title, gamma=theory_gamma(probe.law), fmt="png")
    converged = table["converged"]
    ok = int(converged.sum())
    e_d, theory_col, f_r = table["e_d"], table["e_d_theory"], table["f_r"]
    err = np.nanmax(np.abs(e_d - theory_col)) if np.isfinite(theory_col).any() else float("nan")
    line = f"wrote {out}" + ("" if no_plot else f" and {png}") + f": {len(f_r)} levels, {ok} converged"
    if name:
        line += f" ({len(levels)} per value of {name}: {', '.join(f'{v:g}' for v in values)})"
    if np.isfinite(e_d).any():
        imax = int(np.nanargmax(e_d))
        line += (f"; max e_d {e_d[imax]:.4f} at f_r {f_r[imax]:.4f} "
                 f"(Coulomb theory 4/pi = 1.2732 at sqrt(2)/pi = 0.4502); "
                 f"max |e_d - Coulomb theory| {err:.2e}")
    click.echo(line)
    if ok < len(f_r):
        bad = ", ".join(f"{f:g}" for f in f_r[~converged])
        click.echo(f"warning: shooting did not converge at f_r = {bad}; their e_d is NaN in the CSV",
                   err=True)
        raise click.exceptions.Exit(2)


def write_csv(path: Path, header: list[str], columns: dict) -> None:
    """The curve table as pandas' ``to_csv(index=False, float_format="%.12g")`` writes it
    (NaN as an empty field, True/False, minimal quoting), without importing pandas."""
    import csv

    def cell(value) -> str:
        if isinstance(value, float):
            return "" if value != value else f"{value:.12g}"
        return str(value)

    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for row in zip(*(columns[c].tolist() for c in header), strict=True):
            w.writerow([cell(v) for v in row])


def _param_values(param: str | None, opts: dict) -> tuple[str, list[float]]:
    """``--param NAME=V1,V2,...`` as (NAME, [V1, V2, ...]); ("", [nan]) without it. NAME is
    a scene or law flag (checked per value when the scene is built)."""
    if not param:
        return "", [float("nan")]
    name, sep, text = param.partition("=")
    name = name.strip().lstrip("-")
    flags = [k for k in opts if k not in ("scene_file", "law", "rtol", "method")]
    if not sep or name not in flags:
        raise FdlabInputError(f"--param {param!r}: expected NAME=V1,V2,... with NAME one of "
                              f"{', '.join(sorted(flags))}")
    if opts.get(name) is not None:
        raise FdlabInputError(f"--param {param!r}: --{name} is given too; give its values "
                              "in --param only")
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise FdlabInputError(f"--param {param!r}: the values must be numbers separated by "
                              "commas, e.g. eps=1,10,100,1000") from None
    if not 1 <= len(values) <= 8:
        raise FdlabInputError(f"--param {param!r}: give 1 to 8 values (one line style each)")
    return name, values


def curve_outputs(output: Path) -> tuple[Path, Path]:
    """The CSV and the PNG of ``curve -o OUTPUT``: ``c.csv`` -> (c.csv, c.png); a PNG name
    ``c.png`` -> (c.csv, c.png); any other name is the CSV and the PNG goes beside it."""
    if output.suffix.lower() == ".png":
        return output.with_suffix(".csv"), output
    return output, output.with_suffix(".png")
