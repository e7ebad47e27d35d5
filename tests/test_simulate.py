"""simulate(): the reel program flown in every model, against the design and physics.

Each check states its tolerance in physical units. The elastic cable of the baseline
is stiff (axial frequency about 114 rad/s); the runs are compiled (Numba, cached to
disk), so most take tens of milliseconds once compiled.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from tetherdeploy import (
    MODELS,
    SIMULATION_SUMMARY_UNITS,
    Scenario,
    ScenarioError,
    Trajectory,
    design,
    simulate,
    solve_for,
)
from tetherdeploy.cli import main
from tetherdeploy.run_metrics import LENGTH_TOLERANCE

BASE = Scenario.default()
T_F = BASE.deployment.duration
OMEGA = BASE.orbit.rate
#: The physics models a user picks; ``elastic_reel`` is the reel the flight adds to
#: ``elastic`` (tests/test_reel.py, and the conformance test of tests/test_models.py).
PHYSICS = ("cartesian", "elastic", "rigid")
PERTURBED = BASE.with_overrides({"initial_errors.roll": 0.01, "initial_errors.spin_rate": 0.05})

#: Keys the issue requires in ``simulate --json``.
REQUIRED_KEYS = {
    "final_length_mean", "final_length_amplitude", "spin_rate_mean", "spin_rate_ripple",
    "tension_ripple", "pitch_error_at_end", "max_length_deviation", "slack_events",
    "min_clearance", "min_clearance_time", "keep_out_exit_time", "recontact",
}


@pytest.fixture(scope="module")
def baseline_design():
    return design(BASE)


@pytest.fixture(scope="module")
def runs(baseline_design):
    """The nominal 100-s run of every model (compensated)."""
    return {name: simulate(BASE, model=name, design=baseline_design) for name in PHYSICS}


# ---------------------------------------------------------------------------------
# The design is reproduced
# ---------------------------------------------------------------------------------
def test_rigid_reproduces_the_designed_pitch_and_stays_in_plane(runs):
    r = runs["rigid"]
    s = r.summary()
    assert abs(s["pitch_error_at_end"]) < 1e-6  # rad, at T_F against 2 pi n
    dep = r.deployment
    assert np.max(np.abs(r.pitch[dep] - r.design_programs["pitch"][dep])) < 1e-6  # rad
    assert np.max(np.abs(r.spin_rate[dep] - r.design_programs["spin_rate"][dep])) < 1e-8
    np.testing.assert_array_equal(r.roll, 0.0)  # in-plane initial state stays in plane
    np.testing.assert_array_equal(r.z, 0.0)
    # The constraint force is the design's tension (docs/method.md, the paper's (20)).
    np.testing.assert_allclose(r.tension[dep], r.design_programs["tension"][dep], rtol=1e-8)


def test_compensated_elastic_follows_the_design(runs):
    for name in ("elastic", "cartesian"):
        r = runs[name]
        s = r.summary()
        assert s["max_length_deviation"] < LENGTH_TOLERANCE  # 1 mm, the requirement
        assert s["max_length_deviation"] < 1e-8  # m: what the model achieves
        assert abs(s["final_length_error"]) < LENGTH_TOLERANCE
        assert s["final_length_amplitude"] < LENGTH_TOLERANCE  # axial oscillation
        assert s["final_length_amplitude"] < 1e-7  # m: only the gravity-gradient ripple
        assert s["slack_events"] == 0 and s["status"] == 0
        assert abs(s["pitch_error_at_end"]) < 1e-6
        assert s["follows_design"] and s["misses"] == []
        assert REQUIRED_KEYS <= set(s)


def test_uncompensated_reel_shows_the_error_it_causes(baseline_design):
    r = simulate(BASE, model="elastic", compensate=False, design=baseline_design)
    s = r.summary()
    assert r.compensated is False
    # Paying out l = L leaves the cable unstretched at push-off: it bounces and goes slack.
    assert abs(s["final_length_error"]) > 10 * LENGTH_TOLERANCE
    assert s["final_length_amplitude"] > 10 * LENGTH_TOLERANCE
    assert s["max_length_deviation"] > 10 * LENGTH_TOLERANCE
    assert not s["follows_design"]
    text = " ".join(s["misses"])
    assert "final length" in text and "oscillates" in text and "slack" in text
    assert any("uncompensated" in n for n in s["notes"])


def test_elastic_and_cartesian_agree():
    e = simulate(PERTURBED, model="elastic")
    c = simulate(PERTURBED, model="cartesian")
    se, sc = e.summary(), c.summary()
    assert abs(se["final_length_mean"] / sc["final_length_mean"] - 1) < 1e-6
    assert np.max(np.abs(e.length - c.length)) < 1e-6  # m, throughout
    assert np.max(np.abs(e.pitch - c.pitch)) < 1e-6  # rad
    assert np.max(np.abs(e.roll - c.roll)) < 1e-8  # rad
    assert np.max(np.abs(e.tension - c.tension)) < 1e-3  # N (of up to 4.6 kN)


def test_stiff_cable_tends_to_the_rigid_model():
    """Perturbed runs: the elastic-rigid difference falls as 1 / EF."""
    t_end = T_F
    rigid = simulate(PERTURBED, model="rigid", t_end=t_end, samples=4001)
    gaps = []
    for stiffness in (2.6e5, 2.6e6, 2.6e7):
        s = PERTURBED.with_overrides({"tether.axial_stiffness": stiffness})
        e = simulate(s, model="elastic", t_end=t_end, samples=4001)
        gaps.append(max(np.max(np.abs(e.pitch - rigid.pitch)),
                        np.max(np.abs(e.length - rigid.length)),
                        np.max(np.abs(e.roll - rigid.roll))))
    assert gaps[0] / gaps[1] > 8 and gaps[1] / gaps[2] > 8
    assert gaps[2] < 1e-3  # rad or m


# ---------------------------------------------------------------------------------
# Invariants and convergence
# ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PHYSICS)
def test_angular_momentum_is_conserved_without_gravity(name):
    s = PERTURBED.with_overrides({"orbit.mu": 0.0})
    r = simulate(s, model=name)
    K = r.angular_momentum()
    assert r.status == 0
    assert np.max(np.abs(K / K[0] - 1)) < 1e-7  # relative, over deployment and after


@pytest.mark.parametrize("name", PHYSICS)
def test_jacobi_integral_is_conserved_in_the_free_phase(name):
    r = simulate(PERTURBED, model=name)
    J = r.jacobi_integral()[r.free_phase]
    assert np.ptp(J) / abs(np.mean(J)) < 1e-9  # relative


def test_solutions_converge_as_tolerances_tighten():
    reference = simulate(PERTURBED, model="elastic", t_end=60.0, rtol=1e-13, atol=1e-13)
    errors = []
    for tol in (1e-6, 1e-8, 1e-10):
        r = simulate(PERTURBED, model="elastic", t_end=60.0, rtol=tol, atol=tol)
        errors.append(np.max(np.abs(r.length - reference.length)))
    assert errors[0] > 10 * errors[1] and errors[1] > 5 * errors[2]
    assert errors[2] < 1e-7  # m at the default tolerances


@pytest.mark.parametrize("name", PHYSICS)
def test_roll_perturbation_gives_bounded_roll(name):
    r = simulate(BASE.with_overrides({"initial_errors.roll": 0.01}), model=name)
    s = r.summary()
    # The spin plane is tilted by the initial roll and stays tilted: |phi| <= 0.01 rad.
    assert s["max_roll"] < 0.0101
    assert np.max(np.abs(r.roll[r.free_phase])) > 0.009
    assert s["follows_design"]


# ---------------------------------------------------------------------------------
# The paper's post-deployment figures
# ---------------------------------------------------------------------------------
def test_spin_ripple_at_twice_the_spin_frequency(runs):
    """Fig. 12: theta' ripples at 2 wF with amplitude 3 omega^2 / (4 wF)."""
    wF = BASE.deployment.final_spin_rate
    for name, r in runs.items():
        s = r.summary()
        assert s["spin_ripple_frequency"] == pytest.approx(2 * wF, rel=1e-3), name
        assert s["spin_rate_ripple"] == pytest.approx(0.75 * OMEGA**2 / wF, rel=0.01), name


