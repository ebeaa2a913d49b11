"""Compiled (numba) kernels of the simulator, and the switch that turns them off.

The pure-Python integrators of :mod:`fdlab.simulation` stay the reference; the kernels
here compute the same periodic solutions (the same event-driven period map, closed-form
slip, exact stick, shooting and energies) in compiled code. ``FDLAB_NO_JIT=1`` in the
environment switches every compiled path off (read at each call, so a test can flip it).

This package imports nothing heavy: numba is imported by the kernel modules only, and
they are imported only on the paths that run them (never at ``fdlab`` start).
"""

from __future__ import annotations


def enabled() -> bool:
    """True unless ``FDLAB_NO_JIT`` is set to something other than ``""`` or ``"0"`` (the
    switch :meth:`fdlab.friction.base.FrictionLaw.compiled` reads)."""
    from fdlab.friction.base import _compiled_disabled

    return not _compiled_disabled()
