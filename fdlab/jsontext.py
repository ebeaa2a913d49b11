"""JSON that strict parsers read: NaN and Inf written as ``null``, numpy scalars as numbers.

One encoder for every JSON that fdlab writes (``simulate --json``, ``threshold.json``, the
summary in ``results.h5``): Python's ``json`` writes bare ``NaN`` and ``Infinity``, which
are not JSON (RFC 8259) and which strict parsers (JavaScript, jq, Go) reject.
"""

from __future__ import annotations

import json
import math
from typing import IO, Any

import numpy as np


def jsonable(obj: Any) -> Any:
    """``obj`` with dicts, lists and tuples walked, non-finite floats as None, numpy
    scalars as Python numbers and booleans; anything else as it is."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def dumps(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`jsonable` ``(obj)``; refuses to write NaN or Inf."""
    return json.dumps(jsonable(obj), allow_nan=False, **kwargs)


def dump(obj: Any, fp: IO[str], **kwargs: Any) -> None:
    """``json.dump`` of :func:`jsonable` ``(obj)`` to an open text file, piece by piece
    (no string of the whole document: a long campaign's summary is megabytes); refuses
    to write NaN or Inf."""
    json.dump(jsonable(obj), fp, allow_nan=False, **kwargs)


def nan_for_null(obj: Any) -> Any:
    """The inverse for reading: None (JSON ``null``) as NaN, in dicts and lists, so that
    numbers written as ``null`` format and compare as the NaN they were."""
    if obj is None:
        return math.nan
    if isinstance(obj, dict):
        return {k: nan_for_null(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [nan_for_null(v) for v in obj]
    return obj


__all__ = ["dump", "dumps", "jsonable", "nan_for_null"]
