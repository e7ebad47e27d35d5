"""The report's best designs on a cable with mass, and the scan at each design's own samples.

The scan of a search designs every grid point at the sample count it gets alone
(:func:`samples_each`, in groups), not the batch's common count: the optimum comes from
the refinement at each design's own count either way. Checked against independent
routes: brute force for the one-parameter search, and for the two-parameter one a grid
that no feasible point of beats the optimum plus the edge it sits on.
"""

from __future__ import annotations

import numpy as np
import pytest

from tetherdeploy import Scenario, design, design_batch
from tetherdeploy.core.deployment_law import default_samples, samples_each
from tetherdeploy.feedforward import law_parameters
from tetherdeploy.optimization import _SAMPLE_STEP, _sample_groups

# A light cable (0.01 kg/m) and a short deployment: 14 turns in 10 s, the peak reel
# speed (4.07 m/s) limited to 80 % of the design's.
LIGHT = Scenario.default().with_overrides({
    "deployment.duration": 10.0, "deployment.turns": 14.0, "tether.linear_density": 0.01,
    "limits.max_reel_speed": 3.2559351755})


def _box_scenarios(n: int = 7) -> list:
    d = np.linspace(2.0, 300.0, n)  # w0 = 15 rad/s for 300 s: 5730 samples alone
    t = np.linspace(3.0, 175.0, n)
    return [LIGHT.with_overrides({"deployment.duration": a, "deployment.turns": b})
            for a in d for b in t]


def test_samples_each_is_the_count_of_each_design_alone():
    sc = _box_scenarios()
    each = samples_each(law_parameters(sc))
    alone = [default_samples(law_parameters([s])) for s in sc]
    assert each.tolist() == alone
    assert each.max() <= default_samples(law_parameters(sc))
    assert each.min() == 2001 and each.max() > 2001  # both the floor and above it


def test_sample_groups_give_each_point_at_most_the_step_more():
    sc = _box_scenarios()
    need = samples_each(law_parameters(sc))
    groups = _sample_groups(sc)
    seen = np.concatenate([idx for idx, _ in groups])
    assert sorted(seen.tolist()) == list(range(len(sc)))  # every point once
    for idx, samples in groups:
        assert np.all(need[idx] <= samples)
        assert np.all(samples <= np.maximum(_SAMPLE_STEP * need[idx], 2001))
    floor = [samples for idx, samples in groups if np.all(need[idx] == 2001)]
    assert floor == [2001]


@pytest.fixture(scope="module")
def best():
    from tetherdeploy import report

    return report._best_designs(LIGHT)


def test_the_report_searches_its_best_designs_on_a_cable_with_mass(best):
    assert len(best) == 2 and all(b.feasible for b in best)
    assert all(np.isfinite(b.value) for b in best)
    shortest, slowest = best
    assert "limits.max_reel_speed" in shortest.binding
    assert shortest.value < LIGHT.deployment.duration


def test_the_shortest_duration_against_a_grid_and_its_edge(best):
    """No feasible point of a 21 x 21 grid is shorter; the optimum is feasible on the
    reel-speed edge (margin within the binding tolerance, 1e-6), and a design 1e-6
    shorter is infeasible at the optimum's turns and at turns around them."""
    shortest = best[0]
    p = {k: v for k, v, _ in shortest.parameters}
    D, n = p["deployment.duration"], p["deployment.turns"]
    assert shortest.value == D
    d = design(LIGHT.with_overrides(p))
    assert d.feasible and d.scalars["max_reel_speed"] <= LIGHT.limits.max_reel_speed
    assert d.scalars["max_reel_speed"] >= LIGHT.limits.max_reel_speed * (1 - 1e-6)
    T, N = LIGHT.deployment.duration, LIGHT.deployment.turns
    grid = [LIGHT.with_overrides({"deployment.duration": a, "deployment.turns": b})
            for a in np.linspace(0.2 * T, 2.0 * T, 21)
            for b in np.linspace(0.2 * N, 2.5 * N, 21)]
    out = design_batch(grid, programs=False)
    durations = np.array([s.deployment.duration for s in grid])
    feasible = out["feasible"].astype(bool)
    assert feasible.any() and D <= durations[feasible].min()
    near = [LIGHT.with_overrides({"deployment.duration": D * (1 - 1e-6),
                                  "deployment.turns": n + dn})
            for dn in np.linspace(-0.5, 0.5, 5)]
    assert not design_batch(near, programs=False)["feasible"].astype(bool).any()


def _slowest_by_brute_force(lo: float, hi: float, dense=101, levels=14, zoom=9) -> float:
    """The least feasible peak reel speed over the turns: a grid, then grids of
    `zoom` points over +-4 spacings that halve each level."""
    def values(turns):
        out = design_batch([LIGHT.with_overrides({"deployment.turns": b}) for b in turns],
                           programs=False)
        return np.where(out["feasible"].astype(bool), out["max_reel_speed"], np.inf)

    x = np.linspace(lo, hi, dense)
    f = values(x)
    best, at, h = float(f.min()), float(x[np.argmin(f)]), (hi - lo) / (dense - 1)
    for _ in range(levels):
        x = np.clip(np.linspace(at - 4 * h, at + 4 * h, zoom), lo, hi)
        f = values(x)
        if f.min() <= best:
            best, at = float(f.min()), float(x[np.argmin(f)])
        h /= 2
    return best


def test_the_slowest_reel_against_brute_force(best):
    """An interior minimum: the value to 1e-10 relative (SLSQP's tolerance on a smooth
    minimum; 14 halvings leave the brute force's spacing at 1.3e-5 turns)."""
    slowest = best[1]
    N = LIGHT.deployment.turns
    v = _slowest_by_brute_force(0.5 * N, 2.0 * N)
    assert slowest.value <= v * (1 + 1e-12)
    assert abs(slowest.value - v) <= 1e-10 * v


def test_a_box_the_strain_limit_excludes_says_so():
    """The strain limit has its words too (a search whose box it excludes raised a
    KeyError before): every design of the turns box strains the cable more than 1e-6."""
    from tetherdeploy.optimization import _exclusion, _scan, binding_words

    s = Scenario.default().with_overrides({"limits.max_strain": 1e-6})
    scan = _scan(s, {"deployment.turns": (60.0, 80.0)}, None, grid=21)
    reason = _exclusion(scan.out)  # what optimize says when nothing is feasible
    assert "max_strain excludes 100% of the grid" in reason
    assert "limits.max_strain" in reason
    assert binding_words("max_strain", s) == (
        "the largest cable strain T/EF sits on limits.max_strain = 1e-06")
