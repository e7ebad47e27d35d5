"""The models fly the Kepler orbit: the law designed for the orbit of eccentricity 0.05
(tests/test_orbit_rebound.py's slow deployment, true anomaly 2 rad at push-off) ends
aligned with the local vertical of that orbit and at the design length, as REBOUND
flies it (2e-9 m, 1e-9 rad there); the circle's law flown in the same orbit misses."""

from __future__ import annotations

import dataclasses
import math

import pytest

import tetherdeploy as td
from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import fly, prepare_flight

SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}
ELLIPSE = {**SLOW, "orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0}
TIGHT = dict(t_end=1500.0, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("model, rtol", [("elastic", 1e-10), ("cartesian", 1e-10),
                                         ("rigid", 1e-12)])
def test_the_orbit_law_flown_in_the_orbit_ends_aligned_at_the_design_length(model, rtol):
    s = Scenario.default().with_overrides(ELLIPSE)
    d = td.design(s)
    end = td.simulate(s, model=model, **{**TIGHT, "rtol": rtol, "atol": 1e-14}).variables
    # measured: elastic 5e-14 rad, 2e-11 m; cartesian 3e-12 rad, 3e-13 m; rigid 7e-11
    # rad (2e-8 at rtol 1e-10, as on a circle: the integrator's tolerance sets these;
    # REBOUND's bound in test_orbit_rebound is 1e-6)
    assert abs(end["pitch"][-1] - 6.0 * math.pi) < 1e-8
    assert abs(end["length"][-1] - d.scalars["final_length"]) < 1e-8
    assert abs(end["spin_rate"][-1] - 0.004) < 1e-10


def test_the_circles_law_flown_in_the_ellipse_misses():
    ellipse = Scenario.default().with_overrides(ELLIPSE)
    circle = ellipse.with_overrides({"orbit.eccentricity": 0.0})
    # the circle's plan (its design and reel table) flown in the ellipse's orbit
    plan = dataclasses.replace(prepare_flight(circle, model="elastic", **TIGHT),
                               scenario=ellipse)
    end = fly(plan).variables
    L_F = td.design(ellipse).scalars["final_length"]
    # REBOUND (docs/orbits.md's table, e = 0.05, nu0 = 2): +0.0898 rad, -0.113 m; the
    # elastic model: +0.08976 rad (the models leave out what REBOUND keeps, 1e-9 rad)
    assert end["pitch"][-1] - 6.0 * math.pi == pytest.approx(0.0898, abs=1e-3)
    assert end["length"][-1] - L_F == pytest.approx(-0.113, abs=1e-3)


@pytest.mark.parametrize("setting, model, needle", [
    ({"law.kind": "smoothstep"}, "elastic", "law.kind = 'smoothstep' is not allowed with "
                                            "orbit.eccentricity = 0.05"),
    ({"tether.linear_density": 1e-3, "tether.segments": 2, "control.mode": "closed"},
     "beads", "control.mode = 'closed' is not allowed with orbit.eccentricity = 0.05 and "
              "model = 'beads'"),
])
def test_what_cannot_fly_the_ellipse_is_refused_in_one_line(setting, model, needle):
    s = Scenario.default().with_overrides({**ELLIPSE, **setting})
    with pytest.raises(ScenarioError) as info:
        td.simulate(s, model=model, t_end=1500.0)
    assert needle in str(info.value) and "\n" not in str(info.value)
