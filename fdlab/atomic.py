"""The one writer of fdlab's outputs: atomic, with the umask's permissions, never over
an input, never into a campaign folder, never leaving a mixed set behind.

Every file and folder fdlab creates goes through this module:

* :func:`atomic_path` - one file: written under a temporary name beside the target
  (``.NAME.PID-XXXX.tmp``), given the permissions the umask gives (``mkstemp`` alone
  would leave 0600), then renamed over the target. An exception, Ctrl-C or SIGTERM
  removes the temporary file and leaves the target as it was.
* :func:`output_folder` - a whole set of outputs (``process``, ``synth``): written into a
  temporary folder beside the target, then swapped in by an atomic exchange of the two
  folders (``renameat2(RENAME_EXCHANGE)``; two renames where the kernel lacks it), so the
  target always holds one complete set, never a mixture of two runs. A folder is only
  replaced when a marker file shows that the same fdlab command wrote it.
* :func:`file_set` - several files side by side that belong together (``curve``: the
  CSV and its PNG): all written first, then renamed in one go.
* :class:`OutputLock` - an advisory lock (``flock``) beside the target, so that two
  processes never write the same output at once; the second one is told who holds it.
  The kernel drops the lock when its holder dies, so a kill -9 leaves no stale lock.
* :func:`check_target` - refuses an output that is one of the command's inputs, holds one
  of them, or lies inside a campaign folder (fdlab never writes into one).

A temporary file or folder left by a kill -9 carries the PID of its writer; the next run
that writes the same target removes it when that process is gone, and says so on the
``fdlab`` logger. Errors of the file system (a full disk, a read-only folder, no
permission) become one :class:`fdlab.errors.FdlabOutputError` line that names what could
not be written and says that the previous output was kept.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import logging
import os
import re
import secrets
import shutil
import signal
import socket
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from fdlab.errors import FdlabInputError, FdlabOutputError

log = logging.getLogger("fdlab")

#: the marker file inside an output folder: which fdlab command wrote it. A folder is
#: replaced only when its marker names the same command (or when it is empty).
MARKER = ".fdlab-output.json"
#: a folder holding either of these is a campaign folder: fdlab writes nothing inside it
CAMPAIGN_FILES = ("rig.toml", "manifest.csv")

#: Signals that asked this process to stop (recorded by the command line's handlers,
#: :func:`request_stop`). The exception a signal handler raises can be swallowed where it
#: lands: raised inside a weakref callback or a ``__del__`` (h5py's object registry, during
#: ``fdlab ingest``), Python prints "Exception ignored" and carries on. So no output is
#: committed once a stop was asked for (:func:`raise_if_stopped` before every rename).
_stop_requests: list[int] = []


def request_stop(signum: int) -> None:
    """Record that signal ``signum`` asked this process to stop."""
    _stop_requests.append(int(signum))


def stop_requested() -> bool:
    """Whether a signal asked this process to stop (:func:`request_stop`)."""
    return bool(_stop_requests)


def clear_stop_requests() -> None:
    """Forget the recorded signals (a command that ended, in a process that goes on)."""
    _stop_requests.clear()


def raise_if_stopped() -> None:
    """Raise the stop a signal asked for, if one did: KeyboardInterrupt for SIGINT,
    SystemExit(128 + signum) otherwise (as the handlers do)."""
    if _stop_requests:
        signum = _stop_requests[-1]
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + signum)


_TMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)-[0-9a-f]{8}\.(?P<kind>tmp|tmpdir|old)$")


# --------------------------------------------------------------------------- modes

def _umask() -> int:
    # os.umask can only be read by setting it; set it straight back (process-wide, but
    # fdlab starts no threads that create files while this runs)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Permissions of a new file under the current umask (0644 under 022)."""
    return 0o666 & ~_umask()


def dir_mode() -> int:
    """Permissions of a new folder under the current umask (0755 under 022)."""
    return 0o777 & ~_umask()


# --------------------------------------------------------------------------- errors

_WRITE_ERRNOS = {errno.ENOSPC: "no space left on the device",
                 errno.EDQUOT: "disk quota exceeded",
                 errno.EFBIG: "file too large for the file system or the size limit",
                 errno.EROFS: "the file system is read-only",
                 errno.EACCES: "permission denied",
                 errno.EPERM: "operation not permitted",
                 errno.EIO: "input/output error"}
