"""The compiled closed loop against the loop it replaced, flown in Python (the oracle).

``tests/closed_loop_reference.py`` holds the segment-by-segment loop as it was before
it moved into one compiled function (NumPy re-plan, Python measurement, identification
and refusals, the compiled segment law, table and integrator called from Python). The
compiled loop must reproduce it: same steps, same events, same report, and every output
to 1e-12 relative (measured: bit for bit), on runs with push-off errors, a stiffness
error, reel lag, tension feedback, measurement noise, a measured length source and
plans refused at the reel's speed limit.
"""

from __future__ import annotations

import math

import closed_loop_reference as reference
import numpy as np
import pytest

import tetherdeploy.simulation as simulation
from tetherdeploy import Scenario, design
from tetherdeploy.core.closed_loop import fly_closed_loop, identify_lag
from tetherdeploy.core.models.reel_table import build_table, fill_program
from tetherdeploy.simulation import fly, prepare_flight

BASE = Scenario.default()
FEEDBACK = BASE.with_overrides({"control.tension_feedback": 1e-3})
NOISY = FEEDBACK.with_overrides({"control.noise_pitch": 1e-4, "control.noise_spin_rate": 1e-4,
                                 "control.noise_length": 1e-4,
                                 "control.noise_length_rate": 1e-4})
COMBINED = {"spin_rate": -0.012, "pitch": 0.0367, "roll": 0.0045, "roll_rate": -0.0342,
            "stiffness": -0.1212, "mass_mismatch": 0.0359, "reel_lag": 0.0197}

CASES = {
    "ideal reel, spin error": (BASE, {"spin_rate": 0.01}, {}),
    "errors, lag, feedback": (FEEDBACK, COMBINED, {}),
    "noise, lag, stiffness": (NOISY, {"reel_lag": 0.03, "stiffness": 0.05}, {}),
    "speed limit refusals": (BASE.with_overrides({"reel.max_speed": 0.8}), None, {}),
    "measured length and rate": (FEEDBACK, {"spin_rate": 0.005, "reel_lag": 0.02},
                                 {"length_rate": "measured", "length_source": "measured"}),
}


def _fly(route, monkeypatch, scenario, errors, options):
    monkeypatch.setattr(simulation, "fly_closed_loop", route)
    plan = prepare_flight(scenario, mode="closed", design=design(scenario), **options)
    return fly(plan, errors, noise_rng=np.random.default_rng(7))


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_loop_reproduces_the_python_loop(case, monkeypatch):
    scenario, errors, options = CASES[case]
    got = _fly(fly_closed_loop, monkeypatch, scenario, errors, options)
    ref = _fly(reference.fly_closed_loop, monkeypatch, scenario, errors, options)
    assert (got.nsteps, got.nfev, got.status, got.slack_events) == (
        ref.nsteps, ref.nfev, ref.status, ref.slack_events)
    assert got.first_slack_time == ref.first_slack_time or (
        math.isnan(got.first_slack_time) and math.isnan(ref.first_slack_time))
    for name, want in vars(ref.report).items():
        have = getattr(got.report, name)
        assert have == pytest.approx(want, rel=1e-12, abs=0.0, nan_ok=True), name
    assert set(got.variables) == set(ref.variables)
    for name, want in ref.variables.items():
        have = got.variables[name]
        assert have.dtype == want.dtype, name
        np.testing.assert_allclose(have, want, rtol=1e-12, atol=0.0, equal_nan=True,
                                   err_msg=name)
    if case == "speed limit refusals":
        assert ref.report.rejected > 0


def _table_by_arrays(t, programs):
    """The quintic Hermite table in array form (the independent route)."""
    h = (t[-1] - t[0]) / (t.size - 1)
    blocks = []
    for p, v, a in programs:
        v = v * h
        a = a * h * h
        p0, v0, a0, v1, a1 = p[:-1], v[:-1], a[:-1], v[1:], a[1:]
        dp = p[1:] - p0
        block = np.zeros((t.size, 6))
        block[:-1, 0] = p0
        block[:-1, 1] = v0
        block[:-1, 2] = 0.5 * a0
        block[:-1, 3] = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1
        block[:-1, 4] = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1
        block[:-1, 5] = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1
        block[-1, 0] = p[-1]
        blocks.append(block)
    return np.hstack(blocks)


def test_fill_program_writes_the_table_of_build_table():
    rng = np.random.default_rng(3)
    t = 2.0 + np.linspace(0.0, 0.1, 11)
    p, v, a = (rng.normal(size=11) for _ in range(3))
    q, w, b = (rng.normal(size=11) * 1e3 for _ in range(3))
    want = _table_by_arrays(t, [(p, v, a), (q, w, b)])
    table, grid = build_table(t, [(p, v, a), (q, w, b)])
    np.testing.assert_array_equal(table, want)
    got = np.full((11, 12), np.nan)
    fill_program(got, 0, p, v, a, grid[1])
    fill_program(got, 6, q, w, b, grid[1])
    np.testing.assert_array_equal(got, want)


def test_identify_lag_equals_the_numpy_fit():
    rng = np.random.default_rng(5)
    v = rng.uniform(-0.8, 0.8, 40)
    lead = 0.02 * v + rng.normal(scale=1e-5, size=40)
    assert identify_lag(lead, v, 0.5) == reference.identify_lag(lead, v, 0.5)
    assert identify_lag(lead[:2], v[:2], 0.5) == 0.5
