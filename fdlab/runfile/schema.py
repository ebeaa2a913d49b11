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


def describe(obj: h5py.Group) -> dict[str, Any]:
    """JSON-able description of an HDF5 group (recursively), without sample data."""
    attrs = {k: attr_value(v) for k, v in obj.attrs.items()}
    datasets, groups = {}, {}
    for name, item in obj.items():
        if isinstance(item, h5py.Dataset):
            datasets[name] = {
                "dtype": _dtype_name(item),
                "shape": list(item.shape),
                "attrs": {k: attr_value(v) for k, v in item.attrs.items()},
            }
        elif isinstance(item, h5py.Group):
            groups[name] = describe(item)
    return {"attrs": attrs, "datasets": datasets, "groups": groups}
