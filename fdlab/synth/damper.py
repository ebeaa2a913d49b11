"""A synthetic displacement-driven friction damper: a loop campaign (``rig.toml`` mode =
``"loop"``) for ``fdlab process --mode loop``.

An actuator drives the damper through ``x(t) = X a(t) sin(2 pi f t)``, the envelope
``a(t)`` rising linearly over ``ramp_cycles`` periods, steady for ``steady_cycles`` and
falling over ``ramp_cycles``. The damper is a Jenkins element (a Coulomb slider of slip
force ``Fs`` behind a contact stiffness ``k_t``: the play operator, exact at every
sample) in parallel with a viscous part ``c v``. Its steady loop has the closed-form area

    E_d = 4 Fs (X - Fs / k_t) + pi c w X^2          (X > Fs / k_t)

the force at zero velocity is ``+-Fs`` (friction level ``Fs``, secant stiffness
``Fs / X``); ``truth.csv`` holds these per record. The records are SigLab version-2
``.vos`` files with the load cell (N), the stroke (mm) and its velocity (mm/s), with
Gaussian noise. A scene file is a ``[damper]`` table (``synthetic/damper.toml``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdlab.atomic import output_folder, write_text_atomic
from fdlab.campaign import MANIFEST_FILE, RIG_FILE
from fdlab.checks import require_int, require_keys, require_range
from fdlab.errors import FdlabInputError
from fdlab.io.siglab_write import ChannelSpec, write_vos
from fdlab.tomlfile import read_toml

TRUTH_FILE = "truth.csv"
WRITER = "fdlab synth"
LABELS = {"force": "Load", "displacement": "Stroke", "velocity": "Stroke vel"}

#: key -> (default, low, high): the ranges keep the loop inside the channels' +-10 V
#: (10 N/V, 0.2 mm/V, 20 mm/s/V) and the record between 3 and 1000 cycles
KEYS: dict[str, tuple] = {
    "seed": (0, 0, 2**32 - 1),
    "slip_force_n": (20.0, 1e-3, 90.0),
    "contact_stiffness_n_m": (2e5, 1.0, 1e12),
    "viscous_n_s_m": (0.0, 0.0, 1e3),
    "frequency_hz": (10.0, 0.1, 200.0),
    "amplitudes_mm": ([0.2, 0.4, 0.8], 1e-4, 1.9),
    "ramp_cycles": (2, 0, 100),
    "steady_cycles": (10, 3, 1000),
    "sample_rate_hz": (2560.0, 51.2, 128000.0),
    "force_noise_n": (0.0, 0.0, 10.0),
    "displacement_noise_mm": (0.0, 0.0, 0.1),
}


@dataclass(frozen=True)
class DamperScene:
    """A ``[damper]`` scene (see :data:`KEYS` for the keys and their ranges)."""

    path: Path
    seed: int
    slip_force_n: float
    contact_stiffness_n_m: float
    viscous_n_s_m: float
    frequency_hz: float
    amplitudes_mm: tuple[float, ...]
    ramp_cycles: int
    steady_cycles: int
    sample_rate_hz: float
    force_noise_n: float
    displacement_noise_mm: float


def is_damper_scene(doc: dict) -> bool:
    """True when a parsed scene file describes a displacement-driven damper."""
    return isinstance(doc.get("damper"), dict)


def load_damper_scene(path: str | os.PathLike) -> DamperScene:
    """Parse and check a ``[damper]`` scene file (one-line refusals naming the key)."""
    path = Path(path)
    doc = read_toml(path, "scene file")
    require_keys(doc, f"{path}: top level", ("damper",))
    table = doc.get("damper")
    if not isinstance(table, dict):
        raise FdlabInputError(f"{path}: damper must be a table [damper]")
    where = f"{path}: [damper]"
    require_keys(table, where, tuple(KEYS))
    values = {}
    for key, (default, lo, hi) in KEYS.items():
        v = table.get(key, default)
        if isinstance(default, list):
            if not isinstance(v, list) or not v:
                raise FdlabInputError(f"{where}: {key} must be a non-empty list of numbers")
            values[key] = tuple(require_range(x, where, key, lo, hi) for x in v)
        elif isinstance(default, int):
            values[key] = require_int(v, where, key, lo, hi)
        else:
            values[key] = require_range(v, where, key, lo, hi)
    from fdlab.io.mat_vos import siglab_rates

    if values["sample_rate_hz"] not in siglab_rates():
        raise FdlabInputError(f"{where}: sample_rate_hz {values['sample_rate_hz']:g} is not a "
                              "SigLab rate (51200 or 128000 Hz / 1, 2, 4, 10, 20, 40, 100, "
                              "200, 400, 1000)")
    if values["frequency_hz"] * 8 > values["sample_rate_hz"]:
        raise FdlabInputError(f"{where}: sample_rate_hz must be at least 8 x frequency_hz")
    return DamperScene(path=path, **values)


def play(x: np.ndarray, slip: float, stiffness: float) -> np.ndarray:
    """The Jenkins element's force at the samples of ``x`` (play operator of width
    ``2 slip / stiffness``), starting unloaded."""
    out = np.empty_like(x)
    z = 0.0  # the slider's position
    width = slip / stiffness
    for i, xi in enumerate(x.tolist()):
        if xi - z > width:
            z = xi - width
        elif xi - z < -width:
            z = xi + width
        out[i] = stiffness * (xi - z)
    return out


def signals(scene: DamperScene, amplitude_m: float) -> dict[str, np.ndarray]:
    """Noise-free ``t``, ``x``, ``v`` and ``F`` of one record (SI)."""
    f, fs = scene.frequency_hz, scene.sample_rate_hz
    r, s = scene.ramp_cycles, scene.steady_cycles
    period = 1.0 / f
    total = (2 * r + s) * period
    t = np.arange(int(math.ceil(total * fs)) + 1) / fs
    if r:
        env = np.clip(np.minimum(t / (r * period), (total - t) / (r * period)), 0.0, 1.0)
        denv = np.where(t < r * period, 1.0 / (r * period),
                        np.where(t > (r + s) * period, -1.0 / (r * period), 0.0))
    else:
        env, denv = np.ones_like(t), np.zeros_like(t)
    w = 2 * math.pi * f
    x = amplitude_m * env * np.sin(w * t)
    v = amplitude_m * (denv * np.sin(w * t) + env * w * np.cos(w * t))
    force = play(x, scene.slip_force_n, scene.contact_stiffness_n_m) + scene.viscous_n_s_m * v
    return {"t": t, "x": x, "v": v, "force": force}


def closed_form(scene: DamperScene, amplitude_m: float) -> dict[str, float]:
    """The steady loop's E_d, friction level, secant stiffness and zeta_eq (module
    docstring); a stroke inside the play (X <= Fs / k_t) dissipates only viscously."""
    fs, k, c = scene.slip_force_n, scene.contact_stiffness_n_m, scene.viscous_n_s_m
    x = amplitude_m
    w = 2 * math.pi * scene.frequency_hz
    slip = x > fs / k
    ed = (4 * fs * (x - fs / k) if slip else 0.0) + math.pi * c * w * x * x
    friction = fs if slip else k * x
    k_sec = friction / x
    return {"X_m": x, "Ed_J": ed, "friction_N": friction, "k_sec_N_m": k_sec,
            "zeta_eq": ed / (2 * math.pi * k_sec * x * x)}


def generate_damper_campaign(scene: DamperScene, out_dir: str | os.PathLike,
                             seed: int | None = None, *, overwrite: bool = False) -> int:
    """Write the loop campaign of ``scene`` into ``out_dir`` (atomically, as ``fdlab
    synth``); returns the number of records."""
    import tomli_w

    rng = np.random.default_rng(scene.seed if seed is None else seed)
    rows, truth = [], []
    f = scene.frequency_hz
    with output_folder(Path(out_dir), WRITER, inputs=[scene.path], flag="--overwrite",
                       overwrite=overwrite) as tmp:
        for i, amp_mm in enumerate(scene.amplitudes_mm, start=1):
            s = signals(scene, amp_mm * 1e-3)
            n = s["t"].size
            force = s["force"] + scene.force_noise_n * rng.standard_normal(n)
            x_mm = s["x"] * 1e3 + scene.displacement_noise_mm * rng.standard_normal(n)
            name = f"D{f:g}_{i:03d}.vos"
            write_vos(tmp / name, [
                ChannelSpec(LABELS["force"], "N", eu_value=10.0, values=force),
                ChannelSpec(LABELS["displacement"], "mm", eu_value=0.2, values=x_mm),
                ChannelSpec(LABELS["velocity"], "mm/s", eu_value=20.0, values=s["v"] * 1e3),
            ], scene.sample_rate_hz, 0, out_f1=f)
            rows.append(f"{name},D,{f:g},{amp_mm:g},up,{i}")
            truth.append({"file": name, **closed_form(scene, amp_mm * 1e-3)})
        rig = {"rig": {"mode": "loop"}, "channels": dict(LABELS)}
        write_text_atomic(tmp / RIG_FILE, "# synthetic displacement-driven damper (fdlab "
                          "synth); ground truth in truth.csv\n" + tomli_w.dumps(rig))
        write_text_atomic(tmp / MANIFEST_FILE, "file,series,excitation_hz,drive_v,direction,"
                          "sequence\n" + "\n".join(rows) + "\n")
        cols = list(truth[0])
        write_text_atomic(tmp / TRUTH_FILE, ",".join(cols) + "\n" + "".join(
            ",".join(str(r[c]) if isinstance(r[c], str) else repr(r[c]) for c in cols) + "\n"
            for r in truth))
    return len(rows)
