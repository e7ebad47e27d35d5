"""The lumped-mass (bead) tether, each check against an independent route.

* Conservation: with ``mu = 0`` the chain is a closed system; the mass, centre of mass,
  momentum and angular momentum about the centre of mass are recomputed from the
  nodes before and after every insertion (and over the whole run).
* The massless limit: the gap to the ``elastic`` model falls in proportion to the
  linear density.
* Transverse vibration: the out-of-plane mode of a spun chain at constant length
  against the taut-string frequency ``(pi / L) sqrt(T / rho)``.
* Convergence in the number of segments.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from bead_setup import design_table

from tetherdeploy import Scenario, design, simulate
from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models import beads
from tetherdeploy.core.models.protocol import InitialConditions, model_parameters
from tetherdeploy.core.models.reel_table import build_table
from tetherdeploy.errors import ScenarioError
from tetherdeploy.simulation import fly, prepare_flight
from tetherdeploy.spin_spectrum import dominant_frequency


def _flight(s: Scenario, rho: float, segments: int, roll: float = 0.0,
            far_mass: float = 11.0, roll_rate: float = 0.02):
    d, table, base = design_table(s)
    P = d.programs
    p = beads.bead_parameters(base, linear_density=rho, segments=segments,
                              deployer_mass=10.0, far_mass=far_mass)
    ic = InitialConditions(P["length"][0], P["length_rate"][0], 0.3, P["spin_rate"][0],
                           roll, roll_rate)
    return beads.initial_state(ic, p, table), p, table


@pytest.mark.parametrize("roll", [0.0, 0.1])
def test_every_insertion_conserves_mass_and_momentum(roll):
    s = Scenario.default().with_overrides({"orbit.mu": 0.0, "tether.linear_density": 0.05})
    y0, p, table = _flight(s, 0.05, 10, roll)
    T_F = s.deployment.duration
    times = beads.insertion_times(p, table, T_F)
    assert times.size == 7 and np.all(np.diff(times) > 0)
    t = np.concatenate([[0.0], times, [T_F]])
    M0, c0, P0, H0 = beads.invariants(y0, p, table)
    y, q = y0, p.copy()
    q[beads.P_ACTIVE] = int(round(beads.chain(y0, p, table)[1].size))
    for a, b in zip(t[:-1], t[1:], strict=True):
        Y = integrate(beads.rhs, beads.monitor, a, y, [b], q, table, 1e-11, 1e-11)[0]
        y = Y[-1]
        before = beads.invariants(y, q, table)
        if b == T_F:
            break
        n = int(q[beads.P_ACTIVE])
        y2, q2 = beads.insert_node(y, q, table, b)
        after = beads.invariants(y2, q2, table)
        assert int(q2[beads.P_ACTIVE]) == n + 1
        scale = np.linalg.norm(before[3])
        assert after[0] == pytest.approx(before[0], rel=1e-14)  # mass, kg
        np.testing.assert_allclose(after[1], before[1], rtol=0, atol=1e-12)  # m
        np.testing.assert_allclose(after[2], before[2], rtol=0, atol=1e-12)  # kg m/s
        assert np.linalg.norm(after[3] - before[3]) < 1e-9 * scale  # kg m^2/s
        # The correction is a small rigid motion: no segment length changes.
        _, _, r1, _ = beads.chain(y, q, table)
        _, _, r2, v2 = beads.chain(y2, q2, table)
        L1 = np.linalg.norm(np.diff(r1, axis=0), axis=1)
        L2 = np.linalg.norm(np.diff(r2, axis=0), axis=1)
        np.testing.assert_allclose(L2[2:], L1[1:], rtol=1e-12)
        np.testing.assert_allclose(L2[0] + L2[1], L1[0], rtol=1e-12)
        y, q = y2, q2
    # Over the whole run (integration error included): to 1e-9 relative.
    M1, c1, P1, H1 = beads.invariants(y, q, table)
    assert M1 == pytest.approx(M0, rel=1e-14)
    assert np.linalg.norm(H1 - H0) < 1e-9 * np.linalg.norm(H0)
    assert np.linalg.norm(P1 - P0) < 1e-9 and np.linalg.norm(c1 - c0) < 1e-9
    assert int(q[beads.P_ACTIVE]) == 11  # 10 segments at the end


@pytest.mark.parametrize("segments", [10, 40])
def test_the_push_off_chain_is_in_its_spinning_equilibrium(segments):
    """At push-off: the design's length and angular momentum, no axial mode rung."""
    s = Scenario.default().with_overrides({"tether.linear_density": 0.05})
    d = design(s)
    y0, p, table = _flight(s, 0.05, segments, far_mass=10.0, roll_rate=0.0)
    _, m, r, v = beads.chain(y0, p, table)
    l0 = table[0, 0]
    assert m.sum() == pytest.approx(20.0 + 0.05 * l0, rel=1e-14)
    np.testing.assert_allclose((m[:, None] * r).sum(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose((m[:, None] * v).sum(axis=0), 0.0, atol=1e-12)
    u = (r[-1] - r[0]) / np.linalg.norm(r[-1] - r[0])
    assert np.linalg.norm(r[-1] - r[0]) == pytest.approx(d.programs["length"][0], rel=1e-14)
    np.testing.assert_allclose(np.cross(r - r[0], u), 0.0, atol=1e-14)  # straight
    # The angular momentum (absolute, about the centre of mass) is the law's.
    omega = s.orbit.rate
    H = beads.invariants(y0, p, table)[3][2] + omega * np.sum(m * (r[:, 0] ** 2
                                                                 + r[:, 1] ** 2))
    assert H == pytest.approx(d.programs["angular_momentum"][0], rel=1e-12)
    # Equilibrium: every node's acceleration along the line is in proportion to its
    # distance from the centre of mass (the line turns and stretches as one; a
    # uniform strain instead leaves each node's own unbalanced pull).
    dydt = np.empty_like(y0)
    p[beads.P_ACTIVE] = m.size
    beads.rhs(0.0, y0, p, table, dydt)
    n_max = y0.size // 6
    slots = beads.chain(y0, p, table)[0]
    along = dydt[3 * n_max:].reshape(n_max, 3)[slots] @ u
    rho_e = r @ u
    ratio = along @ rho_e / (rho_e @ rho_e)
    np.testing.assert_allclose(along, ratio * rho_e, rtol=0,
                               atol=1e-9 * np.max(np.abs(along)))
    # The tension's variation along the cable is the law's parabola (docs/method.md,
    # "Tension along the cable": T = T_far + rho X sigma - rho Y sigma^2 / 2 with
    # X = T_far / m2 and the peak rho X^2 / (2 Y) above T_far), sampled where the
    # lumped balance puts each segment: a full one at its middle, the deployer
    # segment at the node beyond it (its cable is lumped on D).
    L = np.linalg.norm(np.diff(r, axis=0), axis=1)
    ds = table[-1, 0] / segments
    k = m.size - 2
    lengths = np.concatenate([[l0 - k * ds], np.full(k, ds)])
    T = s.tether.axial_stiffness * (L / lengths - 1.0)
    P = d.programs
    X = P["tension_far"][0] / 10.0
    Y = 0.05 * X * X / (2.0 * (P["tension_max_along"][0] - P["tension_far"][0]))
    sigma = np.concatenate([[k * ds], (np.arange(k)[::-1] + 0.5) * ds])
    law = 0.05 * X * sigma - 0.05 * Y * sigma ** 2 / 2.0
    # The lumped quadrature misses rho Y ds^2 / 8 at the deployer segment (its half
    # cell next to the node beyond): 3.5 N at 10 segments, 0.2 N at 40.
    tol = 0.05 * Y * ds ** 2 / 4.0
    rise = P["tension_max_along"][0] - P["tension_far"][0]  # 22 N
    np.testing.assert_allclose(T[1:] - T[-1], law[1:] - law[-1], rtol=0, atol=1e-3 * rise)
    np.testing.assert_allclose(T - T[-1], law - law[-1], rtol=0, atol=tol)


def test_flat_string_out_of_plane_frequency():
    """A spun chain at constant length: the first out-of-plane mode is the taut string's."""
    n, rho, L, spin = 20, 0.01, 16.0, 1.0
    t_grid = np.linspace(0.0, 1.0, 3)
    l = L / (1.0 + 80.0 / 2.6e5)
    table, grid = build_table(t_grid, [(np.full(3, l), np.zeros(3), np.zeros(3)),
                                       (np.zeros(3), np.zeros(3), np.zeros(3))])
    base = model_parameters(0.0, 5.0, 2.6e5, 0.0, grid)
    p = beads.bead_parameters(base, linear_density=rho, segments=n, deployer_mass=10.0,
                              far_mass=10.0)
    y0 = beads.initial_state(InitialConditions(L, 0.0, 0.0, spin, 0.0, 0.0), p, table)
    slots, m, r, _ = beads.chain(y0, p, table)
    sigma = np.linspace(0.0, 1.0, n + 1)
    vz = 1e-3 * np.sin(np.pi * sigma)  # the first mode's shape, m/s
    y0[3 * (n + 1) + 3 * slots + 2] += vz - np.sum(m * vz) / m.sum()
    t = np.linspace(0.0, 20.0, 4001)
    Y, _, _, status, _, _ = integrate(beads.rhs, beads.monitor, 0.0, y0, t, p, table,
                                      1e-10, 1e-10)
    assert status == 0
    mid = slots[n // 2]
    z = Y[:, 3 * mid + 2] - 0.5 * (Y[:, 2] + Y[:, 3 * n + 2])  # off the bodies' line
    T = beads.tension(t, Y, p, table).mean()
    length = beads.spherical(t, Y, p, table)["length"].mean()
    expected = math.pi / length * math.sqrt(T / rho)
    got = dominant_frequency(t, z)
    # Discrete chain of n segments: sin(pi / 2n) / (pi / 2n), 0.1 % at n = 20.
    assert got == pytest.approx(expected, rel=0.01)


@pytest.fixture(scope="module")
def density_runs():
    out = {}
    for rho in (0.05, 0.01, 0.002):
        s = Scenario.default().with_overrides({"tether.linear_density": rho,
                                               "tether.segments": 5})
        d = design(s)
        b = simulate(s, model="beads", t_end=60.0, design=d).summary()
        e = simulate(s, model="elastic", t_end=60.0, design=d,
                     ignore_cable_mass=True).summary()
        out[rho] = (b, e)
    return out


def test_gap_to_the_massless_model_falls_with_the_density(density_runs):
    gaps = {rho: (abs(b["final_length_mean"] - e["final_length_mean"]),
                  abs(b["spin_rate_mean"] - e["spin_rate_mean"]))
            for rho, (b, e) in density_runs.items()}
    for key in (0, 1):
        g = [gaps[rho][key] for rho in (0.05, 0.01, 0.002)]
        # Each step divides the density by 5: the gap by 5 (first order in rho).
        assert 3.5 < g[0] / g[1] < 6.5 and 3.5 < g[1] / g[2] < 6.5, g


def test_simulate_beads_summary(density_runs):
    b, _ = density_runs[0.05]
    assert b["model"] == "beads" and b["status"] == 0
    assert 0.0 < b["max_transverse_deflection"] < 0.5
    assert abs(b["final_length_error"]) < 2e-4  # m (measured -1.9e-5; ten times that)


def test_beads_refused_without_cable_mass():
    with pytest.raises(ScenarioError, match="tether.linear_density"):
        simulate(Scenario.default(), model="beads")
    with pytest.raises(ScenarioError, match="tether.segments = 2.5 is not allowed"):
        Scenario.default().with_overrides({"tether.linear_density": 0.05,
                                           "tether.segments": 2.5})
    run = subprocess.run([sys.executable, "-m", "tetherdeploy", "simulate", "--model",
                          "beads"], capture_output=True, text=True)
    assert run.returncode == 2 and "tether.linear_density" in run.stderr


@pytest.mark.slow
def test_convergence_in_the_number_of_segments():
    """Final length and spin converge with the segments (10, 20, 40), with no slack.

    The baseline (0.05 kg/m) deployed in half the time (25 s, 35 turns: the same law
    at twice the rates, so twice the pay-out speed through every insertion of the
    mesh), with 5 s of free phase for the means: 40 segments cost about 3 s instead of
    13 s for the 100-s baseline run, and the means move by under 1e-7 m and 3e-7 rad/s
    from a 10-s free phase. The errors fall as ``segments^-2`` (the lumping, see the
    README's table): each refinement's change at least halves, and 40 segments are
    within 2e-6 m and 2e-4 rad/s of the design.
    """
    runs = {}
    for n in (10, 20, 40):
        s = Scenario.default().with_overrides({
            "tether.linear_density": 0.05, "tether.segments": n,
            "deployment.duration": 25.0, "deployment.turns": 35.0})
        traj = simulate(s, model="beads", t_end=30.0)
        sm = traj.summary()
        assert sm["status"] == 0 and sm["slack_events"] == 0, n
        assert traj.variables["active_nodes"][-1] == n + 1  # every insertion was made
        runs[n] = (sm["final_length_error"], sm["spin_rate_mean"] - 1.0)
    for key, tol in ((0, 2e-6), (1, 2e-4)):  # m, rad/s
        e = [runs[n][key] for n in (10, 20, 40)]
        assert abs(e[2] - e[1]) < 0.5 * abs(e[1] - e[0]), (key, e)
        assert abs(e[2]) < tol, (key, e)


# ---------------------------------------------------------------------------------
# The reel servo driving the deployer segment
# ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def reel_runs():
    """5 segments, 0.01 kg/m, 60 s: the chain and the massless elastic model, with the
    ideal reel, the reel model held ideal (a speed limit never reached) and a lag."""
    out = {}
    for name, extra in (("plain", {}), ("ideal", {"reel.max_speed": 1e3}),
                        ("lag", {"reel.lag": 0.1})):
        s = Scenario.default().with_overrides({"tether.linear_density": 0.01,
                                               "tether.segments": 5, **extra})
        d = design(s)
        out[name] = (simulate(s, model="beads", t_end=60.0, design=d),
                     simulate(s, model="elastic", t_end=60.0, design=d,
                              ignore_cable_mass=True))
    return out


def test_the_reel_model_held_ideal_flies_the_plain_chain(reel_runs):
    plain, ideal = reel_runs["plain"][0], reel_runs["ideal"][0]
    assert not plain.reel_model and ideal.reel_model and ideal.flown_model == "beads"
    assert "reel_length" in ideal.states and "reel_length" not in plain.states
    a, b = plain.summary(), ideal.summary()
    assert "reel_tracking_error" in b and "reel_tracking_error" not in a
    assert b["reel_tracking_error"] < 1e-9 and not b["reel_saturated"]  # m
    assert b["final_length_mean"] == pytest.approx(a["final_length_mean"], abs=1e-8)  # m
    assert b["spin_rate_mean"] == pytest.approx(a["spin_rate_mean"], abs=1e-8)  # rad/s
    # The insertions follow the reel's own length: here the command's, to its samples.
    np.testing.assert_array_equal(ideal.variables["active_nodes"],
                                  plain.variables["active_nodes"])
    dT = np.abs(ideal.variables["tension"] - plain.variables["tension"])
    assert np.max(dT) < 1e-4 * np.max(plain.variables["tension"])


def test_a_lagging_reel_moves_the_chain_as_it_moves_the_elastic_model(reel_runs):
    beads_run, elastic_run = reel_runs["lag"]
    b, e = beads_run.summary(), elastic_run.summary()
    assert elastic_run.flown_model == "elastic_reel" and beads_run.flown_model == "beads"
    assert b["slack_events"] == 0 and b["status"] == 0
    # The first-order lag's tracking error, tau l_c' at the top speed (no feedback: the
    # same in both models, whatever the cable).
    top = np.max(beads_run.design.programs["reel_speed"])
    assert b["reel_tracking_error"] == pytest.approx(0.1 * top, rel=0.01)
    assert b["reel_tracking_error"] == pytest.approx(e["reel_tracking_error"], rel=1e-9)
    # The length falls behind the design by about the tracking error, as in the
    # elastic model (the gap is the cable's mass, here 0.01 kg/m).
    plain = reel_runs["plain"][0].summary()
    assert plain["max_length_deviation"] < 1e-2 * b["max_length_deviation"]
    assert b["max_length_deviation"] == pytest.approx(b["reel_tracking_error"], rel=0.02)
    assert b["max_length_deviation"] == pytest.approx(e["max_length_deviation"], rel=2e-3)
    # The command is still the law's; the chain ends on it once the reel catches up.
    assert abs(b["final_length_error"]) < 1e-4


def test_a_dispersed_reel_lag_is_the_reel_lag(reel_runs):
    """``errors.reel_lag`` (Monte Carlo) flies the chain as ``reel.lag`` does."""
    s = Scenario.default().with_overrides({"tether.linear_density": 0.01,
                                           "tether.segments": 5})
    plan = prepare_flight(s, model="beads", t_end=60.0)
    run = fly(plan, {"reel_lag": 0.1})
    assert run.reel_model and run.flown_model == "beads"
    a, b = run.summary(), reel_runs["lag"][0].summary()
    for key in ("reel_tracking_error", "final_length_mean", "spin_rate_mean",
                "max_length_deviation"):
        assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-12), key


def test_an_insertion_into_a_straight_chain_conserves_momentum():
    """A chain whose nodes lie on one straight line (two nodes before the first
    insertion, planar) has no inertia about that line: the rigid correction must still
    give back momentum and angular momentum exactly (it used a linear solve that the
    singular inertia made fail, helper report: 4-5 segments, the massless law)."""
    s = Scenario.default().with_overrides({"orbit.mu": 0.0, "tether.linear_density": 0.05})
    y0, p, table = _flight(s, 0.05, 4, roll=0.0, roll_rate=0.0)
    q = p.copy()
    n = int(round(beads.chain(y0, p, table)[1].size))
    q[beads.P_ACTIVE] = n
    # Straighten the chain exactly onto the line between the end bodies, spinning about
    # the orbit normal: every node on one line, every velocity across it.
    _, _, r, _ = beads.chain(y0, q, table)
    y = y0.copy()
    axis = (r[-1] - r[0]) / np.linalg.norm(r[-1] - r[0])
    t_insert = beads.insertion_times(q, table, s.deployment.duration)[0]
    for slot in range(y.size // 6):
        pos = y[3 * slot:3 * slot + 3]
        if not np.any(pos):
            continue  # a parked slot
        along = float(np.dot(pos, axis))
        y[3 * slot:3 * slot + 3] = along * axis
    nodes = y.size // 6
    for slot in range(nodes):
        pos = y[3 * slot:3 * slot + 3]
        y[3 * nodes + 3 * slot:3 * nodes + 3 * slot + 3] = np.cross([0.0, 0.0, 1.0], pos)
    before = beads.invariants(y, q, table)
    H_scale = np.linalg.norm(before[3])
    y2, q2 = beads.insert_node(y, q, table, t_insert)
    after = beads.invariants(y2, q2, table)
    assert int(q2[beads.P_ACTIVE]) == n + 1
    assert np.all(np.isfinite(y2))
    np.testing.assert_allclose(after[2], before[2], rtol=0, atol=1e-12)  # kg m/s
    assert np.linalg.norm(after[3] - before[3]) < 1e-9 * H_scale  # kg m^2/s
