"""Scenario: defaults, TOML round trip, overrides and validation messages."""

import math
import re

import pytest

from tetherdeploy import Scenario, ScenarioError, valid_keys
from tetherdeploy.scenario import is_numeric


def test_default_is_the_paper_baseline():
    s = Scenario.default()
    assert s.tether.end_mass == 10.0 and s.tether.axial_stiffness == 2.6e5
    assert s.orbit.radius == 7.0e6 and s.orbit.mu == 3.986004418e14
    d = s.deployment
    assert (d.initial_length, d.initial_spin_rate, d.final_spin_rate) == (4.0, 15.0, 1.0)
    assert (d.turns, d.duration, d.separation_speed) == (70.0, 50.0, 0.2)
    assert s.limits.retrieval_tolerance == 1e-3 and math.isinf(s.limits.max_tension)
    assert abs(s.orbit.rate - 1.0780e-3) < 1e-6


def test_toml_round_trip(tmp_path):
    s = Scenario.default().with_overrides({"deployment.turns": 65.5, "limits.max_tension": 5e3})
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    assert Scenario.from_toml(path) == s
    assert "# kg, each end body" in s.to_toml()


def test_partial_toml_takes_defaults(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[deployment]\nturns = 80\n")
    s = Scenario.from_toml(path)
    assert s.deployment.turns == 80.0 and s.deployment.duration == 50.0


def test_overrides_accept_strings_and_keep_frozen():
    s = Scenario.default()
    s2 = s.with_overrides({"deployment.turns": "80", "limits.max_reel_speed": "inf"})
    assert s2.deployment.turns == 80.0 and math.isinf(s2.limits.max_reel_speed)
    assert s.deployment.turns == 70.0
    with pytest.raises(AttributeError):
        s.deployment.turns = 1.0


@pytest.mark.parametrize("key,value,match", [
    ("tether.end_mass", -1,
     r"tether.end_mass = -1.0 is not allowed: expected a number >= 1e-09 \(kg\)"),
    ("tether.axial_stiffness", 0, r"tether.axial_stiffness = 0.0 .* >= 1e-06"),
    ("deployment.initial_length", -4, r"deployment.initial_length = -4.0 .* >= 1e-06 \(m\)"),
    ("deployment.duration", "-5", r"deployment.duration = -5.0 .* >= 0.001 \(s\)"),
    ("deployment.turns", "abc", r"deployment.turns = 'abc' is not a number"),
    ("deployment.turns", "nan", r"deployment.turns = nan is not allowed"),
    ("orbit.mu", -1, r"orbit.mu = -1.0 .* >= 0"),
    ("limits.max_tension", -3, r"limits.max_tension"),
    ("deployment.foo", 1,
     r"unknown scenario key 'deployment.foo': valid keys are deployment.initial_length"),
])
def test_bad_values_name_key_value_and_allowed(key, value, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario.default().with_overrides({key: value})


def test_unknown_section_and_bad_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[tethr]\nend_mass = 3\n")
    with pytest.raises(ScenarioError, match="unknown scenario section 'tethr'"):
        Scenario.from_toml(path)
    path.write_text("[tether\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        Scenario.from_toml(path)
    with pytest.raises(ScenarioError, match="no such file"):
        Scenario.from_toml(tmp_path / "missing.toml")


def test_valid_keys_lists_every_field():
    keys = valid_keys()
    assert "deployment.turns" in keys and "limits.max_reel_speed" in keys
    assert len(keys) == len(set(keys))


@pytest.mark.parametrize("key", [k for k in valid_keys() if is_numeric(k)])
def test_every_numeric_key_refuses_subnormal_numbers_and_says_what_it_allows(key):
    from tetherdeploy.scenario import key_allowed

    allowed = key_allowed(key)
    assert allowed and "1.79769e+308" not in allowed
    with pytest.raises(ScenarioError, match=rf"^{re.escape(key)} = 1e-320 is not allowed "
                       r"\(a subnormal number"):
        Scenario.default().with_overrides({key: "1e-320"})


def test_the_bounds_are_in_the_field_definitions():
    import dataclasses

    from tetherdeploy.scenario import SECTIONS

    meta = {f"{s}.{f.name}": f.metadata for s, cls in SECTIONS.items()
            for f in dataclasses.fields(cls)}
    assert meta["tether.end_mass"]["low"] == 1e-9
    assert meta["deployment.initial_length"]["low"] == 1e-6
    assert meta["tether.segments"]["allowed"] == "an integer from 1 to 400"
    assert all("allowed" in m for m in meta.values())
    s = Scenario.default().with_overrides({"tether.segments": "12",
                                           "tether.end_mass": 1e-9})
    assert s.tether.segments == 12 and isinstance(s.tether.segments, int)
    with pytest.raises(ScenarioError, match="tether.end_mass = 9.9e-10 is not allowed: "
                       r"expected a number >= 1e-09 \(kg\)"):
        Scenario.default().with_overrides({"tether.end_mass": 9.9e-10})
