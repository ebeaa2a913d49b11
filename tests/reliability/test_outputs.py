"""Issue 10, items 1-5 and 10: outputs never lose or mix up data.

Every test here failed before the one output writer (fdlab/atomic.py): the demo deleted
its folder's contents, process replaced its own input and defaulted to the campaign's
name, a failing ingest replaced a good run file, outputs were a mixture after a kill,
files were created 0600, and a full disk or read-only folder gave tracebacks.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from fdlab import atomic
from fdlab.atomic import MARKER, OutputLock
from fdlab.cli import main

#: a tiny campaign: one series, one frequency, 3 levels up and down (6 records, ~1 s)
TINY_SCENE = """
[campaign]
seed = 3
txt_every = 3
[acquisition]
decimation = 40
frame_length = 2560
pretrigger = 64
[sweep]
levels = 3
[[series]]
name = "T"
Fs = 0.5
frequencies_hz = [14]
"""
#: a larger one, so that a subprocess can be caught mid-run (about 10-20 s of work)
SLOW_SCENE = TINY_SCENE.replace("levels = 3", "levels = 40").replace("[14]", "[14, 15, 16]")

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(Path(__file__).resolve().parents[2]), os.environ.get("PYTHONPATH", "")])}


def _cli(*args: str):
    return CliRunner().invoke(main, list(args))


def _digest(path: Path) -> dict[str, str]:
    """SHA-256 of every file below ``path`` (or of the file itself)."""
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    return {str(p.relative_to(path.parent)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in files}


def _one_line_error(result) -> str:
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.output.splitlines() if ln.startswith("Error:")]
    assert len(lines) == 1, result.output
    return lines[0]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A synth campaign, its run file and its processed folder (module scope: ~3 s)."""
    root = tmp_path_factory.mktemp("outputs")
    scene = root / "tiny.toml"
    scene.write_text(TINY_SCENE)
    assert _cli("synth", str(scene), "-o", str(root / "P"), "--no-progress").exit_code == 0
    assert _cli("ingest", str(root / "P"), "-o", str(root / "P.h5"), "--no-progress").exit_code == 0
    return root


def _copy_campaign(tiny: Path, dest: Path) -> Path:
    import shutil

    shutil.copytree(tiny / "P", dest)
    return dest


# ---------------------------------------------------------------- item 1: demo / synth

def test_demo_refuses_a_folder_it_did_not_write(tmp_path, tiny):
    target = tmp_path / "D"
    target.mkdir()
    (target / "campaign").mkdir()
    (target / "campaign" / "mine.txt").write_text("my data")
    (target / "run.h5").write_text("my run")
    before = _digest(target)
    err = _one_line_error(_cli("demo", "-o", str(target), "--scene", str(tiny / "tiny.toml"),
                               "-q"))
    assert "not empty" in err or "not written by" in err
    err = _one_line_error(_cli("demo", "-o", str(target), "--scene", str(tiny / "tiny.toml"),
                               "-q", "--overwrite"))
    assert "not written by `fdlab demo`" in err
    assert _digest(target) == before


def test_demo_overwrite_replaces_only_its_own_files(tmp_path, tiny):
    target = tmp_path / "D"
    scene = str(tiny / "tiny.toml")
    assert _cli("demo", "-o", str(target), "--scene", scene, "-q").exit_code == 0
    (target / "notes.txt").write_text("the user's own file beside the demo")
    again = _cli("demo", "-o", str(target), "--scene", scene, "-q")
    assert "--overwrite" in _one_line_error(again)
    done = _cli("demo", "-o", str(target), "--scene", scene, "-q", "--overwrite")
    assert done.exit_code == 0, done.output
    assert (target / "notes.txt").read_text().startswith("the user's own file")
    assert (target / "run.results" / "records.csv").is_file()


def test_synth_overwrite_replaces_only_a_synth_folder(tmp_path, tiny):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "data.vos").write_text("precious")
    err = _one_line_error(_cli("synth", str(tiny / "tiny.toml"), "-o", str(user), "--overwrite",
                               "--no-progress"))
    assert "not written by `fdlab synth`" in err or "campaign folder" in err
    assert (user / "data.vos").read_text() == "precious"


