"""The dynamics models on plain arrays: interpolation, protocol conformance, equations.

Tolerances are in physical units; each model is checked against an independent form
of the same physics (cartesian against spherical, closed-form Clohessy-Wiltshire
against a numerical integration).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdeploy import MODELS, Scenario, design
from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models import cartesian, elastic
from tetherdeploy.core.models.centre_of_mass import (
    body_positions,
    clearance,
    cw_position,
    segment_distance,
)
from tetherdeploy.core.models.protocol import (
    SPHERICAL_NAMES,
    InitialConditions,
    Model,
    model_parameters,
    reduced_mass,
)
from tetherdeploy.core.models.reel_table import build_table, program_at, programs_at

OMEGA = Scenario.default().orbit.rate


@pytest.fixture(scope="module")
def baseline():
    return design(Scenario.default())


def _table(d, names):
    P = d.programs
    return build_table(d.t, [tuple(P[n] for n in names)])


# ---------------------------------------------------------------------------------
# The command table: quintic Hermite against the design's closed form
# ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "names",
    [("reel_length", "reel_speed", "reel_accel"), ("length", "length_rate", "length_accel")],
)
def test_table_matches_design_evaluate(baseline, names):
    table, grid = _table(baseline, names)
    T_F = baseline.scenario.deployment.duration
    # Midpoints and quarter points of the grid intervals: where interpolation is worst.
    t = np.linspace(0.0, T_F, 8 * (baseline.t.size - 1) + 1)[:-1] + T_F / (16 * baseline.t.size)
    exact = baseline.evaluate(t)
    got = programs_at(table, grid, 0, t)
    assert np.max(np.abs(got[0] - exact[names[0]])) < 1e-10  # m
    assert np.max(np.abs(got[1] - exact[names[1]])) < 1e-9  # m/s
    assert np.max(np.abs(got[2] - exact[names[2]])) < 1e-7  # m/s^2


def test_table_is_exact_on_nodes_and_holds_after_the_end(baseline):
    table, grid = _table(baseline, ("reel_length", "reel_speed", "reel_accel"))
    P = baseline.programs
    got = programs_at(table, grid, 0, baseline.t)
    np.testing.assert_allclose(got[0], P["reel_length"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[1], P["reel_speed"], rtol=0, atol=1e-12)
    after = programs_at(table, grid, 0, [50.0 + 1e-9, 60.0, 1e6])
    np.testing.assert_array_equal(after[0], P["reel_length"][-1])
    np.testing.assert_array_equal(after[1:], 0.0)
    before = programs_at(table, grid, 0, [-1.0, np.nan])
    np.testing.assert_array_equal(before[0], P["reel_length"][0])


def test_table_reproduces_a_quintic_exactly():
    t = np.linspace(0.0, 2.0, 5)
    c = np.array([0.3, -1.0, 0.5, 2.0, -0.7, 0.1])  # degree 5, highest power first
    p, dp, ddp = np.poly1d(c), np.poly1d(c).deriv(), np.poly1d(c).deriv(2)
    table, grid = build_table(t, [(p(t), dp(t), ddp(t))])
    s = np.linspace(0.0, 2.0, 101)
    got = programs_at(table, grid, 0, s)
    np.testing.assert_allclose(got[0], p(s), atol=1e-13)
    np.testing.assert_allclose(got[1], dp(s), atol=1e-12)
    np.testing.assert_allclose(got[2], ddp(s), atol=1e-11)
    assert program_at(table, 0, grid[0], grid[1], grid[2], 1.3)[0] == pytest.approx(p(1.3))


def test_table_rejects_a_bad_grid():
    with pytest.raises(ValueError, match="uniform"):
        build_table(np.array([0.0, 1.0, 3.0]), [(np.zeros(3),) * 3])
    with pytest.raises(ValueError, match="shape"):
        build_table(np.linspace(0, 1, 3), [(np.zeros(4),) * 3])


# ---------------------------------------------------------------------------------
# One conformance test over every model
# ---------------------------------------------------------------------------------
def _setup(model: Model, d, ic: InitialConditions):
    P = d.programs
    if model.command == "length":
        table, grid = _table(d, ("length", "length_rate", "length_accel"))
    else:  # the reel command and the planned tension, as a flight tabulates them
        table, grid = build_table(d.t, [
            (P["reel_length"], P["reel_speed"], P["reel_accel"]),
            (P["tension"], P["tension_rate"], np.gradient(P["tension_rate"], d.t))])
    s = d.scenario
    params = model.parameters(model_parameters(s.orbit.rate, reduced_mass(10.0, 10.0),
                                               s.tether.axial_stiffness, 0.0, grid))
    return model.initial_state(ic, params, table), params, table


@pytest.mark.parametrize("name", sorted(MODELS))
def test_model_conforms_to_the_protocol(name, baseline):
    model = MODELS[name]
    assert model.name == name
    assert len(model.state_names) == len(model.state_units) == model.size
    assert model.command in {"length", "unstretched_length"}
    P = baseline.programs
    ic = InitialConditions(P["length"][0], 0.01, 0.2, P["spin_rate"][0], 0.05, -0.1)
    y0, params, table = _setup(model, baseline, ic)
    assert y0.shape == (model.size,) and y0.dtype == np.float64
    dydt = np.empty_like(y0)
    model.rhs(0.0, y0, params, table, dydt)
    assert np.all(np.isfinite(dydt))
    assert model.monitor(0.0, y0, params, table) > 0.0  # taut at push-off
    # The spherical view of the initial state is the initial conditions.
    view = model.spherical(np.zeros(1), y0[None, :], params, table, pitch0=ic.pitch)
    assert set(view) == set(SPHERICAL_NAMES)
    for key in SPHERICAL_NAMES:
        if model.command == "length" and key == "length_rate":
            continue  # prescribed by the program
        if name == "beads" and key in ("spin_rate", "roll_rate"):
            # The chain turns with the continuous cable's angular momentum: its lumped
            # moment of inertia is off by the deployer segment's lumping
            # (test_beads.py, the push-off equilibrium).
            assert view[key][0] == pytest.approx(getattr(ic, key), rel=2e-3), key
            continue
        assert view[key][0] == pytest.approx(getattr(ic, key), rel=1e-12, abs=1e-12), key
    # A short compiled run: finite, tension positive and close to the design's.
    t = np.linspace(0.0, 0.5, 11)
    Y, nsteps, nfev, status, n_events, _ = integrate(
        model.rhs, model.monitor, 0.0, y0, t, params, table, 1e-10, 1e-10)
    assert status == 0 and nsteps > 0 and n_events == 0
    T = model.tension(t, Y, params, table)
    assert T.shape == t.shape and np.all(T > 0.0)
    # The state is off the design (pitch, roll and their rates): measured -4.4e-4 (beads)
    # and -2.45e-3 (rigid, and the inextensible payout model) from the design's tension;
    # 5e-15 on the others. Twice that.
    off = {"beads": 1e-3, "rigid": 5e-3, "payout": 5e-3}.get(name, 1e-12)
    assert T[0] == pytest.approx(P["tension"][0], rel=off)


# ---------------------------------------------------------------------------------
# The equations, pointwise
# ---------------------------------------------------------------------------------
def test_cartesian_and_spherical_accelerations_agree(baseline):
    """The Hill-frame equations are the spherical ones in other coordinates."""
    rng = np.random.default_rng(7)
    table, grid = _table(baseline, ("reel_length", "reel_speed", "reel_accel"))
    params = model_parameters(1e-3, 5.0, 2.6e5, 3.0, grid)  # a fast orbit: gravity shows
    for _ in range(20):
        t = rng.uniform(0.0, 50.0)
        ic = InitialConditions(rng.uniform(4.0, 16.0), rng.normal(0, 0.5),
                               rng.uniform(-np.pi, np.pi), rng.normal(5.0, 5.0),
                               rng.uniform(-1.2, 1.2), rng.normal(0, 2.0))
        ys, yc = elastic.initial_state(ic), cartesian.initial_state(ic)
        ds, dc = np.empty(6), np.empty(6)
        elastic.rhs(t, ys, params, table, ds)
        cartesian.rhs(t, yc, params, table, dc)
        # Acceleration of the spherical motion, rebuilt in the Hill frame.
        L, Ld, th, thd, ph, phd = ys
        Ldd, thdd, phdd = ds[1], ds[3], ds[5]
        ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
        u = np.array([cp * ct, cp * st, sp])
        u_th = np.array([-cp * st, cp * ct, 0.0])
        u_ph = np.array([-sp * ct, -sp * st, cp])
        u_thth = np.array([-cp * ct, -cp * st, 0.0])
        u_phph = -u
        u_thph = np.array([sp * st, -sp * ct, 0.0])
        acc = (Ldd * u + 2 * Ld * (thd * u_th + phd * u_ph)
               + L * (thdd * u_th + phdd * u_ph + thd**2 * u_thth + phd**2 * u_phph
                      + 2 * thd * phd * u_thph))
        np.testing.assert_allclose(dc[3:], acc, rtol=1e-10, atol=1e-9 * np.max(np.abs(acc)))
        np.testing.assert_allclose(dc[:3], yc[3:], rtol=0, atol=0)


def test_cable_is_a_unilateral_damped_spring():
    EF, c = 2.6e5, 40.0
    assert elastic.cable_tension(4.0, 0.0, 4.0, 0.0, EF, c) == 0.0  # at rest length
    assert elastic.cable_tension(3.9, 1.0, 4.0, 0.0, EF, c) == 0.0  # slack
    assert elastic.cable_tension(4.04, 0.0, 4.0, 0.0, EF, 0.0) == pytest.approx(EF * 0.01)
    assert elastic.cable_tension(4.04, 0.5, 4.0, 0.2, EF, c) == pytest.approx(EF * 0.01 + c * 0.3)
    # Damping may reduce the tension to zero but never make the cable push.
    assert elastic.cable_tension(4.0001, -100.0, 4.0, 0.0, EF, c) == 0.0


def test_rigid_monitor_is_the_constraint_tension(baseline):
    model = MODELS["rigid"]
    P = baseline.programs
    ic = InitialConditions(P["length"][0], 0.0, 0.0, P["spin_rate"][0], 0.0, 0.0)
    y0, params, table = _setup(model, baseline, ic)
    # With the design's own state, the constraint force is the design's tension.
    assert model.monitor(0.0, y0, params, table) == pytest.approx(P["tension"][0], rel=1e-12)


# ---------------------------------------------------------------------------------
# Centre of mass and clearance
# ---------------------------------------------------------------------------------
def test_clohessy_wiltshire_closed_form_matches_integration():
    omega = 1.1e-3
    r0, v0 = np.array([3.0, -2.0, 1.0]), np.array([0.2, -0.1, 0.05])
    t = np.linspace(0.0, 6000.0, 61)

    def cw(_, s):
        x, y, z, u, v, w = s
        return [u, v, w, 2 * omega * v + 3 * omega**2 * x, -2 * omega * u, -(omega**2) * z]

    sol = solve_ivp(cw, (0, t[-1]), np.concatenate([r0, v0]), t_eval=t, rtol=1e-12,
                    atol=1e-12, method="DOP853")
    np.testing.assert_allclose(cw_position(t, r0, v0, omega), sol.y[:3], atol=1e-7)
    # No orbit: a straight line.
    np.testing.assert_allclose(cw_position(t, r0, v0, 0.0), r0[:, None] + v0[:, None] * t)


def test_segment_distance_and_bodies():
    a = np.array([[-1.0, 0.0, 2.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])  # three segments
    b = np.array([[1.0, 0.0, 3.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    got = segment_distance([0.0, 0.0, 0.0], a.T.T[:, :], b)
    # (-1,0,0)-(0,0,0): touches; (0,1,0)-(0,1,0): point at 1; (2,0,0)-(3,0,0): end at 2.
    np.testing.assert_allclose(got, [0.0, 1.0, 2.0])
    lower, upper = body_positions(np.zeros((3, 1)), np.array([[2.0], [0.0], [0.0]]), 10.0, 10.0)
    np.testing.assert_allclose(lower[:, 0], [-1.0, 0, 0])
    np.testing.assert_allclose(upper[:, 0], [1.0, 0, 0])
    lower, upper = body_positions(np.zeros((3, 1)), np.array([[3.0], [0.0], [0.0]]), 20.0, 10.0)
    np.testing.assert_allclose(upper[:, 0] - lower[:, 0], [3.0, 0, 0])
    np.testing.assert_allclose(20.0 * lower[:, 0] + 10.0 * upper[:, 0], 0.0, atol=1e-14)


def test_clearance_skips_the_push_off_contact():
    t = np.linspace(0.0, 10.0, 11)
    growing = 0.2 * t
    value, when, recedes = clearance(t, growing)
    assert recedes and value == pytest.approx(2.0) and when == 10.0
    back = np.array([0.0, 1.0, 2.0, 1.5, 0.5, 0.8, 2.0, 3.0, 4.0, 5.0, 6.0])
    value, when, recedes = clearance(t, back)
    assert not recedes and value == 0.5 and when == 4.0
