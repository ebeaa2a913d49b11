"""Write ``run.h5``: the layout of ``raw_data_schema/run_file.schema.json``.

The file is built under a temporary name in the output folder, checked against the
schema, and only then renamed to its final name (``os.replace``), so an interrupted
or failed write leaves no partial run file.
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import math
import os
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
from h5py import h5a, h5d, h5g, h5p, h5s, h5t
from h5py._objects import ObjectID

from fdlab import __version__
from fdlab.atomic import atomic_path, check_write_failures
from fdlab.campaign import ManifestRow
from fdlab.errors import FdlabError, FdlabInputError
from fdlab.record import Channel, Record
from fdlab.runfile.h5cache import bound_metadata_cache
from fdlab.runfile.meta import CampaignMeta
from fdlab.runfile.schema import attr_value, format_version
from fdlab.runfile.validate import consistency_problems, schema_problems
from fdlab.units import ROLES


@dataclass(frozen=True)
class RecordEntry:
    """One record to store: the record, its manifest row and its channels by role."""

    record: Record
    row: ManifestRow
    roles: dict[str, Channel]
    extra: tuple[Channel, ...] = ()

    @property
    def overload(self) -> bool:
        return any(c.overload for c in self.roles.values())

    @property
    def clipped(self) -> bool:
        return any(c.clipping.clipped for c in self.roles.values())


@dataclass
class RunSummary:
    """What :func:`write_run` wrote."""

    path: Path
    n_records: int = 0
    names: list[str] = field(default_factory=list)
    #: False when ``commit`` kept the previous file
    written: bool = False


def _nan(x: float) -> float:
    return float(x) if x is not None and math.isfinite(x) else math.nan


def _channel_attrs(ch: Channel) -> dict:
    """A channel's attributes: ``unit`` and the compound ``calibration`` (format 2)."""
    return {
        "unit": ch.unit,
        "calibration": {
            "quantity": ch.quantity,
            "label": ch.label,
            "channel_number": np.int64(ch.number),
            "source_unit": ch.source_unit,
            "eu_on": np.int8(ch.eu_on),
            "eu_value": _nan(ch.eu_value),
            "scale_to_si": float(ch.scale_to_si),
            "sensitivity_source": ch.sensitivity_source,
            "vrng_v": _nan(ch.vrng),
            "overload": np.int8(ch.overload),
            "clipped": np.int8(ch.clipping.clipped),
            "clipped_samples": np.int64(ch.clipping.samples),
            "clip_runs": np.int64(ch.clipping.runs),
            "clip_method": ch.clipping.method,
        },
    }


def _record_attrs(e: RecordEntry) -> dict:
    """A record group's attributes: source file, SHA-256 and manifest fields each on its
    own, the rest in the compound ``record`` (format 2)."""
    r, m = e.record, e.row
    return {
        "source_file": m.file,
        "source_sha256": r.sha256,
        "series": m.series,
        "excitation_hz": float(m.excitation_hz),
        "drive_v": float(m.drive_v),
        "direction": m.direction,
        "sequence": np.int64(m.sequence),
        "record": {
            "manifest_index": np.int64(m.index),
            "sample_rate_hz": float(r.sample_rate),
            "trig_delay_samples": np.int64(r.trig_delay),
            "t0_s": float(r.t0),
            "n_samples": np.int64(r.n_samples),
            "flagged": np.int8(e.overload or e.clipped),
            "overload": np.int8(e.overload),
            "clipped": np.int8(e.clipped),
            "source_format": r.format,
            "source_format_detail": r.format_detail,
            "acquired": r.acquired,
            "out_function": r.out_function,
            "out_f1_hz": _nan(r.out_f1),
        },
    }


def _dataset_name(label: str) -> str:
    """An HDF5-safe dataset name for an extra channel's label."""
    return re.sub(r"[/.]", "_", label) or "_"


_SCALAR = h5s.create(h5s.SCALAR)
_STR = h5py.string_dtype()
#: numpy dtype of each Python type an attribute value may have: the same HDF5 types as
#: ``obj.attrs[k] = v`` (variable-length UTF-8 strings, native numbers).
_DTYPES = {str: np.dtype(_STR), float: np.dtype("f8"), np.int64: np.dtype("i8"),
           np.int8: np.dtype("i1")}


