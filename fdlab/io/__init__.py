"""Readers of the rig's record formats, registered in one place.

``FORMATS`` maps a format name to a :class:`Format` with its file extensions, a check
``is_format(path) -> bool`` that never raises, and ``read(path) -> Record``. The CLI
and the campaign take their list of formats and extensions from here.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from fdlab.errors import FdlabInputError
from fdlab.io import mat_vos, siglab_txt
from fdlab.io.guard import guarded
from fdlab.record import Record


class Format(NamedTuple):
    name: str
    extensions: tuple[str, ...]
    is_format: Callable[[str | os.PathLike], bool]
    read: Callable[[str | os.PathLike], Record]


FORMATS: dict[str, Format] = {
    mat_vos.FORMAT: Format(mat_vos.FORMAT, mat_vos.EXTENSIONS, mat_vos.is_vos, mat_vos.read_vos),
    siglab_txt.FORMAT: Format(siglab_txt.FORMAT, siglab_txt.EXTENSIONS,
                              siglab_txt.is_siglab_txt, siglab_txt.read_siglab_txt),
}

#: lower-case extension -> format name
EXTENSIONS: dict[str, str] = {ext: f.name for f in FORMATS.values() for ext in f.extensions}


def format_for(path: str | os.PathLike) -> Format:
    """The format a record file is read with, chosen by its extension."""
    ext = Path(path).suffix.lower()
    if ext not in EXTENSIONS:
        raise FdlabInputError(
            f"{path}: unknown record format {ext!r}; supported extensions are "
            f"{', '.join(EXTENSIONS)} (formats {', '.join(FORMATS)})"
        )
    return FORMATS[EXTENSIONS[ext]]


def read_record(path: str | os.PathLike, format: str | None = None) -> Record:
    """Read one record with the named format, or the one its extension selects.

    A file whose content is not of the format selected by its extension is refused
    with the file name (it is not guessed from the content). A parsing error that a
    reader did not name more precisely is still refused naming the file
    (:func:`fdlab.io.guard.guarded`), never a traceback.
    """
    if format is not None:
        if format not in FORMATS:
            raise FdlabInputError(
                f"{path}: unknown format {format!r}; allowed values are {', '.join(FORMATS)}"
            )
        reader = FORMATS[format]
    else:
        reader = format_for(path)
    with guarded(path, f"{reader.name} record"):
        return reader.read(path)
