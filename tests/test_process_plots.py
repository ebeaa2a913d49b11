"""The plots of ``fdlab process``: error bars, normalised loops, the blitted PNGs against a
full draw, reuse without leftovers, the pool against one process, and the names the
report groups them by."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fdlab.plots import process_plots as pp
from fdlab.plots.blit import Blitter


@pytest.fixture(scope="module")
def results(reliability_run, tmp_path_factory) -> Path:
    """results.h5 of the 8-record reliability campaign (no plots)."""
    from fdlab.processing.pipeline import process_run

    out = tmp_path_factory.mktemp("plots") / "res"
    process_run(reliability_run, out)
    return out / "results.h5"


def _table(results: Path) -> pd.DataFrame:
    from fdlab.runfile.results import read_results_table

    return read_results_table(results)


def test_error_bars_propagate_the_period_scatter():
    sub = pd.DataFrame({"e_d": [1.2, 0.5], "f_r": [0.4, 0.7], "F0_N": [2.0, 1.0],
                        "F0_std_N": [0.02, 0.0], "Ed_J": [1e-3, 2e-4],
                        "Ed_std_J": [3e-5, np.nan]})
    xerr, yerr = pp._ed_errors(sub)
    # e_d ~ E_d / F0^2: relative errors 3 % and 2 x 1 % in quadrature; f_r ~ 1 / F0
    assert yerr[0] == pytest.approx(1.2 * math.sqrt(0.03**2 + 0.02**2), rel=1e-12)
    assert xerr[0] == pytest.approx(0.4 * 0.01, rel=1e-12)
    assert yerr[1] == 0.0 and xerr[1] == 0.0  # no scatter known: no bar, not NaN


def test_normalised_loop_area_is_e_d(results):
    """The loop F_r/F0 against x/x0 encloses e_d per period (Eqs. 10, 19): an independent
    check of the scales of the loops and time plots."""
    from fdlab.runfile.results import read_snippets, sledge_mass

    table = _table(results)
    snippets = read_snippets(results)
    mass = sledge_mass(results)
    ok = table[table["status"] == "ok"]
    assert len(ok) == 8
    for _, r in ok.iterrows():
        ns = pp.normalised_signals(snippets[r["file"]], r["F0_N"], r["excitation_hz"], mass)
        x, y = ns["displacement"], ns["friction"]
        assert ns["t"][-1] == pytest.approx(2.0, abs=0.01)  # two periods
        area = abs(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) / 2
        # 2 %: the snippet is the last two periods, e_d the mean over every block
        # (measured within 0.5 % on the demo's 48 records)
        assert area == pytest.approx(r["e_d"], rel=0.02), r["file"]


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def test_blitted_png_matches_a_full_draw_and_reuse_leaves_nothing(results, tmp_path):
    from fdlab.plots.figure import save_figure

    table = _table(results)
    other = table.assign(e_d=table["e_d"] * 0.7, f_r=table["f_r"] * 1.1)
    fig = pp.ed_frequency_figure(table, "first")
    blit = Blitter(fig)
    blit.save(tmp_path / "first.png", pp.dynamic_artists(fig))
    fig = pp.ed_frequency_figure(other, "second", fig)  # reused: first's data removed
    blit.save(tmp_path / "reused.png", pp.dynamic_artists(fig))
    save_figure(fig, tmp_path / "full.png")  # the same figure, drawn whole by savefig
    fresh = pp.ed_frequency_figure(other, "second")
    Blitter(fresh).save(tmp_path / "fresh.png", pp.dynamic_artists(fresh))
    reused, full, fresh_px = (_pixels(tmp_path / f"{n}.png") for n in ("reused", "full", "fresh"))
    assert reused.shape == full.shape
    # only the stacking order differs (data above spines and legend): < 0.5 % of pixels
    assert (np.abs(reused - full).max(axis=2) > 40).mean() < 0.005
    assert np.array_equal(reused, fresh_px)  # nothing of the first plot is left
    assert not np.array_equal(reused, _pixels(tmp_path / "first.png"))


def test_pool_draws_the_same_files_as_one_process(results, tmp_path):
    table = _table(results)
    # a second series (the same records, other numbers) so that figures get reused
    two = pd.concat([table, table.assign(series="T", e_d=table["e_d"] * 0.9)], ignore_index=True)
    one = pp.make_all_plots(tmp_path / "one", two, results, workers=1)
    done = []
    pool = pp.make_all_plots(tmp_path / "pool", two, results, workers=2,
                             progress=lambda d, t: done.append((d, t)))
    assert [p.name for p in one] == [p.name for p in pool]
    assert done[-1] == (len(pool), len(pool)) and len(done) == len(pool)
    assert {p.name for p in one} >= {"ed_T_13Hz.png", "time_T_13Hz.png", "loops_T_13Hz.png",
                                     "ed_T_all.png", "ed_all_13Hz.png", "calibration.png"}
    for a, b in zip(one, pool, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_report_groups_every_plot(results):
    from fdlab.report.html import classify_plots

    table = _table(results)
    two = pd.concat([table, table.assign(series="T")], ignore_index=True)
    stems = [j.stem for j in pp.plan_plots(two)]
    groups = classify_plots(Path(f"{s}.png") for s in stems)
    assert [g["group"] for g in groups].count("other") == 0
    assert {g["group"] for g in groups} == {"sweep", "series", "frequency", "calibration"}


def test_png_writer_round_trips_through_an_independent_decoder(tmp_path):
    from PIL import Image

    from fdlab.plots.png import write_png

    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, (37, 53, 4), dtype=np.uint8)  # odd sizes: no row padding
    rgba[..., 3] = 255
    with Image.open(write_png(tmp_path / "noise.png", rgba)) as im:
        assert im.mode == "RGB" and im.size == (53, 37)
        assert np.array_equal(np.asarray(im), rgba[..., :3])
    with pytest.raises(ValueError, match="uint8"):
        write_png(tmp_path / "bad.png", rgba.astype(np.float32))
    assert not (tmp_path / "bad.png").exists()


def test_plot_shares_keep_kinds_whole_and_hold_every_plot_once(results):
    table = _table(results)
    jobs = pp.plan_plots(pd.concat([table, table.assign(series="T")], ignore_index=True))
    shares = pp.share_plots(jobs, 2)
    assert len(shares) == 2
    assert sorted(j.stem for s in shares for j in s) == sorted(j.stem for j in jobs)
    kinds = [{j.kind for j in s} for s in shares]
    assert not kinds[0] & kinds[1]  # a layout is drawn by one worker only
    for s in shares:  # each share in the order of the plan
        assert [jobs.index(j) for j in s] == sorted(jobs.index(j) for j in s)
    assert pp.share_plots(jobs[:1], 2) == [jobs[:1]]  # no empty share
