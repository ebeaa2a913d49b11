"""The registry of record readers: one table of built-in formats plus entry points.

Every format is one module (for the built-ins, in :mod:`fdlab.io`) that defines

* ``FORMAT``: the format's name (what ``--format`` takes);
* ``EXTENSIONS``: the file extensions that mark a file as this format's record even when
  its content is damaged (then the format's own reader says what is wrong);
  ``CLAIMS_FILES = False`` when a file with such an extension that the manifest does not
  list is not to be taken for a record (CSV: a campaign folder holds ``manifest.csv``);
* ``is_<ident>(path) -> bool``: does the content look like this format; never raises;
* ``read_<ident>(path, ...) -> Record``, where ``<ident>`` is ``FORMAT`` with ``-``
  written ``_`` (``siglab-txt`` -> ``read_siglab_txt``);
* optionally ``OPTIONS``: the keyword arguments of ``read_<ident>`` that ``rig.toml``
  can set (``sample_rate``), ``DESCRIPTION`` (one line for help texts) and ``WRITER``
  (the program whose export a damaged file is asked for again).

A lab adds its own format as a package that declares the module in the entry-point
group ``fdlab.readers`` (``name = "package.module"``; the name is the format's). The
format of a file is sniffed from its content (``is_<ident>``), the formats whose
extensions the file has asked first, as ObsPy does.
"""

from __future__ import annotations

import functools
import importlib
import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from fdlab.errors import FdlabInputError
from fdlab.record import Record

#: the entry-point group through which a package adds a reader
ENTRY_POINT_GROUP = "fdlab.readers"

#: the built-in formats: module of each, in the order a file's content is tried
BUILTIN_MODULES: tuple[str, ...] = (
    "fdlab.io.mat_vos",
    "fdlab.io.siglab_txt",
    "fdlab.io.uff58",
    "fdlab.io.tdms",
    "fdlab.io.csv_table",
)

_log = logging.getLogger("fdlab")


@dataclass(frozen=True)
class Format:
    """One registered format.

    Attributes
    ----------
    name : str
        What ``--format`` takes.
    extensions : tuple of str
        Lower-case extensions (with the dot) that mark a file as this format's record.
    is_format : callable
        ``is_format(path) -> bool``, never raises.
    read : callable
        ``read(path, **options) -> Record``.
    options : tuple of str
        The keyword arguments of ``read`` that ``rig.toml`` can set.
    description : str
        One line for help texts.
    origin : str
        ``fdlab`` or the entry point and distribution it came from.
    writer : str
        The program to export a damaged record from again.
    claims_files : bool
        A file with one of ``extensions`` that the manifest does not list is a record
        file (refused as unlisted) rather than another file (named and ignored).
    """

    name: str
    extensions: tuple[str, ...]
    is_format: Callable[[str | os.PathLike], bool]
    read: Callable[..., Record]
    options: tuple[str, ...] = ()
    description: str = ""
    origin: str = "fdlab"
    writer: str = "the program that wrote it"
    claims_files: bool = True

    def label(self) -> str:
        """``name (.ext, .ext)`` for messages."""
        exts = ", ".join(self.extensions) if self.extensions else "by content"
        return f"{self.name} ({exts})"


def format_from_module(module: ModuleType, name: str | None = None,
                       origin: str = "fdlab") -> Format:
    """The :class:`Format` a reader module defines (see the module docstring).

    Raises
    ------
    ValueError
        The module lacks ``is_<ident>`` or ``read_<ident>``, or its names are not text.
    """
    name = name or getattr(module, "FORMAT", None)
    if not isinstance(name, str) or not name:
        raise ValueError(f"module {module.__name__} defines no FORMAT name")
    ident = name.replace("-", "_")
    is_format = getattr(module, f"is_{ident}", None)
    read = getattr(module, f"read_{ident}", None)
    if not callable(is_format) or not callable(read):
        raise ValueError(f"module {module.__name__} lacks is_{ident}() or read_{ident}()")
    exts = tuple(str(e).lower() for e in getattr(module, "EXTENSIONS", ()))
    options = tuple(str(o) for o in getattr(module, "OPTIONS", ()))
    return Format(name, exts, is_format, read, options,
                  str(getattr(module, "DESCRIPTION", "")), origin,
                  str(getattr(module, "WRITER", Format.writer)),
                  bool(getattr(module, "CLAIMS_FILES", True)))


def _entry_points() -> list[Any]:
    from importlib.metadata import entry_points

    return list(entry_points(group=ENTRY_POINT_GROUP))