# ------------------------------------------------------ item 2: inputs and campaign folders

def test_process_never_replaces_its_input(tmp_path, tiny):
    d = tmp_path / "D"
    d.mkdir()
    (d / "results.h5").write_bytes((tiny / "P.h5").read_bytes())
    before = _digest(d)
    err = _one_line_error(_cli("process", str(d / "results.h5"), "-o", str(d), "-q"))
    assert "holds the input" in err
    assert _digest(d) == before


def test_process_default_outdir_never_is_the_campaign(tmp_path, tiny):
    # the campaign P and the run file P.h5 side by side: the old default P/ was the campaign
    camp = _copy_campaign(tiny, tmp_path / "P")
    (tmp_path / "P.h5").write_bytes((tiny / "P.h5").read_bytes())
    before = _digest(camp)
    res = _cli("process", str(tmp_path / "P.h5"), "-q", "--no-plots")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "P.results" / "records.csv").is_file()
    assert _digest(camp) == before


@pytest.mark.parametrize("inside", ["", "sub"])
def test_no_output_inside_a_campaign_folder(tmp_path, tiny, inside):
    camp = _copy_campaign(tiny, tmp_path / "C")
    before = _digest(camp)
    out = camp / inside if inside else camp
    err = _one_line_error(_cli("process", str(tiny / "P.h5"), "-o", str(out), "-q"))
    assert "campaign folder" in err
    err = _one_line_error(_cli("ingest", str(tiny / "P"), "-o", str(out / "x.h5"),
                               "--no-progress"))
    assert "campaign folder" in err
    err = _one_line_error(_cli("curve", "--fr", "0.2:0.8:3", "-o", str(out / "c.csv"),
                               "--no-progress"))
    assert "campaign folder" in err
    assert _digest(camp) == before


# ----------------------------------------------------- item 3: a failing ingest keeps the file

def test_failing_ingest_keeps_the_previous_run_file(tmp_path, tiny):
    camp = _copy_campaign(tiny, tmp_path / "C")
    run = tmp_path / "run.h5"
    assert _cli("ingest", str(camp), "-o", str(run), "--no-progress").exit_code == 0
    good = _digest(run)
    next(camp.glob("*.vos")).unlink()  # one listed file missing: rc 1
    res = _cli("ingest", str(camp), "-o", str(run), "--no-progress")
    assert res.exit_code == 1 and "kept as it was" in res.output and "Traceback" not in res.output
    assert _digest(run) == good
    res = _cli("ingest", str(camp), "-o", str(run), "--no-progress", "--partial")
    assert res.exit_code == 1  # still a refusal, but the file now holds the records that passed
    assert _digest(run) != good
    with __import__("h5py").File(run) as f:
        assert len(f["records"]) == 5


# ------------------------------------------------------------ item 4: one complete set, locks

def test_process_replaces_the_whole_set(tmp_path, tiny):
    out = tmp_path / "out"
    assert _cli("process", str(tiny / "P.h5"), "-o", str(out), "-q").exit_code == 0
    stale = out / "plots" / "ed_OLD_13Hz.png"  # a plot of a series that no longer exists
    stale.write_bytes(b"old")
    assert _cli("process", str(tiny / "P.h5"), "-o", str(out), "-q").exit_code == 0
    assert not stale.exists()
    assert (out / "plots").is_dir() and (out / MARKER).is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporaries, no lock


def test_a_second_writer_is_refused_naming_the_holder(tmp_path, tiny):
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from fdlab.atomic import OutputLock\n"
         f"with OutputLock({str(out)!r}, command='fdlab process held-by-test'):\n"
         "    print('locked', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "locked"
        err = _one_line_error(_cli("process", str(tiny / "P.h5"), "-o", str(out), "-q"))
        assert f"pid {holder.pid}" in err and "held-by-test" in err
        assert not out.exists()
    finally:
        holder.kill()
        holder.wait()
    # the kernel released the dead holder's lock: the next run goes through
    assert _cli("process", str(tiny / "P.h5"), "-o", str(out), "-q", "--no-plots").exit_code == 0


