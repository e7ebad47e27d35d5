"""The reel between command and cable: lag, limits, dead band, tension feedback.

Tolerances are in physical units. The reel model is checked pointwise against its
defining equations, against the ideal elastic model, and in flown deployments: a reel
that cannot follow the command must be reported, not hidden.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdeploy import Scenario, design, simulate
from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models import elastic, elastic_reel
from tetherdeploy.core.models.protocol import InitialConditions, model_parameters
from tetherdeploy.core.models.reel_table import build_table, programs_at
from tetherdeploy.errors import ScenarioError
from tetherdeploy.hardware import build_plant

BASE = Scenario.default()
D = design(BASE)


def _tables(d=D):
    P = d.programs
    return build_table(d.t, [(P["reel_length"], P["reel_speed"], P["reel_accel"]),
                             (P["tension"], P["tension_rate"],
                              np.gradient(P["tension_rate"], d.t))])


def _ic(d=D):
    P = d.programs
    return InitialConditions(P["length"][0], 0.0, 0.0, P["spin_rate"][0], 0.0, 0.0)


def _params(grid, **reel):
    base = model_parameters(BASE.orbit.rate, 5.0, BASE.tether.axial_stiffness, 0.0, grid)
    return elastic_reel.reel_parameters(base, **reel)


def test_ideal_reel_model_reproduces_the_elastic_model():
    table, grid = _tables()
    P = D.programs
    t = np.linspace(0.0, 50.0, 501)
    y0 = elastic_reel.initial_state(_ic(), reel_length=P["reel_length"][0],
                                    reel_speed=P["reel_speed"][0])
    Y, _, _, status, n_ev, _ = integrate(elastic_reel.rhs, elastic_reel.monitor, 0.0, y0, t,
                                         _params(grid), table, 1e-10, 1e-10)
    params = model_parameters(BASE.orbit.rate, 5.0, BASE.tether.axial_stiffness, 0.0, grid)
    Ye, *_ = integrate(elastic.rhs, elastic.monitor, 0.0, elastic.initial_state(_ic()), t,
                       params, table, 1e-10, 1e-10)
    assert status == 0 and n_ev == 0
    np.testing.assert_allclose(Y[:, 6], D.evaluate(t)["reel_length"], rtol=0, atol=1e-8)  # m
    np.testing.assert_allclose(Y[:, 0], Ye[:, 0], rtol=0, atol=1e-7)  # m
    np.testing.assert_allclose(Y[:, 2], Ye[:, 2], rtol=0, atol=1e-7)  # rad


@pytest.mark.parametrize("lag", [0.0, 0.004, 0.02, 0.2])
def test_reel_rate_is_the_first_order_lag(lag):
    """tau >= LAG_FLOOR: l' = (l_c - l) / tau; below it the command delayed by tau."""
    table, grid = _tables()
    params = _params(grid, lag=lag)
    y = elastic_reel.initial_state(_ic(), reel_length=5.0, reel_speed=0.0)
    t = 30.0
    lc, lcd, lcdd = (float(v) for v in programs_at(table, grid, 0, [t])[:, 0])
    y[6] = lc - 0.01  # 1 cm behind the command
    dydt = np.empty(8)
    elastic_reel.rhs(t, y, params, table, dydt)
    if lag >= elastic_reel.LAG_FLOOR:
        assert dydt[6] == pytest.approx(0.01 / lag, rel=1e-12)
    else:
        expect = (lcd - lag * lcdd) + (0.01 - lag * lcd) / elastic_reel.RESTORE
        assert dydt[6] == pytest.approx(expect, rel=1e-12)
    assert dydt[7] == 0.0  # no acceleration limit: the speed state is unused


def test_speed_limit_and_dead_band_pointwise():
    table, grid = _tables()
    y = elastic_reel.initial_state(_ic(), reel_length=5.0, reel_speed=0.0)
    dydt = np.empty(8)
    lc = float(programs_at(table, grid, 0, [30.0])[0, 0])
    y[6] = lc - 0.01
    elastic_reel.rhs(30.0, y, _params(grid, lag=0.05, max_speed=0.1), table, dydt)
    assert dydt[6] == 0.1  # 0.2 m/s demanded, clipped
    elastic_reel.rhs(30.0, y, _params(grid, lag=0.05, dead_band=0.004), table, dydt)
    assert dydt[6] == pytest.approx(0.006 / 0.05, rel=1e-12)
    y[6] = lc - 0.003  # inside the dead band: the servo does not move
    elastic_reel.rhs(30.0, y, _params(grid, lag=0.05, dead_band=0.004), table, dydt)
    assert dydt[6] == 0.0


