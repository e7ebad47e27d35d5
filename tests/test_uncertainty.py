"""Uncertainty model: parsing, determinism by seed, statistics, scenario sections."""

import numpy as np
import pytest

from tetherdeploy import Scenario, ScenarioError
from tetherdeploy.uncertainty import REFERENCE_SET, parse_distribution, sample

REF = Scenario.default().with_overrides(REFERENCE_SET)


@pytest.mark.parametrize("text,kind,a,b", [
    ("0", "fixed", 0.0, 0.0),
    ("0.25", "fixed", 0.25, 0.0),
    ("normal(0.01)", "normal", 0.0, 0.01),
    ("normal(1, 2e-3)", "normal", 1.0, 2e-3),
    (" uniform( -1 , 3 ) ", "uniform", -1.0, 3.0),
])
def test_parse(text, kind, a, b):
    d = parse_distribution("uncertainty.x", text)
    assert (d.kind, d.a, d.b) == (kind, a, b)


@pytest.mark.parametrize("text", ["gauss(1)", "normal(-1)", "uniform(2, 1)", "nan", "normal()"])
def test_parse_rejects(text):
    with pytest.raises(ScenarioError, match="uncertainty.x"):
        parse_distribution("uncertainty.x", text)


def test_random_sampling_depends_only_on_seed_and_index():
    a = sample(REF.uncertainty, 10, seed=7)
    b = sample(REF.uncertainty, 4, seed=7)
    c = sample(REF.uncertainty, 10, seed=8)
    for k in a:
        np.testing.assert_array_equal(a[k][:4], b[k])
    assert not np.array_equal(a["pitch"], c["pitch"])


@pytest.mark.parametrize("method", ["random", "lhs", "sobol"])
def test_statistics_match_the_distributions(method):
    s = REF.with_overrides({"uncertainty.sampling": method})
    x = sample(s.uncertainty, 2048, seed=1)
    assert abs(np.std(x["spin_rate"]) - 0.01) < 0.001
    assert abs(np.mean(x["pitch"])) < 3 * np.deg2rad(2) / np.sqrt(2048)
    assert np.all(x["reel_lag"] >= 0)
    assert np.all(x["length_rate"] == 0)
    np.testing.assert_array_equal(x["stiffness"], sample(s.uncertainty, 2048, seed=1)["stiffness"])


def test_latin_hypercube_is_stratified():
    s = REF.with_overrides({"uncertainty.sampling": "lhs", "uncertainty.pitch": "uniform(0, 1)"})
    x = sample(s.uncertainty, 50, seed=3)["pitch"]
    assert sorted(np.floor(x * 50).astype(int).tolist()) == list(range(50))


def test_new_sections_validate_words_and_numbers():
    s = Scenario.default().with_overrides({"control.mode": "closed", "reel.lag": "0.05"})
    assert s.control.mode == "closed" and s.reel.lag == 0.05 and not s.reel.ideal
    assert Scenario.default().reel.ideal
    with pytest.raises(ScenarioError, match="control.hold = 'both' is not allowed: choose one"):
        Scenario.default().with_overrides({"control.hold": "both"})
    with pytest.raises(ScenarioError, match="reel.lag = -1.0"):
        Scenario.default().with_overrides({"reel.lag": -1})
    with pytest.raises(ScenarioError, match="runs = 0 is not allowed"):
        sample(REF.uncertainty, 0, seed=1)
