"""Exceptions that fdlab raises for a user's mistake, as opposed to a bug.

The CLI turns these into a one-line message and a non-zero exit status instead of a
traceback.
"""


class FdlabError(Exception):
    """Base class of fdlab's own errors."""


class FdlabInputError(FdlabError, ValueError):
    """Bad input: the message names the file, the field, what is wrong and what to do."""


class FdlabConvergenceError(FdlabError, RuntimeError):
    """A numerical procedure did not converge; the message says what was tried."""


class FdlabOutputError(FdlabError, OSError):
    """An output could not be written (full disk, read-only folder, no permission); the
    message names it and says that the previous output was kept."""
