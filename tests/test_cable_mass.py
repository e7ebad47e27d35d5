"""The law on a cable with mass (docs/method.md, "A cable with mass"), by independent routes.

* the moment of inertia of the bodies and the cable by quadrature of the mass
  distribution, not by the closed form of the law;
* the length program against a ``solve_ivp`` solution of the angular-momentum ODE
  ``d/dt [I (omega + theta')] = -3 omega^2 I sin theta cos theta``, and with ``mu = 0``
  against ``I (omega + theta') = const``;
* the tensions at both ends, the largest along the cable and the stretch compensation
  against the force balance of the cable's material points, with their accelerations by
  finite differences of the programs in time and the integrals along the cable by the
  trapezoidal rule;
* the limit ``rho -> 0`` against today's (massless) law.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdeploy import Scenario, ScenarioError, Status, design, design_batch

BASE = Scenario.default()


def massive(rho: float, **over) -> Scenario:
    return BASE.with_overrides({"tether.linear_density": rho, **over})


@pytest.fixture(scope="module")
def heavy():
    return design(massive(0.2))


def _pitch(d, t):
    """theta, theta', theta'' of a design at times t (from its polynomial)."""
    c = np.asarray(d.coefficients)[::-1]
    p = np.poly1d(c)
    return p(t), p.deriv()(t), p.deriv(2)(t)


def _inertia_quadrature(L, l, m, rho, l0):
    """Moment of inertia about the centre of mass, by Gauss-Legendre along the cable."""
    x, wq = np.polynomial.legendre.leggauss(4)
    L = np.asarray(L, dtype=float)[..., None]
    l = np.asarray(l, dtype=float)[..., None]
    m1 = m - rho * (l - l0)
    lam = rho * l / L  # kg per stretched metre (uniform)
    s = 0.5 * L * (1 + x)  # nodes from the deployer body
    w = 0.5 * L * wq * lam
    M = m1 + m + np.sum(w, axis=-1, keepdims=True)
    xc = (m * L + np.sum(w * s, axis=-1, keepdims=True)) / M
    inertia = m1 * xc**2 + m * (L - xc) ** 2 + np.sum(w * (s - xc) ** 2, axis=-1,
                                                      keepdims=True)
    return inertia[..., 0]


def test_inertia_closed_form():
    """I = L^2 [m1 m2 + (m1 + m2) m_c/3 + m_c^2/12] / M for bodies and a uniform rod."""
    L, m1, m2, mc = 7.0, 3.0, 5.0, 2.0
    M = m1 + m2 + mc
    closed = L**2 * (m1 * m2 + (m1 + m2) * mc / 3 + mc**2 / 12) / M
    # rod of 2 kg on 7 m as 20001 point masses
    s = (np.arange(20001) + 0.5) / 20001 * L
    pos = np.concatenate([[0.0, L], s])
    mass = np.concatenate([[m1, m2], np.full(s.size, mc / s.size)])
    xc = np.sum(mass * pos) / M
    assert np.sum(mass * (pos - xc) ** 2) == pytest.approx(closed, rel=1e-8)


def test_angular_momentum_ode(heavy):
    """L(t) with l(t) solves d/dt[I (omega + theta')] = -3 omega^2 I sin theta cos theta."""
    d, s = heavy, heavy.scenario
    om, m, rho = s.orbit.rate, s.tether.end_mass, s.tether.linear_density
    l0 = d.reel_length[0]

    def rhs(t, y):
        th, w, _ = _pitch(d, t)
        return [-1.5 * om**2 * np.sin(2 * th) * y[0] / (om + w)]

    K0 = _inertia_quadrature(d.length[0], l0, m, rho, l0) * (om + d.spin_rate[0])
    sol = solve_ivp(rhs, (0.0, d.t[-1]), [K0], method="DOP853", rtol=1e-12, atol=0,
                    dense_output=True)
    idx = np.arange(0, d.t.size, 50)
    _, w, _ = _pitch(d, d.t[idx])
    I_ode = sol.sol(d.t[idx])[0] / (om + w)
    I_law = _inertia_quadrature(d.length[idx], d.reel_length[idx], m, rho, l0)
    assert np.max(np.abs(I_law / I_ode - 1)) < 1e-10
    # the law's own momentum program is the same quantity
    assert np.allclose(d.angular_momentum[idx], I_ode * (om + w), rtol=1e-10, atol=0)


