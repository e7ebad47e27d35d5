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
