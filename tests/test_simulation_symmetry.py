"""Half-period symmetric shooting against shooting on the full period.

With a half-wave-symmetric excitation fdlab shoots on ``G(z) = -P_{T/2}(z)``; the full
period is then reconstructed by ``z(t + T/2) = -z(t)``. Each case is solved both ways
(``use_symmetry=False`` shoots on the full period, the path every other test of the
simulator was written against) and the two must agree to the accuracy of the
integrator used.
"""

import numpy as np
import pytest

from fdlab.excitation import Excitation
from fdlab.friction import make_law
from fdlab.scene import Scene
from fdlab.simulation import find_periodic_solution

SINE = Excitation.sine(1.0, 1.0)

# (law, params, scene extras, tolerance on e_d / state / samples): closed-form slip is
# exact to rounding (both paths ~1e-14, so 1e-10); DOP853 slip at rtol 1e-12 with
# shooting to 1e3 rtol (1e-9); smooth laws (LSODA 1e-11, shooting to 1e-10) 1e-7
CASES = [
    ("coulomb", {"Fs": 0.3}, {}, 1e-10),  # continuous sliding
    ("coulomb", {"Fs": 0.7}, {}, 1e-10),  # stick-slip
    ("coulomb", {"Fs": 0.5, "Fd": 0.35}, {}, 1e-10),  # Fs > Fd
    ("coulomb", {"Fs": 0.3}, {"k": 0.5, "c": 0.1}, 1e-10),  # spring and damper
    ("coulomb", {"Fs": 0.2}, {"c": 0.3}, 1e-10),  # free mass with a damper
    ("stribeck", {"Fs": 0.4, "gamma": 0.7, "vs": 0.1}, {}, 1e-8),
    ("stribeck", {"Fs": 0.6, "gamma": 0.7, "vs": 0.01}, {}, 1e-8),
    ("stribeck", {"Fs": 0.4, "gamma": 0.7, "vs": 0.1}, {"k": 0.3, "c": 0.05}, 1e-8),
    ("arctan", {"Fd": 0.4, "eps": 1e3}, {}, 1e-7),
    ("switch", {"Fd": 0.85, "eta": 1e-3, "alpha": 10.0}, {}, 1e-7),  # short slips near the peak
    ("lugre", {"Fs": 0.5, "gamma": 0.7, "vs": 0.1, "sigma0": 1e4, "sigma1": 100.0}, {}, 1e-7),
]


@pytest.mark.parametrize("law,params,extra,tol", CASES)
def test_half_period_shooting_equals_full_period(law, params, extra, tol):
    exc = Excitation.fourier(1.0, sin=[1.0, 0.0, 0.15]) if law == "coulomb" and "k" in extra else SINE
    scene = Scene(m=1.0, law=make_law(law, **params), excitation=exc, **extra)
    sym = find_periodic_solution(scene)
    full = find_periodic_solution(scene, use_symmetry=False)
    assert sym.converged and full.converged
    assert "half-period" in sym.message and "half-period" not in full.message
    assert sym.e_d == pytest.approx(full.e_d, rel=tol, abs=tol)
    assert sym.W_in == pytest.approx(full.W_in, rel=tol, abs=tol)
    assert sym.E_damper == pytest.approx(full.E_damper, rel=tol, abs=tol)
    assert sym.regime == full.regime
    assert sym.stick_fraction == pytest.approx(full.stick_fraction, abs=max(tol, 1e-6 if law in ("arctan", "lugre", "switch") else tol))
    # the shooting state: velocity (and position where there is a spring)
    k = 0 if "k" in extra else 1
    assert np.allclose(sym.state0[k:], full.state0[k:], atol=10 * tol)
    # Floquet multipliers of the full period: DG^2 against the full-period monodromy
    # (by finite differences where there is a spring, step 1e-7 of the scale: 1e-5; for
    # smooth laws step sqrt(rtol) ~ 3e-6 on a stiff right-hand side, whose curvature makes
    # the O(step) error of the difference quotient 5e-5 for LuGre: 1e-3)
    fd = 1e-3 if law in ("arctan", "lugre", "switch") else 1e-5 if "k" in extra else 1e-9
    assert np.allclose(np.sort(np.abs(sym.floquet)), np.sort(np.abs(full.floquet)), atol=fd)
    # the reconstructed second half of the period (samples across the whole period)
    t = np.linspace(0.0, 2 * scene.period, 1001)
    a, b = sym.sample(t), full.sample(t)
    for key in ("v", "friction", "a"):
        assert np.max(np.abs(a[key] - b[key])) < 1e3 * tol, key
    # positions agree up to the free mass's neutral offset
    dx = a["x"] - b["x"]
    assert np.max(np.abs(dx - dx[0])) < 1e3 * tol
    # energy balance of the symmetric solution on its own
    assert abs(sym.energy_mismatch) < 1e2 * tol


def test_free_mass_symmetric_solution_does_not_drift():
    sol = find_periodic_solution(Scene(m=1.0, law=make_law("coulomb", Fs=0.3), excitation=SINE))
    assert sol.drift == 0.0
    x = sol.sample(np.array([0.0, sol.period, 7 * sol.period]))["x"]
    assert np.allclose(x, x[0], atol=1e-12)


@pytest.mark.parametrize("exc,symmetric", [
    (Excitation.sine(1.0, 1.0), True),
    (Excitation.fourier(1.0, sin=[1.0, 0.0, 0.2], cos=[0.1, 0.0, 0.05]), True),
    (Excitation.fourier(1.0, sin=[1.0, 0.2]), False),  # 2nd harmonic
    (Excitation.fourier(1.0, a0=0.1, sin=[1.0]), False),  # mean
    (Excitation.fourier(1.0, sin=[1.0], cos=[0.0, 0.0, 0.0, 0.1]), False),  # 4th harmonic
])
def test_half_wave_symmetry_of_the_excitation(exc, symmetric):
    assert exc.half_wave_symmetric is symmetric
    t = np.linspace(0.0, exc.period, 97)
    assert np.allclose(exc.force(t + exc.period / 2), -exc.force(t)) is symmetric


def test_asymmetric_excitation_shoots_on_the_full_period():
    exc = Excitation.fourier(1.0, sin=[1.0, 0.3])
    sol = find_periodic_solution(Scene(m=1.0, law=make_law("coulomb", Fs=0.3), excitation=exc))
    assert sol.converged and "half-period" not in sol.message


def test_a_half_period_solution_that_does_not_close_is_not_converged(monkeypatch):
    """Fault injection: the switch model integrated without its step cap (the old bug:
    the step grew over the break-away in one half period only). The half-period map then
    has a fixed point that one full period does not reproduce; the full period that
    _finish integrates must catch it instead of returning half the e_d as converged."""
    from scipy.integrate import solve_ivp

    from fdlab.simulation import smooth

    def uncapped(scene, t0, y0, t1, rtol=1e-9, method="Radau", energies=False, dense=False):
        rhs, jac = smooth.make_rhs(scene, energies)
        y0 = np.asarray(y0, dtype=float)
        if energies:
            y0 = np.concatenate([y0, np.zeros(3)])
        return solve_ivp(rhs, (t0, t1), y0, method=method, rtol=rtol, jac=jac,
                         atol=smooth.atol_vector(scene, rtol, energies), dense_output=dense)

    monkeypatch.setattr(smooth, "integrate_smooth", uncapped)
    sol = find_periodic_solution(Scene(m=1.0, law=make_law("switch", Fd=0.85, eta=1e-3, alpha=10.0),
                                       excitation=SINE), method="Radau")
    assert not sol.converged
    assert "does not close over the full period" in sol.message
