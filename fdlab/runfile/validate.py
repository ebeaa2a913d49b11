"""Check a run file against ``raw_data_schema`` and for internal consistency."""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import h5py

from fdlab.runfile.schema import describe, load_schema, merged_fields

if TYPE_CHECKING:
    import jsonschema

ROLE_NAMES = ("force", "acceleration", "velocity", "displacement")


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
    for name, rec in records.items():
        a = merged_fields(rec.get("attrs", {}))
        if a.get("source_file") not in (None, name):
            out.append(f"/records/{name}: source_file {a['source_file']!r} differs from the "
                       "group name")
        n, fs, trig, t0 = (a.get(k) for k in ("n_samples", "sample_rate_hz",
                                              "trig_delay_samples", "t0_s"))
        if None not in (fs, trig, t0) and fs and not math.isclose(t0, trig / fs, rel_tol=1e-12,
                                                                   abs_tol=1e-15):
            out.append(f"/records/{name}: t0_s {t0} != trig_delay_samples / sample_rate_hz "
                       f"({trig / fs})")
        any_over = any_clip = 0
        channels = list(rec.get("datasets", {}).items()) + [
            (f"extra/{k}", v)
            for k, v in rec.get("groups", {}).get("extra", {}).get("datasets", {}).items()
        ]
        for ds_name, ds in channels:
            da = merged_fields(ds.get("attrs", {}))
            if n is not None and ds.get("shape") != [n]:
                out.append(f"/records/{name}/{ds_name}: shape {ds.get('shape')} but n_samples "
                           f"is {n}")
            if ds_name in ROLE_NAMES and da.get("quantity") not in (None, ds_name):
                out.append(f"/records/{name}/{ds_name}: quantity {da['quantity']!r} is not "
                           f"{ds_name}")
            if ds_name in ROLE_NAMES:
                any_over |= da.get("overload", 0)
                any_clip |= da.get("clipped", 0)
            if "clipped" in da and "clipped_samples" in da and \
                    da["clipped"] != int(da["clipped_samples"] > 0):
                out.append(f"/records/{name}/{ds_name}: clipped disagrees with clipped_samples")
        for flag, value in (("overload", any_over), ("clipped", any_clip)):
            if flag in a and a[flag] != value:
                out.append(f"/records/{name}: {flag} is {a[flag]} but its channels say {value}")
        if {"flagged", "overload", "clipped"} <= a.keys() and \
                a["flagged"] != (a["overload"] | a["clipped"]):
            out.append(f"/records/{name}: flagged must be overload or clipped")
    return out


def validate_run(path: str | os.PathLike) -> list[str]:
    """All problems of a run file; an empty list means it is valid.

    Each problem is one line: the HDF5 path inside the file and what is wrong.
    A file that HDF5 cannot open gives a single problem.
    """
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            description = describe(f)
    except OSError as exc:
        return [f"{path}: not a readable HDF5 file ({exc})"]
    problems = schema_problems(description)
    return problems + consistency_problems(description)
