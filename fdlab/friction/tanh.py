"""Tanh-regularised Coulomb friction: ``F_r = Fd tanh(v / eta)``.

A common smooth stand-in for the sign function (beyond the paper, which uses the
viscous band of Eq. 11 and the arctan of Eq. 12): monotone, analytic, and Coulomb
friction in the limit ``eta -> 0``; for ``|v| << eta`` it is a viscous damper
``c = Fd / eta``. The whole law is this class on the :class:`SmoothLaw` contract (and
one registration line in :mod:`fdlab.friction`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fdlab.friction.base import SmoothLaw, param


@dataclass(frozen=True)
class TanhCoulomb(SmoothLaw):
    """Tanh regularisation of Coulomb friction: ``F_r = Fd tanh(v / eta)``.

    Parameters
    ----------
    Fd : float
        Friction force [N], >= 0 (set by ``f_r = Fd / F0``).
    eta : float
        Regularisation velocity [m/s], > 0 (default 1e-3): the force reaches
        ``0.76 Fd`` at ``v = eta``.
    """

    Fd: float = param(help="Friction force", unit="N", low=0.0, force=True, flag=False)
    eta: float = param(1e-3, help="Zero-velocity band", unit="m/s", low=0.0, low_open=True)

    name: ClassVar[str] = "tanh"
    summary: ClassVar[str] = "tanh-regularised Coulomb friction, Fd tanh(v/eta)"
    level: ClassVar[str] = "Fd"
    stiff_parameters: ClassVar[tuple[str, ...]] = ("eta",)

    @property
    def monotone(self) -> bool:
        return True

    @property
    def stick_band(self) -> float:
        return float(self.eta)

    def force(self, v, applied=0.0, z=None):
        """Friction force for velocity ``v`` (vectorised)."""
        return self.Fd * np.tanh(np.asarray(v, dtype=float) / self.eta)

    def rhs(self, v, applied, z):
        return self.Fd * math.tanh(v / self.eta), ()

    def jac(self, v, applied, z):
        th = math.tanh(v / self.eta)
        return self.Fd * th, self.Fd / self.eta * (1.0 - th * th), 0.0, (), (), ()
