"""Shared fixtures. Names are prefixed by the part of fdlab they serve."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fdlab.io.siglab_write import ChannelSpec, write_txt, write_vos

# A shell without job control starts background jobs with SIGINT ignored, and children
# inherit an ignored signal across exec: the tests that press Ctrl-C on an fdlab
# subprocess would then see it ignored and the command finish with status 0 (the flaky
# SIGINT failure of a CI run). Give this process the usual Ctrl-C, and so its children
# (a caught signal is reset to the default at exec).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
# A blocked signal is inherited too (the signal mask survives fork and exec): a CI harness
# that runs the suite with SIGINT blocked made the same test fail, the child's Ctrl-C
# staying pending until it exited 0 (reproduced by running pytest with SIGINT blocked).
# Unblock both signals the tests send, in this thread, whose mask the children get.
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})

# ---- the numba cache: compiled on the second core while the suite runs on the first --------
# On a fresh clone the compiled kernels' first compile costs about 4 min of CPU (issue 13),
# paid by whichever test first runs them; pytest itself uses one core. When a whole-suite
# run finds the cache cold:
# - the test files that run the kernels (_KERNEL_FILES) are moved to the end of the run,
#   in their own order (a file stays whole, so its module fixtures are unchanged);
# - tests/kernel_warmup.py runs at the start in a background process, output discarded,
#   on the second core: it calls every compiled entry point once and exits, and numba
#   caches each function as soon as it is compiled (under a temporary name, then
#   renamed: the two processes never see a half-written file), so that the suite loads
#   them from the cache when it gets there instead of compiling them itself.
# The tests run, and are judged, in the main process as always; the background process is
# stopped at the end if it is still running. (It used to run the kernel test files
# themselves: after compiling it went on running their 4 min of tests, against the main
# process and its subprocesses, for nothing.) A simulation uses the kernels once any test
# of the process has loaded them (fdlab.simulation.jit.dispatch.loaded), so a test file
# must not load them at import (pytest imports every file at collection).
# _KERNEL_FILES was found by running the suite with a plugin that noted, after each test,
# whether a kernel module had been imported and then removed it from sys.modules; a file
# missing from the list, or an entry point the warm-up misses, costs time on a cold cache,
# never a wrong result.

_KERNEL_FILES = (
    "test_simulation_jit.py", "test_simulation_jit_smooth.py",
    "reliability/test_campaign_faults.py", "reliability/test_simulate_faults.py",
    "test_cli_simulate.py", "test_continuation.py", "test_extreme_cases.py",
    "test_friction_tanh.py", "test_simulation_curve.py", "test_simulation_laws.py",
    "test_simulation_symmetry.py", "test_sweep.py", "test_sweep_dask.py",
)
_TESTS = Path(__file__).resolve().parent
_warming: list[subprocess.Popen] = []
_kernel_files: list[Path] = []  # the kernel files of this run, when it warms the cache


def checkout_env() -> dict:
    """This process's environment with the checkout under test first on PYTHONPATH
    (whatever fdlab is installed), for the subprocesses of the tests."""
    root = str(_TESTS.parent)
    return {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _cache_cold() -> bool:
    from fdlab.simulation import jit

    cache = Path(os.environ.get("NUMBA_CACHE_DIR") or Path(jit.__file__).parent / "__pycache__")
    return not any(cache.rglob("stiff.*.nbi")) or not any(cache.rglob("setvalued.*.nbi"))


def _kernel_rank(path: Path) -> int | None:
    try:
        return _KERNEL_FILES.index(path.resolve().relative_to(_TESTS).as_posix())
    except ValueError:
        return None


def pytest_collection_modifyitems(session, config, items) -> None:  # noqa: ARG001
    ranks = {}
    for item in items:
        path = Path(str(item.fspath))
        if path not in ranks:
            ranks[path] = _kernel_rank(path)
    kernel = sorted((p for p, r in ranks.items() if r is not None), key=ranks.get)
    # (under pytest-xdist every worker would start one: not there)
    if (not kernel or len(kernel) == len(ranks) or os.environ.get("PYTEST_XDIST_WORKER")
            or os.environ.get("FDLAB_NO_JIT", "") not in ("", "0") or not _cache_cold()):
        return
    _kernel_files.extend(kernel)
    order = {p: (0, 0) if r is None else (1, r) for p, r in ranks.items()}
    items.sort(key=lambda item: order[Path(str(item.fspath))])  # stable: file order kept


def pytest_collection_finish(session) -> None:  # noqa: ARG001
    if not _kernel_files:
        return
    # the checkout under test first on its path, whatever fdlab is installed (the
    # script's own folder, tests/, is what python puts there)
    _warming.append(subprocess.Popen(
        [sys.executable, str(_TESTS / "kernel_warmup.py")], cwd=_TESTS.parent, env=checkout_env(),
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))


def pytest_sessionfinish(session, exitstatus) -> None:  # noqa: ARG001
    for proc in _warming:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # (SIGTERM ignored where the run was started)
            proc.kill()
            proc.wait()


# ---- raw data (issue 3): SigLab records and campaign folders -----------------------------

RAWDATA_FS = 2560.0  # Hz, 51200 / 20
RAWDATA_N = 8192  # samples: 8192 / 2560 s x 13 Hz = 41.6 periods (>= 25)
RAWDATA_TRIG = -20  # samples of pre-trigger
RAWDATA_RIG = (
    '[rig]\nsledge_mass_kg = 1.32\n\n[channels]\nforce = "Force"\nacceleration = "Accel"\n'
    'velocity = "LDV vel"\ndisplacement = "LDV disp"\n'
)


def rawdata_volts(f_hz: float = 13.0, n: int = RAWDATA_N, fs: float = RAWDATA_FS):
    """Four closed-form channels in volts: offsets kept, all well inside 1 V."""
    t = (RAWDATA_TRIG + np.arange(n)) / fs
    w = 2 * np.pi * f_hz
    return [
        0.5 * np.sin(w * t) + 0.02,  # force, with a DC offset
        0.3 * np.cos(w * t) - 0.01,  # acceleration
        0.2 * np.sin(w * t - 0.7),  # velocity
        0.1 * np.sin(w * t) + 0.05 * t,  # displacement with drift
    ]


def rawdata_channels(volts=None, **over) -> list[ChannelSpec]:
    """ChannelSpecs Force (N, 10 N/V), Accel (g, 1 g/V), LDV vel (mm/s, 100), LDV disp (um, 1000)."""
    v = rawdata_volts() if volts is None else volts
    specs = [
        ChannelSpec("Force", "N", eu_value=10.0, vrng=1.0, volts=v[0]),
        ChannelSpec("Accel", "g", eu_value=1.0, vrng=1.0, volts=v[1]),
        ChannelSpec("LDV vel", "mm/s", eu_value=100.0, vrng=1.0, volts=v[2]),
        ChannelSpec("LDV disp", "um", eu_value=1000.0, vrng=1.0, volts=v[3]),
    ]
    return [s if s.label not in over else over[s.label] for s in specs]


#: the SI factor per volt of each channel above, from the unit definitions (independent
#: of fdlab.units): N, g = 9.80665 m/s^2, mm/s = 1e-3 m/s, um = 1e-6 m
RAWDATA_SI_PER_VOLT = (10.0, 9.80665, 100.0 * 1e-3, 1000.0 * 1e-6)


def rawdata_make_campaign(folder: Path, formats=("vos5", "vos4", "txt"), rig: str = RAWDATA_RIG,
                          freqs=(13.0, 14.0, 13.0)) -> Path:
    """A campaign folder with one record per entry of ``formats`` and its manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = ["file,series,excitation_hz,drive_v,direction,sequence"]
    for i, (fmt, f) in enumerate(zip(formats, freqs, strict=True)):
        ch = rawdata_channels(rawdata_volts(f))
        name = f"B{int(f)}_{i + 1:03d}." + ("txt" if fmt == "txt" else "vos")
        if fmt == "txt":
            write_txt(folder / name, ch, RAWDATA_FS, RAWDATA_TRIG)
        else:
            write_vos(folder / name, ch, RAWDATA_FS, RAWDATA_TRIG, level=int(fmt[-1]), out_f1=f)
        rows.append(f"{name},B,{f:g},{0.06 + 0.005 * i:.3f},{'up' if i < 2 else 'down'},{i + 1}")
    (folder / "manifest.csv").write_text("\n".join(rows) + "\n")
    (folder / "rig.toml").write_text(rig)
    return folder