def test_tension_ripple_is_about_two_tenths_of_a_millinewton(runs, baseline_design):
    """The paper: about 0.0002 N. Closed form for L >> and wF >> omega: 3 m* L omega^2.

    In the elastic models the free phase also carries the integrator's own axial
    oscillation: at rtol = 1e-10 it is 1e-8 m, which is EF/L x 1e-8 = 1.7e-4 N of
    tension, as large as the physics, and it moves with the last bit of the design
    (measured: 2.9e-4 N, then 4.0e-4 N after a 1e-16 change of the programs). At
    rtol = 1e-11 the ripple is the physics' (2.70e-4 N).
    """
    s = runs["rigid"].summary()
    L = s["final_length_mean"]
    closed_form = 3 * 5.0 * L * OMEGA**2
    assert s["tension_ripple"] == pytest.approx(closed_form, rel=0.01)
    for name in ("elastic", "cartesian"):
        r = simulate(BASE, model=name, design=baseline_design, rtol=1e-11, atol=1e-11)
        ripple = r.summary()["tension_ripple"]
        assert 1.5e-4 < ripple < 3.5e-4  # N, "about 0.0002 N"
        assert ripple == pytest.approx(closed_form, rel=0.02), name
    for r in runs.values():  # at the default tolerance: within a factor of two
        assert 1.5e-4 < r.summary()["tension_ripple"] < 2 * closed_form


