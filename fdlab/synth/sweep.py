"""The operator's sweep: per frequency, drive levels up then down (section 4.1).

At each excitation frequency the drive amplitude is first increased and then decreased
in small steps. The range is chosen from the Coulomb theory so that both the stick-slip
to continuous-sliding threshold (``f_r = 0.537``, Eq. 6, i.e. ``F0 = Fs / 0.537``) and
the optimum (``f_r = 0.450``, Eq. 8, ``F0 = Fs / 0.450``) are crossed: the levels run
linearly in voltage from ``Fs / (fr_high H(f))`` to ``Fs / (fr_low H(f))``, with ``H(f)``
the force-cell amplitude per volt of the friction-free sledge
(:meth:`fdlab.synth.shaker.Rig.linear_slope`), rounded to the generator's resolution.
In stick-slip the real force amplitude is larger than ``H V`` (the sledge moves less,
so the cell sees more of the coil force, up to ``G V``), so the real ``f_r`` of the lowest
level is somewhat below ``fr_high``; ``fr_high`` must leave room for that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.synth.shaker import Rig
from fdlab.theory import F_OPT, THRESHOLD

#: Most drive levels per direction: an operator's sweep has tens; 1000 levels at two
#: directions is 2000 records per frequency.
MAX_LEVELS = 1000


@dataclass(frozen=True)
class Sweep:
    """Drive levels of one frequency, in normalised friction force of the Coulomb theory.

    Attributes
    ----------
    fr_high : float
        ``Fs / F0`` aimed at by the lowest drive level; above :data:`fdlab.theory.THRESHOLD`
        so the sweep starts in stick-slip.
    fr_low : float
        ``Fs / F0`` aimed at by the highest level; below :data:`fdlab.theory.F_OPT` so the
        sweep passes the maximum of e_d.
    levels : int
        Drive levels per direction (>= 3).
    resolution_v : float
        Generator amplitude resolution [V]; levels are rounded to it.
    """

    fr_high: float = 0.8
    fr_low: float = 0.3
    levels: int = 12
    resolution_v: float = 0.001

    def __post_init__(self) -> None:
        if not (isinstance(self.levels, int) and 3 <= self.levels <= MAX_LEVELS):
            raise FdlabInputError(f"sweep: levels = {self.levels!r}: give an integer from 3 "
                                  f"to {MAX_LEVELS}")
        if not (math.isfinite(self.fr_high) and THRESHOLD < self.fr_high < 1.5):
            raise FdlabInputError(
                f"sweep: fr_high = {self.fr_high!r} must lie above the stick-slip threshold "
                f"{THRESHOLD:.3f} (Eq. 6) and below 1.5, so the sweep starts in stick-slip")
        if not (math.isfinite(self.fr_low) and 0 < self.fr_low < F_OPT):
            raise FdlabInputError(
                f"sweep: fr_low = {self.fr_low!r} must lie in (0, {F_OPT:.3f}) (below the "
                "optimum of Eq. 8), so the sweep passes the maximum of e_d")
        if not (math.isfinite(self.resolution_v) and self.resolution_v > 0):
            raise FdlabInputError(f"sweep: resolution_v = {self.resolution_v!r} must be > 0")

    def drive_levels(self, Fs: float, f: float, rig: Rig) -> np.ndarray:
        """Ascending drive amplitudes [V] for static friction ``Fs`` [N] at ``f`` [Hz]."""
        slope = rig.linear_slope(f)
        lo, hi = Fs / (self.fr_high * slope), Fs / (self.fr_low * slope)
        volts = np.round(np.linspace(lo, hi, self.levels) / self.resolution_v) * self.resolution_v
        volts = np.round(volts, 12)  # drop the float dust of the multiplication
        if volts[0] <= 0 or np.any(np.diff(volts) <= 0):
            raise FdlabInputError(
                f"sweep at {f:g} Hz, Fs = {Fs:g} N: the levels {lo:.4g} .. {hi:.4g} V do not "
                f"give {self.levels} distinct multiples of resolution_v = {self.resolution_v:g} V;"
                " use a finer resolution_v or fewer levels")
        return volts

    def sequence(self, Fs: float, f: float, rig: Rig) -> list[tuple[float, str]]:
        """The acquisition order at one frequency: ``(drive_v, direction)``, up then down.

        Both directions visit every level, the top one twice (once at the end of the
        increase, once at the start of the decrease).
        """
        volts = [float(v) for v in self.drive_levels(Fs, f, rig)]
        return [(v, "up") for v in volts] + [(v, "down") for v in reversed(volts)]
