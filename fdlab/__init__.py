"""fdlab: friction-damper experiments.

Simulation of a harmonically forced mass with friction (exact stick/slip), the
closed-form Coulomb theory, and processing of SigLab-style rig measurements, after
the paper in ``shared/seed-paper.txt`` (sections 2-5).
"""

__version__ = "0.1.0"
