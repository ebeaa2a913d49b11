"""A hand-edited or damaged run file through `validate`, `info` and `process` (issue 10,
item 9): every command refuses it with one clear line and exit status 1 (validate: one
line per problem), never a traceback or a hang; and ingest refuses what no measurement
can give (non-finite samples, EU values and quantities outside their physical range)."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from fdlab.checks import PHYSICAL_RANGES
from fdlab.errors import FdlabInputError
from fdlab.processing.blocks import SampleGrid, plan_blocks


def _first(f: h5py.File) -> h5py.Group:
    return f["records"][sorted(f["records"])[0]]


def _set_field(obj, attr: str, field: str, value) -> None:
    """Change one field of a compound attribute, keeping its type."""
    v = obj.attrs[attr]
    arr = np.array(v, dtype=v.dtype)
    arr[field] = value
    obj.attrs[attr] = arr


def _replace(group, name: str, data) -> None:
    del group[name]
    group[name] = data


def _soft_loop(f):
    name = sorted(f["records"])[0]
    del f["records"][name]
    f["records"][name] = h5py.SoftLink(f"/records/{name}")


def _records_loop(f):
    del f["records"]
    f["records"] = h5py.SoftLink("/records")


def _overwrite(path, offset_fraction: float, n: int = 4096) -> None:
    b = bytearray(path.read_bytes())
    at = int(len(b) * offset_fraction)
    b[at:at + n] = bytes(n)
    path.write_bytes(bytes(b))


#: name -> (change to the run file: h5py.File -> None, or ("bytes", path -> None);
#: the words the one-line refusal of `process` and `info` must contain (besides the file))
MUTATIONS = {
    "force dataset missing": (lambda f: _first(f).__delitem__("force"), ["force"]),
    "velocity as text": (lambda f: _replace(_first(f), "velocity",
                                            np.array(["x"] * 4096, dtype=object)), ["velocity"]),
    "force shorter than n_samples": (lambda f: _replace(_first(f), "force",
                                                        _first(f)["force"][:100]), ["force"]),
    "mass NaN": (lambda f: f["campaign"].attrs.__setitem__("sledge_mass_kg", np.nan),
                 ["sledge_mass_kg"]),
    "mass zero": (lambda f: f["campaign"].attrs.__setitem__("sledge_mass_kg", 0.0),
                  ["sledge_mass_kg"]),
    "mass as text": (lambda f: f["campaign"].attrs.__setitem__("sledge_mass_kg", "1.32"),
                     ["sledge_mass_kg"]),
    "mass missing": (lambda f: f["campaign"].attrs.__delitem__("sledge_mass_kg"),
                     ["sledge_mass_kg"]),
    "n_samples 1e12": (lambda f: _set_field(_first(f), "record", "n_samples", 10**12),
                       ["n_samples"]),
    "n_samples 0": (lambda f: _set_field(_first(f), "record", "n_samples", 0), ["n_samples"]),
    "excitation_hz 1e20": (lambda f: _first(f).attrs.__setitem__("excitation_hz", 1e20),
                           ["excitation_hz"]),
    "excitation_hz NaN": (lambda f: _first(f).attrs.__setitem__("excitation_hz", np.nan),
                          ["excitation_hz"]),
    "excitation_hz as text": (lambda f: _first(f).attrs.__setitem__("excitation_hz", "13"),
                              ["excitation_hz"]),
    "excitation_hz an array": (lambda f: _first(f).attrs.__setitem__(
        "excitation_hz", np.array([13.0, 14.0])), ["excitation_hz"]),
    "excitation_hz missing": (lambda f: _first(f).attrs.__delitem__("excitation_hz"),
                              ["excitation_hz"]),
    "sample rate 1e-300": (lambda f: _set_field(_first(f), "record", "sample_rate_hz", 1e-300),
                           ["sample_rate_hz"]),
    "sample rate Inf": (lambda f: _set_field(_first(f), "record", "sample_rate_hz", np.inf),
                        ["sample_rate_hz"]),
    "t0 NaN": (lambda f: _set_field(_first(f), "record", "t0_s", np.nan), ["t0_s"]),
    "sequence as text": (lambda f: _first(f).attrs.__setitem__("sequence", "one"),
                         ["sequence"]),
    "record attribute as text": (lambda f: _first(f).attrs.__setitem__("record", "x"),
                                 ["record"]),
    "series missing": (lambda f: _first(f).attrs.__delitem__("series"), ["series"]),
    "direction not up or down": (lambda f: _first(f).attrs.__setitem__("direction", "sideways"),
                                 ["direction", "sideways"]),
    "refusals dataset missing": (lambda f: f["campaign"].__delitem__("refused"), ["refused"]),
    "records group missing": (lambda f: f.__delitem__("records"), ["records"]),
    "soft-link loop (record)": (_soft_loop, ["link"]),
    "soft-link loop (records)": (_records_loop, ["link"]),
    "truncated": (("bytes", lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])),
                  ["HDF5"]),
    "not HDF5": (("bytes", lambda p: p.write_text("time,force\n0,1\n")), ["HDF5"]),
    "empty file": (("bytes", lambda p: p.write_bytes(b"")), ["HDF5"]),
    "heap overwritten": (("bytes", lambda p: _overwrite(p, 0.0, 4096)), []),
}


@pytest.fixture
def mutated(reliability_run, tmp_path):
    def make(name: str):
        change, _ = MUTATIONS[name]
        path = tmp_path / "run.h5"
        shutil.copy(reliability_run, path)
        if isinstance(change, tuple):
            change[1](path)
        else:
            with h5py.File(path, "r+") as f:
                change(f)
        return path

    return make


@pytest.mark.parametrize("name", list(MUTATIONS))
@pytest.mark.parametrize("command", ["process", "info"])
def test_process_and_info_refuse_a_broken_run_file_in_one_line(mutated, reliability_cli,
                                                               tmp_path, name, command):
    path = mutated(name)
    args = [command, path] + (["-o", tmp_path / "out", "--no-plots", "-q"]
                              if command == "process" else [])
    code, lines, exc = reliability_cli(args)
    assert exc is None, f"{name}: {type(exc).__name__}: {exc}"
    assert code == 1 and len(lines) == 1, (name, lines)
    assert "Traceback" not in lines[0] and str(path) in lines[0]
    for word in MUTATIONS[name][1]:
        assert word.lower() in lines[0].lower(), (word, lines[0])


@pytest.mark.parametrize("name", list(MUTATIONS))
def test_validate_lists_the_problems_of_a_broken_run_file(mutated, reliability_cli, name):
    path = mutated(name)
    code, lines, exc = reliability_cli(["validate", path])
    assert exc is None, f"{name}: {type(exc).__name__}: {exc}"
    assert code == 1 and len(lines) >= 2, (name, lines)  # problems, then "INVALID (n ...)"
    assert all(ln.startswith(f"{path}: ") for ln in lines), lines
    assert lines[-1].startswith(f"{path}: INVALID") and "Traceback" not in "".join(lines)


def test_the_unchanged_run_file_is_valid(reliability_run, reliability_cli):
    """The control of the table above: without a change every command succeeds."""
    code, lines, exc = reliability_cli(["validate", reliability_run])
    assert (code, lines, exc) == (0, [f"{reliability_run}: valid"], None)
    code, lines, exc = reliability_cli(["info", reliability_run])
    assert code == 0 and exc is None and "8 records" in lines[0]


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_validate_reports_nonfinite_samples(reliability_run, reliability_cli, tmp_path, value):
    path = tmp_path / "run.h5"
    shutil.copy(reliability_run, path)
    with h5py.File(path, "r+") as f:
        name = sorted(f["records"])[0]
        data = f["records"][name]["velocity"][()]
        data[[5, 70]] = value
        f["records"][name]["velocity"][...] = data
    code, lines, exc = reliability_cli(["validate", path])
    assert exc is None and code == 1
    assert lines[0] == (f"{path}: /records/{name}/velocity: 2 NaN/Inf sample(s), the first at "
                        "index 5; samples must be finite")


@pytest.mark.parametrize("field, value", [("excitation_hz", 1e20), ("drive_v", 1e300),
                                          ("excitation_hz", np.inf)])
def test_validate_checks_the_physical_range_of_every_quantity(reliability_run, reliability_cli,
                                                              tmp_path, field, value):
    """Values the schema's types allow but no measurement has (validate called a record
    of 1e20 Hz valid, and process then looped forever on it)."""
    path = tmp_path / "run.h5"
    shutil.copy(reliability_run, path)
    with h5py.File(path, "r+") as f:
        _first(f).attrs[field] = value
        name = _first(f).name
    code, lines, exc = reliability_cli(["validate", path])
    assert exc is None and code == 1
    low, high, unit, _ = PHYSICAL_RANGES[field]
    bounds = f"[{low:g}, {high:g}] {unit}" if np.isfinite(value) else "a finite number"
    assert any(ln.startswith(f"{path}: {name}: {field} must") and bounds in ln
               for ln in lines), lines


@pytest.mark.parametrize("frequency, rate", [(1e20, 1280.0), (13.0, 1e-300), (np.nan, 1280.0),
                                             (13.0, np.inf)])
def test_plan_blocks_ends_on_any_input(frequency, rate):
    """plan_blocks stopped advancing (start -= length left start unchanged) and looped
    forever; now it refuses a layout in which a block holds less than one sample."""
    import signal

    def alarm(signum, frame):
        raise TimeoutError("plan_blocks still running after 10 s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(10)
    try:
        with pytest.raises(ValueError, match="plan_blocks"):
            plan_blocks(SampleGrid(4096, rate, 0.0), frequency, 25)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_plan_blocks_unchanged_on_a_normal_record():
    """The guard changes nothing for a real record: 4096 samples at 1280 Hz hold 41.6
    periods of 13 Hz, one block of 25 (two would need 50)."""
    (block,) = plan_blocks(SampleGrid(4096, 1280.0, -0.1), 13.0, 25)
    assert block.n_periods == 25 and block.t_end == pytest.approx(-0.1 + 4095 / 1280.0)


# ---- ingest refuses what no measurement gives -------------------------------------------

@pytest.mark.parametrize("eu_value, words", [(-10.0, ["negative EU value inverts"]),
                                             (0.0, ["EU value"]),  # the .vos reader itself
                                             (1e300, ["EU value must lie"])])
def test_ingest_refuses_an_impossible_eu_value(rawdata, tmp_path, reliability_cli, eu_value,
                                               words):
    """A negative EU value (inverted polarity) gave a negative E_d with status ok; one of
    1e300 gave F0 = inf, ok. Ingest refuses the record, naming the file and channel."""
    from fdlab.io.siglab_write import ChannelSpec, write_vos

    folder = rawdata.make_campaign(tmp_path / "campaign", formats=("vos5", "vos5"),
                                   freqs=(13.0, 13.0))
    volts = rawdata.volts(13.0)
    chans = rawdata.channels(volts, **{"Force": ChannelSpec("Force", "N", eu_value=eu_value,
                                                            vrng=1.0, volts=volts[0])})
    bad = sorted(folder.glob("*.vos"))[0]
    write_vos(bad, chans, rawdata.fs, rawdata.trig, level=5, out_f1=13.0)
    code, lines, exc = reliability_cli(["ingest", folder, "-o", tmp_path / "run.h5",
                                        "--no-progress"])
    assert exc is None and code == 1
    refused = [ln for ln in lines if ln.startswith("refused: ")]
    assert len(refused) == 1 and str(bad) in refused[0] and "'Force'" in refused[0], lines
    for word in words:
        assert word in refused[0], refused[0]


def test_a_record_with_nonfinite_samples_is_refused_in_the_common_path(tmp_path):
    """Record (what every reader returns) refuses NaN/Inf samples itself, naming the file
    and the channel, so that no reader can let them through."""
    from pathlib import Path

    from fdlab.record import Channel, Record

    good = Channel("Force", 1, np.zeros(8), "force", "N", True, 10.0, 10.0, 1.0, False)
    bad = good.replace(label="Accel", number=2, data=np.array([0.0] * 7 + [np.inf]))
    with pytest.raises(FdlabInputError, match=r"r\.vos: channel 'Accel': samples: 1 NaN/Inf "
                                              r"value\(s\), the first at index 7"):
        Record(Path("r.vos"), "vos", 1280.0, 0, (good, bad), "0" * 64)
    with pytest.raises(FdlabInputError, match=r"r\.vos: sample_rate_hz must lie"):
        Record(Path("r.vos"), "vos", 1e-300, 0, (good,), "0" * 64)


def test_a_channel_that_overflows_when_squared_rejects_its_record_not_the_run(
        reliability_run, reliability_cli, tmp_path):
    """A velocity of 1e298 m/s (a scale of 1e300, found by scripts/fuzz_inputs.py) is
    finite, but its noise weights underflow: the stick timing's normal matrices were
    singular and process stopped with a LinAlgError traceback. Now that record's
    passages are not timed, and its non-finite E_d scatter rejects it."""
    import pandas as pd

    path = tmp_path / "run.h5"
    shutil.copy(reliability_run, path)
    with h5py.File(path, "r+") as f:
        rec = _first(f)
        name = rec.name.rsplit("/", 1)[-1]
        rec["velocity"][...] = rec["velocity"][()] * 1e300
    code, lines, exc = reliability_cli(["process", path, "-o", tmp_path / "out", "--no-plots",
                                        "-q"])
    assert exc is None and code == 0, lines
    table = pd.read_csv(tmp_path / "out" / "records.csv").set_index("file")
    assert table.loc[name, "status"].startswith("rejected: nonfinite")
    assert (table.drop(index=name)["status"] == "ok").all()
