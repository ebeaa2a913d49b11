"""The SigLab acquisition: sample instants, sensors, analyzer input ranges, 16-bit ADC.

A record is the steady periodic state sampled at ``t_k = tau + (TrigDelay + k) / fs``,
``k = 0 .. TDL-1``: ``fs = SystemClk / d`` (``docs/campaign-format.md`` section 1), a
negative ``TrigDelay`` is the pre-trigger and ``tau``, the trigger instant, falls at a
random phase of the excitation. Each sensor turns its physical quantity into volts at
the analyzer input:

    volts = (signal + offset + drift (t - t_0) + noise) / sensitivity_SI + hum,

with ``offset`` a DC offset (its scene value plus a per-record jitter), ``drift`` a
linear drift (the LDV displacement's), ``noise`` white and Gaussian, all in SI units,
and ``hum`` an electrical pick-up of the mains frequency in volts with a random phase.
The analyzer quantises the volts with a 16-bit converter over ``+-Vrng``: codes
``-32768 .. 32767`` in steps of ``Vrng / 32768``; an input beyond the range sits at the
rail and raises the channel's overload flag (``ChanStat`` column 4).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.io.mat_vos import DECIMATIONS, SYSTEM_CLOCKS
from fdlab.io.siglab_write import ChannelSpec
from fdlab.units import ROLES, lookup_unit

#: Frame lengths (samples per channel) the analyzer stores.
FRAME_MIN, FRAME_MAX = 64, 8192
#: Resolution of the analyzer's converter.
ADC_BITS = 16


@dataclass(frozen=True)
class Acquisition:
    """Sampling settings of the analyzer.

    Attributes
    ----------
    system_clock : float
        ``SystemClk`` [Hz], one of :data:`SYSTEM_CLOCKS`.
    decimation : int
        ``d`` in :data:`DECIMATIONS`; ``SampleRate = system_clock / d``.
    frame_length : int
        ``TDL``, samples per channel, ``FRAME_MIN .. FRAME_MAX``.
    pretrigger : int
        Samples recorded before the trigger (``TrigDelay = -pretrigger``), ``0 .. TDL-1``.
    mains_hz : float
        Frequency of the mains hum [Hz].
    """

    system_clock: float = 51200.0
    decimation: int = 20
    frame_length: int = 8192
    pretrigger: int = 256
    mains_hz: float = 50.0

    def __post_init__(self) -> None:
        if self.system_clock not in SYSTEM_CLOCKS:
            raise FdlabInputError(f"acquisition: system_clock_hz = {self.system_clock!r}: "
                                  f"allowed values are {', '.join(f'{c:g}' for c in SYSTEM_CLOCKS)}")
        if self.decimation not in DECIMATIONS:
            raise FdlabInputError(f"acquisition: decimation = {self.decimation!r}: allowed "
                                  f"values are {', '.join(map(str, DECIMATIONS))}")
        if not (isinstance(self.frame_length, int) and FRAME_MIN <= self.frame_length <= FRAME_MAX):
            raise FdlabInputError(f"acquisition: frame_length = {self.frame_length!r}: "
                                  f"give an integer from {FRAME_MIN} to {FRAME_MAX}")
        if not (isinstance(self.pretrigger, int) and 0 <= self.pretrigger < self.frame_length):
            raise FdlabInputError(f"acquisition: pretrigger = {self.pretrigger!r}: give an "
                                  f"integer from 0 to frame_length - 1 = {self.frame_length - 1}")
        if not self.mains_hz > 0:
            raise FdlabInputError(f"acquisition: mains_hz = {self.mains_hz!r} must be > 0")

    @property
    def sample_rate(self) -> float:
        """``SampleRate = SystemClk / d`` [Hz]."""
        return self.system_clock / self.decimation

    @property
    def trig_delay(self) -> int:
        """``TrigDelay`` in samples (negative: pre-trigger)."""
        return -self.pretrigger

    def duration(self) -> float:
        """Record length ``TDL / SampleRate`` [s]."""
        return self.frame_length / self.sample_rate

    def tvec(self) -> np.ndarray:
        """``Tvec``: sample instants relative to the trigger [s]."""
        return (self.trig_delay + np.arange(self.frame_length)) / self.sample_rate


@dataclass(frozen=True)
class Sensor:
    """One measurement channel: the sensor, its conditioning and the analyzer input.

    Attributes
    ----------
    role : str
        ``force``, ``acceleration``, ``velocity`` or ``displacement``.
    label : str
        ``ChanLabel``.
    unit : str
        The sensor's engineering unit (``N``, ``g``, ``mm/s``, ``um``, ...; a label that
        :mod:`fdlab.units` knows, of the role's quantity).
    sensitivity : float
        Engineering units (``unit``) per volt.
    vrng : float
        Analyzer input range [V].
    eu_on : bool
        Whether the analyzer applies the engineering units. When False the record holds
        volts and ``rig.toml`` gets the sensitivity (``[sensitivity]`` table).
    noise : float
        Standard deviation of white noise [SI unit of the role].
    offset : float
        DC offset [SI].
    offset_jitter : float
        Standard deviation of the offset's change from record to record [SI].
    drift : float
        Linear drift over the record [SI unit per second].
    hum : float
        Amplitude of the mains hum at the analyzer input [V].
    number : int
        Analyzer channel number.
    """

    role: str
    label: str
    unit: str
    sensitivity: float
    vrng: float
    eu_on: bool = True
    noise: float = 0.0
    offset: float = 0.0
    offset_jitter: float = 0.0
    drift: float = 0.0
    hum: float = 0.0
    number: int = 1

    def __post_init__(self) -> None:
        where = f"channels.{self.role}"
        if self.role not in ROLES:
            raise FdlabInputError(f"channels: unknown role {self.role!r}: allowed values are "
                                  f"{', '.join(ROLES)}")
        found = lookup_unit(self.unit)
        if found is None or found[0] != self.role:
            raise FdlabInputError(f"{where}: unit {self.unit!r} is not a unit of {self.role}; "
                                  f"give one fdlab knows (see fdlab.units)")
        for name in ("sensitivity", "vrng"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise FdlabInputError(f"{where}: {name} = {value!r} must be a number > 0")
        for name in ("noise", "offset_jitter", "hum"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise FdlabInputError(f"{where}: {name} = {value!r} must be a number >= 0")
        for name in ("offset", "drift"):
            if not math.isfinite(getattr(self, name)):
                raise FdlabInputError(f"{where}: {name} must be a finite number")
        # at the analyzer input, against its range: an offset there puts every sample
        # at the rail, a hum or noise of that size clips a large part of each record
        # (an all-clipped campaign was written with status 0)
        for name, volts in (("hum", self.hum), ("noise", self.noise / self.si_per_volt),
                            ("offset", abs(self.offset) / self.si_per_volt)):
            if volts >= self.vrng:
                raise FdlabInputError(
                    f"{where}: {name} = {getattr(self, name)!r} is {volts:.3g} V at the "
                    f"analyzer input, at or beyond its range vrng = {self.vrng:g} V, so the "
                    "records would clip; give a value below the range")

    @property
    def si_per_volt(self) -> float:
        """SI units of the role per volt at the analyzer input."""
        return self.sensitivity * lookup_unit(self.unit)[1]

    def channel_spec(self, volts: np.ndarray, overload: bool) -> ChannelSpec:
        """The writer's description of this channel with its samples in volts."""
        if self.eu_on:
            return ChannelSpec(self.label, self.unit, eu_value=self.sensitivity, eu_on=True,
                               vrng=self.vrng, overload=overload, number=self.number,
                               volts=volts)
        return ChannelSpec(self.label, "Volts", eu_value=1.0, eu_on=False, vrng=self.vrng,
                           overload=overload, number=self.number, volts=volts)


