"""The Zarr store of a sweep: created whole, then filled chunk by chunk.

Layout (an ``xarray.Dataset``; one dimension per axis, coordinates the axis values):

* the per-point variables of :data:`fdlab.sweep.points.VARIABLES`, chunked so that one
  Zarr chunk is one task's block of points;
* ``chunk_done`` (bool) and ``chunk_cpu_s`` over the grid of chunks (dimensions
  ``<axis>_chunk``): which blocks are complete, and the CPU time each took;
* attributes: ``scene``, ``solver`` and ``axes`` (JSON text), ``fdlab_version``,
  ``sweep_digest`` (what a resume must match), ``points_per_task``.

Why this never leaves an unreadable store:

* the store is created complete - metadata, coordinates, attributes, no data - in a
  temporary folder beside the target and swapped in whole (:func:`fdlab.atomic.
  output_folder`), so ``map.zarr`` either does not exist or opens;
* each block is one Zarr chunk per variable, and the Zarr store writes each chunk file
  under a temporary name and renames it, so a reader sees a chunk old or new, never
  half written; a block not yet written reads as its fill values (NaN, 0, False);
* ``chunk_done`` of a block is written after all its variables, so a block marked done
  is complete; a kill between the two costs that block only (it runs again on resume).
* Zarr's temporaries (``<chunk>.<hex>.partial``) are left behind only by a write cut
  short by a kill or by the end of the process (Zarr removes them on an error, not on
  an interrupt): :func:`remove_partials` removes them when a run ends and before a
  resume; they are never read.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.sweep.points import VARIABLES, BlockResult

#: What ``fdlab sweep`` writes in the marker of its stores (see fdlab.atomic).
WRITER = "fdlab sweep"
MULTIPLIER_DIM = "multiplier"


def chunk_shape_for(shape: tuple[int, ...], points: int) -> tuple[int, ...]:
    """Blocks of about ``points`` points: whole runs along the last axes first.

    Filling the last axis first keeps a block a line (or a plane) of the grid, the
    shape a continuation along that axis would use.
    """
    out = []
    left = max(1, int(points))
    for n in reversed(shape):
        # the fewest pieces of at most ``left`` points, of equal length (32 at 23 points:
        # 16 + 16, not 23 + 9)
        c = n if left >= n else math.ceil(n / math.ceil(n / left))
        out.append(c)
        left = max(1, left // c)
    return tuple(reversed(out))


def chunk_grid(shape: tuple[int, ...], chunk: tuple[int, ...]) -> tuple[int, ...]:
    """Number of chunks along each axis."""
    return tuple(math.ceil(n / c) for n, c in zip(shape, chunk, strict=True))


def block_of(cid: tuple[int, ...], chunk: tuple[int, ...],
             shape: tuple[int, ...]) -> tuple[tuple[int, int], ...]:
    """``(start, stop)`` per axis of the chunk ``cid``."""
    return tuple((i * c, min((i + 1) * c, n)) for i, c, n in zip(cid, chunk, shape, strict=True))


def _chunk_dims(spec) -> tuple[str, ...]:
    return tuple(f"{d}_chunk" for d in spec.dims)


def _attrs(spec, points_per_task: int, chunk: tuple[int, ...]) -> dict:
    from fdlab import __version__
    from fdlab.sweep.spec import axis_table, law_parameters

    unused = {}  # per law: the swept friction parameters it does not take
    if any(a.is_law for a in spec.axes):
        for law in spec.laws:
            left = [a.name for a in spec.axes if not a.is_law and axis_table(a.name) == "friction"
                    and a.name not in law_parameters(law)]
            if left:
                unused[law] = left
    return {
        "title": "fdlab sweep: periodic solutions over a parameter grid",
        "fdlab_version": __version__,
        "sweep_file": Path(spec.path).name,
        "sweep_digest": spec.digest(),
        "scene": json.dumps({"scene": spec.scene, "excitation": spec.excitation,
                             "friction": spec.friction}),
        "solver": json.dumps(spec.solver),
        "axes": json.dumps([{"name": a.name, "given": a.given, "count": len(a)} for a in spec.axes]),
        "unused_parameters": json.dumps(unused),
        "points_per_task": int(math.prod(chunk)),
        "chunk_shape": json.dumps(list(chunk)),
    }


def template(spec, chunk: tuple[int, ...]):
    """The dataset of a sweep with no results (lazy dask arrays at the fill values)."""
    import dask.array as da
    import xarray as xr

    shape, dims, n_mult = spec.shape, spec.dims, spec.n_multipliers
    data = {}
    for name, var in VARIABLES.items():
        if var.per_multiplier:
            arr = da.full(shape + (n_mult,), var.fill, dtype=var.dtype, chunks=chunk + (n_mult,))
            data[name] = (dims + (MULTIPLIER_DIM,), arr, var.attrs)
        else:
            data[name] = (dims, da.full(shape, var.fill, dtype=var.dtype, chunks=chunk), var.attrs)
    grid = chunk_grid(shape, chunk)
    ones = (1,) * len(grid)
    data["chunk_done"] = (_chunk_dims(spec), da.zeros(grid, dtype=bool, chunks=ones),
                          {"long_name": "block of points complete"})
    data["chunk_cpu_s"] = (_chunk_dims(spec), da.full(grid, np.nan, chunks=ones),
                           {"long_name": "CPU time of the block's task", "units": "s"})
    coords = {}
    for a in spec.axes:
        values = np.array(a.values) if a.is_law else np.array(a.values, dtype=float)
        coords[a.name] = (a.name, values, {"long_name": f"{_table_name(a.name)} {a.name}"})
    return xr.Dataset(data, coords=coords, attrs=_attrs(spec, math.prod(chunk), chunk))


def _table_name(name: str) -> str:
    from fdlab.sweep.spec import axis_table

    return {"scene": "scene parameter", "excitation": "excitation parameter",
            "friction": "friction law" if name == "law" else "friction parameter"}[axis_table(name)]


def create_store(path: str | Path, spec, chunk: tuple[int, ...]) -> None:
    """Write the empty store of ``spec`` at ``path`` (replacing an old sweep store), whole.

    The caller holds the :class:`fdlab.atomic.OutputLock` of ``path``.
    """
    from fdlab.atomic import output_folder

    ds = template(spec, chunk)
    with output_folder(path, WRITER, inputs=[spec.path], lock=False,
                       info={"sweep_digest": spec.digest()}) as tmp:
        ds.to_zarr(tmp, mode="w", compute=False, consolidated=False)


@dataclass
class StoreState:
    """What an existing store says about the sweep it holds."""

    digest: str
    chunk: tuple[int, ...]
    done: np.ndarray  # bool over the grid of chunks

    @property
    def n_done(self) -> int:
        return int(self.done.sum())


def read_state(path: str | Path) -> StoreState | None:
    """The state of the sweep store at ``path``; None when there is none."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        group = open_group(path)
        attrs = dict(group.attrs)
        chunk = tuple(json.loads(attrs["chunk_shape"]))
        done = np.asarray(group["chunk_done"][...], dtype=bool)
        return StoreState(str(attrs["sweep_digest"]), chunk, done)
    except Exception as exc:  # noqa: BLE001  any failure to read it: not a sweep store
        raise FdlabInputError(f"{path}: exists but is not a readable fdlab sweep store "
                              f"({type(exc).__name__}: {exc}); choose another -o") from None