def test_lock_is_exclusive_within_one_process(tmp_path):
    with OutputLock(tmp_path / "x", command="first"):
        with pytest.raises(Exception, match="first"):
            with OutputLock(tmp_path / "x"):
                pass
    with OutputLock(tmp_path / "x"):  # released
        pass


def test_curve_png_name_gives_a_csv_and_a_png(tmp_path):
    res = _cli("curve", "--fr", "0.2:0.8:3", "-o", str(tmp_path / "c.png"), "--no-progress")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "c.csv").read_text().startswith("f_r,")


# ------------------------------------------------------------------- item 5: permissions

@contextlib.contextmanager
def _umask(mask: int):
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_outputs_get_the_umask_permissions(tmp_path, tiny, mask):
    with _umask(mask):
        assert _cli("synth", str(tiny / "tiny.toml"), "-o", str(tmp_path / "c"),
                    "--no-progress").exit_code == 0
        assert _cli("ingest", str(tmp_path / "c"), "-o", str(tmp_path / "run.h5"),
                    "--no-progress").exit_code == 0
        assert _cli("process", str(tmp_path / "run.h5"), "-q").exit_code == 0
        assert _cli("curve", "--fr", "0.2:0.8:3", "-o", str(tmp_path / "cv" / "c.csv"),
                    "--no-progress").exit_code == 0
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    folders = [p for p in tmp_path.rglob("*") if p.is_dir()]
    assert len(files) > 10
    wrong = {str(p): oct(p.stat().st_mode & 0o777) for p in files
             if p.stat().st_mode & 0o777 != 0o666 & ~mask}
    wrong.update({str(p): oct(p.stat().st_mode & 0o777) for p in folders
                  if p.stat().st_mode & 0o777 != 0o777 & ~mask})
    assert not wrong