def quantise(volts: np.ndarray, vrng: float, bits: int = ADC_BITS) -> tuple[np.ndarray, bool]:
    """Quantise to ``bits`` over ``+-vrng``; return the volts and the overload flag.

    Codes run from ``-2^(bits-1)`` to ``2^(bits-1) - 1`` in steps ``q = vrng / 2^(bits-1)``
    (rounding to the nearest code); inputs beyond the codes sit at the rail. The flag is
    True when the analogue input left ``[-vrng, vrng]``.
    """
    half = 2 ** (bits - 1)
    q = vrng / half
    codes = np.clip(np.rint(volts / q), -half, half - 1)
    overload = bool(np.any(np.abs(volts) > vrng))
    return codes * q, overload


@dataclass(frozen=True)
class Acquired:
    """One acquired channel: quantised volts, the flag, and the noise-free SI signal."""

    sensor: Sensor
    volts: np.ndarray
    overload: bool
    clean: np.ndarray


def acquire(
    signals: Mapping[str, np.ndarray],
    t: np.ndarray,
    sensors: Sequence[Sensor],
    mains_hz: float,
    rng: np.random.Generator,
) -> list[Acquired]:
    """Turn noise-free SI signals into quantised analyzer volts, sensor by sensor.

    Parameters
    ----------
    signals : mapping role -> array
        The physical quantity each sensor sees, SI, sampled at ``t``.
    t : array
        Sample instants [s] (for the drift and the hum).
    sensors : sequence of Sensor
        In channel order. Random numbers are drawn in this order (offset jitter, hum
        phase, noise), so a seeded ``rng`` gives the same record every time.
    mains_hz : float
        Frequency of the hum.
    rng : numpy.random.Generator
    """
    out = []
    for s in sensors:
        clean = np.asarray(signals[s.role], dtype=float)
        offset = s.offset + s.offset_jitter * rng.standard_normal()
        hum_phase = rng.uniform(0.0, 2.0 * np.pi)
        noise = s.noise * rng.standard_normal(clean.shape)
        si = clean + offset + s.drift * (t - t[0]) + noise
        analogue = si / s.si_per_volt
        if s.hum:
            analogue = analogue + s.hum * np.sin(2.0 * np.pi * mains_hz * t + hum_phase)
        volts, overload = quantise(analogue, s.vrng)
        out.append(Acquired(sensor=s, volts=volts, overload=overload, clean=clean))
    return out