def test_sixteen_metre_deployment_from_inverse_design():
    """Fig. 13: L0 for L_F = 16 m by inverse design; the simulation ends at 16 m."""
    solved = solve_for(BASE, "deployment.initial_length", "final_length", 16.0)
    assert solved.value == pytest.approx(4.1304, abs=5e-3)  # the paper's interpolation
    for name in ("elastic", "cartesian"):
        s = simulate(solved.scenario, model=name).summary()
        assert abs(s["final_length_mean"] - 16.0) < 1e-6  # m
        assert s["final_length_amplitude"] < 1e-6
        assert s["follows_design"]


# ---------------------------------------------------------------------------------
# Physics is reported, not raised
# ---------------------------------------------------------------------------------
def test_slack_and_collapse_are_reported_not_raised():
    s = BASE.with_overrides({"initial_errors.length_rate": -30.0})
    r = simulate(s, model="elastic", t_end=60.0)
    summary = r.summary()
    assert summary["slack_events"] > 0 and math.isfinite(summary["first_slack_time"])
    assert not summary["follows_design"]
    assert any("slack" in m for m in summary["misses"])


def test_roll_through_the_pole_is_reported():
    """A tumble over the orbit normal: singular for the spherical models, not for
    cartesian; every model returns a summary."""
    s = BASE.with_overrides({"initial_errors.roll_rate": 15.0,
                             "initial_errors.spin_rate": -15.0})
    for name in PHYSICS:
        summary = simulate(s, model=name, t_end=55.0).summary()
        assert isinstance(summary["message"], str)
        assert not summary["follows_design"]
        if name != "cartesian":
            assert summary["status"] != 0 or any("singular" in n for n in summary["notes"])


def test_in_plane_push_sweeps_the_spacecraft():
    """Pushed along the velocity, the spinning tether passes over the spacecraft;
    pushed along the spin axis, it never comes back."""
    along = simulate(BASE, model="elastic", t_end=60.0,
                     separation_direction=(0, 1, 0)).summary()
    normal = simulate(BASE, model="elastic", t_end=60.0).summary()
    assert along["min_clearance"] < 0.05 and along["recontact"] is True
    assert along["min_clearance_time"] > along["keep_out_exit_time"]
    assert any(m.startswith("recontact") for m in along["misses"])
    # Along the spin axis: out of the 1-m keep-out sphere at 1 m / 0.2 m/s = 5 s.
    assert normal["recontact"] is False and normal["follows_design"]
    assert normal["keep_out_exit_time"] == pytest.approx(5.0, abs=0.05)
    assert normal["min_clearance"] == pytest.approx(1.0, abs=0.01)
    assert any("never turns back" in n for n in normal["notes"])


def test_min_clearance_is_continuous_in_the_inputs(baseline_design):
    """v0.1 jumped from 19.96 m (roll 0.08 rad) to 2.90 m (roll 0.10 rad): the closest
    approach was sought from the first local maximum on. From the keep-out exit on, it
    moves by micrometres."""
    values = [simulate(BASE.with_overrides({"initial_errors.roll": roll}),
                       design=baseline_design).summary()["min_clearance"]
              for roll in (0.08, 0.09, 0.10)]
    assert max(values) - min(values) < 1e-3  # m
    wide = BASE.with_overrides({"spacecraft.keep_out_radius": 3.0})
    s = simulate(wide, design=baseline_design).summary()
    assert s["keep_out_exit_time"] == pytest.approx(15.0, abs=0.2)  # 3 m / 0.2 m/s


