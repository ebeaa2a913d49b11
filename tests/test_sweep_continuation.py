"""``[solver] continuation = "AXIS"``: a sweep solved line by line along one axis gives
the map of the point-by-point sweep, in fewer Newton iterations."""

from __future__ import annotations

import numpy as np
import pytest

from fdlab.errors import FdlabInputError
from fdlab.sweep.spec import load_sweep
from fdlab.sweep.store import open_map

#: Coulomb friction on the spring-mass-damper above resonance: one periodic solution at
#: every point (a monotone law), continuous sliding and stick-slip; steps of 0.05 rad/s.
COULOMB = """
[scene]
k = 1.0
c = 0.05
[friction]
law = "coulomb"
[sweep]
fr = [0.3, 0.8]
w0 = "1.1:1.6:11"
{solver}
"""

#: Stribeck friction above the range where motions coexist (1.16-1.34 rad/s): one stable
#: solution, reached from rest and from the continued start alike.
STRIBECK = """
[scene]
k = 1.0
c = 0.05
[friction]
law = "stribeck"
fr = 0.9
gamma = 0.4
vs = 0.5
[sweep]
w0 = "1.5:2.0:4"
{solver}
"""


def _maps(tmp_path, sweepkit, text, points_per_task):
    """(point-by-point map, continued map) of the same sweep."""
    _, out_p, _ = sweepkit.serial(tmp_path, text.format(solver=""), "points.toml", points_per_task)
    spec, out_c, outcome = sweepkit.serial(
        tmp_path, text.format(solver='[solver]\ncontinuation = "w0"'), "along.toml", points_per_task)
    assert spec.continuation == "w0" and outcome.failed_points == 0
    return open_map(out_p).load(), open_map(out_c).load()


def _assert_same_map(a, b):
    assert bool(a["converged"].all()) and bool(b["converged"].all())
    assert (a["regime"].values == b["regime"].values).all()
    # both maps shoot every point to the same residual on the one periodic solution
    # (1e-12 with closed-form slip phases, 1e3 rtol = 1e-9 with Stribeck's numerical
    # ones): measured differences 1e-12 (Coulomb) and 1e-10 (Stribeck); 1e-9 (a
    # different solution would differ by more than 1e-3)
    for name in ("e_d", "E_d", "stick_fraction", "phase_lag"):
        np.testing.assert_allclose(b[name].values, a[name].values, rtol=0, atol=1e-9, err_msg=name)
    ma = np.hypot(a["floquet_real"].values, a["floquet_imag"].values)
    mb = np.hypot(b["floquet_real"].values, b["floquet_imag"].values)
    # the multipliers are eigenvalues of a finite-difference monodromy matrix (step 1e-7
    # of the state scale, periodic.fd_step_of) at states 1e-12 apart: measured 1.1e-6
    # apart in modulus; 1e-5
    np.testing.assert_allclose(np.sort(mb, axis=-1), np.sort(ma, axis=-1), rtol=0, atol=1e-5)
    assert (b["reason"].values == "").all()


def test_continued_coulomb_map_equals_the_point_by_point_map(tmp_path, sweepkit):
    # 11 points per task: each block is one whole line along w0 (the last axis)
    a, b = _maps(tmp_path, sweepkit, COULOMB, 11)
    assert set(a["regime"].values.ravel()) == {2, 3}  # stick-slip and continuous sliding
    _assert_same_map(a, b)
    # the continued starts save Newton iterations (measured 86 against 104)
    assert int(b["iterations"].sum()) < int(a["iterations"].sum())


def test_continued_stribeck_map_equals_the_point_by_point_map(tmp_path, sweepkit):
    a, b = _maps(tmp_path, sweepkit, STRIBECK, 4)
    _assert_same_map(a, b)


def test_a_misleading_continued_start_is_shot_again_from_rest(tmp_path, sweepkit, monkeypatch):
    # an extrapolation that sends Newton nowhere (NaN: find_periodic_solution refuses the
    # guess): every point after a line's first is retried from rest, so the map is still
    # the point-by-point one, with no failure recorded (without the retry, 20 of the 22
    # points would fail)
    import fdlab.simulation.curve as curve

    monkeypatch.setattr(curve, "extrapolated_state",
                        lambda levels, states, p: np.full_like(states[0], np.nan))
    a, b = _maps(tmp_path, sweepkit, COULOMB, 11)
    _assert_same_map(a, b)


@pytest.mark.parametrize("value, words", [
    ('"nope"', "continuation (an axis of [sweep]) allowed values are 'fr', 'w0'"),
    ('"law"', "continuation (an axis of [sweep]) allowed values are 'fr', 'w0'"),
    ("3", "allowed values are"),
])
def test_continuation_must_name_a_numeric_axis(tmp_path, value, words):
    path = tmp_path / "s.toml"
    path.write_text(COULOMB.format(solver=f"[solver]\ncontinuation = {value}").replace(
        "fr = [0.3, 0.8]", "fr = [0.3, 0.8]\nlaw = [\"coulomb\", \"tanh\"]"))
    with pytest.raises(FdlabInputError) as err:
        load_sweep(path)
    text = str(err.value)
    assert "\n" not in text and f"{path} [solver]" in text and words in text, text
