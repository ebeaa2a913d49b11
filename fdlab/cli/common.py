"""Pieces shared by the command modules: error reporting, signals and progress bars."""

from __future__ import annotations

import functools
import logging
import os
import signal
import sys

import click

from fdlab.errors import FdlabError


def user_errors(func):
    """Turn fdlab's own errors into a one-line message and exit status 1 (no traceback).

    A failure of the file system to take an output (full disk, read-only folder, no
    permission) that escaped fdlab's writer is reported the same way, as one line.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            out = func(*args, **kwargs)
            atomic = sys.modules.get("fdlab.atomic")  # loaded by the handler if a signal came
            if atomic is not None:
                atomic.raise_if_stopped()  # a Ctrl-C that Python swallowed still stops it
            return out
        except FdlabError as exc:
            from fdlab import atomic

            if atomic.hdf5_broken():
                # HDF5 could not write (full disk): its identifiers still open would fail
                # again, one by one, as Python exits, and may crash it; the temporaries
                # are gone already (finally blocks), so say it once and go
                click.echo(f"Error: {str(exc)}", err=True)
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(1)
            raise click.ClickException(str(exc)) from None
        except (OSError, RuntimeError) as exc:
            from fdlab.atomic import write_error  # (socket, ctypes: only where it is needed)

            if write_error(exc) is None:
                raise
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            raise click.ClickException(f"{where}cannot write: {exc.strerror or exc}; the "
                                       "previous outputs are kept") from None

    return wrapper


class _Terminated(SystemExit):
    """Raised by SIGTERM, so that every ``finally`` (temporary files) runs as on Ctrl-C."""


def _on_signal(signum, frame):  # noqa: ARG001
    """SIGTERM and SIGINT: recorded (where Python swallows the exception, in a weakref
    callback or a ``__del__``, no output is committed all the same:
    :func:`fdlab.atomic.raise_if_stopped`), then raised as on Ctrl-C."""
    from fdlab.atomic import request_stop

    request_stop(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise _Terminated(128 + signum)


def _quiet_swallowed_stop(previous):
    """``sys.unraisablehook`` while a command runs: a stop that Python swallowed (the
    exception of :func:`_on_signal` raised inside a weakref callback or a ``__del__``)
    prints nothing, since it is honoured at the next commit and when the command ends
    (:func:`fdlab.atomic.raise_if_stopped`); anything else goes to ``previous``."""

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, (KeyboardInterrupt, _Terminated)):
            atomic = sys.modules.get("fdlab.atomic")
            if atomic is not None and atomic.stop_requested():
                return
        previous(unraisable)

    return hook


def install_cli_handlers(ctx: click.Context) -> None:
    """SIGTERM unwinds like Ctrl-C (temporaries removed), and neither commits an output
    once it came (:func:`_on_signal`); fdlab's notes go to stderr.

    Both are undone when the command ends, so a Python session that runs the CLI (tests,
    notebooks) keeps its own handlers.
    """
    logger = logging.getLogger("fdlab")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("note: %(message)s"))
    logger.addHandler(handler)
    old_level = logger.level
    if logger.level == logging.NOTSET or logger.level > logging.WARNING:
        logger.setLevel(logging.WARNING)
    previous = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGINT):
            previous[sig] = signal.signal(sig, _on_signal)
    except ValueError:  # not in the main thread
        pass
    old_hook = sys.unraisablehook
    sys.unraisablehook = _quiet_swallowed_stop(old_hook)

    def restore() -> None:
        logger.removeHandler(handler)
        logger.setLevel(old_level)
        for sig, old in previous.items():
            signal.signal(sig, old)
        sys.unraisablehook = old_hook
        atomic = sys.modules.get("fdlab.atomic")
        if atomic is not None:
            atomic.clear_stop_requests()

    ctx.call_on_close(restore)


def progress_bar(length: int, label: str, enabled: bool = True):
    """A click progress bar on stderr, hidden when ``enabled`` is False."""
    return click.progressbar(length=length, label=label, file=sys.stderr, hidden=not enabled,
                             show_pos=True, show_eta=True)


class FormatChoice(click.Choice):
    """``--format``: the formats of the reader registry (:func:`fdlab.io.names`), built-in
    and from entry points, looked up only when the option is used or its help shown
    (scanning the entry points costs start-up time for every command)."""

    def __init__(self) -> None:
        super().__init__((), case_sensitive=True)

    @property
    def choices(self) -> tuple[str, ...]:
        from fdlab.io import names

        return tuple(names())

    @choices.setter
    def choices(self, value) -> None:  # click.Choice.__init__ sets it; the registry rules
        pass
