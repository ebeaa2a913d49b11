"""Many PNGs of one layout at the cost of their data: the static part is rendered once.

A :class:`Blitter` holds a figure whose axes, ticks, labels, legends and theory curves
do not change from one plot to the next (fixed axes positions and limits). The first
:meth:`Blitter.save` renders the figure without its dynamic artists and keeps the
pixels; every save then restores them and draws only the dynamic artists (data, titles)
on top, and writes the pixel buffer as PNG (:mod:`fdlab.plots.png`). Drawing text
(tick labels above all) was most of the cost of a figure; here it is paid once per
layout, not once per plot.

The result is the image that a full draw would give, except for the stacking order: the
dynamic artists are drawn above all static ones (above the legend too), which is why the
static legends sit outside the data area.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg

from fdlab.plots.png import write_canvas


class Blitter:
    """Render ``fig`` once without its dynamic artists, then only those for each PNG."""

    def __init__(self, fig) -> None:
        self.fig = fig
        self.canvas = FigureCanvasAgg(fig)
        self._background = None

    def save(self, path: str | Path, dynamic: Sequence) -> Path:
        """Write the figure with ``dynamic`` (artists of the figure) drawn over the static
        background as PNG to ``path``, atomically."""
        path = Path(path)
        if self.fig.canvas is not self.canvas:  # a PDF save swapped the canvas
            self.canvas = FigureCanvasAgg(self.fig)
        if self._background is None:
            shown = [a.get_visible() for a in dynamic]
            for a in dynamic:
                a.set_visible(False)
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
            for a, v in zip(dynamic, shown, strict=True):
                a.set_visible(v)
        else:
            self.canvas.restore_region(self._background)
        renderer = self.canvas.get_renderer()
        for a in dynamic:
            if a.get_visible():
                a.draw(renderer)
        return write_canvas(path, self.canvas)
