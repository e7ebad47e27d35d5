"""Permissible ranges (edges by root finding) and inverse design (to 1e-9 m)."""

import json

import numpy as np
import pytest

from tetherdeploy import Scenario, ScenarioError, SolveError, design, permissible_ranges, solve_for
from tetherdeploy.permissible import margin_at

BASE = Scenario.default()


def test_turns_range_edges_located_to_1e_4_of_span():
    r = permissible_ranges(BASE, "deployment.turns", 45, 90)
    assert len(r.intervals) == 1
    lo, hi = r.intervals[0]
    span = 45.0
    # overshoot below ~55-60 turns, mid-way spin-up (retrieval) at high turns
    assert 54 < lo < 60 and 70 < hi < 80
    for edge in (lo, hi):
        m, _ = margin_at(BASE, "deployment.turns", [edge - 1e-4 * span, edge + 1e-4 * span])
        assert (m[0] >= 0) != (m[1] >= 0)
    inside, _ = margin_at(BASE, "deployment.turns", np.linspace(lo + 0.01, hi - 0.01, 9))
    assert np.all(inside >= 0)
    assert [c for _, c in r.edges] == ["retrieval", "retrieval"]


def test_range_with_reel_speed_limit_and_duration():
    s = BASE.with_overrides({"limits.max_reel_speed": 0.9})
    r = permissible_ranges(s, "deployment.turns", 45, 90)
    lo, hi = r.intervals[0]
    assert design(s.with_overrides({"deployment.turns": hi - 1e-3})).feasible
    assert not design(s.with_overrides({"deployment.turns": hi + 1e-2})).feasible
    rd = permissible_ranges(BASE, "deployment.duration", 30, 80, grid=51)
    assert rd.intervals  # some durations work at 70 turns
    for a, b in rd.intervals:
        assert design(BASE.with_overrides({"deployment.duration": 0.5 * (a + b)})).feasible


def test_range_treats_singular_values_as_infeasible():
    r = permissible_ranges(BASE, "deployment.turns", 5, 90, grid=86)
    assert all(a > 20 for a, _ in r.intervals)


def test_range_bad_input():
    with pytest.raises(ScenarioError, match=r"range of deployment.turns \(lower\) = 'x'"):
        permissible_ranges(BASE, "deployment.turns", "x", 90)
    with pytest.raises(ScenarioError, match="grid = 2 is not allowed"):
        permissible_ranges(BASE, "deployment.turns", 45, 90, grid=2)
    with pytest.raises(ScenarioError, match="upper > lower"):
        permissible_ranges(BASE, "deployment.turns", 90, 45)
    with pytest.raises(ScenarioError, match="unknown scenario key"):
        permissible_ranges(BASE, "deployment.tunrs", 45, 90)
    with pytest.raises(ScenarioError, match="deployment.initial_length = -1.0"):
        permissible_ranges(BASE, "deployment.initial_length", -1, 5)


@pytest.mark.parametrize("key", [
    "deployment.initial_length", "deployment.final_spin_rate", "deployment.initial_spin_rate",
])
def test_solve_for_final_length_to_1e_9(key):
    r = solve_for(BASE, key, "final_length", 16.0)
    again = design(BASE.with_overrides({key: r.value})).scalars["final_length"]
    assert abs(again - 16.0) < 1e-9
    assert r.to_dict() == {"parameter": key, "value": r.value, "final_length": r.achieved}


def test_solve_initial_length_is_linear_in_the_final_length():
    """L_F is proportional to L0 (closed form); the paper interpolates to 4.1304 m."""
    r = solve_for(BASE, "deployment.initial_length", "final_length", 16.0)
    L_F4 = design(BASE).scalars["final_length"]
    assert abs(r.value - 4.0 * 16.0 / L_F4) < 1e-12
    assert abs(r.value - 4.1304) / 4.1304 < 1e-3


def test_solve_reports_unreachable_target():
    with pytest.raises(SolveError, match="no value of deployment.initial_length"):
        solve_for(BASE, "deployment.initial_length", "final_length", -5.0)
    with pytest.raises(ScenarioError, match="target = 'bogus'"):
        solve_for(BASE, "deployment.initial_length", "bogus", 1.0)


