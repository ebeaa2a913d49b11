"""Issue 15 section 2: UFF58 time records, written here with pyuff (not by fdlab): one
dataset per channel joined into one record by the function and node fields, units from
the datasets' unit fields."""

from __future__ import annotations

import numpy as np
import pytest
import pyuff

from fdlab.io import read_record, resolve

#: the abscissa increment is written E13.5 (6 significant digits, the UFF layout): 1/FS =
#: 5.00000e-04 s is written exactly, so the rate read back is 2 kHz to rounding
FS = 2000.0
N = 512


def dataset(label, unit, spec, node, direction=3, data=None, **over):
    t = (np.arange(N) - 4) / FS  # pyuff writes abscissa_min from x[0]
    values = np.sin(2 * np.pi * 16 * t + node) if data is None else data
    d = dict(func_type=1, rsp_node=node, rsp_dir=direction, ref_node=0, ref_dir=0, id1=label,
             data=values, x=t, abscissa_spacing=1, abscissa_min=-4 / FS, abscissa_inc=1 / FS,
             abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
             ordinate_spec_data_type=spec, ordinate_axis_units_lab=unit,
             orddenom_spec_data_type=0, orddenom_axis_units_lab="", z_axis_spec_data_type=0,
             z_axis_axis_units_lab="", num_pts=N, load_case_id=1, binary=0)
    d.update(over)
    return pyuff.prepare_58(**d)


def write(path, sets):
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


def test_datasets_are_joined_into_one_record_with_their_units(tmp_path):
    force = 50.0 * np.sin(np.arange(N) / 9.0)
    disp = 0.25 * np.cos(np.arange(N) / 9.0)
    p = write(tmp_path / "r.uff", [dataset("Load", "kN", 13, 1, data=force / 1e3),
                                   dataset("Stroke", "mm", 8, 2, data=disp),
                                   dataset("", "m/s", 11, 2, direction=-1)])
    assert resolve(p).name == "uff58"
    rec = read_record(p)
    assert rec.sample_rate == pytest.approx(FS, rel=1e-12) and rec.trig_delay == -4
    load, stroke, vel = rec.channels
    assert [c.label for c in rec.channels] == ["Load", "Stroke", "NONE:2:-X"]
    assert (load.quantity, stroke.quantity, vel.quantity) == ("force", "displacement", "velocity")
    # pyuff writes ASCII values with 12 significant digits: 5e-12 relative
    np.testing.assert_allclose(load.data, force, rtol=1e-11)
    np.testing.assert_allclose(stroke.data, disp * 1e-3, rtol=1e-11)


@pytest.mark.parametrize("change, words", [
    (dict(func_type=4), ["dataset 2", "function type 4", "not a time response"]),
    (dict(load_case_id=2), ["dataset 2", "load case 2"]),
    (dict(rsp_node=1), ["dataset 2", "same response node and direction", "dataset 1"]),
    (dict(ordinate_axis_units_lab="furlong"), ["dataset 2", "unknown unit 'furlong'"]),
    (dict(ordinate_axis_units_lab=""), ["dataset 2", "no unit"]),
    (dict(ordinate_spec_data_type=13), ["dataset 2", "unit 'mm'", "says force"]),
    (dict(x=(np.arange(N) - 4) * 2 / FS), ["dataset 2", "abscissa_inc", "one sample rate"]),
    (dict(abscissa_axis_units_lab="Hz"), ["dataset 2", "'Hz' is not a time unit"]),
    (dict(x=np.arange(N) / FS + 1.0), ["dataset 2", "abscissa_min", "start together"]),
])
def test_inconsistent_datasets_are_refused_naming_the_dataset(tmp_path, io_refused, change, words):
    p = write(tmp_path / "r.uff", [dataset("Load", "N", 13, 1),
                                   dataset("Stroke", "mm", 8, 2, **change)])
    io_refused(p, *words)
