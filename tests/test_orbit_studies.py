"""The studies over designs in an elliptic orbit (massless cable): permissible ranges,
region maps, inverse design, optimisation and the report's numbers, each against an
independent route (a bisection over design(), the answer re-designed forward)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tetherdeploy as td
from tetherdeploy.core.orbit_motion import orbit_state
from tetherdeploy.errors import TargetOutOfReachError
from tetherdeploy.inverse_design import frame_rates, momentum_needs
from tetherdeploy.scenario import Scenario

#: the slow deployment of issue 17, where the orbit matters (tests/test_orbit_design.py)
SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}
ELLIPSE = {**SLOW, "orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0}


def _feasible(s: Scenario, turns: float) -> bool:
    return td.design(s.with_overrides({"deployment.turns": turns})).feasible


def test_a_range_edge_in_an_ellipse_is_where_design_changes_feasibility():
    """The edge by Brent's method on the batch's margin against a bisection over
    design()'s verdict; and it is not the circle's edge (measured 3.0e-3 apart)."""
    s = Scenario.default().with_overrides(ELLIPSE)
    lo, hi = 2.7, 2.9
    r = td.permissible_ranges(s, "deployment.turns", lo, hi, grid=5)
    assert len(r.edges) == 1 and r.edges[0][1] == "retrieval", r.edges
    edge = r.edges[0][0]
    a, b = lo, hi  # infeasible at a, feasible at b
    assert not _feasible(s, a) and _feasible(s, b)
    xtol = 1e-6 * (hi - lo)
    while b - a > xtol:
        mid = 0.5 * (a + b)
        a, b = (a, mid) if _feasible(s, mid) else (mid, b)
    assert abs(edge - 0.5 * (a + b)) <= 2 * xtol
    circle = td.permissible_ranges(Scenario.default().with_overrides(SLOW),
                                   "deployment.turns", lo, hi, grid=5)
    assert abs(circle.edges[0][0] - edge) > 1000 * xtol


def test_a_region_map_in_an_ellipse_holds_each_points_design():
    s = Scenario.default().with_overrides(ELLIPSE)
    ds = td.region_map(s, ("deployment.turns", [2.6, 3.0]),
                       ("deployment.final_spin_rate", [0.0039, 0.0041]))
    for t in (2.6, 3.0):
        for w in (0.0039, 0.0041):
            point = ds.sel({"deployment.turns": t, "deployment.final_spin_rate": w})
            d = td.design(s.with_overrides({"deployment.turns": t,
                                            "deployment.final_spin_rate": w}))
            assert bool(point["feasible"]) == d.feasible
            # the map samples every point alike (the grid's count): to the sampling
            assert float(point["final_length"]) == pytest.approx(d.scalars["final_length"],
                                                                 rel=1e-9)
            assert float(point["max_reel_speed"]) == pytest.approx(
                d.scalars["max_reel_speed"], rel=1e-6)


def test_solve_in_an_ellipse_is_redesigned_forward_and_differs_from_the_circle():
    s = Scenario.default().with_overrides(ELLIPSE)
    r = td.solve_for(s, "deployment.final_spin_rate", "final_length", 21.5,
                     bounds=(0.0035, 0.0045))
    again = td.design(s.with_overrides({"deployment.final_spin_rate": r.value}))
    assert again.orbit_law is not None
    assert abs(again.scalars["final_length"] - 21.5) <= 1e-9 * 21.5
    circle = td.solve_for(Scenario.default().with_overrides(SLOW),
                          "deployment.final_spin_rate", "final_length", 21.5,
                          bounds=(0.0035, 0.0045))
    assert abs(circle.value - r.value) > 1e-5  # measured 4.9e-5 rad/s apart


def test_the_frame_rates_are_the_kepler_orbits_and_the_momentum_needs_use_them():
    s = Scenario.default().with_overrides(ELLIPSE)
    o = s.orbit
    om0, omF = frame_rates(s)
    # nu' = h / r^2 with r = a (1 - e^2) / (1 + e cos nu): at push-off by hand
    p = o.radius * (1 - o.eccentricity**2)
    r0 = p / (1 + o.eccentricity * math.cos(o.true_anomaly))
    assert om0 == pytest.approx(math.sqrt(o.mu * p) / r0**2, rel=1e-14)
    assert omF == float(orbit_state([1500.0], semi_major_axis=o.radius,
                                    eccentricity=o.eccentricity, mu=o.mu,
                                    true_anomaly=o.true_anomaly).nu_dot[0])
    assert frame_rates(Scenario.default()) == (Scenario.default().orbit.rate,) * 2
    text = momentum_needs(s, 22.0, ["deployment.final_spin_rate"], 21.0)
    # the need scales K = m* L^2 (nu' + wF) at T_F by (21/22)^2, with the orbit's rate there
    need = (omF + 0.004) * (21.0 / 22.0) ** 2 - omF
    assert f"deployment.final_spin_rate near {need:.4g} rad/s" in text
    assert "nu'(T_F)" in text and f"{omF:.6g}" in text
    with pytest.raises(TargetOutOfReachError, match=r"nu'\(0\) \+ w0"):
        td.solve_for(s, "deployment.final_spin_rate", "final_length", 40.0,
                     bounds=(0.0035, 0.0045))


@pytest.mark.slow  # 9 s on a loaded 2-core machine: each elliptic design is 15 ms
def test_the_optimum_in_an_ellipse_sits_on_the_ranges_edge():
    """Two routes to one point: SLSQP's least peak reel speed over the turns is bound by
    the retrieval, at the permissible range's edge found by Brent's method (both to
    1e-6 of the span); its design, re-made, is feasible with that speed."""
    s = Scenario.default().with_overrides(ELLIPSE)
    o = td.optimize(s, "max_reel_speed", {"deployment.turns": (2.3, 2.7)}, "min", grid=5)
    assert o.feasible and o.binding == ["retrieval"]
    r = td.permissible_ranges(s, "deployment.turns", 2.3, 2.7, grid=5)
    edges = [v for v, _ in r.edges]
    turns = o.parameters["deployment.turns"]
    assert min(abs(turns - v) for v in edges) <= 2e-6 * 0.4
    d = td.design(s.with_overrides({"deployment.turns": turns}))
    assert d.feasible or max(d.scalars["retrieval_length"]
                             - s.limits.retrieval_tolerance, 0) < 1e-9
    assert d.scalars["max_reel_speed"] == pytest.approx(o.value, rel=1e-9)


@pytest.mark.slow  # 15 s on a quiet 2-core machine (0.7 s on the circle)
def test_the_report_of_an_ellipse_searches_its_best_designs():
    """The report's two searches in the ellipse: each optimum, re-designed in the
    ellipse, is feasible (or on the retrieval limit) and has the value reported."""
    from tetherdeploy import report

    s = Scenario.default().with_overrides(ELLIPSE)
    best = report._best_designs(s)
    assert len(best) == 2 and all(b.feasible for b in best), best
    for b, key in zip(best, ("deployment.duration", "max_reel_speed"), strict=True):
        d = td.design(s.with_overrides({k: v for k, v, _ in b.parameters}))
        assert d.feasible or max(d.scalars["retrieval_length"]
                                 - s.limits.retrieval_tolerance, 0) < 1e-9
        got = (d.scenario.deployment.duration if key == "deployment.duration"
               else float(d.scalars[key]))
        assert got == pytest.approx(b.value, rel=1e-9), (key, got, b.value)


def test_a_range_of_the_eccentricity_itself_finds_where_the_orbit_makes_it_feasible():
    """From the circle (the compiled law) into the ellipses (the orbit law): turns
    between the circle's edge (2.7858) and that of e = 0.05 (2.7828) are infeasible on
    the circle and feasible in the ellipse; the edge in e is where design() changes its
    verdict (measured 0.0304)."""
    s = Scenario.default().with_overrides({**SLOW, "deployment.turns": 2.784,
                                           "orbit.true_anomaly": 2.0})
    r = td.permissible_ranges(s, "orbit.eccentricity", 0.0, 0.08, grid=9)
    assert len(r.edges) == 1 and r.intervals[0][1] == 0.08
    edge, xtol = r.edges[0][0], 1e-6 * 0.08
    assert 0.0 < edge < 0.05
    for x, verdict in ((edge - 2 * xtol, False), (edge + 2 * xtol, True)):
        assert td.design(s.with_overrides({"orbit.eccentricity": x})).feasible is verdict


def test_fig11s_envelope_in_an_ellipse_is_the_gradient_of_the_day():
    """The torque program takes mu / r(t)^3, so must its envelope: it bounds the torque
    and touches it (with the circle's omega^2, 5 % off at nu0 = 2, it would not)."""
    from tetherdeploy.paper_figures import gravity_torque

    s = Scenario.default().with_overrides({"orbit.eccentricity": 0.05,
                                           "orbit.true_anomaly": 2.0})
    g = gravity_torque(td.design(s))
    ratio = np.abs(g.torque) / g.envelope
    assert np.all(ratio <= 1.0 + 1e-12) and np.max(ratio) > 0.999
