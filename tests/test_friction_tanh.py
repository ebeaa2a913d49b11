"""The tanh-regularised Coulomb law (fdlab/friction/tanh.py), the law added to prove the
law contract: one class plus its registration line. Checked against independent
results: the Coulomb closed form in the limit eta -> 0, the linear viscous damper for
|v| << eta, a much tighter run, and the energy balance from sampled quadrature."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from fdlab import theory
from fdlab.cli import main
from fdlab.friction import LAWS, TanhCoulomb, make_law
from fdlab.scene import paper_scene
from fdlab.simulation import find_periodic_solution


def test_registered_with_its_declared_parameters():
    law = make_law("tanh", Fd=0.3)
    assert LAWS["tanh"] is TanhCoulomb and law.eta == 1e-3 and law.static_force == 0.3
    assert law.scaled(2.0) == TanhCoulomb(Fd=0.6, eta=1e-3)  # eta is no force
    with pytest.raises(Exception, match="eta"):
        make_law("tanh", Fd=0.3, eta=0.0)


def test_jacobian_is_the_derivative_of_the_force():
    law = TanhCoulomb(Fd=0.7, eta=2e-3)
    for v in (-5e-3, -1e-4, 0.0, 3e-4, 1e-2):
        fr, dfr_dv, da, *_ = law.jac(v, 0.0, ())
        h = 1e-9
        fd = (law.rhs(v + h, 0.0, ())[0] - law.rhs(v - h, 0.0, ())[0]) / (2 * h)
        assert fr == law.rhs(v, 0.0, ())[0] and da == 0.0
        # central difference: error ~ h^2 f''' ~ 1e-18 * Fd / eta^3 ~ 1e-10 relative
        assert dfr_dv == pytest.approx(fd, rel=1e-6)


def test_tends_to_the_coulomb_closed_form_linearly_in_eta():
    """e_d - e_d(Coulomb) at f_r = 0.3 is a first-order bias in eta (measured 2.26e-4 at
    eta = 1e-3 v0, 2.27e-5 at 1e-4): it must fall tenfold per decade of eta and be below
    3e-5 at 1e-4."""
    exact = float(theory.coulomb_ed(0.3))
    err = [find_periodic_solution(paper_scene("tanh", 0.3, eta=eta)).e_d - exact
           for eta in (1e-3, 1e-4)]
    assert 0 < err[1] < 3e-5
    assert 9.0 < err[0] / err[1] < 11.0


def test_is_a_viscous_damper_far_below_eta():
    """Fd = eta = 1e3 (SI) on the paper scene: c = Fd/eta = 1 N s/m = m w0, so the
    linear steady state has V = F0 / sqrt(c^2 + (m w0)^2) = 1/sqrt(2) and
    E_d = pi c V^2 = pi / 2. tanh's cubic term changes it by at most (V/eta)^2 ~ 5e-7."""
    sol = find_periodic_solution(paper_scene("tanh", 1e3, eta=1e3))
    assert sol.converged and sol.regime == "continuous"
    assert sol.E_d == pytest.approx(np.pi / 2, rel=1e-6)


def test_energy_balance_from_the_sampled_motion():
    """The input work and the friction energy by quadrature of the dense output (an
    independent path from the energy states the solver integrates) agree with the
    reported W_in and E_d, and with each other (free mass: W_in = E_d). 2^16 samples per
    period resolve the transition at v = 0 (width eta / |a| ~ 1e-2 s at eta = 1e-2):
    the periodic trapezoid rule then agrees to ~1e-8 (measured 1e-10)."""
    sol = find_periodic_solution(paper_scene("tanh", 0.45, eta=1e-2))
    n = 2**16
    t = np.arange(n) * sol.period / n
    s = sol.sample(t)
    W = float(np.sum(s["force"] * s["v"])) * sol.period / n
    E = float(np.sum(s["friction"] * s["v"])) * sol.period / n
    assert W == pytest.approx(sol.W_in, rel=1e-8)
    assert E == pytest.approx(sol.E_d, rel=1e-8)
    assert E == pytest.approx(W, rel=1e-8)


def test_default_tolerance_agrees_with_a_much_tighter_run():
    """LSODA at its default rtol 1e-11 against rtol 1e-14 (Radau at 1e-11 agrees with the
    latter to 1e-13): the default's error in e_d was measured 2.4e-10 relative at
    eta = 1e-3 v0, so 1e-8."""
    scene = paper_scene("tanh", 0.45)
    ref = find_periodic_solution(scene, rtol=1e-14)
    sol = find_periodic_solution(scene)
    assert sol.method == "LSODA" and ref.converged and sol.converged
    assert sol.e_d == pytest.approx(ref.e_d, rel=1e-8)


def test_on_the_command_line_from_its_declaration():
    res = CliRunner().invoke(main, ["simulate", "--law", "tanh", "--fr", "0.3", "--eta",
                                    "1e-3", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["converged"] and d["scene"]["friction"] == {"law": "tanh", "Fd": 0.3, "eta": 1e-3}
    res = CliRunner().invoke(main, ["simulate", "--law", "tanh", "--eps", "3"])
    assert res.exit_code == 1 and "does not use --eps" in res.output
    res = CliRunner().invoke(main, ["simulate", "--help"])
    assert "tanh 0.001" in " ".join(res.output.split())  # the --eta help, from the class