@functools.cache
def _types(kinds: type | tuple[tuple[str, type], ...]) -> tuple:
    """(numpy dtype, HDF5 file type, HDF5 memory type) of a value kind, created once.

    ``kinds`` is a Python type, or for a compound the (field, type) pairs.
    """
    dtype = (_DTYPES[kinds] if isinstance(kinds, type)
             else np.dtype([(k, _DTYPES[t]) for k, t in kinds]))
    return dtype, h5t.py_create(dtype, logical=True), h5t.py_create(dtype)


@functools.cache
def _compound_types(names: tuple[str, ...], kinds: tuple[type, ...]) -> tuple:
    """:func:`_types` of a compound, cached by its field names and value types."""
    return _types(tuple(zip(names, kinds, strict=True)))


@functools.cache
def _space(shape: tuple[int, ...]) -> h5s.SpaceID:
    """A simple dataspace of ``shape``, created once (HDF5 copies it into each dataset)."""
    return h5s.create_simple(shape)


def _attr_array(value) -> tuple[np.ndarray, h5t.TypeID, h5t.TypeID]:
    """The value of one attribute with its HDF5 file and memory types.

    A dict becomes one compound attribute (a struct: ``attrs[name][field]`` in h5py,
    a struct in MATLAB), one HDF5 object where separate attributes would cost one each.
    """
    if isinstance(value, dict):
        values = tuple(value.values())
        dtype, ftype, mtype = _compound_types(tuple(value), tuple(map(type, values)))
        return np.array(values, dtype=dtype), ftype, mtype
    dtype, ftype, mtype = _types(type(value))
    return np.array(value, dtype=dtype), ftype, mtype


def _set_attrs(obj: h5py.HLObject | ObjectID, attrs: dict) -> dict:
    """Create scalar (or compound, for a dict value) attributes and return their description.

    Through the low-level API with the HDF5 types created once and passed as the memory
    type: h5py's ``attrs.__setitem__`` writes each attribute under a temporary name and
    renames it, and ``AttrID.write`` without ``mtype`` builds the type again for every
    attribute; together they make an attribute about five times as costly.
    """
    oid = obj if isinstance(obj, ObjectID) else obj.id
    for key, value in attrs.items():
        arr, ftype, mtype = _attr_array(value)
        h5a.create(oid, key.encode(), ftype, _SCALAR).write(arr, mtype=mtype)
    return {k: attr_value(v) for k, v in attrs.items()}


def _node(attrs: dict) -> dict:
    return {"attrs": attrs, "datasets": {}, "groups": {}}


_F64 = h5t.IEEE_F64LE


def _utf8_links() -> h5p.PropLCID:
    lcpl = h5p.create(h5p.LINK_CREATE)
    lcpl.set_char_encoding(h5t.CSET_UTF8)  # names are file names and labels, as h5py does
    return lcpl


_LCPL = _utf8_links()


def _create_group(parent: ObjectID, name: str) -> h5g.GroupID:
    # low-level: Group.create_group builds its property lists and wrappers on every call
    return h5g.create(parent, name.encode(), lcpl=_LCPL)


def _put_channel(group: ObjectID, node: dict, name: str, ch: Channel) -> None:
    # Contiguous float64, no compression: measurement noise makes gzip/lzf gain little on
    # float64 samples while they cost write and read time (scripts/bench_ingest.py).
    # Low-level create + one write: group.create_dataset costs twice as much in Python.
    data = np.ascontiguousarray(ch.data, dtype=np.float64)
    ds = h5d.create(group, name.encode(), _F64, _space(data.shape), lcpl=_LCPL)
    ds.write(h5s.ALL, h5s.ALL, data)
    node["datasets"][name] = {"dtype": "float64", "shape": list(data.shape),
                              "attrs": _set_attrs(ds, _channel_attrs(ch))}


def _lines(group: h5py.Group, node: dict, name: str, lines: Sequence[str]) -> None:
    group.create_dataset(name, data=np.array(list(lines), dtype=object),
                         dtype=_STR, shape=(len(lines),))
    node["datasets"][name] = {"dtype": "string", "shape": [len(lines)], "attrs": {}}


