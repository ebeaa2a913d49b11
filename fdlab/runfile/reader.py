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
from pathlib import Path

import h5py
import numpy as np
from h5py import h5a, h5d, h5g, h5s, h5t

from fdlab.campaign import DIRECTIONS, MODE_ROLES
from fdlab.checks import in_physical_range, require_physical
from fdlab.errors import FdlabInputError
from fdlab.record import Record
from fdlab.runfile.h5cache import bound_metadata_cache
from fdlab.runfile.meta import CampaignMeta
from fdlab.runfile.schema import H5_READ_ERRORS, format_version, merged_fields
from fdlab.runfile.validate import record_problems
from fdlab.units import ROLES

#: what a refusal of a damaged run file adds
_SEE_VALIDATE = "run `fdlab validate` on the file to list its problems"


@contextlib.contextmanager
def _reading(where: str) -> Iterator[None]:
    """Turn what h5py raises on a damaged or hand-edited file into one FdlabInputError
    naming ``where`` (the file, the record)."""
    try:
        yield
    except FdlabInputError:
        raise
    except H5_READ_ERRORS as exc:
        text = str(exc).replace("Unable to synchronously ", "cannot ")
        raise FdlabInputError(f"{where}: cannot be read as a run file ({type(exc).__name__}: "
                              f"{text[:160]}); {_SEE_VALIDATE}") from None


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


#: the numeric fields of a record's compound ``record`` attribute that a Record needs;
#: read as a subset (HDF5 converts compound fields by name), so that the variable-length
#: strings of the other fields are not converted for every record
_RECORD_NUMERIC = (("manifest_index", "<i8"), ("sample_rate_hz", "<f8"), ("t0_s", "<f8"),
                   ("n_samples", "<i8"), ("flagged", "i1"), ("overload", "i1"),
                   ("clipped", "i1"))
