"""Check a run file against ``raw_data_schema`` and for internal consistency."""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from fdlab.campaign import MODE_ROLES
from fdlab.checks import in_physical_range, nonfinite_samples, require_physical
from fdlab.errors import FdlabInputError
from fdlab.runfile.schema import H5_READ_ERRORS, describe, load_schema, merged_fields

if TYPE_CHECKING:
    import jsonschema

ROLE_NAMES = ("force", "acceleration", "velocity", "displacement")

#: the physical fields of a record (merged attributes) and of a channel's calibration,
#: checked against :data:`fdlab.checks.PHYSICAL_RANGES`; None (NaN) is allowed where
#: the schema allows it (an unknown EU value or range of a .txt export)
RECORD_QUANTITIES = ("excitation_hz", "drive_v", "sample_rate_hz", "n_samples", "t0_s")
#: calibration field -> its PHYSICAL_RANGES entry
CHANNEL_QUANTITIES = {"eu_value": "eu_per_volt", "scale_to_si": "scale_to_si",
                      "vrng_v": "vrng_v"}
#: ... of which NaN (unknown) is allowed
CHANNEL_NAN_OK = ("eu_value", "vrng_v")


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def value_problems(where: str, fields: dict, names, *, nan_ok=(), typed: bool = False
                   ) -> list[str]:
    """The fields ``names`` of ``fields`` outside their :data:`~fdlab.checks.PHYSICAL_RANGES`,
    one line each, named ``where: field`` (``names`` a dict: field -> its range's name). A missing field, or one that is not a number,
    is left to the schema, unless ``typed`` (then it is a problem too); None or NaN is
    allowed for the names in ``nan_ok``.
    """
    out = []
    for name in names:
        quantity = names[name] if isinstance(names, dict) else name
        if name not in fields:
            if typed:
                out.append(f"{where}: {name} is missing")
            continue
        v = fields[name]
        if (v is None or (isinstance(v, float) and math.isnan(v))) and name in nan_ok:
            continue
        if not _number(v) and not typed:
            continue
        if not in_physical_range(quantity, v):
            try:
                require_physical(quantity, v, where, name)
            except FdlabInputError as exc:
                out.append(str(exc))
    return out


def record_problems(where: str, fields: dict, *, typed: bool = False) -> list[str]:
    """:func:`value_problems` of a record's merged attributes (:data:`RECORD_QUANTITIES`)."""
    return value_problems(where, fields, RECORD_QUANTITIES, typed=typed)


def _where(path) -> str:
    return "/" + "/".join(str(p) for p in path if p not in ("attrs", "groups", "datasets"))


@functools.cache
def _validator() -> jsonschema.Draft202012Validator:
    """The run-file schema checker, built once per process (it gives the messages).

    ``jsonschema`` is imported here, not at module level: it costs about 0.2 s of CPU to
    import, and ``fdlab ingest`` of a good campaign never needs it (the fast validator
    says yes; jsonschema is only asked for the messages of a rejected description).
    """
    import jsonschema

    return jsonschema.Draft202012Validator(load_schema())


@functools.cache
def fast_validator():
    """The same schema compiled by ``jsonschema_rs`` (Rust), or None when not installed.

    It checks one record description in about 5 us where ``jsonschema`` takes 1.5 ms
    (``scripts/bench_ingest.py``), which makes checking every record at ingest
    affordable. Only its yes/no is used: the messages always come from ``jsonschema``,
    so they do not depend on what is installed (``tests/test_runfile.py`` checks that
    the two agree on the writer's files and on hand-broken ones).
    """
    try:
        import jsonschema_rs
    except ImportError:  # pragma: no cover - depends on the environment
        return None
    return jsonschema_rs.validator_for(load_schema())


def schema_problems(description: dict, *, fast: bool = False) -> list[str]:
    """Schema violations of a description (see :func:`fdlab.runfile.schema.describe`).

    With ``fast``, a description that :func:`fast_validator` accepts is not checked again
    by ``jsonschema``; a rejected one is, for the messages.
    """
    quick = fast_validator() if fast else None
    if quick is not None and quick.is_valid(description):
        return []
    errors = sorted(_validator().iter_errors(description),
                    key=lambda e: [str(p) for p in e.absolute_path])
    return [f"{_where(err.absolute_path)}: {err.message}" for err in errors]


