"""The fast paths of the processing and of the run-file reader against plain references.

Each reference below is written independently of the code under test: numpy.median,
np.unique, explicit loops, and the exact integral of a piecewise-linear function as the
trapezoid rule on its knots (sample instants plus the two ends).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose

from fdlab.campaign import ManifestRow
from fdlab.errors import FdlabInputError
from fdlab.processing.blocks import (
    Block,
    SampleGrid,
    fundamentals,
    interpolant_weights_rows,
    period_integrals,
    periods_max_min,
    phase_sums,
)
from fdlab.processing.stats import grouped_medians, median, row_medians
from fdlab.processing.stickslip import (
    _closed_runs,
    _row_runs,
    classify_regime,
    classify_regimes,
    noise_sigmas,
    quantisation_step,
)
from fdlab.record import Channel, Record
from fdlab.runfile import CampaignMeta, RecordEntry, open_run, write_run

RNG = np.random.default_rng(20240611)


def test_median_is_numpys_median():
    for n in (1, 2, 3, 4, 7, 8, 50, 51, 4266):
        for x in (RNG.standard_normal(n), np.round(RNG.standard_normal(n) * 3),
                  np.full(n, 2.5), 10.0 ** RNG.uniform(-300, 300, n)):
            assert median(x) == np.median(x)  # the same value, bit for bit
    assert np.isnan(median(np.array([1.0, np.nan, 3.0]))) and np.isnan(median(np.array([])))
    for n in (1, 2, 5, 4266):
        x = RNG.standard_normal((3, n))
        x[2, 0] = np.nan
        got = row_medians(x)
        assert got[0] == np.median(x[0]) and got[1] == np.median(x[1]) and np.isnan(got[2])


def _knot_integral(y: np.ndarray, t: np.ndarray, a: float, b: float) -> float:
    """Exact integral over [a, b] of the piecewise-linear interpolant of (t, y)."""
    inside = (t > a) & (t < b)
    knots = np.concatenate(([a], t[inside], [b]))
    return float(np.trapezoid(np.interp(knots, t, y), knots))


def _block(grid: SampleGrid, f: float, n_periods: int, t_start: float) -> Block:
    return Block(0, t_start, 1.0 / f, n_periods, False)


@pytest.mark.parametrize("fs, f", [(2560.0, 13.0), (250.0, 17.3), (97.0, 9.1)])
def test_period_integrals_of_a_stack_are_exact_interpolant_integrals(fs, f):
    grid = SampleGrid(3000, fs, -0.0371)
    t = grid.times()
    block = _block(grid, f, 7, grid.t0 + 0.413 / f)
    ys = np.stack([RNG.standard_normal(grid.n), np.sin(2 * np.pi * f * t) + 0.2])
    got = period_integrals(ys, grid, block)
    b = block.boundaries()
    want = [[_knot_integral(y, t, b[k], b[k + 1]) for k in range(7)] for y in ys]
    # rounding only: a few ulp of sum |y| dt over a period
    assert_allclose(got, want, rtol=0, atol=1e-13 * (fs / f) / fs * 10)
    assert_allclose(period_integrals(ys[1], grid, block), got[1], rtol=0, atol=1e-15)


@pytest.mark.parametrize("f", [13.0, 16.7])
def test_fundamentals_are_interpolant_integrals_of_the_phasor_products(f):
    fs = 2560.0
    grid = SampleGrid(8192, fs, -0.025)
    t = grid.times()
    w = 2 * np.pi * f
    y = 0.7 * np.sin(w * t + 0.4) + 0.1 * np.cos(3 * w * t) + 0.05 * RNG.standard_normal(grid.n)
    for t_start, t_ref in ((grid.t0 + 0.3 / f, None), (grid.t0 + 2.71 / f, 0.0123)):
        block = _block(grid, f, 25, t_start)
        ref = block.t_start if t_ref is None else t_ref
        z = y * np.exp(-1j * w * (t - ref))
        span = block.n_periods * block.period
        want = 2.0 / span * (_knot_integral(z.real, t, block.t_start, block.t_end)
                             + 1j * _knot_integral(z.imag, t, block.t_start, block.t_end))
        (got,) = fundamentals([y], grid, block, t_ref)
        # the phase table holds angles up to w * 3.2 s ~ 340 rad: ~1e-13 absolute
        assert abs(got - want) < 1e-12 * abs(want)


def test_periods_max_min_without_refinement_is_the_sample_extreme_of_each_period():
    grid = SampleGrid(5000, 1000.0, 0.0123)
    t = grid.times()
    y = np.sin(2 * np.pi * 7.3 * t) + 0.3 * RNG.standard_normal(grid.n)
    block = _block(grid, 7.3, 20, grid.t0 + 0.05)
    ymax, ymin = periods_max_min(y, grid, block, halfwidth=0)
    b = block.boundaries()
    for k in range(20):
        sel = (t >= b[k] - 1e-9 / grid.sample_rate) & (t < b[k + 1] - 1e-9 / grid.sample_rate)
        assert ymax[k] == y[sel].max() and ymin[k] == y[sel].min()


def _runs_ref(mask):
    """Start and end (exclusive) of the runs of True, by a loop."""
    runs, start = [], None
    for i, m in enumerate(list(mask) + [False]):
        if m and start is None:
            start = i
        elif not m and start is not None:
            runs.append((start, i))
            start = None
    return runs


def test_closed_runs_and_quantisation_step_match_plain_references():
    def close_ref(mask, gap):
        out = mask.copy()
        for s, e in _runs_ref(~mask):
            if e - s <= gap and s > 0 and e < len(mask):
                out[s:e] = True
        return out

    def step_ref(x):
        u = np.unique(x)
        if len(u) < 3 or len(u) > len(x) // 2:
            return 0.0
        d = np.diff(u)
        return float(d[d > 1e-6 * d.max()].min())

    for _ in range(300):
        n = int(RNG.integers(1, 80))
        masks = RNG.random((int(RNG.integers(1, 4)), n)) < RNG.random()
        for fn, ref in ((_row_runs, lambda m: m), (lambda m: _closed_runs(m, 2),
                                                   lambda m: close_ref(m, 2))):
            row, start, end = fn(masks)
            expected = [(r, s, e) for r, m in enumerate(masks) for s, e in _runs_ref(ref(m))]
            assert list(zip(row.tolist(), start.tolist(), end.tolist(), strict=True)) == expected
        x = np.round(RNG.standard_normal(int(RNG.integers(1, 300))) * RNG.uniform(0.1, 20))
        x = x * RNG.uniform(1e-3, 1.0) if RNG.random() < 0.7 else RNG.standard_normal(len(x))
        assert quantisation_step(x) == step_ref(x)


def test_grouped_medians_are_numpys_median_per_group():
    for _ in range(200):
        n_groups = int(RNG.integers(1, 6))
        values = np.round(RNG.standard_normal(int(RNG.integers(0, 40))), 1)
        if len(values) and RNG.random() < 0.2:
            values[RNG.integers(len(values))] = np.nan
        groups = RNG.integers(0, n_groups, len(values))
        got = grouped_medians(values, groups, n_groups)
        for g in range(n_groups):
            sel = values[groups == g]
            want = np.median(sel) if len(sel) else np.nan
            assert got[g] == want or (np.isnan(got[g]) and np.isnan(want))


def test_a_batch_of_blocks_is_classified_as_each_block_alone():
    """classify_regimes on stacked rows = classify_regime row by row, and noise_sigmas
    of a stack = of each row (quantised, float, noise-free and constant rows)."""
    P, n = 196.9, 4923
    t = np.arange(n) * 2 * np.pi / P
    rows_a, rows_v = [], []
    for k in range(8):
        fr = 0.2 + 0.1 * k
        v = np.maximum(np.sin(t + k) - fr, 0) - np.maximum(-np.sin(t + k) - fr, 0)
        a = np.gradient(v, t)
        noise = (0.0, 1e-3, 1e-2)[k % 3]
        v = v + noise * RNG.standard_normal(n)
        a = a + noise * RNG.standard_normal(n)
        if k % 2:
            v, a = np.round(v * 3000) / 3000, np.round(a * 3000) / 3000
        rows_a.append(a)
        rows_v.append(v)
    rows_v[5] = np.zeros(n)  # at rest throughout
    rows_a[6] = np.full(n, 0.25)
    A, V = np.array(rows_a), np.array(rows_v)
    batch = classify_regimes(A, V, P)
    for b in range(len(A)):
        alone = classify_regime(A[b], V[b], P)
        for got, want in zip(vars(batch[b]).values(), vars(alone).values(), strict=True):
            assert got == want or (got != got and want != want), (b, batch[b], alone)
    sig = noise_sigmas(np.concatenate([V, A]))
    for r, row in enumerate(np.concatenate([V, A])):
        one = noise_sigmas(row[None, :])[0]
        assert sig[r] == one or (np.isnan(sig[r]) and np.isnan(one))


def _run_with_flags(path: Path, flagged: dict[str, bool]) -> Path:
    """A run file of two short records; record 1 has the overload flag on ``flagged``."""
    n, fs = 512, 2560.0
    roles = ("force", "acceleration", "velocity", "displacement")

    def entries():
        for i in range(2):
            chans = {}
            for k, role in enumerate(roles):
                over = i == 1 and flagged.get(role, False)
                chans[role] = Channel(role, k + 1, RNG.standard_normal(n), role, "V", True,
                                      1.0, 1.0, 10.0, over)
            rec = Record(Path(f"r{i}.vos"), "vos", fs, -3, tuple(chans.values()), "0" * 64)
            row = ManifestRow(f"r{i}.vos", "A", 13.0, 0.1 + i, "up", i + 1, i, i + 2)
            yield RecordEntry(rec, row, chans)

    meta = CampaignMeta(source_folder="t", sledge_mass_kg=1.32,
                        roles={r: r for r in roles}, rig_toml="", manifest_csv="")
    write_run(path, meta, entries())
    return path


def test_reader_flags_and_samples_match_h5py(tmp_path):
    path = _run_with_flags(tmp_path / "run.h5", {"velocity": True})
    with open_run(path) as run, h5py.File(path, "r") as h5:
        recs = list(run.iter_records())
        assert [r.name for r in recs] == ["r0.vos", "r1.vos"]
        assert [r.name for r in run.iter_records(include_flagged=False)] == ["r0.vos"]
        for rec in recs:
            g = h5["records"][rec.name]
            for role in ("force", "acceleration", "velocity", "displacement"):
                assert np.array_equal(getattr(rec, role), g[role][()])
                cal = g[role].attrs["calibration"]
                assert rec.overload[role] == bool(cal["overload"])
                assert rec.clipped[role] == bool(cal["clipped"])
            assert (rec.sample_rate, rec.t0) == (g.attrs["record"]["sample_rate_hz"],
                                                 g.attrs["record"]["t0_s"])
        assert recs[1].flagged and recs[1].overload["velocity"] and not recs[0].flagged


def test_reader_names_the_channel_whose_length_disagrees(tmp_path):
    path = _run_with_flags(tmp_path / "run.h5", {})
    with h5py.File(path, "a") as h5:
        g = h5["records/r1.vos"]
        del g["acceleration"]
        g.create_dataset("acceleration", data=np.zeros(100))
    with open_run(path) as run, pytest.raises(
            FdlabInputError, match=r"run\.h5: record r1\.vos, channel acceleration: not 512"):
        list(run.iter_records())


def test_phase_sums_equal_the_dense_interpolant_weights():
    """phase_sums (one product with the phase table plus corrections at the window ends)
    against the weights of interpolant_weights_rows over the whole window."""
    n, dt = 300, 1.0 / 2560
    a = np.arange(n) * 0.1
    cos_a, sin_a = np.cos(a), np.sin(a)
    for lo_end in (0.0, 0.7, 1.0, 1.9, 2.5, 40.2):
        for hi_end in (0.0, 0.3, 1.2, 2.6, 50.5):
            ua = np.array([lo_end, RNG.uniform(0, 2)])
            ub = np.array([n - 1 - hi_end, n - 1 - RNG.uniform(0, 2)])
            ys = RNG.standard_normal((3, 2, n))
            w = interpolant_weights_rows(ua, ub, n, dt)
            zc, zs = phase_sums(ys, ua, ub, dt, cos_a, sin_a)
            assert_allclose(zc, np.einsum("sbj,bj->sb", ys, w * cos_a), rtol=1e-12, atol=1e-15)
            assert_allclose(zs, np.einsum("sbj,bj->sb", ys, w * sin_a), rtol=1e-12, atol=1e-15)



def test_mean_and_std1_are_numpys_bit_for_bit():
    from fdlab.processing.stats import mean, std1

    for n in range(2, 80):
        x = RNG.standard_normal(n) * RNG.uniform(1e-3, 1e3) + RNG.uniform(-5, 5)
        assert mean(x) == float(x.mean()) and std1(x) == float(x.std(ddof=1))


def test_snippet_table_with_and_without_displacement(tmp_path):
    """Snippets buffered across flushes, some records without a displacement channel,
    read back as written (the displacement column NaN where there is none)."""
    from fdlab.runfile.results import SNIPPET_KEYS, SnippetWriter, read_snippet

    written = {}
    with h5py.File(tmp_path / "r.h5", "w") as h5:
        writer = SnippetWriter(h5.create_group("snippets"), flush_rows=25)
        for i in range(7):
            n = int(RNG.integers(5, 15))
            snip = {k: RNG.standard_normal(n) for k in SNIPPET_KEYS if k != "displacement"}
            if i % 3:
                snip["displacement"] = RNG.standard_normal(n)
            writer.add(f"r{i}", snip)
            written[f"r{i}"] = snip
        writer.close()
    for name, snip in written.items():
        got = read_snippet(tmp_path / "r.h5", name)
        assert set(got) == set(snip)
        for k, v in snip.items():
            assert np.array_equal(got[k], v.astype(np.float32).astype(float))
