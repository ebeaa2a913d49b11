"""Processing of rig records (sections 4.2 and 5): blocks of whole periods, per-record
quantities (Eqs. 18-20), the stick/slip regime, the threshold and the scaling of Eq. 21.

Modules: :mod:`~fdlab.processing.blocks` (period blocks, exact-boundary integrals),
:mod:`~fdlab.processing.quantities` (F_r, E_d, F0, phase), :mod:`~fdlab.processing.stickslip`
(regime per record), :mod:`~fdlab.processing.threshold` (transition per sweep, Eq. 21),
:mod:`~fdlab.processing.pipeline` (run file -> tables and report files) and
:mod:`~fdlab.processing.report` (the threshold report).

``from fdlab.processing import process_run, ProcessParams`` gives the entry points; they
are imported on first use, so importing a submodule (as the CLI does at start) does not
load the pipeline and its pandas and h5py.
"""

from __future__ import annotations

import importlib

#: public name -> the module that defines it (imported on first access)
_LAZY = {
    "process_run": "fdlab.processing.pipeline",
    "ProcessResult": "fdlab.processing.pipeline",
    "default_out_dir": "fdlab.processing.pipeline",
    "ProcessParams": "fdlab.processing.record",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