def test_a_tether_that_never_leaves_the_keep_out_radius_misses(baseline_design):
    s = BASE.with_overrides({"spacecraft.keep_out_radius": 50.0})  # 0.2 m/s x 100 s = 20 m
    out = simulate(s, design=baseline_design).summary()
    assert math.isnan(out["min_clearance"]) and not out["recontact"]
    assert any("never leaves spacecraft.keep_out_radius = 50 m" in m for m in out["misses"])


# ---------------------------------------------------------------------------------
# Bad inputs: one-line ScenarioError naming the parameter
# ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"model": "spring"}, r"model = 'spring' is not allowed: expected one of rigid"),
        ({"t_end": 10.0}, r"t_end = 10.0 is not allowed: .*>= deployment.duration = 50"),
        ({"t_end": "soon"}, r"t_end = 'soon' is not allowed"),
        ({"t_end": math.nan}, r"t_end = nan is not allowed"),
        ({"t_end": math.inf}, r"t_end = inf is not allowed"),
        ({"t_end": True}, r"t_end = True is not allowed"),
        ({"damping": -1.0}, r"damping = -1.0 is not allowed"),
        ({"rtol": 0.0}, r"rtol = 0.0 is not allowed"),
        ({"samples": 50}, r"samples = 50 is not allowed: expected an integer >= "),
        ({"separation_direction": (0, 0, 0)}, r"separation_direction"),
    ],
)
def test_bad_input_raises_a_one_line_scenario_error(kwargs, match):
    kwargs = dict(kwargs)
    model = kwargs.pop("model", "elastic")
    with pytest.raises(ScenarioError, match=match) as info:
        simulate(BASE, model=model, **kwargs)
    assert "\n" not in str(info.value)


def test_non_finite_perturbations_are_refused():
    with pytest.raises(ScenarioError, match=r"initial_errors.roll = nan"):
        BASE.with_overrides({"initial_errors.roll": "nan"})
    # Even a scenario built around the validation is refused by simulate.
    errors = dataclasses.replace(BASE.initial_errors)
    object.__setattr__(errors, "spin_rate", math.inf)
    bad = dataclasses.replace(BASE, initial_errors=errors)
    with pytest.raises(ScenarioError, match=r"initial_errors.spin_rate = inf"):
        simulate(bad)


def test_design_of_another_scenario_is_refused(baseline_design):
    other = BASE.with_overrides({"deployment.turns": 75})
    with pytest.raises(ScenarioError, match="another scenario"):
        simulate(other, design=baseline_design)


# ---------------------------------------------------------------------------------
# Outputs: summary, netCDF, CLI, figures
# ---------------------------------------------------------------------------------
def test_trajectory_is_frozen_and_exposes_its_variables(runs):
    r = runs["elastic"]
    assert isinstance(r, Trajectory)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.model = "rigid"
    assert r.length is r.variables["length"]
    assert r.time[0] == 0.0 and r.time[-1] == 2 * T_F and T_F in r.time
    assert set(r.states) == set(MODELS["elastic"].state_names)
    assert set(SIMULATION_SUMMARY_UNITS) <= set(r.summary())


def test_design_programs_match_the_closed_form(runs, baseline_design):
    r = runs["elastic"]
    dep = r.deployment
    exact = baseline_design.evaluate(r.time[dep])
    tolerances = {"length": 1e-12, "length_rate": 1e-10, "pitch": 1e-11,
                  "spin_rate": 1e-10, "tension": 1e-7, "reel_length": 1e-12}
    for key, tol in tolerances.items():
        assert np.max(np.abs(r.design_programs[key][dep] - exact[key])) < tol, key
        assert np.all(np.isnan(r.design_programs[key][~dep]))


def test_to_xarray_round_trips_through_netcdf(runs, tmp_path):
    xr = pytest.importorskip("xarray")
    path = tmp_path / "run.nc"
    runs["cartesian"].to_xarray().to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["length"].values, runs["cartesian"].length)
        assert ds["tension"].attrs["units"] == "N"
        assert ds["state_x"].attrs["units"] == "m"
        assert ds.attrs["model"] == "cartesian"
        assert ds.attrs["slack_events"] == 0
        assert "[tether]" in ds.attrs["scenario"]


