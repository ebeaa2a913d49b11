"""The synthetic acquisition: sampling instants, quantisation, sensors, noise, offsets."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fdlab.errors import FdlabInputError
from fdlab.synth.acquisition import Acquisition, Sensor, acquire, quantise


def test_tvec_starts_at_the_pretrigger_and_steps_by_the_sample_period():
    acq = Acquisition(system_clock=51200.0, decimation=20, frame_length=8192, pretrigger=256)
    t = acq.tvec()
    assert acq.sample_rate == 2560.0
    assert acq.trig_delay == -256
    assert t[0] == -256 / 2560.0
    assert t.shape == (8192,)
    assert_allclose(np.diff(t), 1 / 2560.0, rtol=1e-12)
    assert t[256] == 0.0  # the trigger instant is sample 256


@pytest.mark.parametrize("kwargs, field", [
    ({"system_clock": 48000.0}, "system_clock_hz"),
    ({"decimation": 3}, "decimation"),
    ({"frame_length": 8193}, "frame_length"),
    ({"frame_length": 32}, "frame_length"),
    ({"pretrigger": 8192}, "pretrigger"),
    ({"pretrigger": -1}, "pretrigger"),
])
def test_bad_acquisition_settings_are_named(kwargs, field):
    with pytest.raises(FdlabInputError, match=field):
        Acquisition(**kwargs)


def test_quantise_steps_rails_and_overload():
    vrng = 0.5
    q = vrng / 32768  # 16 bits over +-vrng
    v = np.array([0.0, 0.4 * q, 0.6 * q, -1.4 * q, 0.49, -0.49])
    out, over = quantise(v, vrng)
    assert_allclose(out, [0.0, 0.0, q, -q, round(0.49 / q) * q, -round(0.49 / q) * q])
    assert not over
    out, over = quantise(np.array([0.0, 0.7, -0.7]), vrng)
    assert over
    assert out[1] == vrng - q and out[2] == -vrng  # codes 32767 and -32768
    # exactly at the range is not an overload (the flag is for inputs beyond it)
    assert not quantise(np.array([vrng]), vrng)[1]


def _sensor(**kw) -> Sensor:
    base = dict(role="acceleration", label="Accel", unit="g", sensitivity=10.0, vrng=0.5)
    base.update(kw)
    return Sensor(**base)


def test_sensor_si_per_volt_and_unit_checks():
    assert_allclose(_sensor().si_per_volt, 98.0665)
    assert_allclose(Sensor("velocity", "LDV vel", "mm/s", 25.0, 2.0).si_per_volt, 0.025)
    with pytest.raises(FdlabInputError, match="not a unit of acceleration"):
        _sensor(unit="mm/s")
    with pytest.raises(FdlabInputError, match="vrng"):
        _sensor(vrng=0.0)
    with pytest.raises(FdlabInputError, match="noise"):
        _sensor(noise=-1.0)


def test_noise_free_channel_is_the_signal_within_half_a_step():
    t = np.arange(4096) / 1280.0
    a = 2.0 * np.sin(2 * np.pi * 13.0 * t)  # m/s^2
    s = _sensor()
    (ch,) = acquire({"acceleration": a}, t, [s], 50.0, np.random.default_rng(0))
    step = s.vrng / 32768 * s.si_per_volt  # one code in m/s^2
    assert np.max(np.abs(ch.volts * s.si_per_volt - a)) <= 0.5 * step * (1 + 1e-9)
    assert not ch.overload
    assert_allclose(ch.clean, a)


def test_offset_and_drift_are_added_in_si():
    t = np.linspace(-0.1, 3.1, 4096)
    s = Sensor("displacement", "LDV disp", "um", 200.0, 5.0, offset=1e-4, drift=2e-5)
    (ch,) = acquire({"displacement": np.zeros_like(t)}, t, [s], 50.0, np.random.default_rng(1))
    expected = 1e-4 + 2e-5 * (t - t[0])
    step = s.vrng / 32768 * s.si_per_volt
    assert np.max(np.abs(ch.volts * s.si_per_volt - expected)) <= 0.5 * step * (1 + 1e-9)


def test_noise_level_and_hum_amplitude():
    fs, n = 1280.0, 8192
    t = np.arange(n) / fs
    s = _sensor(noise=0.05, hum=0.01)  # 0.05 m/s^2 rms noise, 10 mV of 50 Hz hum
    (ch,) = acquire({"acceleration": np.zeros(n)}, t, [s], 50.0, np.random.default_rng(2))
    volts = ch.volts
    # hum: 50 Hz is bin 50 * n / fs = 320 exactly, so its amplitude is 2 |X_k| / n
    spec = np.fft.rfft(volts)
    k = round(50.0 * n / fs)
    assert_allclose(2 * abs(spec[k]) / n, 0.01, rtol=0.05)  # noise in the bin: ~0.5 %
    hum_free = volts - 2 * np.real(spec[k] * np.exp(2j * np.pi * k * np.arange(n) / n)) / n
    # sample std of 8192 normal values scatters by 1/sqrt(2 n) = 0.8 %; 4 % is 5 sigma
    assert_allclose(np.std(hum_free) * s.si_per_volt, 0.05, rtol=0.04)


def test_same_generator_state_gives_the_same_volts():
    t = np.arange(1024) / 1280.0
    s = _sensor(noise=0.05, offset=0.1, offset_jitter=0.01, hum=0.001)
    sig = {"acceleration": np.sin(t)}
    one = acquire(sig, t, [s], 50.0, np.random.default_rng(7))[0].volts
    two = acquire(sig, t, [s], 50.0, np.random.default_rng(7))[0].volts
    other = acquire(sig, t, [s], 50.0, np.random.default_rng(8))[0].volts
    assert np.array_equal(one, two)
    assert not np.array_equal(one, other)
