"""The rig physics of the synthetic campaigns, checked against closed forms and quadrature.

Nothing here compares the generator with itself: the force cell in stick and for a
frictionless sledge has closed forms; the records, read back by fdlab's readers, must
satisfy the sledge's equation of motion with the friction law's own forces; the energy
balance is re-integrated independently of the simulator's quadrature.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fdlab.campaign import assign_roles, load_rig
from fdlab.friction import Coulomb
from fdlab.io import read_record
from fdlab.simulation import find_periodic_solution
from fdlab.synth.generate import generate_campaign, plan_campaign, solve_record
from fdlab.synth.scene_file import parse_scene
from fdlab.synth.shaker import Rig
from fdlab.synth.truth import period_grid

QUIET = {"noise": 0.0, "offset": 0.0, "offset_jitter": 0.0, "drift": 0.0, "hum": 0.0}

#: A noise-free scene with every rig term switched on (bearing damping, spring). 16 Hz at
#: 1280 Hz is exactly 80 samples per period, so Eq. 19 over whole periods has no
#: fractional-period error and the comparison below is limited by quantisation alone.
NOISE_FREE = {
    "campaign": {"txt_every": 2, "mat4_every": 2},
    "rig": {"bearing_damping_ns_per_m": 0.4, "spring_n_per_m": 300.0},
    "acquisition": {"decimation": 40, "frame_length": 4096, "pretrigger": 100},
    "sweep": {"levels": 3},
    "channels": {role: dict(QUIET) for role in ("force", "acceleration", "velocity",
                                                 "displacement")},
    "series": [{"name": "N", "Fs": 0.6, "gamma": 0.8, "frequencies_hz": [16]}],
}


@pytest.fixture(scope="module")
def noise_free(tmp_path_factory):
    scene = parse_scene(NOISE_FREE)
    folder = tmp_path_factory.mktemp("synth") / "quiet"
    generate_campaign(scene, folder)
    import pandas as pd

    truth = pd.read_csv(folder / "truth.csv")
    return scene, folder, truth


def _lsb(sensor) -> float:
    """One 16-bit step of a channel in SI."""
    return sensor.vrng / 32768 * sensor.si_per_volt


def test_force_cell_in_stick_is_the_whole_coil_force():
    # Fs far above the coil force: the sledge never moves, so the cell carries G V sin(wt)
    rig = Rig()
    f, V = 14.0, 0.05
    sol = find_periodic_solution(rig.scene(V, f, Coulomb(Fs=10.0)))
    assert sol.regime == "stick"
    t = period_grid(sol.period, 512)
    assert_allclose(rig.force_cell(sol.sample(t)), rig.gain(f) * V * np.sin(2 * np.pi * f * t),
                    atol=1e-12)


def test_force_cell_of_a_frictionless_sledge_follows_the_linear_transfer():
    # Fs = 1e-6 N against ~1 N of force: the cell amplitude is H(f) V to ~1e-6, and the
    # closed form H(f) is evaluated independently here from the complex impedances
    rig = Rig(bearing_damping=0.3, spring=200.0)
    f, V = 15.0, 0.1
    w = 2 * np.pi * f
    sol = find_periodic_solution(rig.scene(V, f, Coulomb(Fs=1e-6)), tol=1e-10)
    t = period_grid(sol.period, 4096)
    cell = rig.force_cell(sol.sample(t))
    z_sledge = -w**2 * rig.sledge_mass + 1j * w * rig.bearing_damping + rig.spring
    z_all = -w**2 * rig.moving_mass + 1j * w * rig.damping + rig.spring
    expected = rig.gain(f) * V * abs(z_sledge / z_all)
    assert_allclose(0.5 * (cell.max() - cell.min()), expected, rtol=1e-5)
    assert_allclose(rig.linear_slope(f) * V, expected, rtol=1e-12)


def test_force_per_volt_rises_with_frequency_as_in_fig8():
    rig = Rig()
    slopes = [rig.linear_slope(f) for f in (13, 14, 15, 16, 17, 18)]
    assert all(b > a for a, b in zip(slopes, slopes[1:], strict=False))
    assert slopes[3] / slopes[0] > 1.15  # a visible change between 13 and 16 Hz


def test_velocity_is_the_integral_of_the_acceleration(noise_free):
    # sample() gives v from the solver's phases and a from the equation of motion; the
    # two agree only if the phases solve the ODE. Cumulative trapezoid on 2^16 points per
    # period: error ~ h * (jump of a at a stick onset) ~ 1e-5 of the velocity amplitude.
    scene, _, _ = noise_free
    for rec in plan_campaign(scene)[:3]:
        sol = solve_record(scene, rec)
        t = np.linspace(0.0, sol.period, 2**16 + 1)
        s = sol.sample(t)
        integral = np.concatenate(([0.0], np.cumsum(0.5 * (s["a"][1:] + s["a"][:-1]) * np.diff(t))))
        vmax = np.max(np.abs(s["v"]))
        assert np.max(np.abs(s["v"] - s["v"][0] - integral)) < 2e-5 * vmax


def test_energy_balance_input_work_is_friction_plus_viscous_losses(noise_free):
    # W_in = E_d + (c_a + c_b) int v^2 dt: the simulator's Gauss-Legendre energies against
    # an independent periodic rectangle rule on 2^15 points (error < 1e-7 relative at the
    # kinks of v); tolerance 1e-6 of W_in.
    scene, _, truth = noise_free
    for rec, row in zip(plan_campaign(scene), truth.itertuples(), strict=True):
        sol = solve_record(scene, rec)
        t = period_grid(sol.period, 2**15)
        s = sol.sample(t)
        dt = sol.period / t.size
        w_in = np.sum(s["force"] * s["v"]) * dt
        e_d = np.sum(s["friction"] * s["v"]) * dt
        viscous = scene.rig.damping * np.sum(s["v"] ** 2) * dt
        assert_allclose(w_in, row.W_in_J, rtol=1e-6)
        assert_allclose(e_d, row.E_d_J, rtol=1e-6)
        assert_allclose(row.W_in_J, row.E_d_J + viscous, rtol=1e-6)
        assert_allclose(row.E_shaker_J + row.E_eq19_J - row.E_d_J, viscous, rtol=1e-6)


def test_records_satisfy_the_sledge_equation_of_motion(noise_free):
    # F_cell - m_s a - c_b v - k x is the friction force of the law: +-Fd while sliding
    # and within [-Fs, Fs] in stick. Read through fdlab's readers (SI), so the channel
    # scaling of the writer and the sensors is checked too. Tolerance: half a 16-bit step
    # of each channel in the sum (the .txt export adds 1e-8 of the EU, negligible).
    scene, folder, truth = noise_free
    rig_toml = load_rig(folder / "rig.toml")
    rig = scene.rig
    tol = 0.5 * (_lsb(scene.sensor("force")) + rig.sledge_mass * _lsb(scene.sensor("acceleration"))
                 + rig.bearing_damping * _lsb(scene.sensor("velocity"))) + 1e-9
    fmts = set()
    for rec, row in zip(plan_campaign(scene), truth.itertuples(), strict=True):
        record = read_record(folder / rec.file)
        fmts.add(record.format)
        ch = assign_roles(record, rig_toml)
        sol = solve_record(scene, rec)
        t = row.trigger_time_s + record.time()
        x = sol.sample(t)["x"]  # the spring's reference; the LDV's origin is arbitrary
        fr = (ch["force"].data - rig.sledge_mass * ch["acceleration"].data
              - rig.bearing_damping * ch["velocity"].data - rig.spring * x)
        v = ch["velocity"].data
        law = rec.law
        sliding = np.abs(v) > 1e-3  # 40 steps of the velocity channel away from rest
        assert sliding.sum() > 0.3 * v.size
        assert np.max(np.abs(fr[sliding] - law.Fd * np.sign(v[sliding]))) < tol
        assert np.max(np.abs(fr)) < law.Fs + tol
        # the displacement is x up to a constant (the LDV's origin)
        dx = ch["displacement"].data - x
        assert np.ptp(dx) < _lsb(scene.sensor("displacement")) + 1e-12
    assert fmts == {"vos", "siglab-txt"}


def test_eq19_and_eq20_on_the_records_give_the_truth(noise_free):
    # Whole periods of exactly 80 samples: Eq. 19 (rectangle rule, error O(80^-2) at the
    # kinks of F_r v, ~1e-3) and Eq. 20 (a sampled peak is low by at most
    # 1 - cos(pi / 80) = 7.7e-4 of the amplitude) agree with the truth to 0.3 %.
    scene, folder, truth = noise_free
    rig_toml = load_rig(folder / "rig.toml")
    m = scene.rig.sledge_mass
    for row in truth.itertuples():
        record = read_record(folder / row.file)
        ch = assign_roles(record, rig_toml)
        P = record.sample_rate / row.excitation_hz
        assert P == 80
        n = int(record.n_samples // P)
        F = ch["force"].data[: n * 80]
        fr = F - m * ch["acceleration"].data[: n * 80]
        e19 = np.sum(fr * ch["velocity"].data[: n * 80]) / record.sample_rate / n
        assert_allclose(e19, row.E_eq19_J, rtol=3e-3)
        blocks = F.reshape(n, 80)
        f0 = np.mean(blocks.max(axis=1) - blocks.min(axis=1)) / 2
        assert_allclose(f0, row.F0_N, rtol=3e-3)
        assert_allclose(row.e_d, m * (2 * math.pi * row.excitation_hz) ** 2 * row.E_d_J
                        / row.F0_N**2, rtol=1e-12)
        assert_allclose(row.f_r, row.Fs_N / row.F0_N, rtol=1e-12)
