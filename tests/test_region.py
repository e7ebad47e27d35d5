"""Permissible-region maps: data consistent with the design and the 1-D ranges; figures."""

from __future__ import annotations

import numpy as np
import pytest

from tetherdeploy import Scenario, ScenarioError, design_batch, permissible_ranges
from tetherdeploy.core.feasibility import CONSTRAINTS
from tetherdeploy.plotting.region import plot_margins_1d, plot_region
from tetherdeploy.region import margins, region_map

BASE = Scenario.default()
TURNS = np.linspace(45.0, 90.0, 19)
DURATIONS = np.array([40.0, 50.0, 60.0])


@pytest.fixture(scope="module")
def region():
    return region_map(BASE, ("deployment.turns", TURNS), ("deployment.duration", DURATIONS),
                      progress=False)


def test_region_layout_and_meaning(region):
    assert region["margin"].dims == ("deployment.duration", "deployment.turns")
    assert region.attrs["x"] == "deployment.turns" and region.attrs["y"] == "deployment.duration"
    assert set(np.unique(region["binding"].values)) <= set(CONSTRAINTS)
    assert np.array_equal(region["feasible"].values, region["margin"].values >= 0)
    assert bool(region["feasible"].sel({"deployment.turns": 70.0, "deployment.duration": 50.0}))
    for c in CONSTRAINTS:
        assert f"margin_{c}" in region
    assert "length" not in region  # a map keeps no programs
    assert 0 < region.attrs["feasible_fraction"] < 1


def test_region_matches_design_batch_and_the_one_parameter_ranges(region):
    row = region.sel({"deployment.duration": 50.0})
    out = design_batch([BASE.with_overrides({"deployment.turns": n}) for n in TURNS])
    assert np.array_equal(row["margin"].values, out["margin"])
    assert [str(b) for b in row["binding"].values] == [CONSTRAINTS[i] for i in out["binding"]]
    (lo, hi), = permissible_ranges(BASE, "deployment.turns", 45, 90).intervals
    inside = (TURNS >= lo) & (TURNS <= hi)
    assert np.array_equal(row["feasible"].values, inside)


def test_margins_over_one_key():
    ds = margins(BASE, {"deployment.duration": [40.0, 50.0, 70.0]})
    assert ds["margin"].dims == ("deployment.duration",)
    assert list(ds["feasible"].values) == [False, True, False]


def test_region_needs_two_keys():
    with pytest.raises(ScenarioError, match="two different"):
        region_map(BASE, ("deployment.turns", [60, 70]), ("deployment.turns", [60, 70]))


def test_region_figures_headless(region, tmp_path):
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"
    fig = plot_region(region, mark=(70.0, 50.0), caption="baseline")
    fig.savefig(tmp_path / "region.png")
    assert (tmp_path / "region.png").stat().st_size > 10_000
    ds = margins(BASE, {"deployment.turns": np.linspace(5, 100, 40)})  # singular ones too
    fig = plot_margins_1d(ds, "deployment.turns", mark=70.0)
    fig.savefig(tmp_path / "m.pdf")
    assert (tmp_path / "m.pdf").stat().st_size > 5_000


def test_region_written_to_netcdf(tmp_path):
    from tetherdeploy.sweeps import open_sweep

    ds = region_map(BASE, ("deployment.turns", [60, 70]), ("deployment.duration", [50, 55]),
                    out=tmp_path / "r.nc", progress=False)
    back = open_sweep(tmp_path / "r.nc")
    assert back.attrs["x"] == "deployment.turns"
    assert np.array_equal(back["margin"].values, ds["margin"].values)


def test_slacks_in_their_own_units_and_normalised_margins():
    """Each constraint's slack is limit minus value in its unit; the margin is documented."""
    from tetherdeploy.core.feasibility import NORMALISATION, SLACK_UNITS

    out = design_batch([BASE], programs=False)
    assert out["slack_retrieval"][0] == 1e-3 - out["retrieval_length"][0]  # m
    assert out["slack_min_tension"][0] == pytest.approx(77.588, abs=1e-3)  # N above 0 N
    assert out["slack_max_tension"][0] == np.inf and out["slack_reel_speed"][0] == np.inf
    assert out["margin_min_tension"][0] == pytest.approx(
        out["slack_min_tension"][0] / out["initial_tension"][0], rel=1e-15)
    assert set(SLACK_UNITS) == set(CONSTRAINTS[:-1]) and set(NORMALISATION) == set(CONSTRAINTS)
    s = BASE.with_overrides({"limits.max_tension": 5000.0, "limits.max_reel_speed": 1.0})
    out = design_batch([s], programs=False)
    assert out["slack_max_tension"][0] == 5000.0 - out["max_tension"][0]
    assert out["slack_reel_speed"][0] == 1.0 - out["max_reel_speed"][0]
    assert out["margin_max_tension"][0] == pytest.approx(out["slack_max_tension"][0] / 5000.0)


def test_region_slacks_have_units_and_match_design_batch(region):
    row = region.sel({"deployment.duration": 50.0})
    out = design_batch([BASE.with_overrides({"deployment.turns": n}) for n in TURNS],
                       programs=False)
    for c, unit in (("retrieval", "m"), ("min_tension", "N"), ("reel_speed", "m/s")):
        assert region[f"slack_{c}"].attrs["units"] == unit
        assert np.array_equal(row[f"slack_{c}"].values, out[f"slack_{c}"], equal_nan=True)


def test_singular_points_have_no_margin():
    ds = margins(BASE, {"deployment.turns": [10.0, 70.0]})
    bad = ds.sel({"deployment.turns": 10.0})
    assert str(bad["binding"].values) == "singular" and int(bad["status"]) == 2
    for name in ["margin", *[f"margin_{c}" for c in CONSTRAINTS],
                 *[f"slack_{c}" for c in CONSTRAINTS[:-1]]]:
        assert np.isnan(float(bad[name])), name
    assert not bool(bad["feasible"])


def test_nearest_permissible_edges():
    r = permissible_ranges(BASE, "deployment.turns", 45, 90)
    edge, constraint, distance = r.nearest_edge(70.0)
    assert (round(edge, 2), constraint, round(distance, 2)) == (73.62, "retrieval", 3.62)
    r = permissible_ranges(BASE, "deployment.duration", 30, 80, grid=51)
    edge, constraint, distance = r.nearest_edge(50.0)
    assert (round(edge, 2), constraint, round(distance, 2)) == (47.54, "retrieval", 2.46)
    r = permissible_ranges(BASE, "deployment.turns", 60, 70, grid=5)
    assert r.nearest_edge(65.0) is None  # feasible over the whole scan: no edge in it


def test_singular_points_drawn_distinctly(tmp_path):
    from matplotlib.collections import PolyCollection

    ds = margins(BASE, {"deployment.turns": np.linspace(5, 100, 40)})
    fig = plot_margins_1d(ds, "deployment.turns", mark=70.0)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "singular law: no margin" in labels
    reg = region_map(BASE, ("deployment.turns", np.linspace(5, 90, 18)),
                     ("deployment.duration", [40.0, 50.0]), progress=False)
    fig = plot_region(reg)
    for ax in fig.axes[:2]:
        hatched = [c for c in ax.collections
                   if isinstance(c, PolyCollection) and c.get_hatch() == "///"]
        assert hatched, ax.get_title()
        assert "singular law: no margin" in [t.get_text() for t in ax.get_legend().get_texts()]
    fig.savefig(tmp_path / "region.png")