def test_no_gravity_conserves_angular_momentum():
    """With mu = 0: I(L, m_c(l)) (omega + theta') is constant, to rounding."""
    d = design(massive(0.1, **{"orbit.mu": 0.0}))
    s = d.scenario
    I = _inertia_quadrature(d.length, d.reel_length, s.tether.end_mass, 0.1, d.reel_length[0])
    K = I * d.spin_rate  # omega = 0
    assert np.max(np.abs(K / K[0] - 1)) < 1e-13


def _material_accelerations(d, t, sig, h=1e-3):
    """Positions from the centre of mass of the material points ``sig`` (unstretched m from
    the far body) and their accelerations, by a 5-point difference of evaluated programs."""
    s = d.scenario
    m, rho = s.tether.end_mass, s.tether.linear_density
    l0 = d.reel_length[0]
    steps = np.array([-2, -1, 0, 1, 2]) * h
    ev = d.evaluate(np.clip(t + steps, 0.0, s.deployment.duration))
    L, l = ev["length"], ev["reel_length"]
    m1 = m - rho * (l - l0)
    mc = rho * l
    M = m1 + m + mc
    xc = (m * L + mc * L / 2) / M  # from the deployer body
    far = L - xc  # the far body from the centre of mass
    pos = far[:, None] - sig[None, :] * (L / l)[:, None]  # uniform stretch
    coef = np.array([-1, 16, -30, 16, -1]) / (12 * h * h)
    return far[2], coef @ far, pos[2], coef @ pos, L[2], l[2]


@pytest.mark.parametrize("tq", [0.0, 3.7, 12.0, 31.0, 50.0])
def test_tension_along_the_cable(heavy, tq):
    """Ends, peak and stretch against the force balance of the cable's material points."""
    d, s = heavy, heavy.scenario
    if tq in (0.0, 50.0):  # one-sided differences would be needed at the ends
        tq = 1e-2 if tq == 0.0 else 50.0 - 1e-2
    om, m, rho, EF = (s.orbit.rate, s.tether.end_mass, s.tether.linear_density,
                      s.tether.axial_stiffness)
    ev = d.evaluate(np.array([tq]))
    l_law = ev["reel_length"][0]
    sig = np.linspace(0.0, l_law, 4001)
    far, far_dd, pos, pos_dd, L, l = _material_accelerations(d, tq, sig)
    th, w, _ = _pitch(d, tq)
    B = (om + w) ** 2 + om**2 * (3 * np.cos(th) ** 2 - 1)
    T_far = m * (B * far - far_dd)
    f = rho * (B * pos - pos_dd)  # N per unstretched metre
    T = T_far + np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(sig))])
    scale = float(np.max(np.abs(T)))
    assert ev["tension_far"][0] == pytest.approx(T_far, abs=1e-6 * scale)
    assert ev["tension"][0] == pytest.approx(T[-1], abs=1e-6 * scale)
    assert ev["tension_deployer"][0] == ev["tension"][0]
    assert ev["tension_max_along"][0] == pytest.approx(T.max(), abs=1e-6 * scale)
    assert ev["tension_min_along"][0] == pytest.approx(T.min(), abs=1e-6 * scale)
    # the stretch, integrated along the cable: L = l + integral T(sigma)/EF d sigma
    stretch = np.sum(0.5 * (T[1:] + T[:-1]) * np.diff(sig)) / EF
    assert L == pytest.approx(l + stretch, abs=1e-9)


