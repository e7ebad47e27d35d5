"""Cable limits: [limits] max_strain (T / EF) as a constraint, and |T| >= EF refused."""

from __future__ import annotations

import numpy as np
import pytest

from tetherdeploy import Scenario, ScenarioError, Status, design, design_batch, solve_for
from tetherdeploy.core.feasibility import CONSTRAINTS, NORMALISATION, SLACK_UNITS
from tetherdeploy.feedforward import SUMMARY_UNITS, CableModelError
from tetherdeploy.permissible import permissible_ranges
from tetherdeploy.plotting.region import CONSTRAINT_COLOURS
from tetherdeploy.region import CONSTRAINT_WORDS, region_map

BASE = Scenario.default()


def test_baseline_strain_is_about_1_7_percent_and_feasible():
    d = design(BASE)
    assert BASE.limits.max_strain == 0.05
    assert d.scalars["max_strain"] == d.scalars["max_tension"] / 2.6e5
    assert d.scalars["max_strain"] == pytest.approx(0.01731, abs=1e-5)
    assert d.feasible and SUMMARY_UNITS["max_strain"] == "1"
    assert d.summary()["max_strain"] == d.scalars["max_strain"]
    out = design_batch([BASE], programs=False)
    assert out["max_strain"][0] == d.scalars["max_strain"]  # the same bits
    assert out["slack_max_strain"][0] == 0.05 - d.scalars["max_strain"]
    assert out["margin_max_strain"][0] == pytest.approx(1 - d.scalars["max_strain"] / 0.05)
    assert "max_strain" in CONSTRAINTS and CONSTRAINTS[-1] == "singular"
    for table in (SLACK_UNITS, NORMALISATION, CONSTRAINT_COLOURS, CONSTRAINT_WORDS):
        assert "max_strain" in table


def test_strain_above_the_limit_is_infeasible_with_time_and_value():
    s = BASE.with_overrides({"tether.axial_stiffness": 5e4})  # 4501 N on 50 kN: 9 %
    d = design(s)
    assert not d.feasible
    (v,) = d.violations
    assert "strain T/EF reaches 0.09001 (9.00%) at t = 0.00 s" in v
    assert "limits.max_strain = 0.05" in v
    out = design_batch([s], programs=False)
    assert out["status"][0] == Status.INFEASIBLE
    assert CONSTRAINTS[out["binding"][0]] == "max_strain"
    assert out["slack_max_strain"][0] == pytest.approx(0.05 - 4500.64687 / 5e4)
    # no limit: feasible again
    assert design(s.with_overrides({"limits.max_strain": "inf"})).feasible


def test_tension_at_or_above_EF_is_refused():
    s = BASE.with_overrides({"tether.axial_stiffness": 1000.0})  # v0.1: FEASIBLE, 3.49 m
    with pytest.raises(CableModelError, match="outside the linear-elastic cable model") as e:
        design(s)
    assert isinstance(e.value, ScenarioError)
    assert "4501 N at t = 0.00 s, at or above EF = tether.axial_stiffness = 1000 N" in str(
        e.value)
    # whatever limits.max_strain says
    with pytest.raises(CableModelError):
        design(s.with_overrides({"limits.max_strain": "inf"}))
    out = design_batch([BASE, s], programs=False)
    assert list(out["status"]) == [Status.OK, Status.INVALID]
    assert "linear-elastic" in out["reason"][1] and out["reason"][0] == ""
    assert np.isnan(out["margin"][1]) and np.isnan(out["max_strain"][1])
    assert np.isnan(out["slack_max_strain"][1]) and not out["feasible"][1]


def test_solve_refuses_a_design_beyond_EF():
    """final_length = 1000 m needs L0 = 258 m: an initial tension of 290 kN > EF = 260 kN."""
    with pytest.raises(CableModelError) as e:
        solve_for(BASE, "deployment.initial_length", "final_length", 1000.0)
    msg = str(e.value)
    assert msg.startswith("deployment.initial_length = 258.3")
    assert "2.907e+05 N" in msg and "260000 N" in msg
    assert solve_for(BASE, "deployment.initial_length", "final_length", 16.0).value == \
        pytest.approx(4.13326, abs=1e-5)


def test_range_and_region_include_the_strain():
    r = permissible_ranges(BASE, "tether.axial_stiffness", 2e4, 3e5, grid=29)
    ((lo, hi),) = r.intervals
    t0 = design(BASE).scalars["max_tension"]  # at t = 0, independent of EF
    assert lo == pytest.approx(t0 / 0.05, rel=1e-5) and hi == 3e5
    assert r.edges[0][1] == "max_strain"
    reg = region_map(BASE, ("tether.axial_stiffness", [3e4, 6e4, 1e5, 2.6e5]),
                     ("deployment.turns", [60.0, 70.0]), progress=False)
    binding = set(np.unique(reg["binding"].values))
    assert "max_strain" in binding
    assert reg["slack_max_strain"].attrs["units"] == "1"


def test_refused_points_in_a_range_are_an_edge_named_refused():
    s = BASE.with_overrides({"limits.max_strain": "inf"})
    r = permissible_ranges(s, "tether.axial_stiffness", 1000.0, 2e4, grid=20)
    ((lo, hi),) = r.intervals
    t0 = design(BASE).scalars["max_tension"]
    assert lo == pytest.approx(t0, rel=1e-4) and r.edges == [(lo, "refused")]


def test_cli_messages_and_exit_codes(capsys):
    from tetherdeploy.cli import main

    assert main(["design", "--set", "tether.axial_stiffness=1000"]) == 2
    out, err = capsys.readouterr()
    assert "outside the linear-elastic cable model" in err and len(err.strip().splitlines()) == 1
    assert "FEASIBLE" not in out
    assert main(["design", "--set", "tether.axial_stiffness=5e4"]) == 1
    out, _ = capsys.readouterr()
    assert "INFEASIBLE" in out and "strain T/EF reaches 0.09001" in out
    assert main(["solve", "--target", "final_length=1000", "--for",
                 "deployment.initial_length"]) == 2
    _, err = capsys.readouterr()
    assert "258.3" in err and "at or above EF" in err and len(err.strip().splitlines()) == 1
    assert main(["design", "--set", "limits.max_strain=-1"]) == 2
    _, err = capsys.readouterr()
    assert "limits.max_strain" in err