@functools.cache
def formats() -> dict[str, Format]:
    """Every registered format by name: the built-in table, then the entry points.

    A reader package that cannot be loaded, or that names a format fdlab has already, is
    left out with a note (logger ``fdlab``) naming it and why; it never stops fdlab.
    Cached; ``formats.cache_clear()`` reads the entry points again.
    """
    out: dict[str, Format] = {}
    for mod in BUILTIN_MODULES:
        f = format_from_module(importlib.import_module(mod))
        out[f.name] = f
    for ep in _entry_points():
        dist = getattr(getattr(ep, "dist", None), "name", None) or "?"
        origin = f"entry point {ep.name} = {ep.value} ({ENTRY_POINT_GROUP}, {dist})"
        if ep.name in out:
            _log.warning("reader %s: format %r is registered already (%s); left out",
                         origin, ep.name, out[ep.name].origin)
            continue
        try:
            obj = ep.load()
            f = obj if isinstance(obj, Format) else format_from_module(obj, ep.name, origin)
        except Exception as exc:  # noqa: BLE001 - a third-party package must not stop fdlab
            _log.warning("reader %s cannot be loaded (%s: %s); left out", origin,
                         type(exc).__name__, exc)
            continue
        out[ep.name] = f
    return out


def names() -> list[str]:
    """The registered format names (for ``--format``)."""
    return list(formats())


def supported() -> str:
    """The formats with their extensions, for messages."""
    return "; ".join(f.label() for f in formats().values())


def content_check(check: Callable[[str | os.PathLike], bool]) -> Callable[[str | os.PathLike], bool]:
    """The ``is_<ident>(path)`` of a reader module from ``check(path)``: by the registry's
    contract a content check never raises, so any exception (an unreadable file, a
    damaged header, a plugin's own bug) reads as "not this format" (False)."""
    @functools.wraps(check)
    def safe(path: str | os.PathLike) -> bool:
        try:
            return bool(check(path))
        except Exception:  # noqa: BLE001 - a check that raises says "not mine"
            return False

    return safe


def file_head(path: str | os.PathLike, size: int) -> bytes:
    """The first ``size`` bytes of the file (what a content check looks at)."""
    with open(path, "rb") as fh:
        return fh.read(size)


def _safe_is(fmt: Format, path: str | os.PathLike) -> bool:
    return content_check(fmt.is_format)(path)


def detect(path: str | os.PathLike) -> Format | None:
    """The format whose content check accepts the file, or None; never raises.

    The formats that claim the file's extension are asked first, then the others in
    registry order.
    """
    ext = Path(path).suffix.lower()
    table = list(formats().values())
    for fmt in sorted(table, key=lambda f: ext not in f.extensions):
        if _safe_is(fmt, path):
            return fmt
    return None


def claimed_by_extension(path: str | os.PathLike) -> Format | None:
    """The first format that claims the file's extension, or None."""
    ext = Path(path).suffix.lower()
    return next((f for f in formats().values() if ext in f.extensions), None)


def is_record_file(path: str | os.PathLike) -> bool:
    """True when a format claims the file by its extension (``claims_files``) or
    recognises its content: a file in a campaign folder that must be listed."""
    fmt = claimed_by_extension(path)
    return (fmt is not None and fmt.claims_files) or detect(path) is not None


def resolve(path: str | os.PathLike, format: str | None = None) -> Format:
    """The format to read ``path`` with: the one named, else the one its content shows,
    else the one its extension claims (whose reader then says what is damaged).

    Raises
    ------
    FdlabInputError
        An unknown format name, or a file that no format recognises; both name the file
        and the formats supported.
    """
    table = formats()
    if format is not None:
        if format not in table:
            raise FdlabInputError(
                f"{path}: unknown format {format!r}; allowed values are {', '.join(table)}"
            )
        return table[format]
    fmt = detect(path) or claimed_by_extension(path)
    if fmt is None:
        ext = Path(path).suffix.lower() or "(none)"
        raise FdlabInputError(
            f"{path}: not a record of any supported format (extension {ext}, content not "
            f"recognised); supported formats: {supported()}; export the record in one of "
            f"them, or install a reader package (entry points {ENTRY_POINT_GROUP})"
        )
    return fmt


def read_record(path: str | os.PathLike, format: str | None = None, **options: Any) -> Record:
    """Read one record with the named format, or the one :func:`resolve` finds.

    ``options`` (from ``rig.toml``, e.g. ``sample_rate``) are passed to the formats that
    declare them in ``OPTIONS`` and not to the others. A parsing error that a reader did
    not name more precisely is refused naming the file (:func:`fdlab.io.guard.guarded`),
    never a traceback.
    """
    from fdlab.io.guard import guarded

    fmt = resolve(path, format)
    kwargs = {k: v for k, v in options.items() if k in fmt.options and v is not None}
    with guarded(path, f"{fmt.name} record", fmt.writer):
        return fmt.read(path, **kwargs)
