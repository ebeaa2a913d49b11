"""Write SigLab-style records: ``.vos`` (MAT-file Level 5 or 4) and the ASCII ``.txt`` export.

A public API used by the tests and by the synthetic campaign generator. The files
follow ``shared/siglab-export.md``; what is written is exactly what
:mod:`fdlab.io.mat_vos` and :mod:`fdlab.io.siglab_txt` read.

Example
-------
>>> ch = [ChannelSpec("Force", "N", eu_value=10.0, volts=v_force),
...       ChannelSpec("Accel", "g", eu_value=1.0, volts=v_acc)]          # doctest: +SKIP
>>> write_vos("B13_001.vos", ch, sample_rate=2560, trig_delay=-20)     # doctest: +SKIP
>>> write_txt("B13_001.txt", ch, sample_rate=2560, trig_delay=-20)     # doctest: +SKIP
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.io

from fdlab.atomic import atomic_path
from fdlab.io.mat_vos import system_clock_for

LABEL_WIDTH = 20  # ChanLabel / EULabel are NCH x 20 char matrices
KEY_LEVEL5 = "DSPt vos_2 file"
KEY_LEVEL4 = "DSPt vos_1 file"


@dataclass(frozen=True)
class ChannelSpec:
    """One channel to write.

    Give the samples either as ``volts`` (at the analyzer input, what ``TimeDat``
    holds) or as ``values`` in engineering units (``eu_label``); the other follows
    from ``eu_value`` (engineering units per volt). For an EU-off channel
    (``eu_on=False``) the file holds volts and ``eu_label`` should be ``"Volts"``.

    Attributes
    ----------
    label : str
        Channel label (at most 19 characters: a ``~`` terminates it in the file).
    eu_label : str
        Unit label, e.g. ``"N"``, ``"g"``, ``"mm/s"``, ``"um"``, ``"Volts"``.
    eu_value : float
        Engineering units per volt (``ChanStat`` column 3).
    eu_on : bool
        ``ChanStat`` column 2.
    vrng : float
        Input range in volts (``ChanStat`` column 5). The writer does not clip.
    overload : bool
        ``ChanStat`` column 4.
    number : int or None
        Analyzer channel number; None numbers the channels 1, 2, ... in order.
    volts, values : array_like or None
        The samples, exactly one of the two.
    """

    label: str
    eu_label: str
    eu_value: float = 1.0
    eu_on: bool = True
    vrng: float = 10.0
    overload: bool = False
    number: int | None = None
    volts: np.ndarray | None = None
    values: np.ndarray | None = None

    def as_volts(self) -> np.ndarray:
        """The samples in volts at the analyzer input."""
        if (self.volts is None) == (self.values is None):
            raise ValueError(f"channel {self.label!r}: give exactly one of volts= or values=")
        if self.volts is not None:
            return np.asarray(self.volts, dtype=float)
        scale = self.eu_value if self.eu_on else 1.0
        return np.asarray(self.values, dtype=float) / scale

    def as_values(self) -> np.ndarray:
        """The samples as the ``.txt`` export writes them (engineering units, or volts)."""
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        scale = self.eu_value if self.eu_on else 1.0
        return self.as_volts() * scale


def _numbers(channels: Sequence[ChannelSpec]) -> list[int]:
    return [c.number if c.number is not None else i + 1 for i, c in enumerate(channels)]


def _char_matrix(texts: Sequence[str]) -> np.ndarray:
    """NCH x 20 char matrix: each text followed by ``~`` and blank padding."""
    for t in texts:
        if len(t) >= LABEL_WIDTH or "~" in t:
            raise ValueError(f"label {t!r}: at most {LABEL_WIDTH - 1} characters and no '~'")
    return np.array([(t + "~").ljust(LABEL_WIDTH) for t in texts])


def _clock(when: _dt.datetime) -> np.ndarray:
    return np.array(
        [[when.year, when.month, when.day, when.hour, when.minute,
          when.second + when.microsecond * 1e-6]], dtype=float
    )


def vos_variables(
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    *,
    system_clk: float | None = None,
    center_freq: float = 0.0,
    acquired: _dt.datetime | None = None,
    out_function: str | None = "sine1",
    out_f1: float | None = None,
    level: int = 5,
) -> dict[str, np.ndarray]:
    """The variables of a ``.vos`` record as a dict ready for :func:`save_mat`.

    Tests build bad files by changing or deleting entries of this dict.

    Parameters
    ----------
    channels : sequence of ChannelSpec
        All of equal length TDL.
    sample_rate : float
        Samples per second, ``system_clk / d``.
    trig_delay : int
        Trigger delay in samples (negative = pre-trigger); ``Tvec`` starts at
        ``trig_delay / sample_rate``.
    system_clk : float or None
        Base clock; None picks 51200 or 128000, whichever ``sample_rate`` divides.
    center_freq : float
        ``CenterFreq``; anything but 0 makes a zoom record that fdlab refuses.
    acquired : datetime or None
        ``vi_timestamp``; None writes 2007-03-14 15:41:07.
    out_function, out_f1 : str or None, float or None
        Generator settings; None leaves the variable out.
    level : {5, 4}
        Selects the ``key`` text (``vos_2`` for Level 5, ``vos_1`` for Level 4).
    """
    volts = np.column_stack([c.as_volts() for c in channels])
    tdl = volts.shape[0]
    numbers = _numbers(channels)
    if system_clk is None:
        system_clk = system_clock_for(sample_rate)
    chanstat = np.array(
        [[n, float(c.eu_on), float(c.eu_value), float(c.overload), float(c.vrng)]
         for n, c in zip(numbers, channels, strict=True)], dtype=float
    )
    when = acquired or _dt.datetime(2007, 3, 14, 15, 41, 7)
    out: dict[str, np.ndarray] = {
        "key": np.array([KEY_LEVEL5 if level == 5 else KEY_LEVEL4]),
        "SystemClk": np.array([[float(system_clk)]]),
        "SampleRate": np.array([[float(sample_rate)]]),
        "CenterFreq": np.array([[float(center_freq)]]),
        "ChanStat": chanstat,
        "ChanLabel": _char_matrix([c.label for c in channels]),
        "EULabel": _char_matrix([c.eu_label for c in channels]),
        "Navg": np.array([[0.0]]),
        "TrigDelay": np.array([[float(trig_delay)]]),
        "Tvec": (trig_delay + np.arange(tdl, dtype=float)).reshape(-1, 1) / sample_rate,
        "TimeMap": np.array(numbers, dtype=float).reshape(-1, 1),
        "TimeDat": volts,
        "vi_timestamp": _clock(when),
    }
    if out_function is not None:
        out["OutFunction"] = np.array([out_function])
    if out_f1 is not None:
        out["OutF1"] = np.array([[float(out_f1)]])
    return out


def save_mat(path: str | os.PathLike, variables: Mapping[str, np.ndarray], level: int = 5) -> Path:
    """Write ``variables`` as a MAT-file of the given level (5 or 4), atomically."""
    if level not in (4, 5):
        raise ValueError(f"MAT level must be 4 or 5, got {level}")
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        scipy.io.savemat(fh, dict(variables), format=str(level), oned_as="column")
    return path


def write_vos(
    path: str | os.PathLike,
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    *,
    level: int = 5,
    **kwargs,
) -> Path:
    """Write a SigLab ``.vos`` record (MAT Level 5 or 4); keywords as :func:`vos_variables`."""
    return save_mat(path, vos_variables(channels, sample_rate, trig_delay, level=level, **kwargs),
                    level)


def txt_text(
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    *,
    created: _dt.datetime | None = None,
    source_name: str = r"C:\data\record.vos",
    center_freq: float = 0.0,
) -> str:
    """The SigLab ASCII export of a record as one string (see :func:`write_txt`)."""
    values = np.column_stack([c.as_values() for c in channels])
    tdl = values.shape[0]
    numbers = _numbers(channels)
    when = created or _dt.datetime(2007, 3, 14, 15, 41, 7)
    hour12 = when.hour % 12 or 12
    stamp = f"{when:%d-%b-%Y} at {hour12}:{when:%M:%S}{'AM' if when.hour < 12 else 'PM'}"
    over = [str(n) for n, c in zip(numbers, channels, strict=True) if c.overload]
    overload_line = f"Channels overloaded: {','.join(over)}" if over else "No channels were overloaded"
    cols = "".join(
        f"{c.label} ({c.eu_label if c.eu_on else 'Volts'})\t" for c in channels
    )
    header = [
        f"DSPT SigLab VOS Data File created {stamp} for {source_name}",
        "",
        "\tGeneral Setup Parameters",
        f"Acquired data on {len(channels)} channels ( {','.join(map(str, numbers))} )",
        f"Acquired {tdl} points per channel",
        f"Sampled at {sample_rate:g} Hz",
        "All channels have Engineering Units applied if relevant",
        overload_line,
        "Performed 0 averages",
        f"Zoom Center Frequency = {center_freq:g} Hz",
        "",
        f"Time(sec)\t{cols}",
    ]
    table = np.column_stack([(trig_delay + np.arange(tdl)) / sample_rate, values])
    fmt = "\t".join(["%6.8f"] * table.shape[1]) + "\t"
    body = "\n".join(fmt % tuple(row) for row in table)
    return "\n".join(header) + "\n" + body + "\n"


def write_txt(
    path: str | os.PathLike,
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    **kwargs,
) -> Path:
    """Write a SigLab tab-delimited ASCII export (``.txt``), atomically.

    Header lines 1-11, the column header on line 12, then one row per sample with
    every value written ``%6.8f`` and a tab (``shared/siglab-export.md`` section 2).
    Values are in engineering units (volts for an EU-off channel). Keywords as
    :func:`txt_text`.
    """
    path = Path(path)
    text = txt_text(channels, sample_rate, trig_delay, **kwargs)
    with atomic_path(path) as tmp, open(tmp, "w", newline="\n", encoding="ascii") as fh:
        fh.write(text)
    return path