def test_margin_at_is_the_margin_of_a_sweep():
    """One design_batch call gives, bit for bit, what a sweep of the key stores."""
    from tetherdeploy.region import margins

    values = np.linspace(5, 90, 18)  # singular, overshooting, feasible, retrieving
    m, b = margin_at(BASE, "deployment.turns", values)
    ds = margins(BASE, {"deployment.turns": values})
    assert np.array_equal(m, ds["margin"].values, equal_nan=True)
    assert b == [str(x) for x in ds["binding"].values]


def test_readme_band_of_turns_and_durations():
    (lo, hi), = permissible_ranges(BASE, "deployment.turns", 45, 90).intervals
    assert (round(lo, 2), round(hi, 2)) == (55.08, 73.62)
    (a, b), = permissible_ranges(BASE, "deployment.duration", 30, 80, grid=51).intervals
    assert (round(a, 2), round(b, 2)) == (47.54, 63.55)


# --- solve: bounds on the command line, and an impossible ask answered with the physics
ASK = BASE.with_overrides({"deployment.initial_length": 1.0,
                           "deployment.final_spin_rate": 0.3})


def test_solve_out_of_reach_says_where_the_spin_reverses_and_what_momentum_needs():
    import re

    from tetherdeploy.errors import SingularLawError, TargetOutOfReachError

    with pytest.raises(TargetOutOfReachError) as err:
        solve_for(ASK, "deployment.initial_spin_rate", "final_length", 40.0)
    text = str(err.value)
    assert err.value.exit_code == 1 and "\n" not in text
    # The upper end: the first design beyond it is singular (the spin reverses there).
    beyond = float(re.search(r"beyond the upper end, at ([0-9.e+-]+) rad/s, the spin "
                             r"reverses", text).group(1))
    with pytest.raises(SingularLawError):
        design(ASK.with_overrides({"deployment.initial_spin_rate": beyond}))
    # K = m* L^2 (omega + w) constant: w0 = (omega + wF) (L_F / L0)^2 - omega.
    om = ASK.orbit.rate
    closed = (om + 0.3) * 40.0**2 - om
    need = float(re.search(r"needs deployment.initial_spin_rate near ([0-9.e+]+) rad/s",
                           text).group(1))
    assert abs(need - closed) < 0.01 * closed


def test_solve_from_to_on_the_command_line(capsys):
    from tetherdeploy.cli import main

    argv = ["solve", "--target", "final_length=16", "--for", "deployment.initial_length"]
    assert main([*argv, "--from", "1", "--to", "10", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    r = solve_for(BASE, "deployment.initial_length", "final_length", 16.0, bounds=(1, 10))
    assert got["value"] == r.value
    # Bounds that exclude the answer (4.13 m) are searched, not the scenario's bracket.
    assert main([*argv, "--from", "5", "--to", "6"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "in [5, 6]" in err and "reaches only" in err


@pytest.mark.parametrize(("bounds", "words"), [
    (["--from", "10", "--to", "1"], "--from = 10, --to = 1 is not allowed"),
    (["--from", "3", "--to", "3"], "lower < upper"),
    (["--from", "1", "--to", "inf"], "expected finite bounds"),
    (["--from", "nan", "--to", "3"], "expected finite bounds"),
    (["--from", "abc", "--to", "3"], "--from = 'abc' is not a number"),
    (["--from", "-1", "--to", "3"], "--from = -1 is not allowed for deployment.initial_length"),
    (["--from", "1", "--to", "1e400"], "--to"),
    (["--from", "1"], "--from alone is not allowed"),
    (["--to", "1"], "--to alone is not allowed"),
])
def test_solve_bad_bounds_are_one_line_exit_2(bounds, words, capsys):
    from tetherdeploy.cli import main

    assert main(["solve", "--target", "final_length=16", "--for",
                 "deployment.initial_length", *bounds]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err
