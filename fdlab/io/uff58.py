"""Reader of Universal File Format dataset 58 time records (Simcenter Testlab, modal
software), with pyuff.

A UFF file is a sequence of datasets; a record's channels are its datasets 58 of
function type 1 (time response), one per channel, joined into one record by their
function fields (all of one load case) and told apart by their node fields (response
entity, node and direction). Each dataset gives its time axis (even abscissa spacing,
``abscissa_min`` and ``abscissa_inc`` in s) and its unit (``ordinate_axis_units_lab``,
checked against ``ordinate_spec_data_type`` where that names a quantity). A channel's
label, which ``rig.toml`` ``[channels]`` names, is the dataset's first ID line
(``id1``), or ``<entity>:<node>:<direction>`` (e.g. ``NONE:1:+Z``) when ``id1`` is blank.
Other datasets (151 header, 164 units, ...) are skipped.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from fdlab.errors import FdlabInputError
from fdlab.io.channels import TIME_UNITS, trig_delay, unit_channel
from fdlab.io.guard import guarded
from fdlab.io.registry import content_check, file_head
from fdlab.io.source import read_source
from fdlab.record import Record

FORMAT = "uff58"
EXTENSIONS = (".uff", ".unv", ".uf")
DESCRIPTION = "Universal File Format, datasets 58 of time responses (one per channel)"
WRITER = "the test software (Universal File, dataset 58)"

#: function type of a time response (UFF dataset 58, record 6 field 1)
TIME_RESPONSE = 1
#: ordinate data types of real values (2 single, 4 double precision)
REAL_TYPES = (2, 4)
#: abscissa data type of time (17) or unknown (0)
TIME_ABSCISSA = (0, 17)
#: ordinate specific data types that name a quantity fdlab has a role for
SPEC_QUANTITY = {8: "displacement", 9: "force", 11: "velocity", 12: "acceleration",
                 13: "force"}
DIRECTIONS = {0: "S", 1: "+X", 2: "+Y", 3: "+Z", 4: "+RX", 5: "+RY", 6: "+RZ",
              -1: "-X", -2: "-Y", -3: "-Z", -4: "-RX", -5: "-RY", -6: "-RZ"}
#: the datasets' abscissa start and increment agree to this relative difference (one
#: value per acquisition, written with 6 or more significant digits)
TIME_RTOL = 1e-6
_BLANK = ("", "NONE")


@content_check
def is_uff58(path: str | os.PathLike) -> bool:
    """True when the file is a Universal File whose first datasets include a dataset 58;
    never raises (reads the start of the file only)."""
    lines = file_head(path, 65536).split(b"\n")
    if not lines or lines[0].strip() != b"-1":
        return False
    # a dataset starts with a "-1" line followed by its number ("58", "58b")
    return any(a.strip() == b"-1" and b.strip().split(b" ")[0] in (b"58", b"58b")
               for a, b in zip(lines, lines[1:], strict=False))


def read_uff58(path: str | os.PathLike) -> Record:
    """Read a UFF58 time record (one dataset per channel).

    Returns
    -------
    Record
        Channels in SI (``V`` channels stay in volts) in dataset order; ``eu_value`` and
        ``vrng`` NaN; clipping from plateaus at a channel's extremes.

    Raises
    ------
    FdlabInputError
        Not a UFF file or damaged; no dataset 58; a dataset that is no time response,
        complex, unevenly sampled, of another load case, node and direction twice, a
        unit missing, unknown or not of the quantity its data type names, datasets of
        different time axes.
    """
    path = Path(path)
    raw, sha256 = read_source(path)  # pyuff reads the file itself again, by name
    with guarded(path, "UFF dataset 58", WRITER):
        return _read(path, raw, sha256)


def _delimiters(raw: bytes) -> int | None:
    """The number of ``-1`` lines that open and close the datasets of an ASCII file, or
    None for a file with binary datasets (``58b``), whose bytes may hold such a line."""
    lines = raw.split(b"\n")
    if any(line.strip().startswith(b"58b") for line in lines):
        return None
    return sum(1 for line in lines if line.strip() == b"-1")


def _sets(path: Path, raw: bytes) -> list[tuple[int, dict]]:
    import pyuff

    try:
        uff = pyuff.UFF(str(path))
        types = list(uff.get_set_types())
        # pyuff reads a truncated file up to its last whole dataset: the rest is lost in
        # silence, so the datasets' delimiters are counted (two per dataset)
        marks = _delimiters(raw)
        if marks is not None and (marks != 2 * len(types) or raw.rstrip()[-2:] != b"-1"):
            raise FdlabInputError(
                f"{path}: the Universal File is damaged or truncated ({marks} '-1' dataset "
                f"delimiters for {len(types)} whole datasets; every dataset begins and ends "
                "with one); export it again")
        index = [i for i, t in enumerate(types) if int(t) == 58]
        if not index:
            raise FdlabInputError(f"{path}: no dataset 58 (dataset types "
                                  f"{sorted({int(t) for t in types})}); export the time "
                                  "records as UFF dataset 58")
        sets = uff.read_sets(index)
    except FdlabInputError:
        raise
    except Exception as exc:  # noqa: BLE001 - pyuff raises bare Exception on damaged files
        detail = " ".join(str(exc).split())[:100]
        raise FdlabInputError(f"{path}: the Universal File is damaged or truncated "
                              f"({type(exc).__name__}: {detail}); export it again") from None
    if isinstance(sets, dict):
        sets = [sets]
    return list(zip(index, sets, strict=True))


def _text(d: dict, key: str) -> str:
    v = d.get(key, "")
    return v.strip() if isinstance(v, str) else str(v)


def _number(path: Path, where: str, d: dict, key: str) -> float:
    try:
        v = float(d[key])
    except (KeyError, TypeError, ValueError):
        raise FdlabInputError(f"{path}: {where}: {key} missing or not a number; the dataset "
                              "is damaged: export it again") from None
    if not math.isfinite(v):
        raise FdlabInputError(f"{path}: {where}: {key} is {v}; the dataset is damaged")
    return v


def _label(d: dict) -> str:
    id1 = _text(d, "id1")
    if id1 not in _BLANK:
        return id1
    direction = DIRECTIONS.get(int(d.get("rsp_dir", 0)), str(d.get("rsp_dir")))
    return f"{_text(d, 'rsp_ent_name') or 'NONE'}:{int(d.get('rsp_node', 0))}:{direction}"


def _read(path: Path, raw: bytes, sha256: str) -> Record:
    sets = _sets(path, raw)
    nodes: dict[tuple, int] = {}
    axis = None  # (t0, dt, n, load case) of the first dataset
    channels = []
    for number, (i, d) in enumerate(sets, start=1):
        label = _label(d)
        where = f"dataset {i + 1} ({label!r})"
        func = int(_number(path, where, d, "func_type"))
        if func != TIME_RESPONSE:
            raise FdlabInputError(f"{path}: {where}: function type {func}, not a time "
                                  f"response ({TIME_RESPONSE}); export the time records, "
                                  "not spectra or frequency responses")
        if int(_number(path, where, d, "ord_data_type")) not in REAL_TYPES:
            raise FdlabInputError(f"{path}: {where}: ord_data_type {d['ord_data_type']}: "
                                  "complex or unknown values; a time record is real")
        if int(_number(path, where, d, "abscissa_spacing")) != 1:
            raise FdlabInputError(f"{path}: {where}: uneven abscissa spacing; export the "
                                  "record evenly sampled")
        if int(_number(path, where, d, "abscissa_spec_data_type")) not in TIME_ABSCISSA:
            raise FdlabInputError(f"{path}: {where}: abscissa data type "
                                  f"{d['abscissa_spec_data_type']} is not time (17)")
        t_unit = _text(d, "abscissa_axis_units_lab")
        t_scale = 1.0 if t_unit in _BLANK else TIME_UNITS.get(t_unit)
        if t_scale is None:
            raise FdlabInputError(f"{path}: {where}: abscissa unit {t_unit!r} is not a time "
                                  f"unit ({', '.join(TIME_UNITS)})")
        t0 = _number(path, where, d, "abscissa_min") * t_scale
        dt = _number(path, where, d, "abscissa_inc") * t_scale
        if not dt > 0:
            raise FdlabInputError(f"{path}: {where}: abscissa_inc {dt:g} s is not a positive "
                                  "sample period")
        data = np.asarray(d.get("data"))
        if data.dtype.kind not in "biuf" or data.ndim != 1:
            raise FdlabInputError(f"{path}: {where}: data of type {data.dtype} and shape "
                                  f"{data.shape}, not one row of real numbers")
        if data.size != int(_number(path, where, d, "num_pts")):
            raise FdlabInputError(f"{path}: {where}: {data.size} samples but num_pts says "
                                  f"{d['num_pts']}; the dataset is damaged: export it again")
        case = int(_number(path, where, d, "load_case_id"))
        if axis is None:
            axis = (t0, dt, data.size, case)
        elif case != axis[3]:
            raise FdlabInputError(f"{path}: {where}: load case {case}, but the first dataset "
                                  f"is of load case {axis[3]}; keep one record (load case) "
                                  "per file")
        elif not math.isclose(dt, axis[1], rel_tol=TIME_RTOL):
            raise FdlabInputError(f"{path}: {where}: abscissa_inc {dt:g} s differs from the "
                                  f"first dataset's {axis[1]:g} s; a record's channels share "
                                  "one sample rate")
        elif not math.isclose(t0, axis[0], rel_tol=0, abs_tol=TIME_RTOL * axis[1] * axis[2]):
            raise FdlabInputError(f"{path}: {where}: abscissa_min {t0:g} s differs from the "
                                  f"first dataset's {axis[0]:g} s; a record's channels start "
                                  "together")
        elif data.size != axis[2]:
            raise FdlabInputError(f"{path}: {where}: {data.size} samples but the first "
                                  f"dataset has {axis[2]}; a record's channels have one length")
        node = (_text(d, "rsp_ent_name"), int(d.get("rsp_node", 0)), int(d.get("rsp_dir", 0)))
        if node in nodes:
            raise FdlabInputError(
                f"{path}: {where}: the same response node and direction ({node[0]} node "
                f"{node[1]} {DIRECTIONS.get(node[2], node[2])}) as dataset {nodes[node] + 1}; "
                "each channel is one dataset: remove the duplicate")
        nodes[node] = i
        unit = _text(d, "ordinate_axis_units_lab")
        if unit in _BLANK:
            raise FdlabInputError(f"{path}: {where}: no unit (ordinate_axis_units_lab is "
                                  "blank); export the record with its engineering units")
        ch = unit_channel(path, where, label, number, data, unit, " (ordinate_axis_units_lab)")
        spec = SPEC_QUANTITY.get(int(d.get("ordinate_spec_data_type", 0)))
        if spec is not None and ch.quantity not in (spec, "voltage"):
            raise FdlabInputError(
                f"{path}: {where}: unit {unit!r} is a unit of {ch.quantity}, but "
                f"ordinate_spec_data_type {d['ordinate_spec_data_type']} says {spec}; "
                "correct the unit or the data type in the export")
        channels.append(ch)
    t0, dt, n, case = axis
    if n < 2:
        raise FdlabInputError(f"{path}: {n} sample(s) per channel; a record needs at least 2")
    fs = 1.0 / dt
    return Record(source=path, format=FORMAT, sample_rate=fs, trig_delay=trig_delay(t0, fs),
                  channels=tuple(channels), sha256=sha256,
                  format_detail=f"UFF58, {len(channels)} datasets, load case {case}")
