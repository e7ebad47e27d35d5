"""law.kind friction and tension in elastic_reel: its reel holds the elastic cable at the
law's tension (the model's law mode).

The independent route is the payout model (an inextensible cable, the law's tension in
its length equation): the reel holds the cable's tension at the law's, so the distance
obeys the payout model's equations whatever the axial stiffness; the two agree at T_F to
1e-8 m in length and 1e-6 rad in pitch (measured 7e-10 m and 3e-8 rad, on EF = 2.6e5 and
2.6e7 N, the stiff-cable limit). Without gravity the angular momentum is conserved (a
central cable force), 1e-9 relative. Each law ends at the paper's L_F within
LENGTH_TOLERANCE.
"""

from __future__ import annotations

import numpy as np
import pytest

from tetherdeploy.comparison import compare_laws, default_model
from tetherdeploy.errors import ScenarioError
from tetherdeploy.laws import TENSION_LAWS, design_law
from tetherdeploy.montecarlo import monte_carlo
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import simulate

BASE = Scenario.default()
TF = BASE.deployment.duration
#: The paper's L_F of the baseline, m (every law ends there).
LF = float(design_law(BASE).scalars["final_length"])
#: Agreement with the payout model at T_F: length m, pitch rad, spin rad/s (about 15
#: times the largest measured, 7e-10 m, 3e-8 rad over 70 turns, 1e-10 rad/s).
AGREE = {"length": 1e-8, "pitch": 1e-6, "spin_rate": 1e-8}


@pytest.fixture(scope="module")
def designs():
    return {k: design_law(BASE.with_overrides({"law.kind": k})) for k in TENSION_LAWS}


def _at_end(r, name):
    return float(getattr(r, name)[int(np.searchsorted(r.time, TF))])


@pytest.mark.parametrize("kind", TENSION_LAWS)
@pytest.mark.parametrize("stiffness", [None, 2.6e7])
def test_the_law_ends_at_the_final_length_and_flies_like_the_payout_model(kind, stiffness,
                                                                          designs):
    s = BASE.with_overrides({"law.kind": kind})
    d = designs[kind]
    p = simulate(s, model="payout", design=d, t_end=TF)
    if stiffness is not None:  # the stiff cable: its own design (the stretch it pays out)
        s = s.with_overrides({"tether.axial_stiffness": stiffness})
        d = design_law(s)
    r = simulate(s, model="elastic_reel", design=d, t_end=TF + 5.0)
    assert r.status == 0 and r.slack_events == 0 and r.reel_model
    assert abs(_at_end(r, "length") - LF) <= LENGTH_TOLERANCE
    for name, tol in AGREE.items():
        assert abs(_at_end(r, name) - _at_end(p, name)) < tol, name
    # the reel locks at T_F (and pays out before it)
    free = r.time > TF
    assert np.all(r.reel_speed[free] == 0.0) and np.ptp(r.reel_length[free]) == 0.0
    assert np.max(r.reel_speed[~free]) > 0.1
    # the servo holds the cable at the law's tension of the flown state (TensionLaw's
    # formula, in the plane): 1e-6 of the peak, 14 times the largest measured (7e-8,
    # the brake's push-off transient)
    dep = ~free
    law = d.law.tension(r.pitch[dep], r.spin_rate[dep], r.length[dep], r.length_rate[dep],
                        s.orbit.rate, 0.5 * s.tether.end_mass)
    assert np.max(np.abs(r.tension[dep] - law)) < 1e-6 * np.max(law)


@pytest.mark.parametrize("kind", [pytest.param("friction", marks=pytest.mark.slow),
                                  "tension"])  # the brake's fit without gravity: 14 s
def test_the_angular_momentum_is_conserved_without_gravity(kind):
    s = BASE.with_overrides({"law.kind": kind, "orbit.mu": 0.0})
    r = simulate(s, model="elastic_reel", t_end=TF + 5.0, rtol=1e-11, atol=1e-11)
    K = r.angular_momentum()
    assert r.status == 0 and np.all(np.isfinite(K))
    assert np.max(np.abs(K / K[0] - 1.0)) < 1e-9