def _start(args: list[str], cwd: Path, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fdlab", *args], cwd=cwd, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_for(pattern: str, folder: Path, proc: subprocess.Popen, timeout: float = 120) -> Path:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = sorted(folder.glob(pattern))
        if found:
            return found[0]
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError(f"no {pattern} in {folder} after {timeout} s")


@pytest.fixture(scope="module")
def slow(tmp_path_factory):
    """A 240-record campaign, its run file and a first processed folder."""
    root = tmp_path_factory.mktemp("slow")
    (root / "slow.toml").write_text(SLOW_SCENE)
    assert _cli("synth", str(root / "slow.toml"), "-o", str(root / "C"),
                "--no-progress").exit_code == 0
    assert _cli("ingest", str(root / "C"), "-o", str(root / "run.h5"),
                "--no-progress").exit_code == 0
    assert _cli("process", str(root / "run.h5"), "-o", str(root / "out"), "-q",
                "--no-plots").exit_code == 0
    return root


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_mid_ingest_removes_the_temporary_and_keeps_the_file(slow, sig):
    before = _digest(slow / "run.h5")
    proc = _start(["ingest", "C", "-o", "run.h5", "--no-progress"], slow)
    _wait_for(".run.h5.*.tmp", slow, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "Traceback" not in err, err
    assert not list(slow.glob(".run.h5.*"))  # temporary and lock removed
    assert _digest(slow / "run.h5") == before


def test_kill_9_mid_ingest_and_mid_process_then_the_next_run_cleans_up(slow):
    run_before, out_before = _digest(slow / "run.h5"), _digest(slow / "out")
    proc = _start(["ingest", "C", "-o", "run.h5", "--no-progress"], slow)
    left = _wait_for(".run.h5.*.tmp", slow, proc)
    proc.kill()
    proc.wait()
    assert left.exists() and _digest(slow / "run.h5") == run_before
    proc = _start(["process", "run.h5", "-o", "out", "-q", "--no-plots"], slow)
    left_dir = _wait_for(".out.*.tmpdir", slow, proc)
    time.sleep(0.3)  # let it write something into the temporary folder
    proc.kill()
    proc.wait()
    assert left_dir.exists() and _digest(slow / "out") == out_before
    # the next runs find the dead writers' temporaries, remove them and say so
    res = subprocess.run([sys.executable, "-m", "fdlab", "process", "run.h5", "-o", "out", "-q",
                          "--no-plots"], cwd=slow, env=ENV, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"removed {left_dir}" in res.stderr or left_dir.name in res.stderr
    assert not left_dir.exists()
    res = subprocess.run([sys.executable, "-m", "fdlab", "ingest", "C", "-o", "run.h5",
                          "--no-progress"], cwd=slow, env=ENV, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert left.name in res.stderr and not left.exists()


# ------------------------------------------------------ item 10: full disk, read-only folder

@contextlib.contextmanager
def _tmpfs(path: Path, size: str):
    """A small tmpfs at ``path`` (root only); None when it cannot be mounted here."""
    path.mkdir()
    ok = os.geteuid() == 0 and subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
        capture_output=True).returncode == 0
    try:
        yield path if ok else None
    finally:
        if ok:
            subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _limit_file_size(limit: int):
    def preexec():  # a full disk as the kernel's file-size limit: EFBIG instead of ENOSPC
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return preexec


def _run_limited(args: list[str], preexec=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fdlab", *args], env=ENV, capture_output=True,
                          text=True, timeout=300, preexec_fn=preexec)


def _assert_one_line(res: subprocess.CompletedProcess, *words: str) -> None:
    assert res.returncode == 1, (res.returncode, res.stderr[-2000:])  # not -11 (segfault)
    assert "Traceback" not in res.stderr and "Exception ignored" not in res.stderr
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and len(res.stderr.splitlines()) == 1, res.stderr[-2000:]
    for w in words:
        assert w in errors[0], errors[0]


def test_a_full_file_system_is_refused_before_writing(tmp_path, tiny):
    """A real full file system (a tmpfs with room for one run file but not two)."""
    size = (tiny / "P.h5").stat().st_size
    with _tmpfs(tmp_path / "fs", f"{int(size * 1.6)}") as fs:
        if fs is None:  # cannot mount here: the size check is then met in the next test
            fs = tmp_path / "fs"
            pytest.MonkeyPatch().setattr(os, "statvfs", lambda _p: type(
                "S", (), {"f_bavail": size // 2, "f_frsize": 1})())
        (fs / "run.h5").write_bytes((tiny / "P.h5").read_bytes())
        before = _digest(fs / "run.h5")
        res = _cli("ingest", str(tiny / "P"), "-o", str(fs / "run.h5"), "--no-progress")
        err = _one_line_error(res)
        assert "not enough free space" in err and "MB are free" in err
        assert _digest(fs / "run.h5") == before
        assert sorted(p.name for p in fs.iterdir()) == ["run.h5"]  # no temporaries


def test_a_disk_full_while_writing_gives_one_line_and_keeps_the_previous_outputs(tmp_path, tiny):
    """The disk fills up in the middle of an HDF5 write (the kernel's file-size limit:
    EFBIG where a full disk gives ENOSPC; the same code path). HDF5 then fails on every
    identifier still open, which flooded stderr and segfaulted at exit before."""
    run, out = tmp_path / "run.h5", tmp_path / "out"
    run.write_bytes((tiny / "P.h5").read_bytes())
    assert _cli("process", str(run), "-o", str(out), "-q").exit_code == 0
    before = _digest(tmp_path)
    size = run.stat().st_size
    res = _run_limited(["ingest", str(tiny / "P"), "-o", str(run), "--no-progress"],
                       _limit_file_size(size // 3))
    _assert_one_line(res, "cannot write", "kept")
    res = _run_limited(["process", str(run), "-o", str(out), "-q"],
                       _limit_file_size(30_000))
    _assert_one_line(res, f"{out}: cannot write", "kept")
    assert _digest(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "run.h5"]


def test_read_only_folder_gives_one_line(tmp_path, tiny):
    with _tmpfs(tmp_path / "ro", "1m") as fs:
        if fs is not None:
            (fs / "out").mkdir()
            subprocess.run(["mount", "-o", "remount,ro", str(fs)], check=True)
            targets = [fs / "out" / "run.h5", fs / "out" / "res"]
        if fs is None:  # no mount here: the same error injected where the writer opens files
            pytest.MonkeyPatch().setattr(atomic.os, "open", _raise(30))
            targets = [tmp_path / "run.h5", tmp_path / "res"]
        res = _cli("ingest", str(tiny / "P"), "-o", str(targets[0]), "--no-progress")
        assert "read-only" in _one_line_error(res)
        res = _cli("process", str(tiny / "P.h5"), "-o", str(targets[1]), "-q")
        assert "read-only" in _one_line_error(res)


def _raise(code: int):
    def fail(*_a, **_k):
        raise OSError(code, os.strerror(code))
    return fail


def test_injected_enospc_in_the_writer_keeps_the_previous_set(tmp_path, tiny, monkeypatch):
    out = tmp_path / "out"
    assert _cli("process", str(tiny / "P.h5"), "-o", str(out), "-q", "--no-plots").exit_code == 0
    before = _digest(out)
    real = atomic._swap_in

    def full(new, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic, "_swap_in", full)
    err = _one_line_error(_cli("process", str(tiny / "P.h5"), "-o", str(out), "-q"))
    assert "no space left" in err and "kept" in err
    monkeypatch.setattr(atomic, "_swap_in", real)
    assert _digest(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.fixture
def stop_asked():
    """A stop requested by a signal whose exception Python swallowed (raised inside a
    weakref callback or a ``__del__``: measured on h5py's object registry mid-ingest)."""
    from fdlab import atomic

    atomic.request_stop(signal.SIGINT)
    yield
    atomic.clear_stop_requests()


def test_a_swallowed_interrupt_commits_no_output(tmp_path, stop_asked):
    from fdlab.atomic import atomic_path, file_set, output_folder

    old = tmp_path / "old.txt"
    old.write_text("previous")
    with pytest.raises(KeyboardInterrupt), atomic_path(old) as tmp:
        tmp.write_text("new")
    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    with pytest.raises(KeyboardInterrupt), file_set([a, b]) as (ta, tb):
        ta.write_text("a")
        tb.write_text("b")
    folder = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt), output_folder(folder, "test") as tmp:
        (tmp / "x.txt").write_text("x")
    # nothing committed, nothing left behind, the previous file as it was
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.txt"]
    assert old.read_text() == "previous"


def test_a_swallowed_interrupt_stops_a_command_with_no_output(stop_asked):
    # ``simulate`` writes nothing: the command still ends as interrupted, not with 0
    res = _cli("simulate", "--fr", "0.45")
    assert res.exit_code != 0 and isinstance(res.exception, (KeyboardInterrupt, SystemExit))


def test_a_swallowed_stop_prints_no_traceback(capsys):
    """Python reports an exception it swallows (a signal's KeyboardInterrupt raised in a
    weakref callback, as in h5py's registry mid-ingest) through ``sys.unraisablehook``
    with a traceback; once a stop was asked for, the command line's hook keeps it quiet
    (the stop is honoured at the next commit), and passes everything else on."""
    import sys
    import weakref

    from fdlab import atomic
    from fdlab.cli.common import _quiet_swallowed_stop

    class Thing:
        pass

    def interrupted(_ref):
        raise KeyboardInterrupt

    def swallow(exc_callback) -> None:
        thing = Thing()
        ref = weakref.ref(thing, exc_callback)  # noqa: F841  (the callback runs at the del)
        del thing

    seen = []
    old = sys.unraisablehook
    sys.unraisablehook = _quiet_swallowed_stop(lambda u: seen.append(type(u.exc_value)))
    try:
        atomic.request_stop(signal.SIGINT)
        swallow(interrupted)
        assert seen == []  # the requested stop: quiet
        atomic.clear_stop_requests()
        swallow(interrupted)
        assert seen == [KeyboardInterrupt]  # no stop asked for: reported as before

        def failing(_ref):
            raise ValueError("a real fault")

        atomic.request_stop(signal.SIGINT)
        swallow(failing)
        assert seen == [KeyboardInterrupt, ValueError]  # other faults are never hidden
    finally:
        atomic.clear_stop_requests()
        sys.unraisablehook = old
    assert "Traceback" not in capsys.readouterr().err