_FLAGS = (("overload", "i1"), ("clipped", "i1"), ("clipped_samples", "i8"))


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
        with _reading(f"{path}: /campaign"):
            self.campaign = self._campaign(h5)
        with _reading(f"{path}: /records"):
            if h5.get("records", getclass=True) is not h5py.Group:
                raise FdlabInputError(f"{path}: /records: no group of records; "
                                      f"{_SEE_VALIDATE}")

    def _campaign(self, h5: h5py.File) -> CampaignMeta:
        a, c = h5.attrs, h5["campaign"].attrs
        mass = c["sledge_mass_kg"]
        mass = mass.item() if isinstance(mass, np.generic) else mass
        mode = _text(c.get("mode", "free-mass"))
        # loop mode: a mass of 0 says no mass sits between the load cell and the damper
        if not in_physical_range("sledge_mass_kg", mass) and not (mode == "loop"
                                                                 and mass == 0):
            require_physical("sledge_mass_kg", mass, f"{self.path}: /campaign")
        self._required = MODE_ROLES.get(mode, MODE_ROLES["free-mass"])
        return CampaignMeta(
            mode=mode,
            sledge_mass_kg=float(mass),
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
        return self._order(meta=False)

    def _scan(self, meta: bool = True) -> Iterator[tuple[str, np.void, tuple | None]]:
        """(name, numeric fields of its ``record`` compound, its manifest attributes or
        None) of every record in storage order, each checked (:func:`_check_record`)."""
        with _reading(f"{self.path}: /records"):
            gid = self._f["records"].id
            names = list(self._f["records"])
        for n in names:
            with _reading(f"{self.path}: record {n}"):
                g = h5g.open(gid, n.encode())
                r = self._attrs.read(g, b"record", _RECORD_NUMERIC)
                m = self._manifest_attrs(g) if meta else None
                _check_record(f"{self.path}: record {n}", r, m)
            yield n, r, m

    def _index(self) -> list[tuple[str, np.void, tuple]]:
        """:meth:`_scan` in manifest order, kept (a few hundred bytes per record)."""
        return sorted(self._scan(), key=lambda row: int(row[1]["manifest_index"]))

    def _order(self, meta: bool = True) -> list[str]:
        """The record names in manifest order, every record checked first (a damaged
        record is refused before any is processed); only the names are kept: the
        fields of a campaign of 20,000 records kept as read cost ~0.6 KB each, 12 MB.
        :meth:`iter_records` reads them again per record, which costs time: measured
        2.5 -> 3.3 ms CPU per record of 2200 x 4 samples read (load ~8 on 2 cores),
        ~6 % of a record's processing at that load."""
        order = sorted((int(r["manifest_index"]), n) for n, r, _ in self._scan(meta))
        return [n for _, n in order]

    def _manifest_attrs(self, g) -> tuple:
        """source_file, source_sha256, series, excitation_hz, drive_v, direction, sequence
        of the open record group ``g`` (the numbers as stored: :func:`_check_record`
        checks their types)."""
        at = self._attrs
        return (at.text(g, b"source_file"), at.text(g, b"source_sha256"), at.text(g, b"series"),
                _scalar(at.read(g, b"excitation_hz")), _scalar(at.read(g, b"drive_v")),
                at.text(g, b"direction"), _scalar(at.read(g, b"sequence")))

    def record_attrs(self, name: str) -> dict:
        """The attributes of one record group, compound ``record`` fields merged in (no
        samples read; not checked: :meth:`overview` gives the checked fields)."""
        with _reading(f"{self.path}: record {name}"):
            return _fields(self._f["records"][name].attrs)

    def overview(self) -> list[dict]:
        """Per record in manifest order, the checked fields ``fdlab info`` shows:
        source_file, series, excitation_hz, direction, drive_v, sample_rate_hz,
        n_samples, flagged, overload, clipped (no samples read)."""
        out = []
        gid = self._f["records"].id
        for name, r, m in self._index():
            with _reading(f"{self.path}: record {name}"):
                self._check_channels(name, h5g.open(gid, name.encode()), int(r["n_samples"]))
            out.append({"source_file": m[0], "series": m[2], "excitation_hz": float(m[3]),
                        "drive_v": float(m[4]), "direction": m[5],
                        "sample_rate_hz": float(r["sample_rate_hz"]),
                        "n_samples": int(r["n_samples"]), "flagged": int(r["flagged"]),
                        "overload": int(r["overload"]), "clipped": int(r["clipped"])})
        return out

    def _check_channels(self, name: str, g, n: int) -> None:
        """Refuse a record whose force, acceleration or velocity (loop mode: force and
        displacement) is not a dataset of ``n`` numbers (what :meth:`read_record` would
        find when it reads the samples)."""
        for role in self._required:
            key = role.encode()
            if key not in g:
                raise FdlabInputError(f"{self.path}: record {name}: no {role} channel; "
                                      f"{_SEE_VALIDATE}")
            dset = h5d.open(g, key)
            if dset.shape != (n,) or dset.dtype.kind not in "fiu":
                raise FdlabInputError(
                    f"{self.path}: record {name}, channel {role}: {dset.shape} samples of "
                    f"{dset.dtype} but n_samples is {n} numbers; {_SEE_VALIDATE}")

    def read_record(self, name: str) -> Record:
        """Read one record's samples and metadata.

        Low-level reads (one group open, named attributes, datasets read whole into new
        arrays): the same values as ``g[role][()]`` and ``g.attrs[...]``. The per-channel
        ``calibration`` compounds are read only when the record's own ``overload`` or
        ``clipped`` flag is set; the validator checks that those are the OR of the
        channels' flags, so otherwise every channel's flag is False.
        """
        where = f"{self.path}: record {name}"
        with _reading(where):
            g = h5g.open(self._f["records"].id, name.encode())
            r = self._attrs.read(g, b"record", _RECORD_NUMERIC)
            meta = self._manifest_attrs(g)
            _check_record(where, r, meta)
            return self._read_record(name, g, r, meta)

    def _read_record(self, name: str, g, r: np.void, meta: tuple | None = None) -> Record:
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
            except H5_READ_ERRORS as exc:
                raise FdlabInputError(
                    f"{self.path}: record {name}, channel {role}: not {n} numeric samples "
                    f"as the record's n_samples says ({exc}); run `fdlab validate` on the "
                    "file") from None
        present = list(channels)
        if r["overload"] or r["clipped"]:
            with _reading(f"{self.path}: record {name}, calibration"):
                cal = {role: at.read(h5d.open(g, role.encode()), b"calibration", _FLAGS)
                       for role in present}
            overload = {role: bool(cal[role]["overload"]) for role in present}
            # a clipped channel counts at least one sample (a file written without counts)
            clipped = {role: max(int(cal[role]["clipped_samples"]), 1) if cal[role]["clipped"]
                       else 0 for role in present}
        else:
            overload, clipped = dict.fromkeys(present, False), dict.fromkeys(present, 0)
        for role in self._required:
            if role not in channels:
                raise FdlabInputError(f"{self.path}: record {name}: no {role} channel; "
                                      f"{_SEE_VALIDATE}")
        return Record.from_arrays(
            channels["force"], channels.get("acceleration"), channels.get("velocity"),
            channels.get("displacement"),
            sample_rate=float(r["sample_rate_hz"]), t0=float(r["t0_s"]),
            excitation_hz=float(excitation_hz), labels=self.campaign.roles,
            overload=overload, clipped=clipped, sha256=sha256, format_name="run-file",
            name=name, file=file, series=series, drive_v=float(drive_v), direction=direction,
            sequence=int(sequence), manifest_index=int(r["manifest_index"]),
        )

    def iter_records(self, *, series: str | None = None, excitation_hz: float | None = None,
                     include_flagged: bool = True) -> Iterator[Record]:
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
        for name in self._order():
            with _reading(f"{self.path}: record {name}"):
                g = h5g.open(gid, name.encode())
                r = self._attrs.read(g, b"record", _RECORD_NUMERIC)
                meta = self._manifest_attrs(g)
            if not include_flagged and int(r["flagged"]):
                continue
            if series is not None and meta[2] != series:
                continue
            if excitation_hz is not None and not math.isclose(meta[3], excitation_hz,
                                                              rel_tol=1e-9):
                continue
            yield self._read_record(name, g, r, meta)

    def __len__(self) -> int:
        with _reading(f"{self.path}: /records"):
            return len(self._f["records"])


def _scalar(v):
    """A numeric attribute value as a Python number; anything else (text, an array) as it
    is, for :func:`_check_record` to refuse."""
    if isinstance(v, np.generic) and v.dtype.kind in "biuf":
        return v.item()
    return v


#: the record fields that must be whole numbers
_WHOLE = ("manifest_index", "n_samples", "sequence")


def _check_record(where: str, r: np.void, meta: tuple | None) -> None:
    """Refuse a record whose fields the processing needs are of the wrong type or out of
    their physical range (:func:`fdlab.runfile.validate.record_problems`, the checks of
    ``fdlab validate``), with one line naming the record and the field."""
    fields = {"sample_rate_hz": float(r["sample_rate_hz"]), "t0_s": float(r["t0_s"]),
              "n_samples": int(r["n_samples"]), "manifest_index": int(r["manifest_index"])}
    if meta is not None:
        fields.update(excitation_hz=meta[3], drive_v=meta[4], sequence=meta[6])
        if not meta[2]:
            raise FdlabInputError(f"{where}: series is empty; {_SEE_VALIDATE}")
        if meta[5] not in DIRECTIONS:
            raise FdlabInputError(f"{where}: direction must be one of "
                                  f"{', '.join(DIRECTIONS)}, but got {meta[5]!r:.40} instead; "
                                  f"{_SEE_VALIDATE}")
    for key in _WHOLE:
        v = fields.get(key, 0)
        if isinstance(v, bool) or not isinstance(v, int):
            raise FdlabInputError(f"{where}: {key} must be a whole number, but got "
                                  f"{v!r:.40} instead; {_SEE_VALIDATE}")
    problems = record_problems(where, fields, typed=meta is not None)
    if problems:
        raise FdlabInputError(f"{problems[0]}; {_SEE_VALIDATE}")


@contextlib.contextmanager
def open_run(path: str | os.PathLike) -> Iterator[RunFile]:
    """Open a run file for reading.

    Yields
    ------
    RunFile
        ``.campaign`` (:class:`~fdlab.runfile.meta.CampaignMeta`: ``sledge_mass_kg``, roles, provenance,
        refusals), ``.record_names``, ``.read_record(name)`` and
        ``.iter_records(series=..., excitation_hz=..., include_flagged=...)`` yielding
        :class:`~fdlab.record.Record` one at a time.

    Raises
    ------
    FdlabInputError
        Not an HDF5 file, or not a run file of a format version this fdlab reads.
    """
    path = Path(path)
    try:
        h5 = bound_metadata_cache(h5py.File(path, "r"))
    except OSError as exc:
        raise FdlabInputError(f"{path}: not a readable HDF5 run file ({exc})") from None
    try:
        with _reading(str(path)):
            if _text(h5.attrs.get("format", "")) != "fdlab-run" or "campaign" not in h5:
                raise FdlabInputError(f"{path}: format: not an fdlab run file (run "
                                      "`fdlab validate` on it)")
            version = _text(h5.attrs.get("format_version", ""))
            if version.split(".")[0] != format_version().split(".")[0]:
                raise FdlabInputError(f"{path}: format_version {version!r}: this fdlab reads "
                                      f"version {format_version()}")
            run = RunFile(h5, path)
        yield run
    finally:
        h5.close()
