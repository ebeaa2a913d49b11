"""Parameter studies: maps of e_d over any scene, excitation or law parameters.

A sweep file (:mod:`fdlab.sweep.spec`) is a scene file with a ``[sweep]`` table of
axes. :func:`fdlab.sweep.execute.run_sweep` computes every point of the grid, in
process or on a ``dask.distributed`` cluster, and writes the results chunk by chunk
into a Zarr store (:mod:`fdlab.sweep.store`), which :func:`fdlab.sweep.store.open_map`
reads back as an ``xarray.Dataset``.

This package imports nothing heavy at start; dask, xarray and zarr are imported inside
the functions that use them.
"""
