"""Reading TOML files (scenes, rig.toml) with one-line errors that name the file."""

from __future__ import annotations

import sys
from pathlib import Path

from fdlab.errors import FdlabInputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def parse_toml(text: str, path: str | Path) -> dict:
    """Parse TOML ``text`` read from ``path``; a syntax error names the file."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FdlabInputError(f"{path}: not valid TOML ({exc})") from None


def read_toml(path: str | Path, what: str = "file") -> dict:
    """Read and parse a TOML file; a missing or unreadable file names ``what`` it is."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FdlabInputError(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FdlabInputError(f"{path}: cannot read the {what} ({exc})") from None
    return parse_toml(text, path)
