"""tetherdeploy compare / compare_laws: the paper's law against simpler reel programs."""

from __future__ import annotations

import csv
import json
import math

import pytest

from tetherdeploy.cli import main
from tetherdeploy.comparison import (
    LAW_NUMBER_UNITS,
    PERCENTILE_KEYS,
    cannot_fly,
    compare_laws,
    wrap_angle,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.laws import BASELINES, TENSION_LAWS
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.scenario import LAW_KINDS, Scenario
from tetherdeploy.simulation import PITCH_TOLERANCE, SPIN_RATE_TOLERANCE

BASE = Scenario.default()


def test_wrap_angle_is_in_minus_pi_to_pi():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi
    assert wrap_angle(2 * math.pi * 70 + 0.25) == pytest.approx(0.25, abs=1e-12)
    assert wrap_angle(-2 * math.pi * 3 - 0.5) == pytest.approx(-0.5, abs=1e-12)


def test_the_paper_law_ends_aligned_and_the_baselines_do_not():
    c = compare_laws(BASE, model="rigid")
    flown = [k for k in LAW_KINDS if k not in TENSION_LAWS]
    assert list(c.laws) == flown and set(c.skipped) == set(TENSION_LAWS)
    paper = c.laws["paper"]
    assert abs(paper["pitch_at_end"]) < PITCH_TOLERANCE
    assert abs(paper["spin_error"]) < SPIN_RATE_TOLERANCE
    for kind in flown:
        n = c.laws[kind]
        assert set(n) == set(LAW_NUMBER_UNITS)
        assert -math.pi < n["pitch_at_end"] <= math.pi
        assert abs(n["final_length_error"]) < LENGTH_TOLERANCE  # all end at the paper's L_F
        # the number is the flown pitch at T_F, wrapped (the trajectory's own sample)
        tr = c.trajectories[kind]
        i = int(tr.time.searchsorted(BASE.deployment.duration))
        assert math.cos(n["pitch_at_end"] - tr.pitch[i]) == pytest.approx(1.0, abs=1e-12)
        if kind != "paper":
            assert abs(n["pitch_at_end"]) > 10 * PITCH_TOLERANCE


def test_a_law_the_model_cannot_fly_is_skipped_by_default_and_refused_when_named():
    massive = BASE.with_overrides({"tether.linear_density": 0.01})
    for kind in BASELINES:
        assert "massless cable" in cannot_fly(kind, "beads", massive)
    for kind in TENSION_LAWS:
        assert "its output is the tension" in cannot_fly(kind, "beads", massive)
    assert cannot_fly("paper", "beads", massive) is None
    closed = BASE.with_overrides({"control.mode": "closed"})
    assert "closed-loop" in cannot_fly("smoothstep", "elastic", closed)
    with pytest.raises(ScenarioError, match="laws = 'smoothstep' is not allowed with "
                                            "model = 'elastic': closed-loop"):
        compare_laws(closed, laws="paper,smoothstep")
    with pytest.raises(ScenarioError, match="did you mean 'exponential'"):
        compare_laws(BASE, laws=["exponentail"])
    with pytest.raises(ScenarioError, match="runs is not allowed without seed"):
        compare_laws(BASE, runs=2)


def test_the_command_prints_json_and_writes_the_table_and_figure(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(["compare", "--model", "rigid", "--laws", "paper,constant_speed", "--json",
                 "--quiet", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads(captured.out)
    assert list(data["laws"]) == ["paper", "constant_speed"]
    assert set(data["laws"]["paper"]) == set(LAW_NUMBER_UNITS)
    with open(out / "comparison.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:2] == ["law", "pitch_at_end [rad]"] and len(rows) == 3
    assert float(rows[2][1]) == data["laws"]["constant_speed"]["pitch_at_end"]
    assert (out / "comparison.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, words", [
    (["--laws", "paper,smoothstp"], "--laws = 'smoothstp' is not allowed: did you mean"),
    (["--runs", "3"], "--runs is not allowed without --seed"),
    (["--runs", "0", "--seed", "1"], "--runs '0' is not allowed"),
    (["--model", "beads", "--laws", "smoothstep", "--set", "tether.linear_density=0.01"],
     "--laws = 'smoothstep' is not allowed with --model = 'beads'"),
])
def test_bad_input_is_one_line_and_exit_2(argv, words, capsys):
    assert main(["compare", *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and words in err, err


def test_monte_carlo_percentiles_fly_every_law_on_the_same_samples():
    s = BASE.with_overrides({"uncertainty.spin_rate": "normal(0.001)"})
    c = compare_laws(s, laws="paper,smoothstep", runs=2, seed=3)
    p, b = c.laws["paper"], c.laws["smoothstep"]
    assert set(PERCENTILE_KEYS) <= set(p)
    # The spin miss comes from the drawn initial spin (1e-3 relative of 15 rad/s, so
    # ~1e-2 rad/s); on the same draws both laws miss alike, up to the smooth program's
    # own nominal miss (~1e-6 rad/s), a thousandth of the spread of other draws.
    assert p["spin_error_p99"] > 1e-4
    assert abs(p["spin_error_p99"] - b["spin_error_p99"]) < 1e-5
