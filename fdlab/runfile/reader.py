"""Read ``run.h5`` one record at a time (for the processing step).

Example
-------
>>> from fdlab.runfile import open_run
>>> with open_run("run.h5") as run:                                   # doctest: +SKIP
...     m = run.campaign.sledge_mass_kg
...     for rec in run.iter_records(series="B"):
...         if rec.flagged:
...             continue                       # overload or clipping: decide explicitly
...         F_r = rec.force - m * rec.acceleration            # Eq. 18
...         t = rec.time()                                   # seconds, t0 may be < 0
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from h5py import h5a, h5d, h5g, h5s, h5t

from fdlab.errors import FdlabInputError
from fdlab.runfile.schema import format_version, merged_fields
from fdlab.units import ROLES


@dataclass(frozen=True)
class CampaignInfo:
    """Campaign metadata of a run file (group ``/campaign`` and root attributes)."""

    sledge_mass_kg: float
    source_folder: str
    roles: dict[str, str]
    fdlab_version: str
    created_utc: str
    format_version: str
    strict: bool
    n_records: int
    refused: tuple[str, ...]
    warnings: tuple[str, ...]
    rig_toml: str
    manifest_csv: str


@dataclass(frozen=True)
class RunRecord:
    """One record of a run file, all arrays in SI.

    Attributes
    ----------
    name : str
        Group name = source file name.
    file, sha256 : str
        Source file name and SHA-256.
    series, direction : str
    excitation_hz, drive_v : float
    sequence, manifest_index : int
    sample_rate : float
        Hz.
    t0 : float
        Time of the first sample, s (negative = pre-trigger).
    force, acceleration, velocity : numpy.ndarray
        N, m/s^2, m/s.
    displacement : numpy.ndarray or None
        m; None when the rig has no displacement channel.
    overload, clipped : dict
        role -> bool, per channel.
    """

    name: str
    file: str
    sha256: str
    series: str
    excitation_hz: float
    drive_v: float
    direction: str
    sequence: int
    manifest_index: int
    sample_rate: float
    t0: float
    force: np.ndarray
    acceleration: np.ndarray
    velocity: np.ndarray
    displacement: np.ndarray | None
    overload: dict[str, bool]
    clipped: dict[str, bool]

    @property
    def flagged(self) -> bool:
        """True when any channel has the overload flag or was clipped."""
        return any(self.overload.values()) or any(self.clipped.values())

    @property
    def n_samples(self) -> int:
        return int(self.force.shape[0])

    def time(self) -> np.ndarray:
        """Sample instants in s: ``t0 + k / sample_rate``."""
        return self.t0 + np.arange(self.n_samples) / self.sample_rate


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def _value(v):
    """A Python str / int / float (a dict for a compound) from an attribute value."""
    if isinstance(v, np.void) and v.dtype.names:
        return {f: _value(v[f]) for f in v.dtype.names}
    if isinstance(v, bytes | str):
        return _text(v)
    return v.item() if hasattr(v, "item") else v


def _fields(attrs) -> dict:
    """Attributes as Python values, the fields of compound attributes merged in."""
    return merged_fields({k: _value(v) for k, v in attrs.items()})


#: the numeric fields of a record's compound ``record`` attribute that a RunRecord needs;
#: read as a subset (HDF5 converts compound fields by name), so that the variable-length
#: strings of the other fields are not converted for every record
_RECORD_NUMERIC = (("manifest_index", "<i8"), ("sample_rate_hz", "<f8"), ("t0_s", "<f8"),
                   ("n_samples", "<i8"), ("flagged", "i1"), ("overload", "i1"),
                   ("clipped", "i1"))
_FLAGS = (("overload", "i1"), ("clipped", "i1"))


class _AttrReader:
    """Scalar attribute reads through h5py's low-level API, memory types made once.

    ``obj.attrs[name]`` rebuilds the numpy dtype from the file type on every read, which
    for the 14-field compound of a record costs ~0.25 ms, more than reading its four
    channels; here the (file type, numpy dtype, memory type) triple is cached per name
    and reused while the file type is the same (``H5Tequal``).
    """

    def __init__(self) -> None:
        self._types: dict = {}

    def read(self, oid, name: bytes, fields: tuple[tuple[str, str], ...] | None = None):
        """The value of attribute ``name`` of ``oid`` (bytes for strings, np.void for a
        compound); ``fields`` reads only those (name, dtype) fields of a compound.

        The memory type made for the first attribute of that name is reused: HDF5
        converts from the file type (numbers to numbers, compound fields by name) or
        refuses, and on refusal the types are made again from this attribute.
        """
        attr = h5a.open(oid, name)
        key = (name, fields)
        hit = self._types.get(key)
        if hit is not None:
            arr = np.zeros(attr.shape, dtype=hit[0])  # () for the run file's scalars
            try:
                attr.read(arr, mtype=hit[1])
                return arr[()]
            except (TypeError, ValueError, OSError):
                pass
        dtype = attr.dtype if fields is None else np.dtype(list(fields))
        hit = self._types[key] = (dtype, h5t.py_create(dtype))
        arr = np.zeros(attr.shape, dtype=dtype)
        attr.read(arr, mtype=hit[1])
        return arr[()]

    def text(self, oid, name: bytes) -> str:
        return _text(self.read(oid, name))


@functools.lru_cache(maxsize=8)
def _memory_space(n: int) -> h5s.SpaceID:
    return h5s.create_simple((n,))


def _read_channel(dset, n: int) -> np.ndarray:
    """A 1-D float64 channel dataset of ``n`` samples (the schema's channel type) in as
    few calls as possible: no shape or dtype query; HDF5 refuses a dataset whose length
    is not ``n`` (the memory selection must match) and converts another numeric type."""
    out = np.empty(n)
    dset.read(_memory_space(n), h5s.ALL, out, mtype=h5t.NATIVE_DOUBLE)
    return out


class RunFile:
    """An open run file; use :func:`open_run`."""

    def __init__(self, h5: h5py.File, path: Path) -> None:
        self._f = h5
        self.path = path
        self._attrs = _AttrReader()
        a, c = h5.attrs, h5["campaign"].attrs
        self.campaign = CampaignInfo(
            sledge_mass_kg=float(c["sledge_mass_kg"]),
            source_folder=_text(c["source_folder"]),
            roles={r: _text(c[f"role_{r}"]) for r in ROLES if _text(c.get(f"role_{r}", ""))},
            fdlab_version=_text(a["fdlab_version"]),
            created_utc=_text(a["created_utc"]),
            format_version=_text(a["format_version"]),
            strict=bool(c["strict"]),
            n_records=int(c["n_records"]),
            refused=tuple(_text(s) for s in h5["campaign/refused"][()]),
            warnings=tuple(_text(s) for s in h5["campaign/warnings"][()]),
            rig_toml=_text(c["rig_toml"]),
            manifest_csv=_text(c["manifest_csv"]),
        )

    @property
    def record_names(self) -> list[str]:
        """Record group names in manifest order."""
        return [name for name, _, _ in self._index(meta=False)]

    def _index(self, meta: bool = True) -> list[tuple[str, np.void, tuple | None]]:
        """(name, numeric fields of its ``record`` compound, its manifest attributes or
        None) of every record, in manifest order, read in one pass over the groups and
        handed to :meth:`_read_record`, which then only reads the samples: the first
        attribute read of a group decodes its header (opening the 13-field compound
        alone costs ~45 us), so a second pass over the attributes would cost that twice.
        A few values per record, like the one row per record that the processing keeps.
        """
        gid = self._f["records"].id
        rows = []
        for n in self._f["records"]:
            g = h5g.open(gid, n.encode())
            rows.append((n, self._attrs.read(g, b"record", _RECORD_NUMERIC),
                         self._manifest_attrs(g) if meta else None))
        return sorted(rows, key=lambda row: int(row[1]["manifest_index"]))

    def _manifest_attrs(self, g) -> tuple:
        """source_file, source_sha256, series, excitation_hz, drive_v, direction, sequence
        of the open record group ``g``."""
        at = self._attrs
        return (at.text(g, b"source_file"), at.text(g, b"source_sha256"), at.text(g, b"series"),
                float(at.read(g, b"excitation_hz")), float(at.read(g, b"drive_v")),
                at.text(g, b"direction"), int(at.read(g, b"sequence")))

    def record_attrs(self, name: str) -> dict:
        """The attributes of one record group, compound ``record`` fields merged in (no
        samples read)."""
        return _fields(self._f["records"][name].attrs)

    def read_record(self, name: str) -> RunRecord:
        """Read one record's samples and metadata.

        Low-level reads (one group open, named attributes, datasets read whole into new
        arrays): the same values as ``g[role][()]`` and ``g.attrs[...]``. The per-channel
        ``calibration`` compounds are read only when the record's own ``overload`` or
        ``clipped`` flag is set; the validator checks that those are the OR of the
        channels' flags, so otherwise every channel's flag is False.
        """
        g = h5g.open(self._f["records"].id, name.encode())
        return self._read_record(name, g, self._attrs.read(g, b"record", _RECORD_NUMERIC))

    def _read_record(self, name: str, g, r: np.void, meta: tuple | None = None) -> RunRecord:
        """:meth:`read_record` of the open group ``g`` whose numeric ``record`` fields
        are ``r`` (and manifest attributes ``meta``, read here when None)."""
        at = self._attrs
        file, sha256, series, excitation_hz, drive_v, direction, sequence = (
            self._manifest_attrs(g) if meta is None else meta)
        n = int(r["n_samples"])
        channels = {}
        for role in ROLES:
            key = role.encode()
            try:
                try:
                    # one lookup: a missing channel is a KeyError (no `key in g` first)
                    dset = h5d.open(g, key)
                except KeyError:
                    if key not in g:
                        continue
                    raise
                channels[role] = _read_channel(dset, n)
            except (OSError, ValueError, TypeError, KeyError) as exc:
                raise FdlabInputError(
                    f"{self.path}: record {name}, channel {role}: not {n} numeric samples "
                    f"as the record's n_samples says ({exc}); run `fdlab validate` on the "
                    "file") from None
        present = list(channels)
        if r["overload"] or r["clipped"]:
            cal = {role: at.read(h5d.open(g, role.encode()), b"calibration", _FLAGS)
                   for role in present}
            overload = {role: bool(cal[role]["overload"]) for role in present}
            clipped = {role: bool(cal[role]["clipped"]) for role in present}
        else:
            overload = clipped = dict.fromkeys(present, False)
        return RunRecord(
            name=name, file=file, sha256=sha256, series=series, excitation_hz=excitation_hz,
            drive_v=drive_v, direction=direction, sequence=sequence,
            manifest_index=int(r["manifest_index"]),
            sample_rate=float(r["sample_rate_hz"]), t0=float(r["t0_s"]),
            force=channels["force"], acceleration=channels["acceleration"],
            velocity=channels["velocity"], displacement=channels.get("displacement"),
            overload=overload, clipped=dict(clipped),
        )

    def iter_records(self, *, series: str | None = None, excitation_hz: float | None = None,
                     include_flagged: bool = True) -> Iterator[RunRecord]:
        """Yield records one at a time in manifest order (only one is held in memory).

        Parameters
        ----------
        series : str or None
            Only this series.
        excitation_hz : float or None
            Only this frequency (compared to 1e-9 relative).
        include_flagged : bool
            False skips records with overload or clipping.
        """
        gid = self._f["records"].id
        for name, r, meta in self._index():
            if not include_flagged and int(r["flagged"]):
                continue
            if series is not None and meta[2] != series:
                continue
            if excitation_hz is not None and not math.isclose(meta[3], excitation_hz,
                                                              rel_tol=1e-9):
                continue
            yield self._read_record(name, h5g.open(gid, name.encode()), r, meta)

    def __len__(self) -> int:
        return len(self._f["records"])


@contextlib.contextmanager
def open_run(path: str | os.PathLike) -> Iterator[RunFile]:
    """Open a run file for reading.

    Yields
    ------
    RunFile
        ``.campaign`` (:class:`CampaignInfo`: ``sledge_mass_kg``, roles, provenance,
        refusals), ``.record_names``, ``.read_record(name)`` and
        ``.iter_records(series=..., excitation_hz=..., include_flagged=...)`` yielding
        :class:`RunRecord` one at a time.

    Raises
    ------
    FdlabInputError
        Not an HDF5 file, or not a run file of a format version this fdlab reads.
    """
    path = Path(path)
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise FdlabInputError(f"{path}: not a readable HDF5 run file ({exc})") from None
    try:
        if _text(h5.attrs.get("format", "")) != "fdlab-run" or "campaign" not in h5:
            raise FdlabInputError(f"{path}: format: not an fdlab run file (run "
                                  "`fdlab validate` on it)")
        version = _text(h5.attrs.get("format_version", ""))
        if version.split(".")[0] != format_version().split(".")[0]:
            raise FdlabInputError(f"{path}: format_version {version!r}: this fdlab reads "
                                  f"version {format_version()}")
        yield RunFile(h5, path)
    finally:
        h5.close()
