"""The curve figure: the threshold of the analytical curve it is compared with, in the
legend, and the legend beside the axes (off the peak)."""

from __future__ import annotations

import pandas as pd
import pytest

from fdlab import theory
from fdlab.plots.curve_plot import curve_figure

TABLE = pd.DataFrame({"f_r": [0.3, 0.45, 0.7], "e_d": [1.1, 1.27, 0.7],
                      "regime": ["continuous", "continuous", "stick-slip"]})


@pytest.mark.parametrize("gamma", [1.0, 0.7, 0.5])
def test_threshold_line_is_that_of_the_compared_curve(gamma):
    fig = curve_figure([("", TABLE)], gamma=gamma)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    f_star = 1 / (1 + (3.141592653589793 * gamma) ** 2 / 4) ** 0.5  # independent of theory
    assert any(f"threshold f_r = {f_star:.3f}" in lab for lab in labels), labels
    if gamma < 1:  # the Fs = Fd threshold is not drawn beside a curve it does not belong to
        assert not any("0.537" in lab for lab in labels), labels
    vlines = [ln for ln in ax.lines if list(ln.get_ydata()) == [0, 1]]  # axvline
    assert [ln.get_xdata()[0] for ln in vlines] == [pytest.approx(f_star)]
    assert theory.stick_slip_threshold(gamma) == pytest.approx(f_star, rel=1e-12)


def test_legend_sits_beside_the_axes_and_overlays_label_each_value():
    fig = curve_figure([("eps = 1", TABLE), ("eps = 10", TABLE.assign(e_d=TABLE["e_d"] * 0.9))])
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    ax = fig.axes[0]
    legend = ax.get_legend()
    assert legend.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1
    labels = [t.get_text() for t in legend.get_texts()]
    assert "simulated, eps = 1" in labels and "simulated, eps = 10" in labels
    styles = {ln.get_label(): ln.get_linestyle() for ln in ax.lines}
    assert styles["simulated, eps = 1"] != styles["simulated, eps = 10"]
