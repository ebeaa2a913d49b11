"""Turn a malformed record's parsing errors into one-line :class:`FdlabInputError`.

A reader parses numbers and text that come from a file; when a field has the wrong
type or shape, numpy and the standard library raise ``ValueError``, ``TypeError``,
``IndexError``, ``KeyError``, ``AttributeError`` or ``OverflowError``. Inside
:func:`guarded` those become an :class:`~fdlab.errors.FdlabInputError` that names the
file and the field, so one bad record is refused and the rest of an ingest goes on.
Everything else (``MemoryError``, ``OSError``, ``RuntimeError``, a ``NameError`` from a
bug in fdlab) passes through unchanged: it is not the user's mistake.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from fdlab.errors import FdlabInputError

#: the exceptions that parsing a malformed value raises
PARSE_ERRORS = (ValueError, TypeError, IndexError, KeyError, AttributeError, OverflowError)


@contextmanager
def guarded(path: str | os.PathLike, field: str, writer: str = "SigLab") -> Iterator[None]:
    """Re-raise a parsing error inside the block as ``FdlabInputError`` naming ``path``
    and ``field``; an ``FdlabInputError`` raised inside passes unchanged. ``writer`` is
    the program the message suggests exporting the record from again."""
    try:
        yield
    except FdlabInputError:
        raise
    except PARSE_ERRORS as exc:
        detail = " ".join(str(exc).split())[:120]
        raise FdlabInputError(
            f"{path}: {field}: malformed ({type(exc).__name__}: {detail}); the record is "
            f"damaged or was not written by {writer} - export it again"
        ) from None


def describe(value: object) -> str:
    """A short description of a value read from a file, for error messages."""
    if hasattr(value, "nnz"):
        return "a sparse matrix"
    if hasattr(value, "_fieldnames"):
        return "a struct"
    if isinstance(value, str):
        text = value if len(value) <= 30 else value[:27] + "..."
        return f"the text {text!r}"
    shape = getattr(value, "shape", None)
    dtype = getattr(value, "dtype", None)
    if dtype is not None:
        kind = {"U": "text", "S": "text", "O": "a cell array", "c": "complex numbers",
                "V": "a struct array"}.get(dtype.kind, str(dtype))
        return f"{kind} of shape {shape}"
    return type(value).__name__
