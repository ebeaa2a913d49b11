"""A new figure and its atomic save: the one place the plots meet matplotlib's canvas.

Figures are plain :class:`matplotlib.figure.Figure` objects, not pyplot figures: nothing
here selects a backend or registers a figure with pyplot, so importing the plots leaves
the user's backend (a notebook's inline one) as it was, and a figure is freed with its
last reference. The Agg canvas is attached only to write a file.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fdlab.atomic import atomic_path
from fdlab.plots.png import write_canvas


def new_figure(figsize: tuple[float, float], dpi: float) -> Figure:
    """A figure of ``figsize`` inches at ``dpi``, outside pyplot."""
    return Figure(figsize=figsize, dpi=dpi)


def save_figure(fig: Figure, path: str | Path, fmt: str | None = None) -> Path:
    """Write ``fig`` to ``path`` atomically through the Agg canvas, in the format ``fmt``
    (default: from the suffix of ``path``, else PNG)."""
    path = Path(path)
    canvas = FigureCanvasAgg(fig)
    fmt = (fmt or path.suffix.lstrip(".") or "png").lower()
    if fmt == "png":  # the pixels of the canvas, through fdlab's PNG writer
        canvas.draw()
        return write_canvas(path, canvas)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt)
    return path
