"""The rig of section 4 of the paper: shaker, armature, force cell and sledge.

Model
-----
The electrodynamic shaker is a coil force ``G(f) V sin(w t)`` (``V`` the drive voltage
amplitude sent to the current amplifier, ``w = 2 pi f``) acting on an armature of mass
``m_a`` that is damped by the back-EMF, ``c_a``. The armature drives the sledge (mass
``m_s``: sledge, friction head and the sledge-side half of the force cell, the ``m``
of Eq. 18) through a force cell stiff enough to count as rigid, so both move with the
same ``x, v, a``. The sledge feels the friction force ``F_r`` (any law of
:mod:`fdlab.friction`), the bearing damping ``c_b`` and, optionally, a weak spring
``k`` to the frame. With ``F_cell`` the force the armature exerts on the sledge
(what the force cell measures):

    armature:  m_a a = G V sin(w t) - c_a v - F_cell
    sledge:    m_s a = F_cell - c_b v - k x - F_r

Adding the two removes ``F_cell``:

    (m_s + m_a) a = G V sin(w t) - (c_a + c_b) v - k x - F_r,

the scene the simulator solves: ``Scene(m = m_s + m_a, c = c_a + c_b, k = k,
excitation = Excitation.sine(G V, w), law)``. The force cell then reads, from either
equation,

    F_cell = m_s a + F_r + c_b v + k x  =  G V sin(w t) - m_a a - c_a v,

which is not a pure sine: its shape follows the sledge's motion (stick, slip), as the
paper notes ("the force is not a perfect sine wave"). Eq. 18 applied to the record,
``F_cell - m_s a``, gives ``F_r + c_b v + k x``; over one period ``k x v`` integrates to
zero, so Eq. 19 measures ``E_d + c_b * int v^2 dt``. The input work of the coil,
``W_in = int G V sin(w t) v dt``, balances ``E_d + (c_a + c_b) int v^2 dt``.

Gain of the shaker
------------------
The force amplitude against drive voltage rises more steeply at higher frequency
(Fig. 8, "the dynamic behaviour of the electromagnetic shaker"). The amplifier and
shaker are summed up by an empirical second-order gain below its resonance ``f_g``:

    G(f) = G0 / sqrt((1 - (f/f_g)^2)^2 + (2 zeta f/f_g)^2),

so that, for a sledge sliding freely (no friction), the force cell amplitude per volt is

    H(f) = G(f) |k + i w c_b - w^2 m_s| / |k + i w (c_a + c_b) - w^2 (m_s + m_a)|,

which grows with ``f`` through ``G(f)`` and through ``w / |i c_a - w M|``. In stick the
sledge does not move and the cell sees the whole coil force ``G V``: the force
amplitude is not linear in the voltage (section 4.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.excitation import Excitation
from fdlab.friction import FrictionLaw
from fdlab.scene import Scene


@dataclass(frozen=True)
class Rig:
    """Shaker, armature, force cell and sledge (SI units).

    Attributes
    ----------
    sledge_mass : float
        ``m_s`` [kg], the moving mass of Eq. 18 (written to ``rig.toml``).
    armature_mass : float
        ``m_a`` [kg], the shaker armature (coil, table, the shaker-side half of the cell).
    coil_gain : float
        ``G0`` [N/V], the static gain of amplifier and shaker.
    gain_resonance_hz : float
        ``f_g`` [Hz] of the empirical gain ``G(f)``; ``inf`` for a flat gain.
    gain_damping : float
        ``zeta`` of ``G(f)``.
    back_emf_damping : float
        ``c_a`` [N s/m] acting on the armature.
    bearing_damping : float
        ``c_b`` [N s/m] of the sledge's bearings (0: none).
    spring : float
        ``k`` [N/m] of a weak spring from the sledge to the frame (0: none, free mass).
    """

    sledge_mass: float = 1.32
    armature_mass: float = 0.2
    coil_gain: float = 9.8
    gain_resonance_hz: float = 25.0
    gain_damping: float = 0.1
    back_emf_damping: float = 10.0
    bearing_damping: float = 0.0
    spring: float = 0.0

    def __post_init__(self) -> None:
        checks = {
            "sledge_mass": self.sledge_mass > 0,
            "armature_mass": self.armature_mass >= 0,
            "coil_gain": self.coil_gain > 0,
            "gain_resonance_hz": self.gain_resonance_hz > 0,
            "gain_damping": self.gain_damping >= 0,
            "back_emf_damping": self.back_emf_damping >= 0,
            "bearing_damping": self.bearing_damping >= 0,
            "spring": self.spring >= 0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and not math.isnan(value)):
                raise FdlabInputError(f"rig: {name} = {value!r} is out of range; "
                                      "masses and the gain must be > 0, the others >= 0")

    @property
    def moving_mass(self) -> float:
        """``M = m_s + m_a``, the mass the simulator moves."""
        return self.sledge_mass + self.armature_mass

    @property
    def damping(self) -> float:
        """``C = c_a + c_b``, the viscous damping the simulator sees."""
        return self.back_emf_damping + self.bearing_damping

    def gain(self, f: float) -> float:
        """``G(f)`` [N/V] of amplifier and shaker (see the module docstring)."""
        r = f / self.gain_resonance_hz
        den = math.hypot(1.0 - r * r, 2.0 * self.gain_damping * r)
        if not den > 0:
            raise FdlabInputError(
                f"rig: the shaker's gain is infinite at {f:g} Hz = gain_resonance_hz with "
                "gain_damping = 0; give gain_damping > 0 or another frequency")
        return self.coil_gain / den

    def linear_slope(self, f: float) -> float:
        """``H(f)`` [N/V]: force-cell amplitude per drive volt for a friction-free sledge."""
        w = 2.0 * math.pi * f
        num = abs(complex(self.spring - w * w * self.sledge_mass, w * self.bearing_damping))
        den = abs(complex(self.spring - w * w * self.moving_mass, w * self.damping))
        return self.gain(f) * num / den

    def scene(self, drive_v: float, f: float, law: FrictionLaw) -> Scene:
        """The simulator's scene for drive amplitude ``drive_v`` [V] at ``f`` [Hz]."""
        exc = Excitation.sine(F0=self.gain(f) * drive_v, w0=2.0 * math.pi * f)
        return Scene(
            m=self.moving_mass,
            law=law,
            excitation=exc,
            k=self.spring if self.spring > 0 else None,
            c=self.damping if self.damping > 0 else None,
        )

    def force_cell(self, state: dict[str, np.ndarray]) -> np.ndarray:
        """``F_cell = m_s a + F_r + c_b v + k x`` from a sampled periodic solution.

        ``state`` is what :meth:`PeriodicSolution.sample` returns (keys ``x, v, a,
        friction``).
        """
        out = self.sledge_mass * state["a"] + state["friction"]
        if self.bearing_damping:
            out = out + self.bearing_damping * state["v"]
        if self.spring:
            out = out + self.spring * state["x"]
        return out