def test_cli_simulate_json_and_exit_codes(capsys, tmp_path):
    out = tmp_path / "sim.nc"
    assert main(["simulate", "--json", "--t-end", "60", "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert REQUIRED_KEYS <= set(s) and s["follows_design"] and out.exists()
    assert main(["simulate", "--no-compensate", "--t-end", "60"]) == 1
    text = capsys.readouterr().out
    assert "MISSES THE DESIGN" in text and "slack" in text
    assert main(["simulate", "--model", "rigid", "--t-end", "50"]) == 0
    assert "FOLLOWS THE DESIGN" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--t-end", "10"],
        ["simulate", "--t-end", "abc"],
        ["simulate", "--model", "spring"],
        ["simulate", "--set", "initial_errors.roll=inf"],
    ],
)
def test_cli_simulate_bad_input_exits_2_with_one_line(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "error" in err


def test_figures_render_headless(runs):
    from tetherdeploy.plotting import plot_spin_ripple, plot_trajectory_3d

    fig = plot_spin_ripple(runs["elastic"])
    assert fig.axes and "ripple" in fig.axes[0].get_title()
    fig3 = plot_trajectory_3d(runs["elastic"])
    assert fig3.axes[0].name == "3d"
    import matplotlib.pyplot as plt

    plt.close("all")


# ---------------------------------------------------------------------------------
# Flying what the scenario says: reel, closed loop, errors; refusals
# ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("model", "overrides", "kwargs", "match"),
    [
        ("rigid", {"reel.lag": 0.5}, {}, r"reel.lag = 0.5 is not allowed: model = 'rigid' "
         r"flies an ideal reel in open loop; use model = 'elastic' for the reel model"),
        ("rigid", {"reel.max_speed": 0.3}, {}, r"reel.max_speed = 0.3 is not allowed"),
        ("cartesian", {"reel.max_accel": 0.1}, {}, r"reel.max_accel = 0.1 is not allowed"),
        ("cartesian", {"reel.dead_band": 1e-3}, {}, r"reel.dead_band = 0.001 is not allowed"),
        ("rigid", {"control.mode": "closed"}, {}, r"control.mode = 'closed' is not allowed: "
         r"model = 'rigid' .* for closed-loop re-planning"),
        ("cartesian", {"control.mode": "closed"}, {}, r"control.mode = 'closed' is not "
         r"allowed: model = 'cartesian'"),
        ("cartesian", {"control.tension_feedback": 1e-3}, {},
         r"control.tension_feedback = 0.001 is not allowed"),
        ("rigid", {"initial_errors.length_rate": 0.01}, {},
         r"initial_errors.length_rate = 0.01 is not allowed: the rigid model prescribes"),
        ("rigid", {}, {"compensate": False}, r"compensate = False is not allowed: the rigid"),
        ("rigid", {}, {"damping": 2.0}, r"damping = 2.0 is not allowed: the rigid model"),
        ("elastic", {"control.mode": "closed"}, {"compensate": False},
         r"compensate = False is not allowed: closed-loop re-planning always pays out"),
        ("elastic", {"control.noise_pitch": 1e-4}, {}, r"control.noise_pitch = 0.0001 is not "
         r"allowed: it applies to closed-loop re-planning only"),
        ("elastic", {"control.replan_rate": 20}, {}, r"control.replan_rate = 20.0 is not "
         r"allowed: it applies to closed-loop re-planning only"),
        ("elastic", {"control.hold": "spin"}, {}, r"control.hold = 'spin' is not allowed"),
        ("elastic", {}, {"replan_stop": 2.0}, r"replan_stop = 2.0 is not allowed: it applies "
         r"to closed-loop re-planning only"),
        ("elastic", {}, {"length_source": "measured"}, r"length_source = 'measured'"),
        ("rigid", {}, {"errors": {"stiffness": 0.1}}, r"errors.stiffness = 0.1 is not "
         r"allowed: the rigid model cannot honour it"),
        ("rigid", {}, {"errors": {"reel_lag": 0.02}}, r"errors.reel_lag = 0.02 is not allowed"),
        ("cartesian", {}, {"errors": {"reel_lag": 0.02}}, r"errors.reel_lag = 0.02 is not "
         r"allowed: the cartesian model flies an ideal reel"),
        ("elastic", {}, {"errors": {"spin": 0.1}}, r"errors key 'spin' is not allowed"),
        ("elastic", {}, {"errors": {"roll": math.nan}}, r"errors.roll = nan is not allowed"),
        ("elastic", {}, {"seed": -1}, r"seed = -1 is not allowed"),
        ("elastic", {"tether.linear_density": 0.01}, {}, r"tether.linear_density = 0.01 is "
         r"not allowed: model = 'elastic' has a massless cable; fly a cable with mass in "
         r"model = 'beads', or ignore its mass \(--ignore-cable-mass\)"),
        ("cartesian", {"tether.linear_density": 0.01}, {}, r"tether.linear_density = 0.01"),
        ("elastic", {"control.mode": "closed", "control.replan_rate": 1e308}, {},
         r"control.replan_rate = 1e\+308 is not allowed: it would re-plan more than 1e\+06"),
    ],
)
def test_settings_a_model_cannot_honour_are_refused(model, overrides, kwargs, match,
                                                    baseline_design):
    s = BASE.with_overrides(overrides)
    with pytest.raises(ScenarioError, match=match) as info:
        simulate(s, model=model, t_end=T_F, design=baseline_design, **kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--model", "rigid", "--set", "reel.lag=0.5"], "reel.lag = 0.5 is not allowed"),
        (["--model", "cartesian", "--set", "control.mode=closed"],
         "control.mode = 'closed' is not allowed"),
        (["--set", "control.tension_feedback=1e-3", "--model", "rigid"],
         "control.tension_feedback = 0.001 is not allowed"),
        (["--set", "control.noise_length=1e-4"], "control.noise_length = 0.0001"),
        (["--model", "rigid", "--no-compensate"], r"--no-compensate is not allowed: the rigid"),
        (["--t-end", "10"], r"--t-end = '10' is not allowed"),
    ],
)
def test_cli_refusals_are_one_line_with_exit_2(argv, match, capsys):
    code = main(["simulate", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(match, err), err


def test_reel_and_closed_loop_settings_change_the_run(baseline_design):
    """What the user sets is flown: the reel's lag, its speed limit, the closed loop."""
    plain = simulate(BASE, design=baseline_design).summary()
    assert "reel_tracking_error" not in plain and plain["mode"] == "open"
    lag = simulate(BASE.with_overrides({"reel.lag": 0.05}), design=baseline_design)
    s = lag.summary()
    assert lag.flown_model == "elastic_reel" and lag.reel_model
    assert s["reel_tracking_error"] == pytest.approx(0.05 * 0.8115, rel=0.02)  # tau l'
    assert s["replans"] == 0 and s["reel_saturated"] is False
    slow = simulate(BASE.with_overrides({"reel.max_speed": 0.3}),
                    design=baseline_design).summary()
    assert slow["reel_saturated"] is True and not slow["follows_design"]
    closed = simulate(BASE.with_overrides({"control.mode": "closed"}),
                      design=baseline_design).summary()
    assert closed["mode"] == "closed" and closed["replans"] == 490
    assert closed["reel_tracking_error"] == 0.0  # an ideal reel


def test_closed_loop_simulate_equals_the_monte_carlo_run_bit_for_bit():
    from tetherdeploy import monte_carlo
    from tetherdeploy.montecarlo import RUN_KEYS

    s = BASE.with_overrides({
        "control.mode": "closed", "control.tension_feedback": 1e-3,
        "control.noise_pitch": 1e-4, "reel.lag": 0.02,
        "uncertainty.spin_rate": "normal(0, 0.01)", "uncertainty.stiffness": "normal(0, 0.05)",
        "uncertainty.reel_lag": "uniform(0, 0.01)"})
    study = monte_carlo(s, 2, seed=3)
    run = study.loop("closed")
    from tetherdeploy.executors import item_rngs
    from tetherdeploy.montecarlo import NOISE_STREAM

    for i in range(2):
        errors = {k: float(v[i]) for k, v in study.errors.items()}
        assert any(errors.values())
        rng = item_rngs((3, NOISE_STREAM), [i])[0]
        numbers = simulate(s, errors=errors, seed=rng).numbers()
        for k in RUN_KEYS:
            got, want = float(run[k][i]), float(numbers[k])
            assert got == want or (math.isnan(got) and math.isnan(want)), k


def test_cli_closed_loop_with_a_spin_error_ends_aligned(capsys):
    """0.15 rad/s of spin error: the open loop ends radians off, the closed loop aligned."""
    code = main(["simulate", "--set", "control.mode=closed",
                 "--set", "initial_errors.spin_rate=0.15", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["mode"] == "closed" and out["replans"] > 400
    assert abs(out["pitch_error_at_end"]) < 0.01  # rad
    assert abs(out["final_length_error"]) < 1e-3  # m
    assert code == 0, out["misses"]
    main(["simulate", "--set", "initial_errors.spin_rate=0.15", "--json"])
    open_loop = json.loads(capsys.readouterr().out)
    assert abs(open_loop["pitch_error_at_end"]) > 0.1


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"initial_errors.roll_rate": 1e308}, r"initial_errors.roll_rate = 1e\+308 is not "
         r"allowed: the push-off state or its rates are not finite"),
        ({"initial_errors.length_rate": -1e308}, r"initial_errors.length_rate = -1e\+308"),
        ({"control.tension_feedback": 1e308}, r"control.tension_feedback = 1e\+308 is not "
         r"allowed"),
        ({"initial_errors.spin_rate": 1e308}, r"initial_errors.spin_rate = 1e\+308 is not "
         r"allowed: the run would spin inf turns"),
        ({"control.mode": "closed", "control.replan_rate": 1e308},
         r"control.replan_rate = 1e\+308 is not allowed"),
    ],
)
def test_extreme_flight_settings_are_refused_not_flown(overrides, match, baseline_design):
    """Finite extremes that v0.1 flew into NaN, overflow or a traceback: refused."""
    with pytest.raises(ScenarioError, match=match) as info:
        simulate(BASE.with_overrides(overrides), t_end=60.0, design=baseline_design)
    assert "\n" not in str(info.value)


