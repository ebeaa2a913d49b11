"""fdlab: friction-damper experiments.

Simulation of a harmonically forced mass with friction (exact stick/slip), the
closed-form Coulomb theory, and processing of SigLab-style rig measurements, after
the paper *Prediction and validation of the energy dissipation of a friction
damper* (sections 2-5). The input format: ``docs/campaign-format.md``.
"""

__version__ = "0.1.0"
