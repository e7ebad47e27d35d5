"""The spool: ``[reel] capacity`` bounds the cable paid out (constraint ``spool``).

The cable paid out is checked against an independent route (the unstretched length
``L / (1 + T/EF)`` of the sampled programs), and the constraint against every consumer:
a single design, a batch, permissible ranges, the optimiser and the region maps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdeploy import Scenario, design
from tetherdeploy.core.feasibility import CONSTRAINTS
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import design_batch
from tetherdeploy.optimization import optimize
from tetherdeploy.permissible import permissible_ranges
from tetherdeploy.region import margins

BASE = Scenario.default()
D = design(BASE)
PAYOUT = D.scalars["payout"]


def test_payout_is_the_unstretched_cable_off_the_spool():
    P = D.programs
    EF = BASE.tether.axial_stiffness
    unstretched = P["length"] / (1.0 + P["tension"] / EF)  # independent of reel_length
    # the baseline pays out monotonically: the largest reel length is the last one
    expected = unstretched[-1] - unstretched[0]
    assert abs(PAYOUT - expected) <= 1e-9 * P["length"][-1]
    assert D.summary()["payout"] == PAYOUT
    assert 0.0 < PAYOUT < D.scalars["final_length"] - BASE.deployment.initial_length + 0.1


def test_default_capacity_is_no_limit():
    assert math.isinf(BASE.reel.capacity)
    assert D.feasible


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, 1e-9])
def test_capacity_refused_outside_its_range(value):
    with pytest.raises(ScenarioError, match="reel.capacity"):
        BASE.with_overrides({"reel.capacity": value})


def test_a_design_paying_out_more_than_the_spool_holds_is_infeasible():
    short = BASE.with_overrides({"reel.capacity": PAYOUT * (1 - 1e-6)})
    ample = BASE.with_overrides({"reel.capacity": PAYOUT * (1 + 1e-6)})
    d = design(short)
    assert not d.feasible
    assert any("reel.capacity" in v for v in d.violations)
    assert design(ample).feasible
    out = design_batch([short, ample], programs=False)
    assert list(out["feasible"]) == [False, True]
    assert CONSTRAINTS[out["binding"][0]] == "spool"
    np.testing.assert_allclose(out["slack_spool"], [-PAYOUT * 1e-6, PAYOUT * 1e-6],
                               rtol=1e-6)
    np.testing.assert_allclose(out["margin_spool"], [1 - 1 / (1 - 1e-6), 1 - 1 / (1 + 1e-6)],
                               rtol=1e-6)


def test_range_of_the_capacity_starts_at_the_payout():
    r = permissible_ranges(BASE, "reel.capacity", 5.0, 20.0, grid=11)
    assert len(r.intervals) == 1
    (edge, constraint), = r.edges
    assert constraint == "spool"
    assert abs(edge - PAYOUT) <= 1e-6 * 15.0  # xtol: 1e-6 of the span


def test_range_and_optimiser_find_the_spin_at_which_the_spool_runs_out():
    capacity = 11.0  # below the baseline's payout: a faster final spin pays out less
    s = BASE.with_overrides({"reel.capacity": capacity})
    r = permissible_ranges(s, "deployment.final_spin_rate", 0.9, 1.2, grid=7)
    (edge, constraint), = r.edges
    assert constraint == "spool"
    at_edge = design(s.with_overrides({"deployment.final_spin_rate": edge}))
    # the edge is located to 1e-6 of the span in the spin; dL/dwF ~ 10 m per rad/s
    assert abs(at_edge.scalars["payout"] - capacity) <= 20.0 * 1e-6 * 0.3
    res = optimize(s, "deployment.final_spin_rate", {"deployment.final_spin_rate": (0.9, 1.2)},
                   grid=5)
    assert res.feasible and res.binding == ["spool"]
    assert abs(res.design.scalars["payout"] - capacity) <= 1e-6 * capacity


def test_region_map_holds_the_spool_constraint():
    s = BASE.with_overrides({"reel.capacity": 11.0})
    ds = margins(s, {"deployment.final_spin_rate": [0.9, 1.2]})
    assert ds["binding"].values[0] == "spool"
    assert ds["margin"].values[0] < 0 <= ds["margin"].values[1]
    assert ds["slack_spool"].attrs["units"] == "m"
    np.testing.assert_allclose(ds["slack_spool"].values, 11.0 - ds["payout"].values,
                               rtol=0, atol=1e-12)
    assert ds["slack_spool"].values[0] < 0 < ds["slack_spool"].values[1]


def test_payout_on_a_cable_with_mass_and_in_a_mixed_batch():
    heavy = BASE.with_overrides({"tether.linear_density": 0.01})
    d = design(heavy)
    rl = d.programs["reel_length"]
    assert abs(d.scalars["payout"] - (rl.max() - rl[0])) <= 1e-9 * rl.max()
    out = design_batch([heavy, BASE], programs=False)
    np.testing.assert_allclose(out["payout"], [d.scalars["payout"], PAYOUT], rtol=1e-12)


def test_a_baseline_law_has_its_payout_and_the_spool_limit():
    from tetherdeploy.laws import design_law

    d = design_law(BASE.with_overrides({"law.kind": "smoothstep"}))
    rl = d.programs["reel_length"]
    assert abs(d.scalars["payout"] - (rl.max() - rl[0])) <= 1e-9 * rl.max()
    short = BASE.with_overrides({"law.kind": "smoothstep",
                                 "reel.capacity": d.scalars["payout"] * (1 - 1e-6)})
    refused = design_law(short)
    assert not refused.feasible and any("reel.capacity" in v for v in refused.violations)