def _dominant_frequency_whole_transform(t, signal):
    """The spin ripple's frequency from the whole 8x zero-padded FFT (the direct route)."""
    import scipy.fft

    n = signal.size
    dt = (t[-1] - t[0]) / (n - 1)
    tau_c = (t - t[0]) - (t - t[0]).mean()
    y_c = signal - signal.mean()
    x = y_c - float(np.sum(tau_c * y_c) / np.sum(tau_c * tau_c)) * tau_c
    pad = scipy.fft.next_fast_len(8 * n, real=True)
    spectrum = np.abs(scipy.fft.rfft(x * np.hanning(n), pad))
    k = 1 + int(np.argmax(spectrum[1:]))
    a, b, c = np.log(spectrum[k - 1:k + 2])
    return 2.0 * np.pi * (k + 0.5 * (a - c) / (a - 2.0 * b + c)) / (pad * dt)


def test_dominant_frequency_equals_the_whole_padded_transform():
    """The peak search (2x FFT, then direct 8x bins) finds the whole transform's peak:
    single and several lines, near-equal lines, noise, a trend, short and long signals."""
    from tetherdeploy.spin_spectrum import dominant_frequency

    rng = np.random.default_rng(11)
    for trial in range(60):
        n = int(rng.integers(2048, 16000)) if trial else 16  # the short route too
        t = np.linspace(50.0, 50.0 + rng.uniform(5.0, 100.0), n)
        nyquist = np.pi / (t[1] - t[0])
        lines = int(rng.integers(1, 4))
        amp = rng.uniform(0.5, 1.0, lines)
        if trial % 5 == 0:
            amp[:] = 1.0  # equal lines: the first of the largest wins in both routes
        signal = sum(a * np.sin(rng.uniform(0.05, 0.5) * nyquist * t + rng.uniform(0, 6))
                     for a in amp)
        signal = signal + 0.01 * t + rng.normal(0.0, [0.0, 0.01, 0.3][trial % 3], n)
        want = _dominant_frequency_whole_transform(t, signal)
        assert dominant_frequency(t, signal) == pytest.approx(want, rel=1e-12), trial


