"""law.kind: the length-program baselines, designed and flown like the paper's law.

The independent route: each length program flown in the rigid model against
``solve_ivp`` of the in-plane pitch equation with the same prescribed length, written
here from the issue's formulas (not from tetherdeploy.laws).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdeploy.cli import main
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import design
from tetherdeploy.laws import BASELINES, ProgramDesign, design_law, length_program
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import PITCH_TOLERANCE, simulate

BASE = Scenario.default()


def _law(kind: str, base: Scenario = BASE) -> Scenario:
    return base.with_overrides({"law.kind": kind})


def _issue_length(kind: str, L0: float, LF: float, TF: float):
    """The issue's programs, L(t) and L'(t), as a user would write them."""
    if kind == "smoothstep":
        return (lambda t: L0 + (LF - L0) * (10 * (t / TF) ** 3 - 15 * (t / TF) ** 4
                                            + 6 * (t / TF) ** 5),
                lambda t: (LF - L0) * 30 * (t / TF) ** 2 * (1 - t / TF) ** 2 / TF)
    if kind == "exponential":
        return (lambda t: L0 * (LF / L0) ** (t / TF),
                lambda t: L0 * (LF / L0) ** (t / TF) * math.log(LF / L0) / TF)
    return (lambda t: L0 + (LF - L0) * t / TF, lambda t: (LF - L0) / TF)


def test_the_kind_is_a_scenario_choice_and_an_unknown_one_is_refused():
    assert BASE.law.kind == "paper"
    assert "[law]" in BASE.to_toml() and 'kind = "paper"' in BASE.to_toml()
    with pytest.raises(ScenarioError, match=r"law\.kind = 'smoothstp' is not allowed.*"
                                            r"did you mean 'smoothstep'\?"):
        _law("smoothstp")
    for kind in BASELINES:
        assert Scenario.from_dict({"law": {"kind": kind}}).law.kind == kind


@pytest.mark.parametrize("kind", BASELINES)
def test_a_length_program_flown_rigid_matches_solve_ivp_of_the_pitch_equation(kind):
    """theta'' = -2 (w + theta') L'/L - 3 w^2 sin cos, with the issue's L(t)."""
    s = _law(kind)
    dep, omega = s.deployment, s.orbit.rate
    LF = float(design(BASE).scalars["final_length"])
    L, Ld = _issue_length(kind, dep.initial_length, LF, dep.duration)

    def rhs(t, y):
        return [y[1], -2 * (omega + y[1]) * Ld(t) / L(t) - 3 * omega**2 * math.sin(y[0])
                * math.cos(y[0])]

    ref = solve_ivp(rhs, (0, dep.duration), [0.0, dep.initial_spin_rate], method="DOP853",
                    rtol=1e-12, atol=1e-12)
    tr = simulate(s, model="rigid", t_end=dep.duration)
    # Both integrate ~260 rad of pitch (the flight at rtol 1e-10): measured 4e-7 rad and
    # 3e-9 rad/s apart; 1e-5 rad is 25 times that and a thousandth of PITCH_TOLERANCE.
    assert tr.pitch[-1] == pytest.approx(ref.y[0, -1], abs=1e-5)
    assert tr.spin_rate[-1] == pytest.approx(ref.y[1, -1], abs=1e-7)
    assert tr.length[-1] == pytest.approx(LF, abs=1e-12 * LF)
    # the design's pitch is the same equation's: it too ends where solve_ivp does
    d = tr.design
    assert isinstance(d, ProgramDesign) and d.kind == kind
    assert d.programs["pitch"][-1] == pytest.approx(ref.y[0, -1], abs=1e-5)
    # the design's tension (from the length equation) is the rigid model's constraint
    # force on the flown pitch: within the linear interpolation of the design's samples
    T = np.interp(tr.time, d.t, d.programs["tension"])
    assert np.max(np.abs(T - tr.tension)) < 1e-4 * np.max(tr.tension)
    # a baseline misses the paper's alignment (the reason to compare them at all)
    theta = ref.y[0, -1]
    assert abs((theta + math.pi) % (2 * math.pi) - math.pi) > 10 * PITCH_TOLERANCE


@pytest.mark.parametrize("kind", BASELINES)
def test_the_closed_form_derivatives_agree_with_the_samples(kind):
    """Tension rate and reel speed, acceleration: second-order differences converge."""
    d = design_law(_law(kind))
    P = d.programs
    for value, rate in (("tension", "tension_rate"), ("reel_length", "reel_speed"),
                        ("reel_speed", "reel_accel"), ("pitch", "spin_rate"),
                        ("spin_rate", "spin_accel")):
        g = np.gradient(P[value], d.t)[2:-2]
        scale = np.max(np.abs(P[rate]))
        # central differences on the design's step: measured <= 7e-5 of the scale
        assert np.max(np.abs(g - P[rate][2:-2])) < 1e-3 * scale, (value, rate)
    # the reel pays out what the design tension stretches to the length
    ef = d.scenario.tether.axial_stiffness
    assert np.allclose(P["reel_length"] * (1 + P["tension"] / ef), P["length"],
                       rtol=1e-14, atol=0)
    L, Ld, *_ = length_program(kind, 4.0, P["length"][-1], d.scenario.deployment.duration,
                               d.t)
    assert np.array_equal(P["length_rate"], Ld)


def test_the_baselines_get_the_papers_diagnostics_and_limits():
    paper = design(BASE)
    d = design_law(_law("smoothstep"))
    assert d.scalars["final_length"] == paper.scalars["final_length"]
    assert set(d.summary()) >= set(paper.summary()) - {"pitch_coefficients"}
    assert d.feasible and d.summary()["law"] == "smoothstep"
    # The same constraint machinery: a reel-speed limit between the two laws' peaks
    # (the smooth program is slower) refuses the paper's law and passes the baseline.
    limit = 0.5 * (d.scalars["max_reel_speed"] + paper.scalars["max_reel_speed"])
    tight = {"limits.max_reel_speed": limit}
    assert not design(BASE.with_overrides(tight)).feasible
    assert design_law(_law("smoothstep").with_overrides(tight)).feasible
    low = {"limits.max_reel_speed": 0.5 * d.scalars["max_reel_speed"]}
    slow = design_law(_law("smoothstep").with_overrides(low))
    assert not slow.feasible and "limits.max_reel_speed" in slow.violations[0]


def test_a_baseline_flown_elastic_ends_at_the_papers_final_length():
    tr = simulate(_law("smoothstep"), model="elastic")
    su = tr.summary()
    assert abs(su["final_length_error"]) < LENGTH_TOLERANCE
    assert su["final_length_amplitude"] < LENGTH_TOLERANCE
    assert any("law.kind = 'smoothstep'" in n for n in su["notes"])


def test_what_cannot_fly_a_baseline_refuses_it():
    s = _law("exponential")
    with pytest.raises(ScenarioError, match=r"law\.kind = 'exponential' is not allowed.*"
                                            "closed-loop"):
        simulate(s.with_overrides({"control.mode": "closed"}))
    with pytest.raises(ScenarioError, match=r"law\.kind = 'exponential' is not allowed.*"
                                            "paper's law only"):
        design(s)
    with pytest.raises(ScenarioError, match=r"law\.kind = 'exponential' is not allowed "
                                            "with tether.linear_density"):
        design_law(s.with_overrides({"tether.linear_density": 0.01}))


def test_the_studies_of_the_papers_law_refuse_a_baseline():
    import tetherdeploy as td

    s = _law("smoothstep")
    calls = [lambda: td.permissible_ranges(s, "deployment.turns", 60, 80),
             lambda: td.solve_for(s, "deployment.initial_length", "final_length", 16.0),
             lambda: td.region_map(s, ("deployment.turns", [60, 70]),
                                   ("deployment.duration", [40, 50])),
             lambda: td.optimize(s, "max_tension", {"deployment.turns": (60, 80)}),
             lambda: td.sweep(s, {"deployment.turns": [60, 70]}),
             lambda: td.design_batch([BASE, s])]
    for call in calls:
        with pytest.raises(ScenarioError, match=r"law\.kind = 'smoothstep' is not allowed "
                                                "here: this designs the paper's law only"):
            call()


@pytest.mark.parametrize("command", [["range", "deployment.turns", "--from", "60", "--to",
                                      "80"], ["report"], ["solve", "--target", "final_length=16",
                                                      "--for", "deployment.initial_length"]])
def test_a_command_of_the_papers_law_refuses_a_baseline_in_one_line(command, capsys,
                                                                     no_work):
    code = main([*command, "--set", "law.kind=smoothstep"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "law.kind = 'smoothstep' is not allowed with" in err


def test_design_honours_the_kind(capsys):
    assert main(["design", "--json", "--set", "law.kind=constant_speed"]) == 0
    out = capsys.readouterr().out
    assert '"law": "constant_speed"' in out


def test_the_law_figure_names_a_baseline():
    from tetherdeploy.plotting import plot_law, plt

    fig = plot_law(design_law(_law("exponential")))
    assert "law.kind = 'exponential'" in fig._suptitle.get_text()
    plt.close(fig)