@pytest.fixture
def rawdata_campaign(tmp_path: Path) -> Path:
    """A good three-record campaign (MAT 5, MAT 4, .txt) in ``tmp_path / 'campaign'``."""
    return rawdata_make_campaign(tmp_path / "campaign")


@pytest.fixture
def rawdata():
    """The raw-data helpers above as one namespace (tests do not import conftest)."""
    from types import SimpleNamespace

    return SimpleNamespace(
        fs=RAWDATA_FS, n=RAWDATA_N, trig=RAWDATA_TRIG, rig=RAWDATA_RIG,
        si_per_volt=RAWDATA_SI_PER_VOLT, volts=rawdata_volts, channels=rawdata_channels,
        make_campaign=rawdata_make_campaign,
    )


@pytest.fixture
def io_refused():
    """``check(path, *words)``: reading the record is refused in one line that starts with
    the file and holds every word (issue 15's readers)."""
    from fdlab.errors import FdlabInputError
    from fdlab.io import read_record

    def check(path, *words, **options) -> str:
        with pytest.raises(FdlabInputError) as info:
            read_record(path, **options)
        msg = str(info.value)
        assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
        for w in words:
            assert w in msg, msg
        return msg

    return check


# ---- reliability (issue 10): a small synthetic run file to mutate -------------------------

