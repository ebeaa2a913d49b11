"""Readers of record formats, registered in one place (:mod:`fdlab.io.registry`).

``formats()`` maps a format name to a :class:`Format` (its extensions, a content check
``is_format(path) -> bool`` that never raises, and ``read(path, ...) -> Record``): the
built-in table plus the ``fdlab.readers`` entry points. The CLI and the campaign take
their list of formats from here; :func:`read_record` sniffs a file's format from its
content.
"""

from __future__ import annotations

from fdlab.io.registry import (
    ENTRY_POINT_GROUP,
    Format,
    detect,
    formats,
    is_record_file,
    names,
    read_record,
    resolve,
    supported,
)

__all__ = ["ENTRY_POINT_GROUP", "Format", "detect", "formats", "is_record_file", "names",
           "read_record", "resolve", "supported"]
