"""Read a record file's bytes once, with their SHA-256 (shared by the readers)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from fdlab.errors import FdlabInputError


def read_source(path: str | os.PathLike) -> tuple[bytes, str]:
    """The bytes of a record file and their SHA-256 (hex); the file is only read.

    The reader parses these same bytes, so the file is read from disk once.
    (Hashing in a background thread while the bytes are parsed was measured with
    ``scripts/bench_ingest.py`` on the shared 2-core machine: no faster, so not done.)

    Raises
    ------
    FdlabInputError
        The file cannot be read.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FdlabInputError(f"{path}: cannot read the file ({exc.strerror})") from None
    return raw, hashlib.sha256(raw).hexdigest()
