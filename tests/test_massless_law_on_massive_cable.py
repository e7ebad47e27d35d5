"""The massless law flown on a cable with mass (``simulate(..., law="massless")``).

The paper's baseline with 0.05 kg/m, 10 segments, flown in the bead model to 60 s
under both laws (measured): the law of this cable ends 5.4e-6 m from its designed final
length (15.643704 m) and 1.0e-3 rad/s from the designed spin (1 rad/s: the chain's
lumping, falling as segments^-2, tests/test_beads.py); the massless law ends 0.1594 m
short and 0.0194 rad/s fast. Independent route for the massless law: the gap of the two
laws' final lengths (0.15955 m, a straight cable would end there) and a straight rod
flown on its length program (benchmarks/massless_law_on_massive_cable.py: +0.0204 rad/s
at 100 s).

Ten segments: the default, sharing the compiled kernel of tests/test_beads.py.
"""

from __future__ import annotations

import pytest

from tetherdeploy import Scenario, ScenarioError, design, simulate
from tetherdeploy.cli import main

RHO = 0.05
CABLE = Scenario.default().with_overrides({"tether.linear_density": RHO,
                                           "tether.segments": 10})
LIGHT = CABLE.with_overrides({"tether.linear_density": 0.0})


@pytest.fixture(scope="module")
def flown():
    return {law: simulate(CABLE, model="beads", t_end=60.0, law=law)
            for law in ("cable", "massless")}


def test_the_cable_law_ends_far_closer_than_the_massless_law(flown):
    own, light = (flown[k].summary() for k in ("cable", "massless"))
    L_own = float(design(CABLE).scalars["final_length"])
    L_light = float(design(LIGHT).scalars["final_length"])
    # Both are judged against what the engineer meant: this cable's law and wF.
    assert own["design_final_length"] == light["design_final_length"] == L_own
    assert own["law"] == "cable" and light["law"] == "massless"
    wF = CABLE.deployment.final_spin_rate
    # Measured -5.4e-6 m and -1.01e-3 rad/s (the law of this cable): the spin misses
    # SPIN_RATE_TOLERANCE (1e-3) by 1 %, the ten-segment chain's lumping (it falls as
    # segments^-2, tests/test_beads.py); the bounds are 1.5 times the measured values ...
    assert abs(own["final_length_error"]) < 8e-6
    assert abs(own["spin_rate_mean"] - wF) < 1.5e-3
    # ... against -0.1594 m and +0.0210 rad/s (the massless law): a straight cable would
    # end at the massless law's L_F, 0.15955 m short; the chain ends 0.12 mm from it.
    assert light["final_length_error"] == pytest.approx(L_light - L_own, abs=2e-3)
    assert 0.015 < light["spin_rate_mean"] - wF < 0.03
    assert abs(light["final_length_error"]) > 1000 * abs(own["final_length_error"])
    assert abs(light["spin_rate_mean"] - wF) > 10 * abs(own["spin_rate_mean"] - wF)
    # The misses and the note say which law was flown and against what it is judged.
    assert any("misses the designed 15.643704 m" in m for m in light["misses"])
    assert any("the massless law" in n and "15.484153" in n for n in light["notes"])
    assert not any("massless law" in n for n in own["notes"])


def test_the_massless_law_flies_the_massless_design(flown):
    light = flown["massless"]
    assert light.design.scenario.tether.linear_density == 0.0
    assert light.target_design.scenario == CABLE
    assert light.scenario == CABLE and flown["cable"].target_design is None
    assert light.plant.initial.length_rate == pytest.approx(
        float(light.design.programs["length_rate"][0]), abs=0)


def test_a_design_must_be_that_of_the_law_flown():
    with pytest.raises(ScenarioError, match="linear_density = 0"):
        simulate(CABLE, model="beads", law="massless", design=design(CABLE))
    with pytest.raises(ScenarioError, match="another scenario"):
        simulate(CABLE, model="beads", design=design(LIGHT))


@pytest.mark.parametrize("scenario,kw,needle", [
    (CABLE, {"law": "rigid"}, "law = 'rigid' is not allowed: expected 'cable'"),
    (CABLE, {"law": None}, "law = None is not allowed"),
    (LIGHT, {"model": "elastic"}, "tether.linear_density = 0: the cable is massless"),
    (LIGHT, {"model": "beads"}, "tether.linear_density = 0: the cable is massless"),
    (CABLE, {"model": "elastic"}, "model = 'elastic' flies a massless cable"),
    (CABLE, {"model": "cartesian", "ignore_cable_mass": True},
     "model = 'cartesian' flies a massless cable"),
])
def test_a_law_that_changes_nothing_is_refused(scenario, kw, needle):
    kw = {"law": "massless", **kw}
    with pytest.raises(ScenarioError, match="^law = ") as exc:
        simulate(scenario, **kw)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_cli_law_flag(capsys):
    code = main(["simulate", "--law", "massless"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--law = 'massless' is not allowed" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--law", "heavy"])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_cli_summary_names_the_law(flown):
    from tetherdeploy.cli.simulate_command import summary_text

    light = flown["massless"]
    text = summary_text(light, light.summary())
    assert text.startswith("Simulation, beads model, MASSLESS law on this cable,")
    assert "MISSES THE DESIGN" in text and "note: flown: the massless law" in text
