"""Reader of NI TDMS records (LabVIEW, NI DAQ), with npTDMS.

A TDMS file holds groups of channels. Every channel of a record is a waveform: its
properties ``wf_increment`` (the sample period in s) and ``wf_start_offset`` (the time
of its first sample, s) give the time axis, and ``unit_string`` its unit
(``docs/campaign-format.md``, section 3; ``V`` for a channel recorded in volts). The
channel's label, which ``rig.toml`` ``[channels]`` names, is the channel's name, or
``group/channel`` when two groups hold a channel of that name. All channels must share
one time axis.
"""

from __future__ import annotations

import logging
import math
import os
import struct
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.io.channels import trig_delay, unit_channel
from fdlab.io.guard import guarded
from fdlab.io.registry import content_check, file_head
from fdlab.io.source import read_source
from fdlab.record import Record

FORMAT = "tdms"
EXTENSIONS = (".tdms",)
DESCRIPTION = "NI TDMS file: waveform channels with wf_increment and unit_string"
WRITER = "the NI software"
#: the lead-in tag of a TDMS segment
MAGIC = b"TDSm"
#: the channels' sample periods and start offsets agree to this relative difference (one
#: double written by one DAQ task; 1e-9 forgives a period written as a decimal)
TIME_RTOL = 1e-9


@content_check
def is_tdms(path: str | os.PathLike) -> bool:
    """True when the file starts with a TDMS segment's lead-in; never raises."""
    return file_head(path, 4) == MAGIC


def read_tdms(path: str | os.PathLike) -> Record:
    """Read a TDMS record.

    Returns
    -------
    Record
        Channels in SI (``V`` channels stay in volts), in file order; ``eu_value`` and
        ``vrng`` NaN; clipping from plateaus at a channel's extremes.

    Raises
    ------
    FdlabInputError
        Not a TDMS file or damaged; no channel; a channel without ``wf_increment`` or
        ``unit_string``, with an unknown unit, non-numeric or of another length, sample
        period or start than the others.
    """
    path = Path(path)
    raw, sha256 = read_source(path)
    with guarded(path, "TDMS file", WRITER):
        return _read(path, raw, sha256)


def _open(path: Path, raw: bytes):
    import io

    from nptdms import TdmsFile

    if raw[:4] != MAGIC:
        raise FdlabInputError(f"{path}: not a TDMS file (it does not start with {MAGIC!r}); "
                              "export the record again as TDMS")
    # npTDMS reads what it can of a truncated file and logs a warning: that is a damaged
    # record here (samples are missing), refused with its words
    caught: list[str] = []
    handler = _Collect(caught)
    log = logging.getLogger("nptdms")
    log.addHandler(handler)
    propagate, log.propagate = log.propagate, False
    try:
        tdms = TdmsFile.read(io.BytesIO(raw))
    except (ValueError, KeyError, IndexError, EOFError, OSError, TypeError, OverflowError,
            MemoryError, struct.error) as exc:
        caught.insert(0, f"{type(exc).__name__}: {exc}")
        tdms = None
    finally:
        log.removeHandler(handler)
        log.propagate = propagate
    if caught:
        detail = " ".join(caught[0].split())[:100]
        raise FdlabInputError(f"{path}: the TDMS file is damaged or truncated ({detail}); "
                              "export it again")
    return tdms


class _Collect(logging.Handler):
    """Keeps the messages of npTDMS's warnings."""

    def __init__(self, into: list[str]) -> None:
        super().__init__(logging.WARNING)
        self.into = into

    def emit(self, record: logging.LogRecord) -> None:
        self.into.append(record.getMessage())


def _prop(path: Path, where: str, props: dict, name: str, hint: str) -> float:
    if name not in props:
        raise FdlabInputError(f"{path}: {where}: no {name} property; {hint}")
    try:
        value = float(props[name])
    except (TypeError, ValueError):
        raise FdlabInputError(f"{path}: {where}: {name} {props[name]!r} is not a number; "
                              f"{hint}") from None
    if not math.isfinite(value):
        raise FdlabInputError(f"{path}: {where}: {name} is {value}; {hint}")
    return value


def _read(path: Path, raw: bytes, sha256: str) -> Record:
    tdms = _open(path, raw)
    found = [(g.name, c) for g in tdms.groups() for c in g.channels()]
    if not found:
        raise FdlabInputError(f"{path}: no channels in the TDMS file; export the record with "
                              "its channels")
    names = [c.name for _, c in found]
    hint = "write the record as waveforms (NI: wf_increment, wf_start_offset, unit_string)"
    dt = t0 = None
    n = None
    channels = []
    for number, (group, ch) in enumerate(found, start=1):
        label = ch.name if names.count(ch.name) == 1 else f"{group}/{ch.name}"
        where = f"channel {label!r} (group {group!r})"
        props = dict(ch.properties)
        inc = _prop(path, where, props, "wf_increment", hint)
        if not inc > 0:
            raise FdlabInputError(f"{path}: {where}: wf_increment {inc:g} s is not a positive "
                                  f"sample period; {hint}")
        start = _prop(path, where, props, "wf_start_offset", hint) \
            if "wf_start_offset" in props else 0.0
        unit = props.get("unit_string")
        if not isinstance(unit, str) or not unit.strip():
            raise FdlabInputError(f"{path}: {where}: no unit_string property; set the "
                                  "channel's unit (e.g. N, mm, m/s) in the acquisition software")
        data = ch[:]
        if not isinstance(data, np.ndarray) or data.dtype.kind not in "biuf":
            kind = getattr(getattr(data, "dtype", None), "name", type(data).__name__)
            raise FdlabInputError(f"{path}: {where}: samples of type {kind}, not real "
                                  "numbers; a record channel holds numeric samples")
        if dt is None:
            dt, t0, n = inc, start, data.size
        elif not math.isclose(inc, dt, rel_tol=TIME_RTOL):
            raise FdlabInputError(f"{path}: {where}: wf_increment {inc:g} s differs from the "
                                  f"first channel's {dt:g} s; a record's channels share one "
                                  "sample rate")
        elif not math.isclose(start, t0, rel_tol=0, abs_tol=TIME_RTOL * dt * max(1, n)):
            raise FdlabInputError(f"{path}: {where}: wf_start_offset {start:g} s differs from "
                                  f"the first channel's {t0:g} s; a record's channels start "
                                  "together")
        elif data.size != n:
            raise FdlabInputError(f"{path}: {where}: {data.size} samples but the first "
                                  f"channel has {n}; a record's channels have one length")
        channels.append(unit_channel(path, where, label, number, data, unit,
                                     " (unit_string)"))
    if n < 2:
        raise FdlabInputError(f"{path}: {n} sample(s) per channel; a record needs at least 2")
    fs = 1.0 / dt
    return Record(source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay(t0, fs),
                  channels=tuple(channels), sha256=sha256,
                  format_detail=f"TDMS, {len(channels)} channels in "
                                f"{len({g for g, _ in found})} group(s), "
                                f"wf_start_offset {t0:g} s")