@pytest.mark.parametrize("omega", [0.0011, 0.0])
def test_compiled_clearance_equals_the_vectorised_route(omega):
    """The compiled clearance against the Clohessy-Wiltshire drift, the body positions
    and the point-segment distance of the vectorised functions, to rounding."""
    from tetherdeploy.core.clearance import clearance_series
    from tetherdeploy.core.models.centre_of_mass import (
        body_positions,
        cw_position,
        segment_distance,
    )

    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 300.0, 5001)
    L = 0.5 + 16.0 * rng.random(t.size)
    theta = rng.uniform(-500.0, 500.0, t.size)
    phi = rng.uniform(-1.4, 1.4, t.size)
    velocity = (0.11, -0.05, 0.03)
    got = clearance_series(t, L, theta, phi, velocity, omega, 7.0, 12.0)
    centre = cw_position(t, (0.0, 0.0, 0.0), velocity, omega)
    relative = L * np.stack([np.cos(phi) * np.cos(theta), np.cos(phi) * np.sin(theta),
                             np.sin(phi)])
    lower, upper = body_positions(centre, relative, 7.0, 12.0)
    want = segment_distance((0.0, 0.0, 0.0), lower, upper)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def _reductions_by_numpy(t, L, spin, T, roll, c, design, duration, radius):
    """The summary reductions as NumPy masks and reductions (the independent route)."""
    from tetherdeploy.core.models.centre_of_mass import clearance, keep_out_clearance

    ok = np.isfinite(L)
    free = (t > duration) & ok
    dep = t <= duration
    out = []
    for a in (L, spin, T):
        sel = a[free]
        if sel.size:
            out += [np.mean(sel), 0.5 * (np.max(sel) - np.min(sel))]
        else:
            out += [a[ok][-1] if ok.any() else math.nan, math.nan]
    dev = np.abs(L[dep] - design[dep])
    if np.any(np.isfinite(dev)):
        k = int(np.nanargmax(dev))
        out += [dev[k], t[dep][k]]
    else:
        out += [math.nan, math.nan]
    out += [np.nanmax(np.abs(roll)), np.nanmin(T), np.nanmax(T)]
    recedes = clearance(t[ok], c[ok])[2]
    c_min, c_time, exit_time, recontact = keep_out_clearance(t[ok], c[ok], radius)
    return out + [float(recedes), c_min, c_time, exit_time, float(recontact)]


