"""Write SigLab-style records: ``.vos`` MAT-files (version 2 or 1) and the ASCII ``.txt`` export.

A public API used by the tests and by the synthetic campaign generator. The layouts are
those SigLab's own code writes (``docs/campaign-format.md``):

* version 2 (:func:`vos2_variables`, the default of :func:`write_vos`): key
  ``DSPt vos_2 file``, the measurement struct ``SLm`` (``clist``, ``tdxvec``,
  ``scmeas(i)`` indexed by channel number with empty entries for the channels outside
  ``clist``, ``ovld``, ...) beside the flat ``ChanStat`` / ``ChanLabel`` / ``EULabel``;
  MAT Level 5 only.
* version 1 (:func:`vos_variables`): key ``DSPt vos_1 file``, flat arrays (``TimeDat``,
  ``TimeMap``, ``Tvec``, ``TrigDelay``); MAT Level 5 or 4.
* the text export (:func:`txt_text`): SigLab's exact header (``Sampled at    2560 Hz``,
  ``No overloads on any channel``, ...), one column per channel number up to the largest
  (all-zero columns for the gaps), every value followed by a tab, CRLF line ends;
  ``layout="old"`` writes the header variant of files re-saved by other tools.

The readers :mod:`fdlab.io.mat_vos` and :mod:`fdlab.io.siglab_txt` are tested against
files built independently of this module (``tests/data``).

Example
-------
>>> ch = [ChannelSpec("Force", "N", eu_value=10.0, volts=v_force),
...       ChannelSpec("Accel", "g", eu_value=1.0, volts=v_acc)]          # doctest: +SKIP
>>> write_vos("B13_001.vos", ch, sample_rate=2560, trig_delay=-20)     # doctest: +SKIP
>>> write_txt("B13_001.txt", ch, sample_rate=2560, trig_delay=-20)     # doctest: +SKIP
"""

from __future__ import annotations

import datetime as _dt
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fdlab.atomic import atomic_path
from fdlab.io.mat_vos import system_clock_for

