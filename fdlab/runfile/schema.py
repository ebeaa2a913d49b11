"""The run-file schema (``raw_data_schema/run_file.schema.json``) and HDF5 -> JSON description.

The schema is JSON Schema (draft 2020-12) of a JSON *description* of the HDF5 file:
every group is ``{"attrs", "datasets", "groups"}``, every dataset is
``{"dtype", "shape", "attrs"}``. The canonical file is ``fdlab/data/run_file.schema.json``
(package data); ``raw_data_schema/run_file.schema.json`` is a symlink to it. The writer
and the validator both load it from here.
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources
from typing import Any

import h5py
import numpy as np

SCHEMA_RESOURCE = "run_file.schema.json"


@functools.cache
def load_schema() -> dict[str, Any]:
    """The run-file JSON Schema, from the package data."""
    text = resources.files("fdlab").joinpath("data", SCHEMA_RESOURCE).read_text("utf-8")
    return json.loads(text)


def format_version() -> str:
    """The format version the schema fixes (``format_version`` root attribute)."""
    return load_schema()["properties"]["attrs"]["properties"]["format_version"]["const"]


def attr_value(v: Any) -> Any:
    """An attribute value as it appears in the JSON description (NaN -> None).

    A compound (struct) attribute appears as an object of its fields.
    """
    kind = type(v)
    if kind is str or kind is int:  # the common cases first: the writer describes every
        return v                    # attribute it writes, tens of thousands per file
    if kind is float:
        return None if math.isnan(v) else v
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, dict):
        return {k: attr_value(x) for k, x in v.items()}
    if isinstance(v, np.void) and v.dtype.names:
        return {k: attr_value(v[k]) for k in v.dtype.names}
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray):
        return [attr_value(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and math.isnan(v):
        return None
    if isinstance(v, list):
        return [attr_value(x) for x in v]
    return v


def merged_fields(attrs: dict) -> dict:
    """Attributes with the fields of compound attributes (dict values) merged in.

    The run file's field names are unique within a group or dataset, compound fields
    included, so nothing is overwritten.
    """
    out = {k: v for k, v in attrs.items() if not isinstance(v, dict)}
    for v in attrs.values():
        if isinstance(v, dict):
            out.update(v)
    return out


def _dtype_name(ds: h5py.Dataset) -> str:
    return "string" if h5py.check_string_dtype(ds.dtype) is not None else str(ds.dtype)


#: what reading a damaged or hand-edited HDF5 file raises through h5py (besides
#: FdlabInputError): missing objects (KeyError), unreadable or truncated data (OSError),
#: unconvertible types (TypeError, ValueError), link loops (RuntimeError)
H5_READ_ERRORS = (KeyError, OSError, TypeError, ValueError, RuntimeError, IndexError,
                  AttributeError, MemoryError)


def _attrs(obj, where: str, problems: list[str] | None) -> dict[str, Any]:
    out = {}
    try:
        names = list(obj.attrs)
    except H5_READ_ERRORS as exc:
        _problem(problems, where, f"attributes cannot be read ({exc})")
        return out
    for k in names:
        try:
            out[k] = attr_value(obj.attrs[k])
        except H5_READ_ERRORS as exc:
            _problem(problems, where, f"attribute {k!r} cannot be read ({exc})")
    return out


def _problem(problems: list[str] | None, where: str, what: str) -> None:
    if problems is None:
        raise ValueError(f"{where}: {what}")
    problems.append(f"{where}: {what}")


def describe(obj: h5py.Group, problems: list[str] | None = None,
             where: str = "") -> dict[str, Any]:
    """JSON-able description of an HDF5 group (recursively), without sample data.

    Links are not followed: a soft or external link (a run file holds none; a loop of
    them would never end) and an object that cannot be read are left out and appended
    to ``problems`` as one line each (``ValueError`` when ``problems`` is None).
    """
    attrs = _attrs(obj, where or "/", problems)
    datasets, groups = {}, {}
    try:
        names = list(obj)
    except H5_READ_ERRORS as exc:
        _problem(problems, where or "/", f"members cannot be listed ({exc})")
        names = []
    for name in names:
        at = f"{where}/{name}"
        try:
            link = obj.get(name, getlink=True)
            if isinstance(link, h5py.SoftLink | h5py.ExternalLink):
                target = link.path if isinstance(link, h5py.SoftLink) else \
                    f"{link.filename}:{link.path}"
                _problem(problems, at, f"is a {type(link).__name__} to {target!r}; a run file "
                         "holds its groups and datasets themselves, no links")
                continue
            item = obj[name]
        except H5_READ_ERRORS as exc:
            _problem(problems, at, f"cannot be read ({exc})")
            continue
        if isinstance(item, h5py.Dataset):
            try:
                datasets[name] = {"dtype": _dtype_name(item), "shape": list(item.shape),
                                  "attrs": _attrs(item, at, problems)}
            except H5_READ_ERRORS as exc:
                _problem(problems, at, f"cannot be read ({exc})")
        elif isinstance(item, h5py.Group):
            groups[name] = describe(item, problems, at)
    return {"attrs": attrs, "datasets": datasets, "groups": groups}
