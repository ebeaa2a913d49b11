"""Tanh-regularised Coulomb friction: ``F_r = Fd tanh(v / eta)``.

A common smooth stand-in for the sign function (beyond the paper, which uses the
viscous band of Eq. 11 and the arctan of Eq. 12): monotone, analytic, and Coulomb
friction in the limit ``eta -> 0``; for ``|v| << eta`` it is a viscous damper
``c = Fd / eta``. The whole law is this class on the :class:`~fdlab.friction.SmoothLaw` contract (and
one registration line in :mod:`fdlab.friction`); its parameters ``Fd`` and ``eta`` are
those of :class:`~fdlab.friction.laws.RegularisedCoulomb`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fdlab.friction.laws import RegularisedCoulomb


@dataclass(frozen=True)
class TanhCoulomb(RegularisedCoulomb):
    """Tanh regularisation of Coulomb friction: ``F_r = Fd tanh(v / eta)``.

    Parameters
    ----------
    Fd : float
        Friction force [N], >= 0 (set by ``f_r = Fd / F0``).
    eta : float
        Regularisation velocity [m/s], > 0 (default 1e-3): the force reaches
        ``0.76 Fd`` at ``v = eta``.
    """

    name: ClassVar[str] = "tanh"
    summary: ClassVar[str] = "tanh-regularised Coulomb friction, Fd tanh(v/eta)"
    compiled_kind: ClassVar[str | None] = "tanh"

    def force(self, v, applied=0.0, z=None):
        """Friction force for velocity ``v`` (vectorised)."""
        return self.Fd * np.tanh(np.asarray(v, dtype=float) / self.eta)

    def rhs(self, v, applied, z):
        return self.Fd * math.tanh(v / self.eta), ()

    def jac(self, v, applied, z):
        th = math.tanh(v / self.eta)
        return self.Fd * th, self.Fd / self.eta * (1.0 - th * th), 0.0, (), (), ()