LABEL_WIDTH = 20  # ChanLabel / EULabel are NCH x 20 char matrices
KEY_V2 = "DSPt vos_2 file"
KEY_V1 = "DSPt vos_1 file"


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
    """The variables of a version-1 ``.vos`` record as a dict ready for :func:`save_mat`.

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
        Unused (kept for callers): version 1 has the same variables in both levels.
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
        "key": np.array([KEY_V1]),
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


def vos2_variables(
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    *,
    center_freq: float = 0.0,
    instrument: str = "vos",
    ovld_reported: bool = True,
    **kwargs,
) -> dict[str, Any]:
    """The variables of a version-2 record (key ``DSPt <instrument>_2 file``, struct
    ``SLm``) as a dict ready for :func:`save_mat` (Level 5).

    ``SLm.scmeas`` has one entry per channel number from 1 to the largest one in use;
    the entries of numbers not in use are empty. ``SLm.ovld`` is 0 (no overload) or the
    overloaded channel numbers, or empty when ``ovld_reported`` is False (the flat
    ``ChanStat`` column 4 then carries the flags). Keywords as :func:`vos_variables`.
    """
    flat = vos_variables(channels, sample_rate, trig_delay, center_freq=center_freq, **kwargs)
    numbers = _numbers(channels)
    tdl = flat["TimeDat"].shape[0]
    fields = ("tdmeas", "label", "eu_on_off", "eu_val", "eu_string", "fs_val",
              "euscale_fac", "db_ref")
    scmeas = np.zeros((1, max(numbers)), dtype=[(f, object) for f in fields])
    for entry in scmeas.flat:  # the channels not in use: every field empty
        for f in fields:
            entry[f] = np.zeros((0, 0))
    for col, (n, c) in enumerate(zip(numbers, channels, strict=True)):
        eu_val = float(c.eu_value)
        scmeas[0, n - 1] = (
            flat["TimeDat"][:, col].reshape(1, -1), c.label, float(c.eu_on), eu_val,
            c.eu_label, float(c.vrng), eu_val if c.eu_on else 1.0, 1.0)
    over = [n for n, c in zip(numbers, channels, strict=True) if c.overload]
    slm = {
        "clist": np.array([numbers], dtype=float),
        "tdxvec": (trig_delay + np.arange(tdl, dtype=float)).reshape(1, -1) / sample_rate,
        "scmeas": scmeas,
        "navg": 0.0,
        "ovld": (np.array([over], dtype=float) if over else 0.0) if ovld_reported
        else np.zeros((0, 0)),
        "zoomcf": float(center_freq),
        "numin": float(len(numbers)),
    }
    out = {k: v for k, v in flat.items()
           if k not in ("TimeDat", "Tvec", "TimeMap", "TrigDelay", "Navg")}
    out["key"] = np.array([f"DSPt {instrument}_2 file"])
    out["ChanStat"] = np.column_stack([flat["ChanStat"], np.ones(len(numbers))])  # + 0 dB ref
    out["UniformFlg"] = np.array([[1.0]])
    out["SLm"] = slm
    return out


def save_mat(path: str | os.PathLike, variables: Mapping[str, Any], level: int = 5) -> Path:
    """Write ``variables`` as a MAT-file of the given level (5 or 4), atomically."""
    import scipy.io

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
    version: int | None = None,
    **kwargs,
) -> Path:
    """Write a SigLab ``.vos`` record; keywords as :func:`vos_variables`.

    ``version`` 2 (the default for MAT Level 5) writes the ``SLm`` struct, version 1
    (the only one MAT Level 4 can hold) the flat arrays.
    """
    version = (2 if level == 5 else 1) if version is None else version
    if version == 2:
        if level != 5:
            raise ValueError("a version-2 record (struct SLm) needs MAT Level 5")
        return save_mat(path, vos2_variables(channels, sample_rate, trig_delay, **kwargs), 5)
    if version != 1:
        raise ValueError(f"record version must be 1 or 2, got {version}")
    return save_mat(path, vos_variables(channels, sample_rate, trig_delay, **kwargs), level)


def _siglab_time(when: _dt.datetime) -> str:
    """``h:mm:s`` + AM/PM as SigLab's exporter writes it: the hour not padded, the
    seconds as MATLAB ``num2str`` gives them (4 decimals at most), and SigLab's
    12-hour rule (hours 0-12 ``AM`` unchanged, 13-23 as 1-11 ``PM``)."""
    sec = when.second + when.microsecond * 1e-6
    sec_text = f"{sec:.4f}".rstrip("0").rstrip(".")
    hour, suffix = (when.hour, "AM") if when.hour <= 12 else (when.hour - 12, "PM")
    return f"{hour}:{when.minute:02d}:{sec_text}{suffix}"


def txt_text(
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    *,
    created: _dt.datetime | None = None,
    source_name: str = r"C:\data\record.txt",
    center_freq: float = 0.0,
    layout: str = "exact",
) -> str:
    """The SigLab ASCII export of a record as one string (see :func:`write_txt`).

    ``layout="exact"`` is what SigLab's exporter writes (line ends are added by
    :func:`write_txt`: CRLF); ``layout="old"`` the variant of a header re-written by
    another tool (``Sampled at 2560 Hz``, ``No channels were overloaded``, one column per
    channel, no gap columns).
    """
    if layout not in ("exact", "old"):
        raise ValueError(f"layout must be 'exact' or 'old', got {layout!r}")
    values = np.column_stack([c.as_values() for c in channels])
    tdl = values.shape[0]
    numbers = _numbers(channels)
    when = created or _dt.datetime(2007, 3, 14, 15, 41, 7)
    over = [n for n, c in zip(numbers, channels, strict=True) if c.overload]
    if layout == "exact":
        stamp = f"{when:%d-%b-%Y} at {_siglab_time(when)}"
        rate = f"Sampled at {sample_rate:7.0f} Hz"
        overload_line = (f"Had Overloads on {chr(len(over))} channels: "
                         f"({' '.join(map(str, over))})" if over
                         else "No overloads on any channel")
        table = np.zeros((tdl, 1 + max(numbers)))
        for col, n in enumerate(numbers):
            table[:, n] = values[:, col]
    else:
        hour12 = when.hour % 12 or 12
        stamp = f"{when:%d-%b-%Y} at {hour12}:{when:%M:%S}{'AM' if when.hour < 12 else 'PM'}"
        rate = f"Sampled at {sample_rate:g} Hz"
        overload_line = (f"Channels overloaded: {','.join(map(str, over))}" if over
                         else "No channels were overloaded")
        table = np.column_stack([np.zeros(tdl), values])
    table[:, 0] = (trig_delay + np.arange(tdl)) / sample_rate
    cols = "".join(
        f"{c.label} ({c.eu_label if c.eu_on else 'Volts'})\t" for c in channels
    )
    header = [
        f"DSPT SigLab VOS Data File created {stamp} for {source_name}",
        "",
        "\tGeneral Setup Parameters",
        f"Acquired data on {len(channels)} channels ( {','.join(map(str, numbers))} )",
        f"Acquired {tdl} points per channel",
        rate,
        "All channels have Engineering Units applied if relevant",
        overload_line,
        "Performed 0 averages",
        f"Zoom Center Frequency = {center_freq:g} Hz",
        "",
        f"Time(sec)\t{cols}",
    ]
    fmt = "\t".join(["%6.8f"] * table.shape[1]) + "\t"
    buf = io.StringIO()
    np.savetxt(buf, table, fmt=fmt, delimiter="", newline="\n")
    return "\n".join(header) + "\n" + buf.getvalue()


def write_txt(
    path: str | os.PathLike,
    channels: Sequence[ChannelSpec],
    sample_rate: float,
    trig_delay: int = 0,
    **kwargs,
) -> Path:
    """Write a SigLab tab-delimited ASCII export (``.txt``), atomically.

    Header lines 1-11, the column header on line 12, then one row per sample with
    every value written ``%6.8f`` and a tab. Values are in engineering units (volts for
    an EU-off channel). SigLab ran on Windows: the exact layout has CRLF line ends and
    the Windows code page (cp1252: ``µm`` is one byte). Keywords as :func:`txt_text`.
    """
    path = Path(path)
    text = txt_text(channels, sample_rate, trig_delay, **kwargs)
    if kwargs.get("layout", "exact") != "old":
        text = text.replace("\n", "\r\n")
    try:
        data = text.encode("cp1252")
    except UnicodeEncodeError:  # a label outside the Windows code page: UTF-8, as a copy
        data = text.encode("utf-8")  # through another system would have it
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)
    return path
