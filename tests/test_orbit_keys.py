"""[orbit] eccentricity and true_anomaly: validated, refused where the tool cannot take
them (a cable with mass in an ellipse), and without effect on today's numbers on a
circle."""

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
])
@pytest.mark.parametrize("command", [["design"], ["range", "deployment.turns", "--from", "50",
                                                  "--to", "90"]])
def test_bad_orbits_are_refused_in_one_line(command, setting, needles, capsys, no_work):
    code, _, err = run(capsys, *command, "--set", setting)
    assert code == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err


def test_the_studies_take_an_ellipse_and_refuse_it_on_a_cable_with_mass(capsys):
    code, out, err = run(capsys, "design", "--set", "orbit.eccentricity=0.01",
                         *(f"--set={k}={v}" for k, v in SHORT.items()))
    assert code == 0 and "eccentricity 0.01" in out, err
    code, out, err = run(capsys, "range", "deployment.turns", "--from", "50", "--to", "90",
                         "--grid", "5", "--json", "--set", "orbit.eccentricity=0.01")
    assert code in (0, 1) and "Traceback" not in err, err
    assert '"parameter": "deployment.turns"' in out
    for command in (["range", "deployment.turns", "--from", "50", "--to", "90"], ["run"],
                    ["optimize", "--minimize", "max_reel_speed", "--vary",
                     "deployment.turns=45:90"]):
        code, _, err = run(capsys, *command, "--set", "orbit.eccentricity=0.01",
                           "--set", "tether.linear_density=0.01")
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert ("tether.linear_density = 0.01 kg/m is not allowed with orbit.eccentricity = "
                "0.01") in err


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


def test_the_library_designs_an_ellipse_and_refuses_a_circles_design_for_it():
    base = Scenario.default().with_overrides(SHORT)
    ellipse = base.with_overrides({"orbit.eccentricity": 0.01})
    assert td.design(ellipse).orbit_law is not None  # designed (tests/test_orbit_design.py)
    out = td.design_batch([base, ellipse], programs=False)
    assert list(out["status"]) == [Status.OK, Status.OK] and out["reason"][1] == ""
    with pytest.raises(ScenarioError, match="design is not allowed: it was made for another"):
        td.simulate(ellipse, design=td.design(base))  # a circular design given: refused


def test_the_design_summary_prints_the_orbit(capsys):
    code, out, _ = run(capsys, "design", "--set", "deployment.duration=20",
                       "--set", "deployment.turns=25", "--set", "orbit.true_anomaly=1")
    assert code == 0
    line = out.splitlines()[1]
    assert line == ("Orbit: semi-major axis 7000000 m, eccentricity 0, orbital rate "
                    f"{Scenario.default().orbit.rate:.6g} rad/s, perigee and apogee altitudes "
                    "621863 m and 621863 m")


def test_altitude_may_stand_for_the_radius(capsys, tmp_path):
    s = Scenario.default().with_overrides({"orbit.altitude": "550e3"})
    assert s.orbit.radius == 6378137.0 + 550e3 and s.get("orbit.altitude") == 550e3
    moon = Scenario.from_dict({"orbit": {"altitude": 1e5, "body_radius": 1737400.0}})
    assert moon.orbit.radius == 1837400.0
    assert "altitude" not in moon.to_toml()  # the radius is written, not the alias
    code, out, _ = run(capsys, "design", "--set", "deployment.duration=20",
                       "--set", "deployment.turns=25", "--set", "orbit.altitude=550e3")
    assert code == 0 and "semi-major axis 6928137 m" in out
    both = tmp_path / "both.toml"
    both.write_text("[orbit]\nradius = 7.0e6\naltitude = 5.0e5\n")
    for argv, needle in ((["--config", str(both)],
                          "orbit.altitude and orbit.radius are both given"),
                         (["--set", "orbit.altitude=0"], "orbit.altitude = 0.0 is not allowed"),
                         (["--set", "orbit.altitude=abc"], "orbit.altitude = 'abc' is not a")):
        code, _, err = run(capsys, "design", *argv)
        assert code == 2 and len(err.strip().splitlines()) == 1 and needle in err, err
