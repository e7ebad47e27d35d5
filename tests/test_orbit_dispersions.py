"""[uncertainty] eccentricity, true_anomaly and linear_density: each run flies the
nominal law in the dispersed orbit (or on the dispersed cable), exactly as the
nominal plan flown in the dispersed scenario; what a flight cannot honour is refused
in one line, a sample that is no orbit is an invalid run with its reason."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tetherdeploy import Scenario, Status, monte_carlo
from tetherdeploy.errors import ScenarioError
from tetherdeploy.montecarlo import RUN_KEYS
from tetherdeploy.simulation import fly, prepare_flight
from tetherdeploy.uncertainty import sample

#: the slow deployment of issue 17 (tests/test_orbit_flight.py), on a circle
SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}
TIGHT = dict(t_end=1500.0, rtol=1e-10, atol=1e-12)


def _same_flight(a, b) -> None:
    assert set(a.variables) == set(b.variables)
    for k in a.variables:
        np.testing.assert_array_equal(a.variables[k], b.variables[k], err_msg=k)
    for k in ("centre_x", "centre_y", "upper_z"):
        np.testing.assert_array_equal(a.variables[k], b.variables[k], err_msg=k)


def test_a_dispersed_orbit_flies_the_nominal_law_in_that_orbit():
    """The circle's law flown with the errors e = 0.05, nu0 = 2 is, to the bit, the
    circle's plan flown in that ellipse; and it misses as REBOUND says the circle's law
    misses there (docs/orbits.md: +0.0898 rad off the local vertical)."""
    circle = Scenario.default().with_overrides(SLOW)
    ellipse = circle.with_overrides({"orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0})
    plan = prepare_flight(circle, model="elastic", **TIGHT)
    got = fly(plan, {"eccentricity": 0.05, "true_anomaly": 2.0})
    _same_flight(got, fly(dataclasses.replace(plan, scenario=ellipse)))
    assert got.plant.eccentricity == 0.05 and got.plant.true_anomaly == 2.0
    assert got.variables["pitch"][-1] - 6.0 * math.pi == pytest.approx(0.0898, abs=1e-3)


def test_each_run_of_a_study_is_the_single_run_at_its_draw():
    s = Scenario.default().with_overrides({
        **SLOW, "uncertainty.eccentricity": "uniform(0.01, 0.06)",
        "uncertainty.true_anomaly": "normal(0.5)"})
    r = monte_carlo(s, 2, seed=1, t_end=1500.0)
    assert np.all(r.status == Status.OK)
    assert np.all((r.errors["eccentricity"] >= 0.01) & (r.errors["eccentricity"] <= 0.06))
    plan = prepare_flight(s, t_end=1500.0)
    run = r.loop("open")
    for i in range(2):
        one = fly(plan, {k: float(v[i]) for k, v in r.errors.items()}).numbers()
        for k in RUN_KEYS:
            got, want = float(run[k][i]), float(one[k])
            assert got == want or (math.isnan(got) and math.isnan(want)), k


def test_a_draw_that_is_no_orbit_is_an_invalid_run_with_its_reason():
    s = Scenario.default().with_overrides({
        "deployment.duration": 20.0, "deployment.turns": 25,
        "uncertainty.eccentricity": "uniform(0.0, 0.2)"})  # perigee inside above 0.0888
    r = monte_carlo(s, 6, seed=2, t_end=20.0)
    bad = r.errors["eccentricity"] > 1.0 - s.orbit.body_radius / s.orbit.radius
    assert bad.any() and not bad.all()
    assert np.all((r.status == Status.INVALID) == bad)
    for why in r.reason[bad]:
        assert "errors.eccentricity" in why and "perigee" in why and "body_radius" in why


def test_the_old_draws_stay_when_the_new_keys_are_not_dispersed():
    """Latin hypercube and Sobol designs depend on their dimension: the keys added for
    the orbit and the cable's density join the draws only when dispersed."""
    base = Scenario.default().uncertainty
    u = dataclasses.replace(base, spin_rate="normal(0.01)", pitch="normal(0.03)",
                            sampling="lhs")
    a = sample(u, 8, seed=4)
    b = sample(dataclasses.replace(u, true_anomaly="0.25"), 8, seed=4)
    c = sample(dataclasses.replace(u, true_anomaly="normal(0.1)"), 8, seed=4)
    np.testing.assert_array_equal(a["pitch"], b["pitch"])
    assert np.all(b["true_anomaly"] == 0.25) and np.all(a["eccentricity"] == 0.0)
    assert not np.array_equal(a["pitch"], c["pitch"])  # a new dimension: a new design


@pytest.mark.parametrize("overrides, kwargs, needle", [
    ({"uncertainty.linear_density": "normal(1e-4)"}, {},
     "uncertainty.linear_density = 'normal(1e-4)' is not allowed with tether.linear_density"
     " = 0"),
    ({"uncertainty.linear_density": "normal(1e-4)", "tether.linear_density": 0.01},
     {"ignore_cable_mass": True},
     "uncertainty.linear_density = 'normal(1e-4)' is not allowed with model = 'elastic': "
     "it cannot honour it"),
    ({"uncertainty.eccentricity": "uniform(0, 0.01)", "tether.linear_density": 0.05,
      "tether.segments": 3, "control.mode": "closed"}, {"model": "beads"},
     "uncertainty.eccentricity = 'uniform(0, 0.01)' is not allowed here: its runs fly "
     "elliptic orbits"),
])
def test_a_dispersion_the_flight_cannot_honour_is_refused_in_one_line(overrides, kwargs,
                                                                      needle):
    s = Scenario.default().with_overrides({"deployment.duration": 20.0,
                                           "deployment.turns": 25, **overrides})
    with pytest.raises(ScenarioError) as info:
        monte_carlo(s, 2, seed=0, t_end=20.0, **kwargs)
    assert needle in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_a_dispersed_density_flies_the_nominal_law_on_that_cable():
    """The bead chain on a cable 10 % heavier than the law's: the nominal plan flown
    in the scenario of that cable, to the bit; a draw to a density <= 0 is refused."""
    heavy = Scenario.default().with_overrides({"tether.linear_density": 0.05,
                                               "tether.segments": 3,
                                               "deployment.duration": 20.0,
                                               "deployment.turns": 25})
    plan = prepare_flight(heavy, model="beads", t_end=20.0)
    got = fly(plan, {"linear_density": 0.005})
    other = dataclasses.replace(plan, scenario=heavy.with_overrides(
        {"tether.linear_density": 0.055}))
    _same_flight(got, fly(other))
    assert got.plant.linear_density == 0.055
    with pytest.raises(ScenarioError, match=r"errors.linear_density = -0.05 is not allowed: "
                                            r"the cable flown would have the density 0"):
        fly(plan, {"linear_density": -0.05})


def test_the_command_line_refuses_it_with_exit_2_in_one_line(capsys, tmp_path):
    from tetherdeploy.cli import main

    argv = ["montecarlo", "--runs", "2", "--seed", "0", "--out", str(tmp_path / "mc.nc"),
            "--quiet", "--set", "deployment.duration=20", "--set", "deployment.turns=25",
            "--set", "uncertainty.eccentricity=uniform(0, 0.01)",
            "--set", "tether.linear_density=0.05", "--set", "tether.segments=3",
            "--set", "control.mode=closed", "--model", "beads"]
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "uncertainty.eccentricity = 'uniform(0, 0.01)' is not allowed here" in err
    assert not (tmp_path / "mc.nc").exists()