@pytest.mark.parametrize("key, value", [("reel.lag", 0.02), ("reel.max_speed", 5.0),
                                        ("control.tension_feedback", 1e-4)])
def test_the_tension_servo_refuses_the_reel_settings_it_cannot_honour(key, value):
    s = BASE.with_overrides({"law.kind": "tension", key: value})
    with pytest.raises(ScenarioError, match=rf"^{key.replace('.', '[.]')} = {value!r} is "
                       "not allowed: with law.kind = 'tension' the elastic_reel model's "
                       "reel holds the cable") as info:
        simulate(s, model="elastic_reel")
    assert "\n" not in str(info.value)
    with pytest.raises(ScenarioError, match=r"^damping = 0\.5 is not allowed"):
        simulate(BASE.with_overrides({"law.kind": "tension"}), model="elastic_reel",
                 damping=0.5)


def test_compare_flies_every_law_on_the_elastic_cable_and_says_which_model():
    c = compare_laws(BASE, laws="constant_speed,exponential,tension")
    assert c.model is None and not c.skipped
    for kind, n in c.laws.items():
        assert n["model"] == default_model(kind) == c.trajectories[kind].model
    assert c.laws["tension"]["model"] == "elastic_reel"
    assert abs(c.laws["tension"]["final_length_error"]) <= LENGTH_TOLERANCE
    # feasible is the design's limits and the flight's: the exponential program's
    # design is within its limits, but its flight goes slack after the stop
    e = c.laws["exponential"]
    assert c.trajectories["exponential"].design.feasible
    assert e["slack_events"] > 0 and e["feasible"] is False
    assert e["reason"].startswith(f"{e['slack_events']} slack events")
    ok = c.laws["constant_speed"]
    assert ok["feasible"] is True and ok["reason"] == "" and ok["slack_events"] == 0
    # a flown limit: the tension law's flown peak above limits.max_tension
    low = BASE.with_overrides({"limits.max_tension": 4490.0})
    t = compare_laws(low, laws="tension").laws["tension"]
    assert t["feasible"] is False and "limits.max_tension = 4490 N" in t["reason"]


def test_monte_carlo_flies_the_tension_laws_with_their_nominal_gains(designs):
    s = BASE.with_overrides({"law.kind": "friction"})
    # the default model, elastic, flies elastic_reel's law mode for it
    r = monte_carlo(s, 1, 0, closed_loop=False, t_end=TF + 2.0)  # no uncertainty
    assert r.model == "elastic"
    ref = simulate(s, model="elastic_reel", design=designs["friction"],
                   t_end=TF + 2.0).summary()
    o = r.loop("open")
    for k in ("final_length_error", "spin_rate_mean", "pitch_error_at_end", "max_tension"):
        assert float(o[k][0]) == ref[k], k
    # compare --runs: every law on the same samples, in its own model
    spun = BASE.with_overrides({"uncertainty.spin_rate": "normal(0.001)"})
    c = compare_laws(spun, laws="paper,tension", runs=2, seed=3, t_end=TF + 2.0)
    p, t = c.laws["paper"], c.laws["tension"]
    assert t["model"] == "elastic_reel" and p["model"] == "elastic"
    # the drawn spin (1e-3 of 15 rad/s) is missed alike by both laws (angular momentum)
    assert t["spin_error_p99"] == pytest.approx(p["spin_error_p99"], rel=0.05)
    # the tension law still lands the length from the perturbed push-off (its gain rule)
    assert t["final_length_error_p99"] <= LENGTH_TOLERANCE


def test_a_dispersed_reel_lag_is_refused_not_ignored_by_the_tension_servo():
    s = BASE.with_overrides({"law.kind": "tension",
                             "uncertainty.reel_lag": "uniform(0.01, 0.02)"})
    r = monte_carlo(s, 2, 1, closed_loop=False, t_end=TF + 1.0)
    assert np.all(r.status != 0)
    assert all("errors.reel_lag" in why and "ideal tension servo" in why for why in r.reason)