_H5_ERRNO = re.compile(r"errno = (\d+)")


def write_error(exc: BaseException) -> int | None:
    """The errno of ``exc`` when it is a failure to write (None otherwise). h5py's
    errors carry it only in their message (``errno = 28``), as an OSError or, when the
    file is closed, a RuntimeError."""
    if not isinstance(exc, (OSError, RuntimeError)):
        return None
    code = getattr(exc, "errno", None)
    if code is None:
        m = _H5_ERRNO.search(str(exc))
        code = int(m.group(1)) if m else None
        if code is None and "write failed" in str(exc).lower():
            code = errno.EIO
    return code if code in _WRITE_ERRNOS else None


#: the errno of each HDF5 write failure seen inside :func:`atomic_path`. Once there is
#: one, HDF5's state is unreliable (closing the identifiers still open fails again for
#: each, and can segfault at exit), so the CLI ends the process at once after its
#: one-line message (cli.common.user_errors), once every temporary has been removed
_hdf5_failure: list[int] = []


def hdf5_broken() -> bool:
    """True once HDF5 failed to write a file in this process (see above)."""
    return bool(_hdf5_failure)


def _watch_hdf5(unraisable) -> bool:
    """True (and remembered) for an h5py error that HDF5 raised while flushing on dealloc:
    h5py can only print these, and the write would go on as if nothing happened."""
    text = str(getattr(unraisable, "exc_value", ""))
    if "write failed" not in text and "errno = " not in text:
        return False
    m = _H5_ERRNO.search(text)
    _hdf5_failure.append(int(m.group(1)) if m else errno.EIO)
    return True


@contextlib.contextmanager
def _hdf5_watch() -> Iterator[None]:
    previous, previous_except = sys.unraisablehook, sys.excepthook

    def hook(unraisable) -> None:
        if not _watch_hdf5(unraisable):
            previous(unraisable)

    def excepthook(kind, value, tb) -> None:  # Cython prints dealloc errors through it too
        if not _watch_hdf5(type("U", (), {"exc_value": value})):
            previous_except(kind, value, tb)

    sys.unraisablehook, sys.excepthook = hook, excepthook
    try:
        yield
    finally:
        # after a failure the hooks stay: the identifiers of the broken file are freed
        # later, with the frames of the exception, and would each print the same error
        if not _hdf5_failure:
            sys.unraisablehook, sys.excepthook = previous, previous_except


def check_write_failures(target: str | os.PathLike) -> None:
    """Raise the one-line error when HDF5 failed to write below ``target`` (long writers
    call this between records, so a full disk stops them at once)."""
    if _hdf5_failure:
        raise _output_error(Path(target), _hdf5_failure[0], Path(target).exists())


def _output_error(target: Path, code: int, kept: bool) -> FdlabOutputError:
    what = _WRITE_ERRNOS.get(code, os.strerror(code))
    tail = ("; the previous output there is kept" if kept else "; nothing was written")
    err = FdlabOutputError(f"{target}: cannot write: {what} ({errno.errorcode.get(code, code)})"
                           f"{tail}; free space or choose another -o")
    err.code = code
    return err


@contextlib.contextmanager
def _as_output_errors(target: Path) -> Iterator[None]:
    """Turn a failure to write below ``target`` into one FdlabOutputError line."""
    try:
        yield
    except FdlabOutputError:
        raise
    except (OSError, RuntimeError) as exc:
        code = write_error(exc)
        if code is None:
            if not _hdf5_failure:
                raise
            code = _hdf5_failure[0]
        elif getattr(exc, "errno", None) is None or isinstance(exc, RuntimeError):
            _hdf5_failure.append(code)  # HDF5's own error: its state is now unreliable
        raise _output_error(target, code, target.exists()) from None


# --------------------------------------------------------------------------- temporaries

def _tmp_name(target: Path, kind: str) -> str:
    return f".{target.name}.{os.getpid()}-{secrets.token_hex(4)}.{kind}"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


#: the temporary output folders this process made (output_folder): nothing stale can be
#: in them, and synth writes hundreds of records into one, so listing it for each record
#: would cost O(n^2)
_fresh: set[Path] = set()


