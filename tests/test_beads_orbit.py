"""The bead chain flies the Kepler orbit: its nodes move in the orbital frame turning at
``nu'(t)`` under the gravity gradient at ``r(t)``, as the massless models do.

* The right-hand side in an ellipse against the equations written out here in NumPy
  from :func:`kepler_frame` (the Euler term ``nu''``, the gradient ``mu / r^3``).
* The massless limit in the ellipse: the chain of a very light cable flying the massless
  orbit law's program ends where the elastic model ends, its gap in proportion to the
  density (the cable's mass, not the orbit: the circle's frame would miss by 0.09 rad,
  tests/test_orbit_flight.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from bead_setup import design_table

from tetherdeploy import Scenario
from tetherdeploy.core.models import beads
from tetherdeploy.core.models.protocol import (
    P_ECCENTRICITY,
    P_MEAN_ANOMALY,
    P_OMEGA,
    InitialConditions,
)
from tetherdeploy.core.orbit_motion import kepler_frame
from tetherdeploy.simulation import fly, prepare_flight

# tests/test_orbit_flight.py's slow deployment in the ellipse of eccentricity 0.05
SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}
ELLIPSE = {**SLOW, "orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0}


def test_the_chains_rhs_in_an_ellipse_is_the_kepler_frames_equations():
    s = Scenario.default().with_overrides({"tether.linear_density": 0.05})
    _, table, base = design_table(s)
    p = beads.bead_parameters(base, linear_density=0.05, segments=5)
    ic = InitialConditions(4.0, 0.1, 0.3, 2.0, 0.05, 0.01)
    y = beads.initial_state(ic, p, table)
    slots = beads.chain(y, p, table)[0]
    n_max = y.size // 6
    v = y[3 * n_max:].reshape(n_max, 3)
    v[slots] += 0.01 * np.sin(np.arange(3 * slots.size)).reshape(-1, 3)  # not rigid
    p[P_ECCENTRICITY], p[P_MEAN_ANOMALY] = 0.05, 1.0
    t = 7.5
    got = np.empty_like(y)
    beads.rhs(t, y, p, table, got)
    p0 = p.copy()
    p0[P_ECCENTRICITY] = 0.0  # the same chain on a circle: the cable's forces alone differ
    circle = np.empty_like(y)
    beads.rhs(t, y, p0, table, circle)
    w = p[P_OMEGA]
    _, nu1, nu2, k = kepler_frame(t, 0.05, w, 1.0)
    r = y[:3 * n_max].reshape(n_max, 3)

    def frame_terms(nu1, nu2, k):
        return np.stack([2 * nu1 * v[:, 1] + nu2 * r[:, 1] + (nu1**2 + 2 * k) * r[:, 0],
                         -2 * nu1 * v[:, 0] - nu2 * r[:, 0] + (nu1**2 - k) * r[:, 1],
                         -k * r[:, 2]], axis=1)

    want = (circle[3 * n_max:].reshape(n_max, 3) - frame_terms(w, 0.0, w * w)
            + frame_terms(nu1, nu2, k))[slots]
    scale = np.abs(circle[3 * n_max:]).max()
    np.testing.assert_allclose(got[3 * n_max:].reshape(n_max, 3)[slots], want, rtol=0,
                               atol=1e-13 * scale)  # rounding of the sums, m/s^2
    np.testing.assert_array_equal(got[:3 * n_max], circle[:3 * n_max])  # the velocities
    assert abs(nu2) > 1e-6 * w * w and abs(nu1 - w) > 1e-3 * w  # an ellipse's frame


@pytest.fixture(scope="module")
def elastic_end():
    s = Scenario.default().with_overrides(ELLIPSE)
    plan = prepare_flight(s, model="elastic", t_end=1500.0, rtol=1e-10, atol=1e-12)
    return plan, fly(plan).variables


def _chain_end(plan, rho):
    # simulate() refuses a cable with mass in an ellipse (its law is the circle's): the
    # massless orbit law's plan, flown in the chain of that cable
    s = plan.scenario.with_overrides({"tether.linear_density": rho, "tether.segments": 2})
    return fly(dataclasses.replace(plan, model=beads.model_for(2), scenario=s)).variables


def test_a_light_chain_in_the_ellipse_ends_where_the_elastic_model_ends(elastic_end):
    plan, e = elastic_end
    gaps = []
    for rho in (1e-4, 1e-5):
        b = _chain_end(plan, rho)
        gaps.append(np.array([b[k][-1] - e[k][-1] for k in ("pitch", "length",
                                                             "spin_rate")]))
    # measured at 1e-5 kg/m: -6.5e-5 rad, 2.1e-9 m, 3.6e-9 rad/s (bounds: 1.5 times)
    assert abs(gaps[1][0]) < 1e-4
    assert abs(gaps[1][1]) < 3e-9
    assert abs(gaps[1][2]) < 5.5e-9
    # in proportion to the density (measured 10.00, 10.9, 9.95): the cable's mass, not
    # the orbit, makes the gap
    ratio = gaps[0] / gaps[1]
    np.testing.assert_allclose(ratio, 10.0, rtol=0.15)
