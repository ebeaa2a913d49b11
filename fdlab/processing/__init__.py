"""Processing of rig records (sections 4.2 and 5): blocks of whole periods, per-record
quantities (Eqs. 18-20), the stick/slip regime, the threshold and the scaling of Eq. 21.

Modules: :mod:`~fdlab.processing.blocks` (period blocks, exact-boundary integrals),
:mod:`~fdlab.processing.quantities` (F_r, E_d, F0, phase), :mod:`~fdlab.processing.stickslip`
(regime per record), :mod:`~fdlab.processing.threshold` (transition per sweep, Eq. 21),
:mod:`~fdlab.processing.pipeline` (run file -> tables and report files) and
:mod:`~fdlab.processing.report` (the threshold report).
"""