def test_acceleration_limit_clips_the_speed_rate():
    table, grid = _tables()
    y = elastic_reel.initial_state(_ic(), reel_length=5.0, reel_speed=0.0)
    y[6] = float(programs_at(table, grid, 0, [30.0])[0, 0]) - 0.01
    dydt = np.empty(8)
    elastic_reel.rhs(30.0, y, _params(grid, lag=0.05, max_accel=0.3), table, dydt)
    assert dydt[6] == y[7] == 0.0  # the reel speed is the state
    assert dydt[7] == 0.3  # the demand (0.2 m/s from rest) needs more: clipped


def test_lagging_reel_tracking_error_is_tau_times_speed():
    f = simulate(BASE, errors={"reel_lag": 0.05}, design=D)
    v = f.variables
    dep = (f.time > 10.0) & (f.time < 49.0)
    # Slowly varying command: l_c - l = tau l' to within tau^2 l'' (< 0.1 mm).
    np.testing.assert_allclose(v["tracking_error"][dep], 0.05 * v["reel_speed"][dep],
                               rtol=0, atol=1e-4)
    s = f.summary()
    assert s["reel_tracking_error"] == pytest.approx(0.05 * 0.8115, rel=0.02)
    assert any("lags the command" in n for n in s["notes"])
    assert not s["reel_speed_saturated"] and not s["reel_accel_saturated"]


def test_a_reel_that_cannot_follow_is_reported():
    """The design needs 0.81 m/s and 0.18 m/s^2; a slower reel saturates, and says so."""
    s = BASE.with_overrides({"reel.max_speed": 0.5})
    f = simulate(s, design=design(s))
    out = f.summary()
    assert out["reel_speed_saturated"] == 1
    assert out["max_reel_speed"] <= 0.5 + 1e-12
    assert out["reel_tracking_error"] > 0.1  # m: the reel falls far behind
    assert not out["follows_design"]
    assert any("reel cannot follow" in m and "reel.max_speed = 0.5" in m
               for m in out["misses"])
    s = BASE.with_overrides({"reel.max_accel": 0.05})
    out = simulate(s, design=design(s)).summary()
    assert out["reel_accel_saturated"] == 1
    assert any("reel.max_accel = 0.05" in m for m in out["misses"])


def test_tension_feedback_damps_the_axial_oscillation():
    """A 10 % stiffness error rings the cable at push-off; the feedback damps it."""
    errors = {"stiffness": 0.1}
    ringing = simulate(BASE, errors=errors, design=D).summary()
    s = BASE.with_overrides({"control.tension_feedback": 1e-3})
    damped = simulate(s, errors=errors, design=D).summary()
    assert ringing["slack_events"] > 0  # the oscillation outgrows the final stretch
    assert damped["slack_events"] == 0
    assert damped["final_length_amplitude"] < ringing["final_length_amplitude"] / 100


def test_reel_diagnostics_tension_is_the_cable_tension():
    table, grid = _tables()
    params = _params(grid, lag=0.05)
    Y = np.array([[4.07, 0.01, 0.0, 15.0, 0.0, 0.0, 4.0, 0.0],
                  [4.00, 0.00, 0.0, 15.0, 0.0, 0.0, 4.01, 0.0]])
    r = elastic_reel.reel_diagnostics(np.array([1.0, 2.0]), Y, params, table)
    assert r["tension"][0] == pytest.approx(2.6e5 * 0.07 / 4.0, rel=1e-12)
    assert r["tension"][1] == 0.0  # slack
    assert math.isfinite(r["tracking_error"][0])


def test_bad_plant_errors_are_one_line_errors():
    with pytest.raises(ScenarioError, match="mass_mismatch = 2.5"):
        build_plant(BASE, D, {"mass_mismatch": 2.5})
    with pytest.raises(ScenarioError, match="stiffness"):
        build_plant(BASE, D, {"stiffness": -1.0})
    with pytest.raises(ScenarioError, match="errors key 'spin' is not allowed"):
        build_plant(BASE, D, {"spin": 0.1})
    with pytest.raises(ScenarioError, match="reel.lag"):
        BASE.with_overrides({"reel.lag": -0.1})
