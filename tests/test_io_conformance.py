"""Every reader over every committed record of ``tests/data``, built without fdlab.

The MAT-files come from ``tests/data/make_mat_files.py`` (numpy + ``scipy.io.savemat``
of the variables SigLab writes), the text exports from ``tests/data/make_txt_files.py``
(header lines typed out literally). The expected values below are computed from those
scripts' inputs (their ``GOOD`` tables and signal formulas) and from the unit
definitions, never from what fdlab reads.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from fdlab.errors import FdlabInputError
from fdlab.io import read_record
from fdlab.io.mat_vos import is_vos
from fdlab.io.siglab_txt import is_siglab_txt

DATA = Path(__file__).parent / "data"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"tests_data_{name}", DATA / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MAT = _load("make_mat_files")
TXT = _load("make_txt_files")

G = 9.80665  # m/s^2, standard gravity (CGPM 1901)
LBF = 0.45359237 * G  # N, pound-force (NIST SP 811)
#: unit -> (SI unit fdlab stores, factor), from the unit definitions
SI = {"N": ("N", 1.0), "kN": ("N", 1e3), "lbf": ("N", LBF), "kip": ("N", 1e3 * LBF),
      "g": ("m/s^2", G), "Gs": ("m/s^2", G), "m/s\u00b2": ("m/s^2", 1.0),
      "mm/s": ("m/s", 1e-3), "\u00b5m/s": ("m/s", 1e-6), "in/s": ("m/s", 0.0254),
      "m/s": ("m/s", 1.0), "um": ("m", 1e-6), "\u00b5m": ("m", 1e-6), "in": ("m", 0.0254),
      "Volts": ("V", 1.0)}


def _same(a, b) -> bool:
    """Equal loadmat values (arrays, structs, sparse), NaN equal to NaN."""
    if hasattr(a, "_fieldnames"):
        return a._fieldnames == b._fieldnames and all(
            _same(getattr(a, f), getattr(b, f)) for f in a._fieldnames)
    if hasattr(a, "nnz"):
        return _same(a.toarray(), b.toarray())
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "O":
        return a.shape == b.shape and all(_same(x, y) for x, y in zip(a.flat, b.flat, strict=True))
    return a.shape == b.shape and a.dtype == b.dtype and bool(
        np.all((a == b) | ((a != a) & (b != b))) if a.dtype.kind in "fc" else np.all(a == b))


def test_committed_files_are_the_generators_output(tmp_path):
    """The files in tests/data are what the two scripts write: the text files byte for
    byte, the MAT-files variable for variable (savemat's bytes may change with scipy)."""
    import scipy.io

    for path in TXT.write(tmp_path):
        assert (DATA / path.relative_to(tmp_path)).read_bytes() == path.read_bytes(), path
    for path in MAT.write(tmp_path):
        committed, fresh = (scipy.io.loadmat(p, squeeze_me=True, struct_as_record=False)
                            for p in (DATA / path.relative_to(tmp_path), path))
        names = {k for k in fresh if not k.startswith("__")}
        assert names == {k for k in committed if not k.startswith("__")}, path
        assert all(_same(committed[k], fresh[k]) for k in names), path


@pytest.mark.parametrize("name", sorted(MAT.GOOD))
def test_good_mat_record(name):
    spec = MAT.GOOD[name]
    path = DATA / "good" / name
    assert is_vos(path) and not is_siglab_txt(path)
    rec = read_record(path)
    assert rec.sample_rate == spec["fs"] and rec.trig_delay == spec["trig"]
    assert rec.n_samples == spec["tdl"]
    assert rec.format_detail == (f"MAT level {spec['level']}, "
                                 f"DSPt {spec['vi']}_{spec['version']} file")
    assert rec.acquired == "2007-03-14T15:41:07.203125"
    assert (rec.out_f1 == spec["out_f1"]) if spec["out_f1"] else math.isnan(rec.out_f1)
    assert [c.number for c in rec.channels] == [c["number"] for c in spec["channels"]]
    for ch, c in zip(rec.channels, spec["channels"], strict=True):
        assert ch.label == c["label"] and ch.eu_on == bool(c["eu_on"])
        assert ch.vrng == c["vrng"] and ch.overload == (c["number"] in spec["overload"])
        volts = MAT.volts(spec, c)
        if c["eu_on"]:
            unit, factor = SI[c["eu_string"]]
            assert ch.source_unit == c["eu_string"] and ch.eu_value == c["eu_val"]
            # a double stored exactly, times two factors: a few ulp
            np.testing.assert_allclose(ch.data, volts * c["eu_val"] * factor,
                                       rtol=4 * np.finfo(float).eps, atol=0)
        else:
            unit = "V"
            np.testing.assert_array_equal(ch.data, volts)
        assert ch.unit == unit
        assert not ch.clipping.clipped  # every signal stays inside its range


@pytest.mark.parametrize("name", sorted(TXT.GOOD))
def test_good_text_record(name):
    spec = TXT.GOOD[name]
    path = DATA / "good" / name
    assert is_siglab_txt(path) and not is_vos(path)
    rec = read_record(path)
    # the sample rate is exact: the SigLab rate (or the header's) the time column follows
    assert rec.sample_rate == spec["fs"] and rec.trig_delay == spec["trig"]
    assert rec.n_samples == spec["rows"] and rec.acquired == spec["acquired"]
    cols = [c for c in spec["columns"] if c is not None]
    assert [c.number for c in rec.channels] == [c[0] for c in cols]
    for ch, col in zip(rec.channels, cols, strict=True):
        number, label, eu = col[:3]
        unit, factor = SI[eu]
        assert ch.label == label and ch.unit == unit and ch.overload == (number in spec["overload"])
        expected = np.array([TXT.value(spec, col, k) for k in range(spec["rows"])])
        # %6.8f rounds to 5e-9 in the file's unit; 1e-15 relative for the product
        np.testing.assert_allclose(ch.data, expected * factor, rtol=1e-15,
                                   atol=5e-9 * factor * (1 + 1e-9))
        assert np.isnan(ch.vrng) and not ch.clipping.clipped


_BAD = {**{n: words for n, (_, _, words) in MAT.BAD.items()},
        **{n: words for n, (_, words) in TXT.BAD.items()}}


@pytest.mark.parametrize("name", sorted(_BAD))
def test_bad_record_refused_in_one_line(name):
    path = DATA / "bad" / name
    with pytest.raises(FdlabInputError) as info:
        read_record(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: "), msg
    for word in _BAD[name]:
        assert word in msg, msg


def test_every_committed_file_is_covered():
    listed = {f"good/{n}" for n in {**MAT.GOOD, **TXT.GOOD}} | {f"bad/{n}" for n in _BAD}
    on_disk = {str(p.relative_to(DATA)) for p in DATA.glob("*/*") if p.is_file()}
    assert on_disk == listed