def clean_stale(target: str | os.PathLike) -> list[Path]:
    """Remove the temporaries that a killed writer of ``target`` left beside it.

    Only names of fdlab's own pattern (``.NAME.PID-XXXXXXXX.tmp|tmpdir|old``) whose PID
    is no longer running are touched; each removal is logged. A left-over ``.old`` folder
    (a swap interrupted between its two renames) is put back when the target is missing.
    The temporary output folders of this process are skipped (nothing stale in them).
    """
    target = Path(target)
    removed: list[Path] = []
    if target.parent in _fresh:
        return removed
    try:
        entries = list(target.parent.iterdir())
    except OSError:
        return removed
    for p in entries:
        m = _TMP_RE.match(p.name)
        if not m or m.group("name") != target.name or _alive(int(m.group("pid"))):
            continue
        try:
            if m.group("kind") == "old" and not target.exists():
                os.rename(p, target)
                log.warning("restored %s from %s (a swap was interrupted)", target, p.name)
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        except OSError as exc:
            log.warning("could not remove the stale temporary %s: %s", p, exc)
            continue
        log.warning("removed %s, left by an interrupted fdlab run (pid %s)", p,
                    m.group("pid"))
        removed.append(p)
    return removed


def check_free_space(target: str | os.PathLike, needed: int, what: str = "output") -> None:
    """Refuse at once, before any work, when the file system of ``target`` has less than
    ``needed`` bytes free (an estimate: a full disk is still caught while writing)."""
    target = Path(target)
    try:
        st = os.statvfs(target.parent if target.parent.exists() else Path.cwd())
    except OSError:
        return
    free = st.f_bavail * st.f_frsize
    if free < needed:
        raise FdlabOutputError(f"{target}: not enough free space for the {what}: it needs about "
                               f"{needed / 1e6:.1f} MB and {free / 1e6:.1f} MB are free; "
                               "nothing was written; free space or choose another -o")


def _mkdir_parent(target: Path) -> None:
    with _as_output_errors(target):
        target.parent.mkdir(parents=True, exist_ok=True)


# --------------------------------------------------------------------------- targets

def is_campaign_folder(path: str | os.PathLike) -> bool:
    """True when ``path`` holds a ``rig.toml`` or a ``manifest.csv``."""
    path = Path(path)
    return any((path / name).is_file() for name in CAMPAIGN_FILES)


def _campaign_above(path: Path) -> Path | None:
    """The nearest folder at or above ``path`` that is a campaign folder."""
    p = path.resolve()
    for folder in (p, *p.parents):
        if folder.is_dir() and is_campaign_folder(folder):
            return folder
    return None


def check_target(target: str | os.PathLike, inputs: Iterable[str | os.PathLike] = (),
                 *, what: str = "output", is_dir: bool = False) -> Path:
    """Refuse ``target`` when writing it could harm an input or a campaign folder.

    Refused: ``target`` is (the same file as) one of ``inputs``; ``target`` is a folder
    (``is_dir``) that holds one of the inputs, which replacing it would delete; or
    ``target`` lies inside a campaign folder (a folder with ``rig.toml`` or
    ``manifest.csv``), which fdlab only ever reads. Whether an existing folder
    ``target`` itself may be replaced is :func:`check_replaceable`'s question.
    """
    target = Path(target)
    resolved = target.resolve()
    for inp in inputs:
        inp_r = Path(inp).resolve()
        same = inp_r == resolved
        if not same and target.exists() and Path(inp).exists():
            with contextlib.suppress(OSError):
                same = os.path.samefile(inp, target)
        if same:
            raise FdlabInputError(f"{target}: the {what} would replace the input {inp}; "
                                  "choose another -o")
        if is_dir and resolved in inp_r.parents:
            raise FdlabInputError(f"{target}: the {what} folder holds the input {inp}, which "
                                  "replacing the folder would delete; choose another -o")
    camp = _campaign_above(target.parent)
    if camp is not None:
        raise FdlabInputError(f"{target}: lies inside the campaign folder {camp} (it holds "
                              f"{' or '.join(CAMPAIGN_FILES)}), which fdlab never writes to; "
                              "choose an -o outside it")
    return target


