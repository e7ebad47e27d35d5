"""Length program: quadrature convergence, exact derivatives, independent ODE route."""

import numpy as np
import pytest
from reference_law import gravity_integral_table, gravity_integrand
from scipy.integrate import quad, solve_ivp

from tetherdeploy import Scenario, design
from tetherdeploy.core.jets import derivatives
from tetherdeploy.core.pitch_program import pitch_jet

BASE = Scenario.default()


def test_final_length_converges_to_1e_9():
    """Convergence study: L_F against samples and nodes, and against adaptive quad."""
    finals = {}
    for samples in (201, 501, 2001, 8001):
        for nodes in (4, 8):
            d = design(BASE, samples=samples)
            c, om = d.coefficients, BASE.orbit.rate
            t = d.t
            G = gravity_integral_table(c, om, t, nodes=nodes)
            finals[(samples, nodes)] = G[-1]
    ref, _ = quad(lambda x: gravity_integrand(d.coefficients, BASE.orbit.rate, x), 0, 50,
                  limit=2000, epsabs=1e-16, epsrel=1e-13)
    # L_F = L0 sqrt(...) exp(-G_g): relative error of L_F equals the error of G_g
    for key, G in finals.items():
        if key[0] >= 2001:
            assert abs(G - ref) < 1e-12, key
    assert abs(finals[(201, 4)] - ref) > abs(finals[(2001, 8)] - ref)  # it does converge
    L_F = [design(BASE, samples=s).scalars["final_length"] for s in (2001, 4001, 16001)]
    assert abs(L_F[0] - L_F[2]) / L_F[2] < 1e-9
    assert abs(L_F[1] - L_F[2]) / L_F[2] < 1e-9


def test_length_matches_independent_ode_solution():
    """Integrate L' = -L g with solve_ivp (the paper's Cauchy problem (2))."""
    d = design(BASE)
    om = BASE.orbit.rate

    def rhs(t, y):
        th = derivatives(pitch_jet(d.coefficients, np.array([t]), 2))[:, 0]
        g = (3 * om**2 * np.sin(2 * th[0]) + 2 * th[2]) / (4 * (om + th[1]))
        return [-y[0] * g]

    sol = solve_ivp(rhs, (0, 50), [4.0], t_eval=d.t[::100], rtol=1e-12, atol=1e-12,
                    method="DOP853")
    np.testing.assert_allclose(d.length[::100], sol.y[0], rtol=1e-9)


@pytest.mark.parametrize("turns", [55.0, 70.0, 85.0])
def test_rates_vanish_at_both_ends(turns):
    d = design(BASE.with_overrides({"deployment.turns": turns}))
    for name in ("length_rate", "length_accel"):
        assert abs(d.programs[name][0]) < 1e-10
        assert abs(d.programs[name][-1]) < 1e-10


def test_second_derivative_matches_numerical_derivative():
    d = design(BASE)
    t = np.linspace(1.0, 49.0, 25)
    h = 1e-4
    num = (d.evaluate(t + h)["length_rate"] - d.evaluate(t - h)["length_rate"]) / (2 * h)
    np.testing.assert_allclose(d.evaluate(t)["length_accel"], num, rtol=1e-6, atol=1e-8)
    numv = (d.evaluate(t + h)["length"] - d.evaluate(t - h)["length"]) / (2 * h)
    np.testing.assert_allclose(d.evaluate(t)["length_rate"], numv, rtol=1e-6, atol=1e-8)
    numr = (d.evaluate(t + h)["reel_speed"] - d.evaluate(t - h)["reel_speed"]) / (2 * h)
    np.testing.assert_allclose(d.evaluate(t)["reel_accel"], numr, rtol=1e-5, atol=1e-7)


def test_second_derivative_matches_paper_formula_11():
    """The jet route against the paper's explicit L'' (11)."""
    d = design(BASE)
    om = BASE.orbit.rate
    th = derivatives(pitch_jet(d.coefficients, d.t, 3))
    L, Ld = d.length, d.length_rate
    W = om + th[1]
    Ldd = (
        -2 * Ld * W * (3 * om**2 * np.sin(2 * th[0]) / 2 + th[2])
        + L * th[2] * (3 * om**2 * np.sin(2 * th[0]) + 2 * th[2])
        - 2 * L * W * (3 * om**2 * th[1] * np.cos(2 * th[0]) + th[3])
    ) / (4 * W**2)
    np.testing.assert_allclose(d.length_accel, Ldd, rtol=1e-9, atol=1e-12)


def test_evaluate_matches_samples():
    d = design(BASE)
    e = d.evaluate(d.t)
    for k in ("length", "tension", "reel_length", "reel_speed", "spin_rate"):
        np.testing.assert_allclose(e[k], d.programs[k], rtol=1e-12, atol=1e-12)
    assert np.isclose(d.program("length")(50.0), d.scalars["final_length"], rtol=1e-13)