#: How Zarr's local store names a chunk file being written (then renamed over the chunk).
PARTIAL = "*.partial"


def remove_partials(path: str | Path) -> int:
    """Remove Zarr's temporaries left in the store by writes cut short; their count.

    The caller holds the store's :class:`fdlab.atomic.OutputLock` and writes nothing
    meanwhile, so every temporary found is a stray one.
    """
    n = 0
    for tmp in Path(path).rglob(PARTIAL):
        if tmp.is_file():
            tmp.unlink(missing_ok=True)
            n += 1
    return n


class ChunkWriter:
    """Writes finished blocks into the store (one writer: the process running the sweep)."""

    def __init__(self, path: str | Path, spec) -> None:
        self.group = open_group(path, "r+")
        self.chunk = tuple(json.loads(self.group.attrs["chunk_shape"]))
        self.arrays = {name: self.group[name] for name in VARIABLES}
        self.done = self.group["chunk_done"]
        self.cpu = self.group["chunk_cpu_s"]

    def write(self, result: BlockResult) -> tuple[int, ...]:
        """Write one block, then mark it done; returns its chunk index."""
        region = tuple(slice(a, b) for a, b in result.block)
        _set_all([(arr, region, result.arrays[name]) for name, arr in self.arrays.items()])
        cid = tuple(a // c for (a, _), c in zip(result.block, self.chunk, strict=True))
        self.cpu[cid] = result.cpu_s
        self.done[cid] = True  # last: a block marked done is complete
        return cid


def _set_all(writes: list) -> None:
    """``arr[region] = values`` for all, at once: zarr 3's writes are coroutines, and
    gathering them costs 40 % less CPU than one after another (measured: 67 against
    112 ms for 14 small chunks on the loaded 2-core machine)."""
    try:
        import asyncio

        from zarr.core.sync import sync
    except ImportError:  # zarr 2
        for arr, region, values in writes:
            arr[region] = values
        return

    async def all_writes() -> None:
        await asyncio.gather(*(arr._async_array.setitem(region, values)
                               for arr, region, values in writes))

    sync(all_writes())


def open_group(path: str | Path, mode: str = "r"):
    """The store's Zarr group, quiet about fdlab's marker file in it."""
    import warnings

    import zarr

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is not recognized as a component")
        return zarr.open_group(str(path), mode=mode)


def open_map(path: str | Path):
    """The map of a sweep store as an ``xarray.Dataset`` (lazy; complete or not).

    ``ds.chunk_done`` says which blocks are complete; a block not done reads as NaN /
    ``converged`` False.
    """
    import warnings

    import xarray as xr

    path = Path(path)
    if not (path / "zarr.json").exists() and not (path / ".zgroup").exists():
        raise FdlabInputError(f"{path}: not a sweep store (no zarr.json); give the -o of "
                              "`fdlab sweep`")
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*is not recognized as a component")
            return xr.open_zarr(str(path), consolidated=False)
    except Exception as exc:  # noqa: BLE001
        raise FdlabInputError(f"{path}: cannot open the sweep store ({type(exc).__name__}: "
                              f"{exc})") from None