def test_peak_tension_is_inside_and_largest(heavy):
    """On a spinning massive cable the tension peaks inside it, at the centre of mass."""
    d = heavy
    assert np.all(d.tension_max_along >= np.maximum(d.tension, d.tension_far) - 1e-9)
    sm = d.summary()
    assert sm["max_tension"] > max(sm["deployer_tension_max"], sm["far_tension_max"])
    assert sm["max_strain"] == sm["max_tension"] / d.scenario.tether.axial_stiffness


def test_mass_bookkeeping(heavy):
    d, s = heavy, heavy.scenario
    rho, m = s.tether.linear_density, s.tether.end_mass
    assert d.deployer_mass[0] == m
    assert np.allclose(d.cable_mass, rho * d.reel_length, rtol=1e-15, atol=0)
    total = d.deployer_mass + d.cable_mass + m
    assert np.max(np.abs(total - total[0])) < 1e-12
    assert d.summary()["min_deployer_mass"] == pytest.approx(
        m - rho * (d.reel_length.max() - d.reel_length[0]), rel=1e-12)


def test_light_cable_limit_is_todays_law():
    """rho -> 0 gives today's law to rounding; the effect is linear in rho for small rho."""
    base = design(BASE)
    tiny = design(massive(1e-15))
    for k in ("length", "length_rate", "length_accel", "tension", "tension_rate",
              "reel_length", "reel_speed", "reel_accel", "angular_momentum"):
        a, b = base.programs[k], tiny.programs[k]
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(a)), k
    assert np.max(np.abs(tiny.tension_far - base.tension)) <= 1e-13 * base.tension.max()
    d1 = design(massive(1e-4)).summary()["final_length"] - base.summary()["final_length"]
    d2 = design(massive(2e-4)).summary()["final_length"] - base.summary()["final_length"]
    assert d2 / d1 == pytest.approx(2.0, rel=1e-3)


def test_massless_numbers_unchanged():
    """linear_density = 0 is the paper's law: the same bits as a scenario without the key."""
    a = design(BASE).summary()
    b = design(massive(0.0)).summary()
    assert a == b
    assert a["deployer_tension_max"] == a["far_tension_max"] == a["max_tension"]
    assert a["min_deployer_mass"] == BASE.tether.end_mass
    assert "tension_far" not in design(BASE).programs


def test_batch_matches_design_and_mixes():
    sc = [BASE, massive(0.05), massive(0.2)]
    b = design_batch(sc)
    for i, s in enumerate(sc):
        d = design(s)
        for k in ("final_length", "max_tension", "deployer_tension_max", "far_tension_max",
                  "min_deployer_mass", "reel_work"):
            assert b[k][i] == d.scalars[k], (i, k)
        assert np.array_equal(b["length"][i], d.length)
    alone = design_batch([BASE])
    assert np.array_equal(alone["length"][0], b["length"][0])
    assert alone["max_tension"][0] == b["max_tension"][0]


def test_evaluate_matches_grid(heavy):
    d = heavy
    idx = np.arange(0, d.t.size, 97)
    ev = d.evaluate(d.t[idx])
    for k in ("length", "tension", "tension_far", "tension_max_along", "reel_length",
              "reel_speed", "deployer_mass"):
        ref = d.programs[k][idx]
        assert np.max(np.abs(ev[k] - ref)) <= 1e-12 * np.max(np.abs(d.programs[k])), k
    assert d.program("tension_far")(12.5) == pytest.approx(
        float(d.evaluate([12.5])["tension_far"][0]))


def test_deployer_running_out_is_refused():
    s = massive(1.0)
    with pytest.raises(ScenarioError, match="tether.linear_density = 1 kg/m.*more cable than "
                                            "the deployer carries"):
        design(s)
    b = design_batch([BASE, s])
    assert b["status"][1] == Status.INVALID and b["status"][0] == Status.OK
    assert "deployer carries" in b["reason"][1]
    assert np.isnan(b["final_length"][1])
