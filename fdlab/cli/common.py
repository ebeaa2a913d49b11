"""Pieces shared by the command modules: error reporting and progress bars."""

from __future__ import annotations

import functools
import sys

import click

from fdlab.errors import FdlabError


def user_errors(func):
    """Turn fdlab's own errors into a one-line message and exit status 1 (no traceback)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except FdlabError as exc:
            raise click.ClickException(str(exc)) from None

    return wrapper


def progress_bar(length: int, label: str, enabled: bool = True):
    """A click progress bar on stderr, hidden when ``enabled`` is False."""
    return click.progressbar(length=length, label=label, file=sys.stderr, hidden=not enabled,
                             show_pos=True, show_eta=True)