RELIABILITY_SCENE = """
# 8 records (one series, one frequency, 4 levels up and down), 4096 samples at 1280 Hz
[campaign]
seed = 3

[sweep]
levels = 4

[acquisition]
decimation = 40
frame_length = 4096
pretrigger = 128

[[series]]
name = "S"
Fs = 0.7
frequencies_hz = [13]
"""


@pytest.fixture(scope="session")
def reliability_run(tmp_path_factory) -> Path:
    """``run.h5`` of a small synthetic campaign (fdlab synth + ingest), made once per
    session; tests copy it before they change it."""
    from fdlab.ingest import ingest, plan
    from fdlab.synth.generate import generate_campaign
    from fdlab.synth.scene_file import load_scene

    root = tmp_path_factory.mktemp("reliability")
    scene = root / "scene.toml"
    scene.write_text(RELIABILITY_SCENE)
    generate_campaign(load_scene(scene), root / "campaign")
    report = ingest(plan(root / "campaign"), root / "run.h5")
    assert report.ok and report.n_records == 8, report.refused
    return root / "run.h5"


@pytest.fixture
def reliability_cli():
    """Run one fdlab command in this process (click's CliRunner) with a 60 s limit.

    Returns ``(exit code, output lines, exception)``: the exception is None or SystemExit
    for a clean exit; anything else escaped the command (a traceback for the user). A
    command still running after 60 s fails the test (a hang) instead of blocking it.
    """
    import signal

    from click.testing import CliRunner

    from fdlab.cli import main

    class Hang(Exception):
        pass

    def alarm(signum, frame):
        raise Hang("fdlab command still running after 60 s")

    def run(args):
        previous = signal.signal(signal.SIGALRM, alarm)
        signal.alarm(60)
        try:
            result = CliRunner().invoke(main, [str(a) for a in args])
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, previous)
        if isinstance(result.exception, Hang):
            pytest.fail(f"fdlab {args[0]} hangs: {args}")
        lines = [ln for ln in result.output.splitlines() if ln.strip()]
        exc = None if isinstance(result.exception, SystemExit) else result.exception
        return result.exit_code, lines, exc

    return run


# ---- sweeps (issue 14): tiny maps and the helpers of tests/test_sweep*.py -----------------

#: 14 Coulomb points (~1-3 ms each): the closed form is e_d to rounding
SWEEP_COULOMB = """
[friction]
law = "coulomb"

[sweep]
fr = "0.05:0.95:7"
gamma = [0.6, 1.0]
"""

#: Arctan (smooth, stiff solver): 0.2-0.4 s per point on the 2-core test machine, slow
#: enough to interrupt a sweep, or kill a worker, while chunks are still to run
SWEEP_ARCTAN = """
[friction]
law = "arctan"
eps = 100.0

[sweep]
fr = "0.2:0.8:{n}"
"""


@pytest.fixture
def sweepkit():
    """Sweep-test helpers: the maps above, ``env()`` for subprocesses (this checkout on
    PYTHONPATH), ``serial(folder, text, name, points_per_task)`` -> (spec, store,
    outcome), a sweep run in process, and ``done_markers(store)``: the committed
    ``chunk_done`` chunk files of a running sweep (zarr writes each under a temporary
    ``<chunk>.<hex>.partial`` in the same folder first, which a poll must not count)."""
    from types import SimpleNamespace

    from fdlab.sweep.execute import plan_sweep, run_sweep
    from fdlab.sweep.spec import load_sweep

    def serial(folder: Path, text: str, name: str = "s.toml", points_per_task: int = 3):
        sweep = folder / name
        sweep.write_text(text)
        spec = load_sweep(sweep)
        out = folder / (Path(name).stem + ".zarr")
        outcome = run_sweep(spec, out, plan_sweep(spec, out, points_per_task=points_per_task))
        return spec, out, outcome

    def done_markers(store: Path) -> list[Path]:
        from fdlab.sweep.store import PARTIAL

        folder = store / "chunk_done" / "c"
        return sorted(p for p in folder.iterdir() if not p.match(PARTIAL)) if folder.is_dir() else []

    return SimpleNamespace(coulomb=SWEEP_COULOMB, arctan=SWEEP_ARCTAN.format, env=checkout_env,
                           serial=serial, done_markers=done_markers)


# ---- simulator (issue 13): the compiled kernels against the pure-Python reference --------


@pytest.fixture
def no_jit(monkeypatch):
    """``no_jit(fn, *args)`` calls ``fn`` with ``FDLAB_NO_JIT=1`` (the pure-Python reference)."""

    def run(fn, *args, **kw):
        monkeypatch.setenv("FDLAB_NO_JIT", "1")
        try:
            return fn(*args, **kw)
        finally:
            monkeypatch.delenv("FDLAB_NO_JIT")

    return run
