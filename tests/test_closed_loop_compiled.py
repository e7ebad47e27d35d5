"""The compiled closed loop against the loop it replaced (the oracle), and against an
independent route.

``tests/closed_loop_reference.py`` holds the segment-by-segment loop as it was before
it moved into one compiled function (NumPy re-plan, Python measurement, identification
and refusals, the compiled segment law, table and integrator called from Python). The
compiled loop must reproduce it: same steps, same events, same report, and every output
to 1e-12 relative (measured: bit for bit), on runs with push-off errors, a stiffness
error, reel lag, tension feedback, measurement noise, a measured length source and
plans refused at the reel's speed limit. That oracle shares the segment law, the
integrator and the table with the loop; ``tests/closed_loop_independent.py`` shares
nothing (NumPy and scipy on the equations of the docs) and must agree to the
integrators' tolerances.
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


# The independent route (tests/closed_loop_independent.py: NumPy re-planning, the 8x8
# boundary conditions by numpy.linalg.solve, the massless law in closed form flown
# untabulated, scipy's DOP853 between re-plans). Measured at rtol 1e-10 of the route
# (2 Hz re-planning, 98 re-plans): 4.3e-7 m of length, 1.2e-9 rad of pitch, 5.6e-8 rad/s
# of spin (1.6e-7 m at rtol 1e-11: the integrators' tolerances set it). Asserted: about
# 20 times that, a hundredth of LENGTH_TOLERANCE and a thousandth of SPIN_RATE_TOLERANCE.
INDEPENDENT = {"length": 1e-5, "pitch": 3e-8, "spin_rate": 1e-6}


@pytest.mark.slow
def test_compiled_loop_agrees_with_an_independent_route():
    import closed_loop_independent as independent

    from tetherdeploy.core.closed_loop import replan_times
    from tetherdeploy.run_metrics import LENGTH_TOLERANCE
    from tetherdeploy.simulation import REPLAN_STOP, SPIN_RATE_TOLERANCE

    assert INDEPENDENT["length"] <= 0.01 * LENGTH_TOLERANCE
    assert INDEPENDENT["spin_rate"] <= 1e-3 * SPIN_RATE_TOLERANCE
    rate = 2.0
    scenario = BASE.with_overrides({"control.replan_rate": rate})
    T_F = scenario.deployment.duration
    d = design(scenario)
    errors = {"spin_rate": 0.01, "stiffness": 0.1}
    run = fly(prepare_flight(scenario, mode="closed", design=d, model="elastic", t_end=T_F),
              errors)
    assert run.status == 0 and run.report.rejected == 0 and run.report.replans > 90
    names = ["length", "length_rate", "pitch", "spin_rate", "roll", "roll_rate"]
    y0 = np.array([run.states[n][0] for n in names])
    m = scenario.tether.end_mass
    pieces = independent.fly(
        y0, times=replan_times(rate, T_F, REPLAN_STOP), T_F=T_F, omega=scenario.orbit.rate,
        m_star=m / 2.0, EF=scenario.tether.axial_stiffness * (1.0 + errors["stiffness"]),
        turns=scenario.deployment.turns, final_length=float(d.scalars["final_length"]),
        design_coefficients=d.coefficients,
        reel_length0=float(d.programs["reel_length"][0]),
        tension0=float(d.programs["tension"][0]))
    pick = np.linspace(0, run.time.size - 1, 200).astype(int)
    want = independent.at(pieces, run.time[pick])
    for i, name in ((0, "length"), (2, "pitch"), (3, "spin_rate")):
        np.testing.assert_allclose(run.states[name][pick], want[:, i], rtol=0.0,
                                   atol=INDEPENDENT[name], err_msg=name)


@pytest.mark.parametrize("name", ["elastic", "elastic_reel"])
def test_the_output_row_gives_the_models_outputs(name):
    """The compiled output row (what the closed loop's kernel evaluates) and
    outputs_from_rows give the model's outputs, bit for bit, on perturbed states."""
    from tetherdeploy.core.models import get_model
    from tetherdeploy.core.models.protocol import model_parameters

    plan = prepare_flight(BASE, mode="closed", design=design(BASE))
    spec = get_model(name)
    assert spec.output_row is not None and spec.output_rows > 0
    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 2.0, 41)
    Y = np.tile([4.0, 0.7, 0.1, 15.0, 0.0, 0.0, 3.99, 0.7][:spec.size], (t.size, 1))
    Y = Y * (1.0 + 1e-3 * rng.standard_normal(Y.shape))
    base = model_parameters(BASE.orbit.rate, 5.0, BASE.tether.axial_stiffness, 20.0,
                            plan.grid)
    if name == "elastic_reel":  # a lagging reel at its limits, with tension feedback
        from tetherdeploy.core.models.elastic_reel import reel_parameters

        params = reel_parameters(base, lag=0.02, max_speed=0.5, max_accel=2.0,
                                 tension_gain=1e-3)
    else:
        params = spec.parameters(base)
    want = spec.outputs_at(t, Y, params, plan.table)
    R = np.full((spec.output_rows, t.size), np.nan)
    row = np.empty(spec.output_rows)
    for k in range(t.size):
        spec.output_row(t[k], np.ascontiguousarray(Y[k]), params, plan.table, row)
        R[:, k] = row
    got = spec.outputs_from_rows(R, Y)
    assert set(got) == set(want)
    for key in want:
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    if name == "elastic_reel":  # the speed limit was reached: the flags exercised
        assert np.any(got["speed_saturated"])