# --------------------------------------------------------------------------- lock

class OutputLock:
    """An exclusive advisory lock on ``target`` (a file ``.NAME.lock`` beside it).

    Raises FdlabInputError naming the holder (pid, host, command, start time) when
    another process holds it. Released on exit; the kernel releases it when the holder
    dies, so no stale lock survives a kill -9.
    """

    def __init__(self, target: str | os.PathLike, command: str = "") -> None:
        self.target = Path(target)
        self.path = self.target.parent / f".{self.target.name}.lock"
        self.command = command or " ".join(["fdlab", *sys.argv[1:]])[:200]
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        import fcntl

        _mkdir_parent(self.target)
        for _ in range(5):
            with _as_output_errors(self.path):
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, file_mode())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = self._holder(fd)
                os.close(fd)
                raise FdlabInputError(f"{self.target}: is being written by another fdlab "
                                      f"process ({holder}); wait for it to finish or choose "
                                      "another -o") from None
            # the file may have been unlinked by the previous holder after we opened it
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._fd = fd
                info = json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                   "command": self.command,
                                   "since": time.strftime("%Y-%m-%d %H:%M:%S")})
                os.ftruncate(fd, 0)
                os.write(fd, info.encode())
                return self
            os.close(fd)
        raise FdlabInputError(f"{self.target}: could not take the lock {self.path}")

    @staticmethod
    def _holder(fd: int) -> str:
        try:
            info = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
            return (f"pid {info.get('pid')} on {info.get('host')}: {info.get('command')!r}, "
                    f"since {info.get('since')}")
        except (OSError, ValueError):
            return "holder unknown"

    def __exit__(self, *exc_info) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.path)
            os.close(self._fd)
            self._fd = None


# --------------------------------------------------------------------------- files

