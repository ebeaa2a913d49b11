"""Figures of a sweep map: a heat map of e_d over two axes and families of curves.

The heat map draws the regime boundaries (where the regime of the periodic solution
changes: stick | stick-slip | continuous) and the line of optima (for each value of the
y axis, the x value of the largest e_d). The curves show e_d over the x axis, one
curve per value of the y axis. Axes beyond two are held at one value (``at``).

Drawn on a bare :class:`matplotlib.figure.Figure` (no pyplot, no backend chosen).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fdlab.atomic import atomic_path
from fdlab.errors import FdlabInputError

#: most curves of a family (every n-th value of the y axis beyond)
MAX_CURVES = 12


def _log_axes(ds) -> set[str]:
    """The axes given as ``log:START:STOP:COUNT`` (drawn on a log scale)."""
    try:
        axes = json.loads(ds.attrs.get("axes", "[]"))
    except ValueError:
        return set()
    return {a["name"] for a in axes if isinstance(a.get("given"), str)
            and a["given"].strip().lower().startswith("log")}


def select(ds, x: str | None, y: str | None, at: dict[str, str]):
    """The 1-D or 2-D slice to draw: the dims ``x`` (and ``y``), the others at ``at``
    (nearest value; default the first), and a text naming the held values."""
    dims = [d for d in ds["e_d"].dims]
    for name in [x, y, *at]:
        if name is not None and name not in dims:
            raise FdlabInputError(f"{name!r} is no axis of the map; its axes are {', '.join(dims)}")
    if x is None:
        x = "fr" if "fr" in dims else dims[0]
    if y is None:
        rest = [d for d in dims if d != x and d not in at and ds.sizes[d] > 1]
        y = rest[0] if rest else None
    if y == x:
        raise FdlabInputError(f"--x and --y are both {x!r}; give two different axes")
    held = []
    sel = ds
    for d in dims:
        if d in (x, y):
            continue
        coord = ds[d].values
        if d in at:
            i = _index(coord, at[d], d)
        else:
            i = 0
        sel = sel.isel({d: i})
        held.append(f"{d}={_fmt(coord[i])}")
    return sel, x, y, ", ".join(held)


def _index(coord: np.ndarray, text: str, name: str) -> int:
    if coord.dtype.kind in "fi":
        try:
            v = float(text)
        except ValueError:
            raise FdlabInputError(f"--at {name}={text}: expected a number") from None
        return int(np.argmin(np.abs(coord - v)))
    values = [str(c) for c in coord]
    if text not in values:
        raise FdlabInputError(f"--at {name}={text}: allowed values are {', '.join(values)}")
    return values.index(text)


def _fmt(v) -> str:
    return str(v) if not isinstance(v, (float, np.floating)) else f"{float(v):.4g}"


def _positions(coord: np.ndarray) -> tuple[np.ndarray, list[str] | None]:
    """Numeric positions of a coordinate (law names: 0, 1, ... with their labels)."""
    if coord.dtype.kind in "fi":
        return coord.astype(float), None
    return np.arange(coord.size, dtype=float), [str(c) for c in coord]


def plot_sweep(ds, path: str | Path, *, x: str | None = None, y: str | None = None,
               at: dict[str, str] | None = None) -> Path:
    """Write the figure of a sweep map ``ds`` (:func:`fdlab.sweep.store.open_map`) to
    ``path`` atomically: heat map and curves for two axes, one curve for one."""
    from matplotlib.figure import Figure

    path = Path(path)
    sel, x, y, held = select(ds, x, y, dict(at or {}))
    sel = sel[["e_d", "regime", "converged"]].load()
    logs = _log_axes(ds)
    xs, xlabels = _positions(sel[x].values)
    if y is None:
        fig = Figure(figsize=(6.4, 4.4), dpi=120)
        _curves(fig.add_subplot(1, 1, 1), sel, x, None, xs, xlabels, logs)
    else:
        fig = Figure(figsize=(12.4, 4.8), dpi=120)
        _heat_map(fig, fig.add_subplot(1, 2, 1), sel, x, y, xs, xlabels, logs)
        _curves(fig.add_subplot(1, 2, 2), sel, x, y, xs, xlabels, logs)
    n_bad = int((~sel["converged"].values).sum())
    title = "e_d = m w0^2 E_d / F0^2 of the periodic solutions"
    try:
        law = json.loads(ds.attrs.get("scene", "{}")).get("friction", {}).get("law")
    except (ValueError, AttributeError):
        law = None
    if law and "law" not in ds["e_d"].dims:
        title = f"{law} friction: {title}"
    if held:
        title += f"; {held}"
    if n_bad:
        title += f"; {n_bad} points without a converged solution (blank)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png")
    return path


def optimum_line(e_d: np.ndarray) -> np.ndarray:
    """For each row (y value) of ``e_d`` (rows y, columns x), the column of the largest
    finite e_d; -1 where a row has none."""
    e = np.where(np.isfinite(e_d), e_d, -np.inf)
    best = np.argmax(e, axis=1)
    return np.where(np.isfinite(e_d).any(axis=1), best, -1)


def _heat_map(fig, ax, sel, x, y, xs, xlabels, logs) -> None:
    ys, ylabels = _positions(sel[y].values)
    e_d = sel["e_d"].transpose(y, x).values
    regime = sel["regime"].transpose(y, x).values.astype(float)
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(e_d), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="e_d")
    if len(xs) > 1 and len(ys) > 1:
        # the regime codes 1 stick, 2 stick-slip, 3 continuous: boundaries at 1.5 and 2.5
        reg = np.where(regime > 0, regime, np.nan)
        levels = [lv for lv in (1.5, 2.5) if np.nanmin(reg) < lv < np.nanmax(reg)] \
            if np.isfinite(reg).any() else []
        if levels:
            cs = ax.contour(xs, ys, reg, levels=levels, colors="white", linewidths=1.2,
                            linestyles=[{1.5: "--", 2.5: "-"}[lv] for lv in levels])
            ax.clabel(cs, fmt={1.5: "stick | stick-slip", 2.5: "stick-slip | continuous"},
                      fontsize=7)
    best = optimum_line(e_d)
    ok = best >= 0
    if ok.any():
        ax.plot(xs[best[ok]], ys[ok], "o-", color="tab:red", ms=3, lw=1.2, label="optimum (max e_d)")
        ax.legend(fontsize=8, loc="upper right")
    _label(ax, "x", x, xlabels, logs)
    _label(ax, "y", y, ylabels, logs)


def _curves(ax, sel, x, y, xs, xlabels, logs) -> None:
    import matplotlib as mpl

    if y is None:
        ax.plot(xs, sel["e_d"].values, "o-", ms=3, lw=1.0)
    else:
        yv = sel[y].values
        step = max(1, int(np.ceil(yv.size / MAX_CURVES)))
        idx = list(range(0, yv.size, step))
        cmap = mpl.colormaps["plasma"]
        for k, j in enumerate(idx):
            line = sel["e_d"].isel({y: j}).values
            ax.plot(xs, line, "-", lw=1.2, color=cmap(k / max(1, len(idx) - 1) * 0.9),
                    label=f"{y} = {_fmt(yv[j])}")
        ax.legend(fontsize=7, loc="best", ncol=2 if len(idx) > 6 else 1)
    _label(ax, "x", x, xlabels, logs)
    ax.set_ylabel("e_d")
    ax.grid(alpha=0.3)


def _label(ax, which: str, name: str, labels, logs) -> None:
    setter = ax.set_xlabel if which == "x" else ax.set_ylabel
    setter(name)
    if labels is not None:
        ticks = ax.set_xticks if which == "x" else ax.set_yticks
        ticks(range(len(labels)), labels)
    elif name in logs:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")
