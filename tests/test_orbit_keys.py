"""[orbit] eccentricity and true_anomaly: validated, refused where the tool cannot fly
them yet (e > 0), and without effect on today's numbers on a circle."""

from __future__ import annotations

import numpy as np
import pytest

import tetherdeploy as td
from tetherdeploy.cli import main
from tetherdeploy.errors import ScenarioError, Status
from tetherdeploy.scenario import Scenario

SHORT = {"deployment.duration": 20.0, "deployment.turns": 25}


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    return (code, *capsys.readouterr())


@pytest.mark.parametrize("setting, needles", [
    ("orbit.eccentricity=1", ("orbit.eccentricity = 1.0 is not allowed", ">= 0 and < 1")),
    ("orbit.eccentricity=-0.01", ("orbit.eccentricity = -0.01 is not allowed",)),
    ("orbit.eccentricity=nan", ("orbit.eccentricity = nan is not allowed",)),
    ("orbit.eccentricity=0.1", ("orbit.eccentricity = 0.1 is not allowed with orbit.radius",
                                "perigee", "below 1 - body_radius / radius = 0.0888376")),
    ("orbit.true_anomaly=inf", ("orbit.true_anomaly = inf is not allowed", "finite")),
    ("orbit.eccentricity=0.01", ("orbit.eccentricity = 0.01 is not flown yet", "expected 0")),
])
@pytest.mark.parametrize("command", [["design"], ["range", "deployment.turns", "--from", "50",
                                                  "--to", "90"]])
def test_bad_orbits_are_refused_in_one_line(command, setting, needles, capsys, no_work):
    code, _, err = run(capsys, *command, "--set", setting)
    assert code == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err


def test_the_orbit_keys_and_their_altitudes():
    s = Scenario.default().with_overrides({"orbit.eccentricity": 0.05,
                                           "orbit.true_anomaly": "2.0"})
    o = s.orbit
    assert (o.eccentricity, o.true_anomaly) == (0.05, 2.0)
    assert o.perigee_altitude == pytest.approx(7.0e6 * 0.95 - 6378137.0, rel=1e-15)
    assert o.apogee_altitude == pytest.approx(7.0e6 * 1.05 - 6378137.0, rel=1e-15)
    assert Scenario.default().orbit.perigee_altitude == 7.0e6 - 6378137.0
    assert "eccentricity = 0.05" in s.to_toml()


def test_a_circle_at_any_true_anomaly_is_todays_design_bit_for_bit():
    base = Scenario.default().with_overrides(SHORT)
    d0 = td.design(base)
    d1 = td.design(base.with_overrides({"orbit.true_anomaly": 2.5}))
    assert np.array_equal(d0.coefficients, d1.coefficients)
    for k, v in d0.programs.items():
        assert np.array_equal(v, d1.programs[k]), k
    assert d0.scalars.keys() == d1.scalars.keys()
    assert all(np.array_equal(v, d1.scalars[k], equal_nan=True) for k, v in d0.scalars.items())


def test_the_library_refuses_an_ellipse_it_cannot_fly():
    base = Scenario.default().with_overrides(SHORT)
    ellipse = base.with_overrides({"orbit.eccentricity": 0.01})
    with pytest.raises(ScenarioError, match="orbit.eccentricity = 0.01 is not flown yet"):
        td.design(ellipse)
    out = td.design_batch([base, ellipse], programs=False)
    assert list(out["status"]) == [Status.OK, Status.INVALID]
    assert "orbit.eccentricity = 0.01 is not flown yet" in out["reason"][1]
    with pytest.raises(ScenarioError, match="orbit.eccentricity = 0.01 is not flown yet"):
        td.simulate(ellipse, design=td.design(base))  # a circular design given: refused