@pytest.mark.parametrize("stop", [None, 7000, 3000])
def test_run_reductions_equal_the_numpy_route(stop):
    """The compiled reductions of the summary against NumPy's, with a run that stops
    during the free phase, during deployment, or not at all (NaN after the stop)."""
    from tetherdeploy.core.run_reductions import RUN_REDUCTIONS, reduce_run

    rng = np.random.default_rng(8)
    t = np.linspace(0.0, 100.0, 10001)
    L = 16.0 + rng.normal(0.0, 1e-3, t.size)
    spin = 1.0 + rng.normal(0.0, 1e-4, t.size)
    T = 77.0 + rng.normal(0.0, 1.0, t.size)
    roll = rng.normal(0.0, 0.01, t.size)
    c = np.concatenate([np.linspace(0.0, 3.0, 4000), 3.0 + np.sin(t[4000:])])  # recedes, then not
    design = L + rng.normal(0.0, 1e-6, t.size)
    if stop is not None:
        for a in (L, spin, T, roll, c):
            a[stop:] = np.nan
    got = reduce_run(t, L, spin, T, roll, c, design, 50.0, 1.0)
    want = _reductions_by_numpy(t, L, spin, T, roll, c, design, 50.0, 1.0)
    for name, w in zip(RUN_REDUCTIONS, want, strict=True):
        assert got[name] == pytest.approx(w, rel=1e-13, abs=0.0, nan_ok=True), name


def test_flight_options_as_one_object_or_keywords_fly_the_same_run(baseline_design):
    from tetherdeploy import FlightOptions

    options = FlightOptions(model="rigid", t_end=T_F, design=baseline_design)
    one = simulate(BASE, options)
    kw = simulate(BASE, model="rigid", t_end=T_F, design=baseline_design)
    # the same code on the same data in one process: the same bits
    assert one.model == kw.model == "rigid" and np.array_equal(one.pitch, kw.pitch)
    assert simulate(BASE, options, model="elastic").model == "elastic"  # keywords replace
    with pytest.raises(TypeError, match="unexpected keyword argument 'modle'"):
        simulate(BASE, modle="rigid")
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.model = "elastic"