def consistency_problems(description: dict) -> list[str]:
    """What the schema cannot say: lengths, t0, roles, counts, flags."""
    out = []
    records = description.get("groups", {}).get("records", {}).get("groups", {})
    camp = description.get("groups", {}).get("campaign", {}).get("attrs", {})
    if "n_records" in camp and camp["n_records"] != len(records):
        out.append(f"/campaign: n_records is {camp['n_records']} but /records holds "
                   f"{len(records)} groups")
    mode = camp.get("mode", "free-mass")
    if "sledge_mass_kg" in camp and not (mode == "loop" and camp["sledge_mass_kg"] == 0):
        out += value_problems("/campaign", camp, ("sledge_mass_kg",))
    required = MODE_ROLES.get(mode, MODE_ROLES["free-mass"])
    for role in required:
        if camp.get(f"role_{role}", None) == "":
            out.append(f"/campaign: role_{role} is empty but {mode} mode needs a {role} "
                       "channel")
    seen_index: dict = {}
    for name, rec in records.items():
        a = merged_fields(rec.get("attrs", {}))
        out += record_problems(f"/records/{name}", a)
        index = a.get("manifest_index")
        if _number(index):
            if index in seen_index:
                out.append(f"/records/{name}: manifest_index {index} is also that of "
                           f"/records/{seen_index[index]}; each record has its own row")
            seen_index.setdefault(index, name)
        if a.get("source_file") not in (None, name):
            out.append(f"/records/{name}: source_file {a['source_file']!r} differs from the "
                       "group name")
        n, fs, trig, t0 = (a.get(k) for k in ("n_samples", "sample_rate_hz",
                                              "trig_delay_samples", "t0_s"))
        if all(map(_number, (fs, trig, t0))) and fs and math.isfinite(fs) and not math.isclose(
                t0, trig / fs, rel_tol=1e-12, abs_tol=1e-15):
            out.append(f"/records/{name}: t0_s {t0} != trig_delay_samples / sample_rate_hz "
                       f"({trig / fs})")
        for role in required:
            if role not in rec.get("datasets", {}):
                out.append(f"/records/{name}: '{role}' is a required channel in {mode} mode")
        any_over = any_clip = 0
        channels = list(rec.get("datasets", {}).items()) + [
            (f"extra/{k}", v)
            for k, v in rec.get("groups", {}).get("extra", {}).get("datasets", {}).items()
        ]
        for ds_name, ds in channels:
            da = merged_fields(ds.get("attrs", {}))
            out += value_problems(f"/records/{name}/{ds_name}", da, CHANNEL_QUANTITIES,
                                  nan_ok=CHANNEL_NAN_OK)
            if n is not None and ds.get("shape") != [n]:
                out.append(f"/records/{name}/{ds_name}: shape {ds.get('shape')} but n_samples "
                           f"is {n}")
            if ds_name in ROLE_NAMES and da.get("quantity") not in (None, ds_name):
                out.append(f"/records/{name}/{ds_name}: quantity {da['quantity']!r} is not "
                           f"{ds_name}")
            if ds_name in ROLE_NAMES:
                any_over |= da.get("overload", 0) if da.get("overload") in (0, 1) else 0
                any_clip |= da.get("clipped", 0) if da.get("clipped") in (0, 1) else 0
            if _number(da.get("clipped")) and _number(da.get("clipped_samples")) and \
                    da["clipped"] != int(da["clipped_samples"] > 0):
                out.append(f"/records/{name}/{ds_name}: clipped disagrees with clipped_samples")
        for flag, value in (("overload", any_over), ("clipped", any_clip)):
            if flag in a and a[flag] != value:
                out.append(f"/records/{name}: {flag} is {a[flag]} but its channels say {value}")
        if {"flagged", "overload", "clipped"} <= a.keys() and \
                all(a[k] in (0, 1) for k in ("flagged", "overload", "clipped")) and \
                a["flagged"] != (a["overload"] | a["clipped"]):
            out.append(f"/records/{name}: flagged must be overload or clipped")
    return out


def validate_run(path: str | os.PathLike) -> list[str]:
    """All problems of a run file; an empty list means it is valid.

    Each problem is one line: the HDF5 path inside the file and what is wrong.
    A file that HDF5 cannot open gives a single problem.
    """
    path = Path(path)
    unreadable: list[str] = []
    try:
        with h5py.File(path, "r") as f:
            description = describe(f, unreadable)
            unreadable += sample_problems(f, description)
    except OSError as exc:
        return [f"{path}: not a readable HDF5 file ({exc})"]
    except H5_READ_ERRORS as exc:  # beyond what describe() reports object by object
        return unreadable + [f"{path}: cannot be read ({type(exc).__name__}: {exc})"]
    problems = schema_problems(description)
    return unreadable + problems + consistency_problems(description)


#: samples read at a time when looking for NaN/Inf (8 MB of float64)
SAMPLE_CHUNK = 1 << 20


def sample_problems(f: h5py.File, description: dict) -> list[str]:
    """NaN or Inf samples in the channels of the records, one line per channel.

    Only the datasets the description holds as 1-D float64 are read (the schema reports
    the others), in chunks of :data:`SAMPLE_CHUNK` samples.
    """
    out = []
    records = description.get("groups", {}).get("records", {}).get("groups", {})
    for name, rec in records.items():
        channels = [(k, v) for k, v in rec.get("datasets", {}).items()]
        channels += [(f"extra/{k}", v) for k, v in
                     rec.get("groups", {}).get("extra", {}).get("datasets", {}).items()]
        for ds_name, ds in channels:
            if ds.get("dtype") != "float64" or len(ds.get("shape", ())) != 1:
                continue
            dset = f["records"][name][ds_name]
            count, first = 0, None
            buf = np.empty(min(SAMPLE_CHUNK, ds["shape"][0]))
            for lo in range(0, ds["shape"][0], SAMPLE_CHUNK):
                chunk = buf[:min(SAMPLE_CHUNK, ds["shape"][0] - lo)]
                dset.read_direct(chunk, np.s_[lo:lo + len(chunk)])
                found = nonfinite_samples(chunk)
                if found is not None:
                    first = lo + found[1] if first is None else first
                    count += found[0]
            if count:
                out.append(f"/records/{name}/{ds_name}: {count} NaN/Inf sample(s), the first "
                           f"at index {first}; samples must be finite")
    return out
