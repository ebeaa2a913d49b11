"""The core data model: one SigLab record, as read from its file and as processed.

Every reader in :mod:`fdlab.io` returns a :class:`Record`: the file's channels with
their labels and calibration. Samples are float64 and in SI (N, m/s^2, m/s, m) when the
channel was recorded with engineering units on; a channel recorded with EU off stays in
volts (``quantity == "voltage"``) until :func:`fdlab.campaign.assign_roles` applies the
sensitivity from ``rig.toml``.

The same :class:`Record` carries, once the channels are assigned to their roles, the
role mapping and the manifest fields: what the run-file reader (:mod:`fdlab.runfile.reader`)
yields (:meth:`Record.from_arrays`) and what the processing
(:mod:`fdlab.processing.record`) takes, so one record type goes from the file readers
through the run file to the results. ``RunRecord`` is another name of it, kept for the
code that names a record by role so.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fdlab.checks import (
    in_physical_range,
    nonfinite_samples,
    require_finite_samples,
    require_physical,
)
from fdlab.errors import FdlabInputError
from fdlab.units import SI_UNIT


@dataclass(frozen=True)
class Clipping:
    """Samples found at the analyzer's range limit.

    Attributes
    ----------
    samples : int
        Number of samples at +-range (within the detector's tolerance).
    runs : int
        Number of runs of consecutive such samples.
    method : str
        ``"vrng"`` (compared with the channel's Vrng in volts) or ``"plateau"`` (no Vrng
        known, as in a ``.txt`` export: runs of equal samples at the channel's extremes);
        ``"run-file"`` for a record read back from a run file (the count the ingest
        stored; ``runs`` then only says whether there were any).
    """

    samples: int = 0
    runs: int = 0
    method: str = "vrng"

    @property
    def clipped(self) -> bool:
        return self.samples > 0


@dataclass(frozen=True)
class Channel:
    """One channel of a record.

    Attributes
    ----------
    label : str
        ``ChanLabel`` text (before the first ``~``) or the ``.txt`` column label.
    number : int
        Analyzer channel number (``ChanStat`` column 1).
    data : numpy.ndarray
        Samples, float64, in ``unit``.
    quantity : str
        ``force``, ``acceleration``, ``velocity``, ``displacement`` or ``voltage``.
    source_unit : str
        The unit label as written in the file (``EULabel`` or ``.txt`` column unit).
    eu_on : bool
        Engineering units applied by the analyzer.
    eu_value : float
        Engineering units (``source_unit``) per volt; NaN when the file does not say
        (``.txt`` export), 1 for an EU-off channel.
    scale_to_si : float
        The factor that took the file's numbers to ``data`` (volts or engineering
        units to SI); ``data / scale_to_si`` gives back the file's numbers.
    vrng : float
        Input range in volts (``ChanStat`` column 5); NaN when unknown.
    overload : bool
        Overload flag written by the analyzer.
    clipping : Clipping
        Samples at the range limit found by the reader.
    sensitivity_source : str
        ``"file"`` (EU value from the record), ``"rig.toml"`` (applied by the campaign
        for an EU-off channel), ``"export"`` (the ``.txt`` export was already scaled)
        or ``"none"`` (still in volts).
    """

    label: str
    number: int
    data: np.ndarray
    quantity: str
    source_unit: str
    eu_on: bool
    eu_value: float
    scale_to_si: float
    vrng: float
    overload: bool
    clipping: Clipping = field(default_factory=Clipping)
    sensitivity_source: str = "file"

    @property
    def unit(self) -> str:
        """The SI unit of ``data``."""
        return SI_UNIT[self.quantity]

    def replace(self, **changes) -> Channel:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Record:
    """One time record: channels of equal length sampled together.

    Attributes
    ----------
    source : pathlib.Path
        The file it was read from.
    format : str
        Reader format name (``vos`` or ``siglab-txt``) plus detail in ``format_detail``.
    sample_rate : float
        Samples per second.
    trig_delay : int
        Trigger delay in samples; the first sample is at ``t0 = trig_delay / sample_rate``
        seconds (negative for pre-trigger). Whole for a file's record; a record made
        from arrays with a start between samples has a fractional one.
    channels : tuple of Channel
        In file column order.
    sha256 : str
        Hex SHA-256 of the source file's bytes.
    format_detail : str
        The MAT level and the record's ``key`` (``MAT level 5, DSPt vos_2 file``), or
        ``ASCII export`` and the export banner's date and time as text (``ASCII export,
        created 14-Mar-2007 at 3:41:7.2031PM``: SigLab's 12-hour form, kept verbatim).
    acquired : str
        Acquisition time, ISO 8601 without zone, or ``""`` when the file has none.
    out_function : str
        Generator function (``OutFunction``), ``""`` when absent.
    out_f1 : float
        Generator frequency in Hz (``OutF1``), NaN when absent.
    roles : dict
        Role (``force``, ``acceleration``, ``velocity``, ``displacement``) -> channel
        label, once assigned (empty for a record just read from its file); the role
        properties (:attr:`force`, ...) read the channels through it.
    name, file : str
        Run-file group name and source file name (manifest).
    series, direction : str
    excitation_hz, drive_v : float
        Manifest fields; NaN when unknown.
    sequence, manifest_index : int
    check_values : bool
        Refuse non-physical values at construction (:func:`check_record_values`); True
        for every file reader. False for the records of a run file or of arrays: the
        processing rejects a record with NaN samples on its own (drop code
        ``nonfinite_samples``) instead of the whole run.
    """

    source: Path
    format: str
    sample_rate: float
    trig_delay: int
    channels: tuple[Channel, ...]
    sha256: str
    format_detail: str = ""
    acquired: str = ""
    out_function: str = ""
    out_f1: float = math.nan
    roles: dict[str, str] = field(default_factory=dict, kw_only=True)
    name: str = field(default="", kw_only=True)
    file: str = field(default="", kw_only=True)
    series: str = field(default="", kw_only=True)
    excitation_hz: float = field(default=math.nan, kw_only=True)
    drive_v: float = field(default=math.nan, kw_only=True)
    direction: str = field(default="", kw_only=True)
    sequence: int = field(default=0, kw_only=True)
    manifest_index: int = field(default=0, kw_only=True)
    check_values: bool = field(default=True, kw_only=True, repr=False, compare=False)

    def __post_init__(self) -> None:
        labels = [c.label for c in self.channels]
        for label in labels:
            if labels.count(label) > 1:
                raise FdlabInputError(
                    f"{self.source}: ChanLabel: two channels are labelled {label!r}; "
                    "give each channel its own label in SigLab and export again"
                )
        lengths = {c.data.shape for c in self.channels}
        if len(lengths) > 1:
            raise FdlabInputError(
                f"{self.source}: channels have different lengths {sorted(lengths)}"
            )
        if self.check_values:
            check_record_values(self)

    @property
    def n_samples(self) -> int:
        return int(self.channels[0].data.shape[0]) if self.channels else 0

    @property
    def t0(self) -> float:
        """Time of the first sample in seconds (negative for pre-trigger)."""
        return self.trig_delay / self.sample_rate

    @property
    def duration(self) -> float:
        """``n_samples / sample_rate`` in seconds."""
        return self.n_samples / self.sample_rate

    def time(self) -> np.ndarray:
        """Sample instants in seconds, ``(trig_delay + k) / sample_rate``."""
        return (self.trig_delay + np.arange(self.n_samples)) / self.sample_rate

    def channel(self, label: str) -> Channel:
        """The channel with this label; FdlabInputError naming the labels present."""
        for c in self.channels:
            if c.label == label:
                return c
        present = ", ".join(repr(c.label) for c in self.channels)
        raise FdlabInputError(
            f"{self.source}: ChanLabel: no channel labelled {label!r} (labels: {present})"
        )

    def replace(self, **changes) -> Record:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------ by role
    @classmethod
    def from_arrays(cls, force: np.ndarray, acceleration: np.ndarray | None = None,
                    velocity: np.ndarray | None = None, displacement: np.ndarray | None = None,
                    *, sample_rate: float, t0: float = 0.0, excitation_hz: float,
                    labels: dict[str, str] | None = None,
                    overload: dict[str, bool] | None = None,
                    clipped: dict[str, int] | None = None, sha256: str = "",
                    format_name: str = "arrays", **manifest) -> Record:
        """A record by role from SI arrays (the run file's records, or arrays in Python).

        Each array becomes a channel of its role (quantity = role, SI units, EU and range
        unknown: NaN), labelled ``labels[role]`` (default: the role). ``t0`` [s] gives
        the trigger delay ``t0 * sample_rate`` (whole samples when it is within 1e-6 of
        them, as for every record of a file). ``overload``/``clipped``: role -> flag /
        clipped sample count. ``format_name``: what :attr:`format` says (``run-file`` for
        the run-file reader's). ``manifest``: ``name``, ``file``, ``series``, ``drive_v``,
        ``direction``, ``sequence``, ``manifest_index``. Values are not checked
        (``check_values = False``).
        """
        labels, overload, clipped = labels or {}, overload or {}, clipped or {}
        arrays = {"force": force, "acceleration": acceleration, "velocity": velocity,
                  "displacement": displacement}
        channels = tuple(
            Channel(labels.get(role, role), k + 1, data, role, SI_UNIT[role], True, math.nan,
                    1.0, math.nan, bool(overload.get(role, False)),
                    Clipping(int(clipped.get(role, 0)), int(bool(clipped.get(role, 0))),
                             "run-file"), "file")
            for k, (role, data) in enumerate(arrays.items()) if data is not None)
        delay = float(t0) * float(sample_rate)
        whole = round(delay)
        return cls(Path(str(manifest.get("file", ""))), format_name, float(sample_rate),
                   whole if abs(delay - whole) < 1e-6 else delay, channels, sha256,
                   roles={c.quantity: c.label for c in channels},
                   excitation_hz=float(excitation_hz), check_values=False, **manifest)

    def role(self, role: str) -> Channel | None:
        """The channel of ``role``, or None (no such role assigned)."""
        label = self.roles.get(role)
        return None if label is None else self.channel(label)

    def _data(self, role: str) -> np.ndarray | None:
        ch = self.role(role)
        return None if ch is None else ch.data

    @property
    def force(self) -> np.ndarray | None:
        """Force samples, N (role ``force``)."""
        return self._data("force")

    @property
    def acceleration(self) -> np.ndarray | None:
        """Acceleration samples, m/s^2 (None in a loop campaign)."""
        return self._data("acceleration")

    @property
    def velocity(self) -> np.ndarray | None:
        """Velocity samples, m/s (None in a loop campaign)."""
        return self._data("velocity")

    @property
    def displacement(self) -> np.ndarray | None:
        """Displacement samples, m; None when the rig has no displacement channel."""
        return self._data("displacement")

    @property
    def overload(self) -> dict[str, bool]:
        """Role -> the analyzer's overload flag of that channel."""
        return {r: self.channel(lab).overload for r, lab in self.roles.items()}

    @property
    def clipped(self) -> dict[str, bool]:
        """Role -> whether samples of that channel were found at the range limit."""
        return {r: self.channel(lab).clipping.clipped for r, lab in self.roles.items()}

    @property
    def flagged(self) -> bool:
        """True when any channel of a role has the overload flag or was clipped."""
        return any(self.overload.values()) or any(self.clipped.values())

    @property
    def meta(self) -> dict:
        """The manifest fields that lead a row of ``records.csv``."""
        return {"file": self.file, "series": self.series, "excitation_hz": self.excitation_hz,
                "direction": self.direction, "drive_v": self.drive_v, "sequence": self.sequence}


def check_record_values(record: Record) -> None:
    """Refuse a record that no measurement can give, with one line naming the file and
    the channel: a sample rate outside its physical range, NaN or Inf samples, an EU
    value that is zero, negative (an inverted channel: its energies would come out
    negative) or beyond any sensor's (:data:`fdlab.checks.PHYSICAL_RANGES`).

    Every reader builds a :class:`Record`, so every record passes here
    (``Record.__post_init__``), whatever its format. NaN EU values are allowed: a
    ``.txt`` export does not say its EU value.
    """
    if not in_physical_range("sample_rate_hz", record.sample_rate):
        require_physical("sample_rate_hz", record.sample_rate, f"{record.source}")
    for ch in record.channels:
        where = f"{record.source}: channel {ch.label!r}"
        if nonfinite_samples(ch.data) is not None:
            require_finite_samples(ch.data, where, "samples")
        eu = ch.eu_value
        if not (isinstance(eu, float) and math.isnan(eu)) and \
                not in_physical_range("eu_per_volt", eu):
            try:
                require_physical("eu_per_volt", eu, where, "EU value")
            except FdlabInputError as exc:
                hint = ("; a negative EU value inverts the channel (correct the sensor's "
                        "sensitivity in SigLab)" if isinstance(eu, int | float) and eu < 0 else "")
                raise FdlabInputError(f"{exc}{hint}") from None


#: the record by role (the run-file reader's and the processing's name of :class:`Record`)
RunRecord = Record