@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, commit=None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it to ``path``.

    The file gets the umask's permissions. On an exception (Ctrl-C and SIGTERM
    included) the temporary file is removed and ``path`` is left as it was. ``commit``,
    a callable, may veto the rename after the body ran (then the temporary is dropped
    and ``path`` left as it was). A full disk or a read-only folder raises one
    :class:`~fdlab.errors.FdlabOutputError` line.
    """
    path = Path(path)
    _mkdir_parent(path)
    clean_stale(path)
    tmp_path = path.parent / _tmp_name(path, "tmp")
    try:
        with _as_output_errors(path), _hdf5_watch():
            fd = os.open(tmp_path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o600)
            os.fchmod(fd, file_mode())
            os.close(fd)
            yield tmp_path
            check_write_failures(path)
            if commit is None or commit():
                raise_if_stopped()
                os.replace(tmp_path, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()


def write_text_atomic(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)
    return Path(path)


@contextlib.contextmanager
def file_set(paths: Sequence[str | os.PathLike]) -> Iterator[list[Path]]:
    """Temporary paths for files that belong together; all renamed once all are written.

    The names must differ. On any failure none of the targets is touched.
    """
    targets = [Path(p) for p in paths]
    if len({t.resolve() for t in targets}) != len(targets):
        raise FdlabInputError(f"{targets[0]}: two outputs would have the same name "
                              f"({', '.join(map(str, targets))}); choose another -o")
    with contextlib.ExitStack() as stack:
        tmps = [stack.enter_context(atomic_path(t, commit=lambda: False)) for t in targets]
        yield tmps
        raise_if_stopped()
        for t, tmp in zip(targets, tmps, strict=True):
            with _as_output_errors(t):
                os.replace(tmp, t)


# --------------------------------------------------------------------------- folders

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def read_marker(folder: str | os.PathLike) -> dict | None:
    """The marker of an output folder (None when there is none or it is unreadable)."""
    try:
        doc = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def check_replaceable(target: str | os.PathLike, writer: str, *, flag: str | None = None,
                      overwrite: bool = True) -> None:
    """Refuse to replace the folder ``target`` unless ``writer`` wrote it.

    A missing or empty folder is always fine. A non-empty one must carry the marker of
    ``writer`` (e.g. ``fdlab process``); with ``flag`` (e.g. ``--overwrite``) it must
    also have been asked for (``overwrite``).
    """
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise FdlabInputError(f"{target}: exists and is not a folder; choose another -o")
    try:
        empty = not target.is_dir() or not any(target.iterdir())
    except OSError as exc:
        raise FdlabInputError(f"{target}: cannot list the folder ({exc.strerror}); choose "
                              "another -o") from None
    if empty:
        return
    marker = read_marker(target)
    by = None if marker is None else marker.get("written_by")
    if by != writer and is_campaign_folder(target):
        raise FdlabInputError(f"{target}: is a campaign folder (it holds "
                              f"{' or '.join(CAMPAIGN_FILES)}), which only `fdlab synth` "
                              "replaces, and only its own; choose another -o")
    if by != writer:
        raise FdlabInputError(f"{target}: folder exists, is not empty and was not written by "
                              f"`{writer}`; fdlab replaces only its own output folders: "
                              "choose another -o")
    if flag is not None and not overwrite:
        raise FdlabInputError(f"{target}: folder exists (written by `{writer}`); pass {flag} "
                              "to replace it, or choose another -o")


@contextlib.contextmanager
def output_folder(target: str | os.PathLike, writer: str, *, inputs: Iterable = (),
                  flag: str | None = None, overwrite: bool = True,
                  info: dict | None = None, lock: bool = True) -> Iterator[Path]:
    """Yield a temporary folder beside ``target``; on success swap it in whole.

    Parameters
    ----------
    target : path
        The output folder. Refused when it is an input or holds one, lies in a campaign
        folder, or exists non-empty without the marker of ``writer``.
    writer : str
        The command that writes it (``"fdlab process"``), recorded in the marker.
    inputs : iterable of paths
        The command's inputs, never replaced or deleted.
    flag, overwrite : str, bool
        When ``flag`` is given, an existing folder is replaced only with ``overwrite``.
    info : dict, optional
        More provenance for the marker.
    lock : bool
        Take the :class:`OutputLock` of ``target`` (False when the caller holds it).

    Notes
    -----
    The lock is held from before the checks until the swap is done, so a second
    process writing the same folder is refused, naming the holder. The old folder is
    removed after the swap; on any failure the temporary folder is removed and
    ``target`` is untouched.
    """
    target = Path(target)
    inputs = list(inputs)
    check_target(target, inputs, is_dir=True)
    _mkdir_parent(target)
    with OutputLock(target) if lock else contextlib.nullcontext():
        check_replaceable(target, writer, flag=flag, overwrite=overwrite)
        clean_stale(target)
        tmp = target.parent / _tmp_name(target, "tmpdir")
        try:
            with _as_output_errors(target):
                os.mkdir(tmp, 0o700)
                os.chmod(tmp, dir_mode())
            _fresh.add(tmp)
            try:
                yield tmp
            except FdlabOutputError as exc:  # name the output folder, not the temporary
                raise _output_error(target, getattr(exc, "code", errno.EIO),
                                    target.exists()) from None
            from fdlab import __version__

            # no time stamp and no paths: same inputs, same bytes (synth's promise); the
            # provenance proper is in the outputs themselves
            doc = {"written_by": writer, "fdlab_version": __version__, **(info or {})}
            with _as_output_errors(target):
                fd = os.open(tmp / MARKER, os.O_WRONLY | os.O_CREAT | os.O_EXCL, file_mode())
                with os.fdopen(fd, "w", encoding="utf-8") as fh:
                    json.dump(doc, fh, indent=1)
                raise_if_stopped()
                _swap_in(tmp, target)
        finally:
            _fresh.discard(tmp)
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)


def _swap_in(new: Path, target: Path) -> None:
    """Put the folder ``new`` at ``target``; the old ``target`` (if any) is removed."""
    if not target.exists():
        os.rename(new, target)
        return
    if _exchange(new, target):
        shutil.rmtree(new, ignore_errors=True)  # ``new`` now holds the old folder
        return
    old = target.parent / _tmp_name(target, "old")
    os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


__all__ = [
    "CAMPAIGN_FILES", "MARKER", "OutputLock", "atomic_path", "check_replaceable",
    "check_free_space", "check_target", "check_write_failures", "clean_stale", "hdf5_broken", "dir_mode", "file_mode", "file_set", "is_campaign_folder",
    "output_folder", "read_marker", "write_error", "write_text_atomic",
]
