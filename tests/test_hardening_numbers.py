"""Numbers that pretend, overflow and size refusals (issue 9).

Every refusal is a ScenarioError (exit 2 on the command line, one line) naming the key,
its value and what is allowed; nothing else escapes, and no summary holds inf or NaN.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
import pytest

from tetherdeploy import Scenario, design, solve_for
from tetherdeploy.core.pitch_program import (
    PITCH_RTOL,
    closed_form_coefficients,
    pitch_jet,
    rounding_error,
)
from tetherdeploy.errors import ScenarioError, SolveError, Status, TetherDeployError
from tetherdeploy.feedforward import design_batch
from tetherdeploy.scenario import is_numeric, valid_keys
from tetherdeploy.uncertainty import SEED_LIMIT, check_runs_and_seed, parse_distribution

BASE = Scenario.default()
OMEGA = BASE.orbit.rate


def _exact_jet(w0, wF, n, T, t):
    """theta^(k)(t), k = 0..3, of the closed form in rational arithmetic (same inputs)."""
    pi, w0, wF, n, T, o, t = map(Fraction, (math.pi, w0, wF, n, T, OMEGA, t))
    npi, o2, T3 = n * pi, o * o, T**3
    c = [Fraction(0)] * 8
    c[1], c[3] = w0, -o2 * w0 / 2
    c[4] = -(-140 * npi + 40 * w0 * T + 30 * wF * T - 4 * o2 * w0 * T3 - o2 * wF * T3) / (
        2 * T**4)
    c[5] = -3 * (112 * npi - 30 * w0 * T - 26 * wF * T + 2 * o2 * w0 * T3 + o2 * wF * T3) / (
        2 * T**5)
    c[6] = -(-280 * npi + 72 * w0 * T + 68 * wF * T - 4 * o2 * w0 * T3 - 3 * o2 * wF * T3) / (
        2 * T**6)
    c[7] = -(80 * npi - 20 * w0 * T - 20 * wF * T + o2 * w0 * T3 + o2 * wF * T3) / (2 * T**7)
    fall = math.factorial
    return [float(sum(c[i] * (fall(i) // fall(i - k)) * t ** (i - k) for i in range(k, 8)))
            for k in range(4)]


@pytest.mark.parametrize("w0, wF, T, n", [
    (15.0, 1.0, 50.0, 70), (15.0, 1.0, 50.0, 1e5), (15.0, 1.0, 50.0, 1e12),
    (15.0, 1.0, 5.0, 0.7), (-15.0, -1.0, 5.0, 1e7), (3.0, -2.0, 500.0, 1e13),
])
def test_rounding_estimate_bounds_the_measured_error(w0, wF, T, n):
    c = closed_form_coefficients(w0, wF, n, T, OMEGA)
    E0, E1 = rounding_error(w0, wF, n, T, OMEGA)
    est = E0 + E1 * abs(n)
    for t in np.linspace(0.0, T, 9):
        exact = _exact_jet(w0, wF, n, T, t)
        jet = pitch_jet(c, np.array([t]), 3)[:, 0]
        for k in range(4):
            assert abs(jet[k] * math.factorial(k) - exact[k]) <= est[k]


def test_too_many_turns_are_refused_with_the_limit():
    # 5e12 turns read L_F = 15.9495 m before (angular momentum: 15.484 m).
    with pytest.raises(ScenarioError, match=r"deployment.turns = 5e\+12 is not allowed: the "
                       r"pitch program's rounding error .* exceeds 1e-09 .* expected \|turns\| "
                       r"below about 1.59e\+04 for deployment.duration = 50 s"):
        design(BASE.with_overrides({"deployment.turns": 5e12}))
    # Just inside the limit the law is computed (on a cable stiff enough for the 2e7 N
    # that so fast a spin pulls; on the baseline's it is refused as beyond the cable).
    ok = design(BASE.with_overrides({"deployment.turns": 1.5e4,
                                     "tether.axial_stiffness": 1e12,
                                     "limits.max_strain": "inf"}))
    assert abs(ok.scalars["final_length"] - 15.4841) < 1e-3
    assert PITCH_RTOL == 1e-9


def test_batch_marks_imprecise_and_overflowing_points_invalid():
    scenarios = [BASE, BASE.with_overrides({"deployment.turns": 5e12}),
                 BASE.with_overrides({"tether.end_mass": 1e308}),
                 BASE.with_overrides({"deployment.turns": 1e308}),
                 BASE.with_overrides({"deployment.turns": 10})]
    out = design_batch(scenarios, programs=False)
    assert list(out["status"][:4]) == [Status.OK, Status.INVALID, Status.INVALID,
                                       Status.INVALID]
    assert out["status"][4] in (Status.SINGULAR, Status.INFEASIBLE, Status.OK)
    assert "deployment.turns = 5e+12" in out["reason"][1]
    assert "tether.end_mass = 1e+308" in out["reason"][2] and "overflows" in out["reason"][2]
    assert "deployment.turns = 1e+308" in out["reason"][3]
    assert not out["feasible"][1:4].any() and np.all(np.isnan(out["margin"][1:4]))
    assert np.all(np.isnan(out["final_length"][1:4]))
    # The valid points keep their bits.
    alone = design_batch([BASE], programs=False)
    assert out["final_length"][0] == alone["final_length"][0]


@pytest.mark.parametrize("key", ["tether.end_mass", "deployment.initial_length"])
def test_overflowing_tension_is_a_refusal_naming_the_key(key):
    with pytest.raises(ScenarioError, match=rf"{key} = 1e\+308 is not allowed: the .* "
                       r"overflows \(inf"):
        design(BASE.with_overrides({key: 1e308}))


def test_solve_answers_an_unreachable_target_at_once():
    # Before: 11.4 s on this machine (24-31 s in the issue), ending in a spurious
    # "root" at 15.5116 m far inside the imprecise region. After: ~0.2 s.
    design(BASE)
    start = time.perf_counter()
    with pytest.raises(SolveError, match=r"no value of deployment.turns in \[.*\] gives "
                       r"final_length = 15.5 m: over that interval it reaches only 15.484"):
        solve_for(BASE, "deployment.turns", "final_length", 15.5)
    assert time.perf_counter() - start < 5.0
    with pytest.raises(SolveError, match="reaches only 15.484"):
        solve_for(BASE, "deployment.turns", "final_length", 15.5, bounds=(60, 80))
    # A bracket with no sign change at its ends but one inside is still solved.
    r = solve_for(BASE, "deployment.initial_length", "final_length", 16.0, bounds=(1, 10))
    assert abs(r.achieved - 16.0) < 1e-9


def test_orbit_inside_the_central_body_is_bad_input():
    with pytest.raises(ScenarioError, match=r"orbit.radius = 1000.0 is not allowed: the orbit "
                       r"lies inside the central body \(orbit.body_radius = 6378137.0 m\)"):
        BASE.with_overrides({"orbit.radius": 1000})
    assert BASE.orbit.body_radius == 6378137.0
    moon = BASE.with_overrides({"orbit.body_radius": 1737400, "orbit.radius": 2e6,
                                "orbit.mu": 4.9048695e12})
    assert design(moon).scalars["final_length"] > 0
    with pytest.raises(ScenarioError, match="orbit.body_radius"):
        BASE.with_overrides({"orbit.body_radius": -1})
    far = BASE.with_overrides({"orbit.radius": 1e308})  # R^3 overflows: the rate does not
    assert 0 <= far.orbit.rate < 1e-150
    with pytest.raises(ScenarioError, match="orbit.radius = 2e-300 is not allowed with"):
        BASE.with_overrides({"orbit.body_radius": 1e-300, "orbit.radius": 2e-300})


@pytest.mark.parametrize("text", ["normal(1e999)", "normal(0, 1e999)", "normal(1e308)",
                                  "uniform(-1e308, 1e308)", "uniform(0, 1e999)"])
def test_infinite_or_overflowing_distributions_are_refused(text):
    with pytest.raises(ScenarioError, match=r"uncertainty.pitch = .* is not allowed"):
        BASE.with_overrides({"uncertainty.pitch": text})
    assert parse_distribution("k", "normal(1e300)").b == 1e300


def test_seed_and_runs_are_bounded_up_front():
    with pytest.raises(ScenarioError, match=r"^seed = 18446744073709551616 is not allowed"):
        check_runs_and_seed(2, SEED_LIMIT, 100)
    check_runs_and_seed(2, SEED_LIMIT - 1, 100)
    with pytest.raises(ScenarioError, match=r"^runs = 1000000000000 is not allowed: the study "
                       r"would hold about 1e\+15 bytes in memory .* expected at most \d+"):
        check_runs_and_seed(10**12, 1, 1000)


def test_monte_carlo_refuses_sizes_before_any_work():
    from tetherdeploy.montecarlo import monte_carlo

    for runs, seed, match in [(10**12, 1, r"^runs = 1000000000000 is not allowed"),
                              (10**8, 1, r"^runs = 100000000 is not allowed"),
                              (2, 2**64, r"^seed = 18446744073709551616 is not allowed")]:
        start = time.perf_counter()
        with pytest.raises(ScenarioError, match=match):
            monte_carlo(BASE, runs, seed)
        assert time.perf_counter() - start < 1.0


def test_sweep_grid_size_is_bounded_up_front():
    from tetherdeploy.sweeps import Grid

    with pytest.raises(ScenarioError, match=r"grid points \(100000 x 100000\) = 10000000000 "
                       r"is not allowed: the sweep's results would hold about 4e\+12 bytes"):
        Grid.build(BASE, {"deployment.turns": "45:90:100000",
                          "deployment.duration": "40:60:100000"})
    with pytest.raises(ScenarioError, match=r"grid of deployment.turns: N = 10\*\*12|"
                       r"grid of deployment.turns: N = 1000000000000 is not allowed"):
        Grid.build(BASE, {"deployment.turns": "45:90:1000000000000"})


EXTREMES = [1e308, -1e308, 1e-300, 0, 10**400, "1e999", "-1e999"]


@pytest.mark.parametrize("key", [k for k in valid_keys() if is_numeric(k)])
def test_extreme_values_of_every_key_are_designs_or_refusals(key):
    for value in EXTREMES:
        try:
            s = BASE.with_overrides({key: value})
        except ScenarioError as exc:
            assert "\n" not in str(exc) and key.split(".")[1] in str(exc)
            continue
        try:
            d = design(s)
        except TetherDeployError as exc:
            assert "\n" not in str(exc)
            continue
        summary = d.summary()
        numbers = [v for v in summary.values() if isinstance(v, float)]
        numbers += summary["pitch_coefficients"]
        assert all(math.isfinite(v) for v in numbers), (key, value, summary)


def test_numbers_beyond_the_floats_name_what_was_typed():
    big = str(10**400)
    for value in (10**400, big):
        with pytest.raises(ScenarioError, match=r"tether.end_mass = 1000000000\.\.\.000000 "
                           r"\(401 digits\) is not allowed: it is beyond the range"):
            BASE.with_overrides({"tether.end_mass": value})
    with pytest.raises(ScenarioError, match="limits.max_tension = 1e999 is not allowed"):
        BASE.with_overrides({"limits.max_tension": "1e999"})
    assert BASE.with_overrides({"limits.max_tension": "inf"}).limits.max_tension == math.inf