def write_run(
    path: str | os.PathLike,
    campaign: CampaignMeta,
    records: Iterable[RecordEntry],
    *,
    refused: Sequence[str] = (),
    warnings: Sequence[str] = (),
    commit: Callable[[], bool] | None = None,
) -> RunSummary:
    """Write a run file, streaming: ``records`` is consumed one entry at a time.

    Parameters
    ----------
    path : path-like
        The run file to create (replaced if it exists, only once complete and valid).
    campaign : CampaignMeta
        What the ingest knows of the campaign (the fields the file adds itself, such as
        ``n_records`` and ``refused``, are ignored).
    records : iterable of RecordEntry
        Consumed lazily, so a generator that reads one file at a time keeps memory
        bounded by one record.
    refused, warnings : sequence of str
        One line each; read *after* ``records`` is exhausted, so a generator may append
        to these lists while it runs.
    commit : callable, optional
        Asked once the file is complete and checked; when it returns False the new file
        is dropped and an existing ``path`` is left as it was (``summary.written`` False).

    Raises
    ------
    FdlabInputError
        When no record was given (no file is written).
    FdlabError
        When the written file does not pass the schema (a bug; no file is written).

    Notes
    -----
    Before the rename the file's description (see :func:`fdlab.runfile.describe`),
    collected while writing, is checked against ``raw_data_schema`` and
    :func:`fdlab.runfile.validate.consistency_problems`; the tests check that
    :func:`fdlab.runfile.validate_run`, which reads the file back, agrees.
    """
    path = Path(path)
    summary = RunSummary(path=path)

    def decide() -> bool:
        summary.written = commit is None or bool(commit())
        return summary.written

    with atomic_path(path, commit=decide) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            bound_metadata_cache(f)
            now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0)
            root = _node(_set_attrs(f, {
                "format": "fdlab-run",
                "format_version": format_version(),
                "fdlab_version": __version__,
                "created_utc": now.strftime("%Y-%m-%dT%H:%M:%SZ"),
                "provenance": f"fdlab {__version__}: ingest(source_folder="
                              f"{campaign.source_folder!r}, strict={campaign.strict})",
            }))
            camp = f.create_group("campaign")
            recs = f.create_group("records", track_order=True)
            recs_node = root["groups"]["records"] = _node({})
            for entry in records:
                check_write_failures(path)  # a full disk stops the stream at once
                name = entry.row.file
                g = _create_group(recs.id, name)
                node = recs_node["groups"][name] = _node(_set_attrs(g, _record_attrs(entry)))
                for role in ROLES:
                    if role in entry.roles:
                        _put_channel(g, node, role, entry.roles[role])
                if entry.extra:
                    x = _create_group(g, "extra")
                    x_node = node["groups"]["extra"] = _node({})
                    for ch in entry.extra:
                        _put_channel(x, x_node, _dataset_name(ch.label), ch)
                summary.n_records += 1
                summary.names.append(name)
            if summary.n_records == 0:
                raise FdlabInputError(
                    f"{campaign.source_folder}: no record could be stored; see the refusals "
                    "above - no run file written"
                )
            camp_node = root["groups"]["campaign"] = _node(_set_attrs(camp, {
                "source_folder": campaign.source_folder,
                "sledge_mass_kg": float(campaign.sledge_mass_kg),
                **{f"role_{r}": campaign.roles.get(r, "") for r in ROLES},
                "rig_toml": campaign.rig_toml,
                "rig_toml_sha256": hashlib.sha256(campaign.rig_toml.encode()).hexdigest(),
                "manifest_csv": campaign.manifest_csv,
                "manifest_csv_sha256":
                    hashlib.sha256(campaign.manifest_csv.encode()).hexdigest(),
                "strict": np.int8(campaign.strict),
                "mode": campaign.mode,
                "n_records": np.int64(summary.n_records),
            }))
            _lines(camp, camp_node, "refused", refused)
            _lines(camp, camp_node, "warnings", warnings)
        problems = schema_problems(root, fast=True) + consistency_problems(root)
        if problems:
            raise FdlabError(f"{path}: the written run file fails its schema (a bug in fdlab, "
                             f"please report): {problems[0]}")
    return summary
