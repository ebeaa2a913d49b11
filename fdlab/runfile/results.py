"""The ``results.h5`` format of ``fdlab process``: writing and reading it.

Layout:

* root attributes: ``format = "fdlab-results"``, ``fdlab_version``, ``created_utc``,
  ``input_path``, ``input_sha256``, ``parameters`` (JSON), ``provenance`` and ``summary``
  (the JSON of ``threshold.json``);
* ``/records``: one dataset per column of ``records.csv`` (strings as UTF-8), the column
  order in the attribute ``columns`` (JSON);
* ``/drop_log``: every rejected record and dropped block
  (:class:`fdlab.processing.status.Drop`), one dataset per field of :data:`DROP_KEYS`
  (``block`` -1 for a whole record), in the order they happened;
* ``/snippets``: the two-period snippet of each processed record for the time plots, one
  float32 table ``samples`` (rows x :data:`SNIPPET_KEYS`, its ``columns`` attribute), the
  record ``names`` and their row ``bounds`` (record ``k``: rows ``bounds[k]:bounds[k+1]``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence

import h5py
import numpy as np
import pandas as pd

from fdlab import __version__
from fdlab.jsontext import dumps
from fdlab.processing.status import Drop

#: the columns of the snippet table in results.h5 (displacement NaN when there is none)
SNIPPET_KEYS = ("t", "force", "acceleration", "velocity", "friction", "displacement")
#: the columns of the drop-log table in results.h5 (the fields of a Drop, and its reason)
DROP_KEYS = ("file", "block", "code", "qualifier", "detail", "reason")


def write_results_table(h5: h5py.File, table: pd.DataFrame, summary: dict) -> None:
    """The root attributes (provenance, summary) and the ``/records`` table of an open
    ``results.h5``."""
    h5.attrs["format"] = "fdlab-results"
    h5.attrs["fdlab_version"] = __version__
    h5.attrs["created_utc"] = summary["created_utc"]
    h5.attrs["input_path"] = summary["input"]["path"]
    h5.attrs["input_sha256"] = summary["input"]["sha256"]
    h5.attrs["parameters"] = json.dumps(summary["parameters"])
    h5.attrs["provenance"] = (f"fdlab {__version__}: process({summary['input']['path']!r}, "
                              f"{json.dumps(summary['parameters'])})")
    h5.attrs["summary"] = dumps(summary)
    g = h5.create_group("records")
    g.attrs["columns"] = json.dumps(list(table.columns))
    for col in table.columns:
        values = table[col]
        if pd.api.types.is_object_dtype(values) or pd.api.types.is_string_dtype(values):
            g.create_dataset(col, data=values.fillna("").astype(str).to_numpy(dtype=object),
                             dtype=h5py.string_dtype())
        else:
            g.create_dataset(col, data=values.to_numpy())


def read_results_table(path: str | os.PathLike) -> pd.DataFrame:
    """The records table of a ``results.h5`` in its column order."""
    with h5py.File(path, "r") as h5:
        g = h5["records"]
        cols = json.loads(g.attrs["columns"])
        data = {}
        for c in cols:
            v = g[c][()]
            data[c] = [s.decode() for s in v] if v.dtype == object else v
    return pd.DataFrame(data, columns=cols)


def write_drop_log(h5: h5py.File, drops: Sequence[Drop]) -> None:
    """The ``/drop_log`` table of an open ``results.h5``."""
    g = h5.create_group("drop_log")
    g.attrs["columns"] = json.dumps(DROP_KEYS)
    rows = [d.to_dict() for d in drops]
    g.create_dataset("block", data=np.array([-1 if r["block"] is None else r["block"]
                                             for r in rows], dtype=np.int64))
    for key in DROP_KEYS:
        if key != "block":
            g.create_dataset(key, data=np.array([r[key] for r in rows], dtype=object),
                             dtype=h5py.string_dtype(), shape=(len(rows),))


def read_drop_log(path: str | os.PathLike) -> list[Drop]:
    """The drop log of a ``results.h5`` (empty for a file written before it had one)."""
    with h5py.File(path, "r") as h5:
        if "drop_log" not in h5:
            return []
        g = h5["drop_log"]
        text = {k: [s.decode() for s in g[k][()]] for k in ("file", "code", "qualifier", "detail")}
        blocks = g["block"][()].tolist()
    return [Drop(text["file"][i], text["code"][i], text["detail"][i], text["qualifier"][i],
                 None if b < 0 else b) for i, b in enumerate(blocks)]


class SnippetWriter:
    """Appends the snippets of all records to one float32 table in ``/snippets``.

    ``samples`` (rows x :data:`SNIPPET_KEYS`), and per record ``names`` with its rows
    ``start:stop``. Snippets are buffered and written every ``flush_rows`` rows, so that
    the file costs a few HDF5 calls per thousand records instead of a group and six
    datasets per record (about 1 ms each record); the float32 table of a flush is built
    column by column from the buffered snippets. The names and bounds are written with
    the samples of each flush, so the memory held is that of one buffer, whatever the
    number of records (kept as lists to the end they cost ~110 bytes per record).
    """

    def __init__(self, group: h5py.Group, flush_rows: int = 1 << 16) -> None:
        self.group = group
        self.flush_rows = flush_rows
        group.attrs["columns"] = json.dumps(SNIPPET_KEYS)
        self.samples = group.create_dataset("samples", shape=(0, len(SNIPPET_KEYS)),
                                            maxshape=(None, len(SNIPPET_KEYS)),
                                            chunks=(4096, len(SNIPPET_KEYS)), dtype=np.float32)
        self._names = group.create_dataset("names", shape=(0,), maxshape=(None,),
                                           chunks=(1024,), dtype=h5py.string_dtype())
        self._bounds = group.create_dataset("bounds", data=np.zeros(1, dtype=np.int64),
                                            maxshape=(None,), chunks=(1024,))
        self._buffer: list[dict[str, np.ndarray]] = []
        self._buffer_names: list[str] = []
        self._buffered = 0

    def add(self, name: str, snippet: dict[str, np.ndarray]) -> None:
        self._buffer.append(snippet)
        self._buffer_names.append(name)
        self._buffered += len(snippet["t"])
        if self._buffered >= self.flush_rows:
            self._flush()

    def _flush(self) -> None:
        if not self._buffer:
            return
        # one float32 table for the buffered snippets, column by column
        data = np.full((self._buffered, len(SNIPPET_KEYS)), np.nan, dtype=np.float32)
        for j, key in enumerate(SNIPPET_KEYS):
            if all(key in snip for snip in self._buffer):
                data[:, j] = np.concatenate([snip[key] for snip in self._buffer])
            else:  # a column some records lack (displacement): record by record
                row = 0
                for snip in self._buffer:
                    n = len(snip["t"])
                    if key in snip:
                        data[row:row + n, j] = snip[key]
                    row += n
        start = self.samples.shape[0]
        self.samples.resize(start + len(data), axis=0)
        self.samples[start:] = data
        stops = start + np.cumsum([len(snip["t"]) for snip in self._buffer], dtype=np.int64)
        k = self._names.shape[0]
        self._names.resize(k + len(stops), axis=0)
        self._names[k:] = np.array(self._buffer_names, dtype=object)
        self._bounds.resize(k + 1 + len(stops), axis=0)
        self._bounds[k + 1:] = stops
        self._buffer, self._buffer_names, self._buffered = [], [], 0

    def close(self) -> None:
        self._flush()


def read_snippet(path: str | os.PathLike, name: str) -> dict[str, np.ndarray] | None:
    """The stored two-period snippet of one record, or None.

    Also reads the layout of results files before the snippet table (one group per
    record).
    """
    with h5py.File(path, "r") as h5:
        g = h5["snippets"]
        if "samples" not in g:
            return {k: g[name][k][()].astype(float) for k in g[name]} if name in g else None
        names = [n.decode() if isinstance(n, bytes) else n for n in g["names"][()]]
        if name not in names:
            return None
        i = names.index(name)
        lo, hi = (int(b) for b in g["bounds"][i:i + 2])
        block = g["samples"][lo:hi].astype(float)
        keys = json.loads(g.attrs["columns"])
        return {k: block[:, j] for j, k in enumerate(keys)
                if not (k == "displacement" and np.isnan(block[:, j]).all())}


def read_snippets(path: str | os.PathLike,
                  names: Iterable[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """The stored snippets of many records (all, or those of ``names``) in one read:
    ``{name: snippet}`` as :func:`read_snippet` gives each (the plots of a campaign read
    them all; one file open and one read of the table instead of one per record)."""
    wanted = None if names is None else set(names)
    out: dict[str, dict[str, np.ndarray]] = {}
    with h5py.File(path, "r") as h5:
        g = h5["snippets"]
        if "samples" not in g:  # the older layout: one group per record
            for name in g:
                if wanted is None or name in wanted:
                    out[name] = {k: g[name][k][()].astype(float) for k in g[name]}
            return out
        all_names = [n.decode() if isinstance(n, bytes) else n for n in g["names"][()]]
        bounds = g["bounds"][()]
        samples = g["samples"][()]
        keys = json.loads(g.attrs["columns"])
    for i, name in enumerate(all_names):
        if wanted is not None and name not in wanted:
            continue
        block = samples[int(bounds[i]):int(bounds[i + 1])].astype(float)
        out[name] = {k: block[:, j] for j, k in enumerate(keys)
                     if not (k == "displacement" and np.isnan(block[:, j]).all())}
    return out


def sledge_mass(path: str | os.PathLike) -> float:
    """The sledge mass (kg) the results were processed with (``parameters`` attribute)."""
    with h5py.File(path, "r") as h5:
        return float(json.loads(h5.attrs["parameters"])["sledge_mass_kg"])
