"""The plotting package draws from data it is given and computes nothing.

Every test prepares the data first, then makes the computations raise (design, batch
design, sweep, region map, permissible range, simulation, a trajectory's summary) and
draws.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from tetherdeploy import Scenario, design, region_map, simulate
from tetherdeploy.region import margins

BASE = Scenario.default()

COMPUTATIONS = (
    "tetherdeploy.feedforward.design",
    "tetherdeploy.feedforward.design_batch",
    "tetherdeploy.simulation.simulate",
    "tetherdeploy.sweeps.sweep",
    "tetherdeploy.region.margins",
    "tetherdeploy.region.region_map",
    "tetherdeploy.permissible.permissible_ranges",
    "tetherdeploy.inverse_design.solve_for",
)


def _boom(*args, **kwargs):
    raise AssertionError("a plotting function computed")


@pytest.fixture
def no_computing(monkeypatch):
    """Make every computation raise while the test draws."""
    for target in COMPUTATIONS:
        monkeypatch.setattr(target, _boom)
    yield monkeypatch


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    from tetherdeploy.plotting import plt

    plt.close("all")


@pytest.fixture(scope="module")
def law():
    return design(BASE)


@pytest.fixture(scope="module")
def run():
    traj = simulate(BASE, model="rigid")
    return traj, traj.summary()


@pytest.fixture(scope="module")
def region():
    return region_map(BASE, ("deployment.turns", np.linspace(45, 90, 10)),
                      ("deployment.duration", [40.0, 50.0, 60.0]), progress=False)


def _png(fig, path):
    fig.savefig(path)
    assert path.stat().st_size > 5_000


def test_law_figure_from_a_design(law, no_computing, tmp_path):
    from tetherdeploy.plotting import plot_law

    fig = plot_law(law)
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert len(labels) == 2 and any("reel" in s for s in labels)  # both curves named
    assert [line.get_label() for line in ax.get_lines()] == labels
    assert np.array_equal(ax.get_lines()[0].get_ydata(), law.programs["length"])
    _png(fig, tmp_path / "law.png")


def test_dynamics_figures_from_a_trajectory(run, no_computing, tmp_path):
    from tetherdeploy.plotting import plot_spin_ripple, plot_trajectory_3d

    traj, summary = run
    no_computing.setattr(type(traj), "summary", _boom)  # the summary given is used
    fig = plot_spin_ripple(traj, summary=summary)
    assert "ripple" in fig.axes[0].get_title()
    assert all(t is fig._suptitle for t in fig.texts)  # no footer on the x label
    _png(fig, tmp_path / "spin.png")
    fig = plot_trajectory_3d(traj)
    assert fig.axes[0].name == "3d"
    x = fig.axes[0].get_lines()[0].get_data_3d()[0]
    assert np.allclose(x, 0.5 * traj.variables["x"][traj.deployment])  # equal masses
    _png(fig, tmp_path / "path.png")


def test_region_figures_from_a_region_dataset(region, no_computing, tmp_path):
    from tetherdeploy.plotting import plot_margins_1d, plot_region

    fig = plot_region(region, mark=(70.0, 50.0), caption="baseline")
    _png(fig, tmp_path / "region.png")
    row = region.sel({"deployment.duration": 50.0})
    fig = plot_margins_1d(row, "deployment.turns", mark=70.0)
    _png(fig, tmp_path / "margins.png")


def test_symlog_ticks_leave_the_linear_part_clear():
    from tetherdeploy.plotting._style import symlog_ticks

    ticks = symlog_ticks(3.0, 3e-3)
    assert ticks == [-1.0, -0.1, -0.01, 0.0, 0.01, 0.1, 1.0]  # not +-1e-3, inside 3e-3
    assert len(symlog_ticks(1e5, 1e-2, per_side=3)) <= 2 * 3 + 1
    assert 1e5 in symlog_ticks(1e5, 1e-2, per_side=3)


def _study() -> xr.Dataset:
    """A Monte Carlo study dataset, as MonteCarloResult.to_xarray() writes it."""
    rng = np.random.default_rng(0)
    runs = 40
    keys = {"final_length_error": "m", "final_length_amplitude": "m",
            "pitch_error_at_end": "rad", "spin_rate_mean": "rad/s", "min_tension": "N",
            "max_tension": "N", "slack_events": "1", "min_clearance": "m",
            "reel_tracking_error": "m", "max_roll": "rad"}
    data = {k: (("loop", "run"), rng.normal(size=(2, runs)), {"units": u})
            for k, u in keys.items()}
    status = np.zeros((2, runs), dtype=np.int32)
    status[1, 0] = 3  # one run that did not fly: left out
    data["loop_status"] = (("loop", "run"), status)
    errors = {"spin_rate": "1", "stiffness": "1", "reel_lag": "s", "roll_rate": "rad/s"}
    for k, u in errors.items():
        data["error_" + k] = ("run", rng.normal(size=runs), {"units": u})
    return xr.Dataset(data, coords={"loop": ["open", "closed"], "run": np.arange(runs)},
                      attrs={"runs": runs, "seed": 7})


def test_montecarlo_figures_from_a_dataset(no_computing, tmp_path):
    from tetherdeploy.plotting.montecarlo import histograms, save_figures, scatter

    ds = _study()
    fig = histograms(ds)
    xlabels = [ax.get_xlabel() for ax in fig.axes if ax.get_visible()]
    assert "final length error [mm]" in xlabels and "slack events [count]" in xlabels
    fig = scatter(ds, "reel_lag", "final_length_error")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "reel lag [ms]"
    assert ax.get_ylabel() == "final length error [mm]"  # the histograms' unit
    open_line = ax.get_lines()[0]
    assert np.allclose(open_line.get_ydata(), 1e3 * ds["final_length_error"].values[0])
    assert len(ax.get_lines()[1].get_ydata()) == 39  # the failed run left out
    fig = scatter(ds, "spin_rate", "pitch_error_at_end")
    assert fig.axes[0].get_xlabel() == "initial spin-rate error [%]"
    for s in (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()):
        assert "[1]" not in s and "_" not in s
    paths = save_figures(ds, tmp_path)
    assert [p.name for p in paths] == ["montecarlo_histograms.png", "montecarlo_scatter.png"]


def test_montecarlo_tables_cover_every_sampled_error_and_metric():
    from tetherdeploy.plotting.montecarlo import ERRORS, HISTOGRAMS, METRICS, SCATTERS
    from tetherdeploy.uncertainty import REFERENCE_SET

    sampled = {k.split(".", 1)[1] for k in REFERENCE_SET}
    assert sampled <= set(ERRORS)
    assert set(HISTOGRAMS) <= set(METRICS)
    assert {e for e, _ in SCATTERS} <= set(ERRORS) and {m for _, m in SCATTERS} <= set(METRICS)


def _backend_after_import(env_backend: str | None = None, use: str | None = None) -> str:
    code = ("import matplotlib\n" + (f"matplotlib.use({use!r})\n" if use else "")
            + "import tetherdeploy.plotting\nprint(matplotlib.get_backend().lower())")
    import os

    env = {k: v for k, v in os.environ.items()
           if k not in ("MPLBACKEND", "DISPLAY", "WAYLAND_DISPLAY")}
    if env_backend:
        env["MPLBACKEND"] = env_backend
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip().splitlines()[-1]


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="a display is assumed there")
def test_backend_policy():
    assert _backend_after_import() == "agg"  # headless, nothing chosen: Agg
    assert _backend_after_import(env_backend="svg") == "svg"  # the user's choice is kept
    assert _backend_after_import(use="pdf") == "pdf"


def test_import_tetherdeploy_leaves_matplotlib_alone():
    out = subprocess.run(
        [sys.executable, "-c", "import sys, tetherdeploy; print('matplotlib' in sys.modules)"],
        capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# The data objects of the paper's figures and the report, then their drawing alone


@pytest.fixture(scope="module")
def paper():
    from tetherdeploy.paper_figures import figure_data

    return figure_data(BASE, model="rigid", turns=np.linspace(50, 80, 4), r0=[2.0, 2.9])


def test_paper_data_holds_the_numbers(paper):
    (lo, hi), = paper.band.intervals
    assert abs(lo - 55.08) < 0.01 and abs(hi - 73.62) < 0.01
    assert paper.turns["length"].dims == ("deployment.turns", "time")
    assert np.allclose(paper.r0["final_length"].values, [15.48, 22.45], atol=0.005)
    assert abs(paper.solved.value - 4.1333) < 1e-3
    m_star = BASE.tether.end_mass / 2
    assert np.all(np.abs(paper.torque.torque) <= paper.torque.envelope * (1 + 1e-9))
    assert paper.torque.envelope[0] == pytest.approx(
        1.5 * BASE.orbit.rate**2 * m_star * BASE.deployment.initial_length**2)
    assert [r.number for r in paper.runs] == [12, 13]
    assert all(r.trajectory is not None and not r.missing for r in paper.runs)
    assert paper.comparison["fig12_simulation"]["model"] == "rigid"


def test_paper_figures_drawn_from_their_data(paper, no_computing, tmp_path):
    from tetherdeploy.paper_figures import draw_figures

    for r in paper.runs:
        no_computing.setattr(type(r.trajectory), "summary", _boom)
    paths = draw_figures(paper, tmp_path, formats=("png", "pdf"))
    # Figs. 2-8 twice (surface, map), 9-10 twice, 11, 12, 13; each as PNG and PDF
    assert len(paths) == 2 * (7 * 2 + 2 * 2 + 3) == 42
    assert all(p.stat().st_size > 5_000 for p in paths)


def test_paper_model_error_names_the_parameter(tmp_path):
    from tetherdeploy import ScenarioError
    from tetherdeploy.paper_figures import write_figures

    with pytest.raises(ScenarioError, match=r"^model = 'bogus' is not allowed") as err:
        write_figures(tmp_path, BASE, model="bogus", progress=False)
    assert "--" not in str(err.value)


@pytest.fixture(scope="module")
def report(law, run):
    from tetherdeploy.report import report_data

    return report_data(BASE, law, run[0])


def test_report_data_holds_the_numbers(report, law, run):
    import dataclasses

    assert report.summary["final_length"] == pytest.approx(15.4842, abs=1e-4)
    assert report.summary == {k: float(law.scalars[k]) for k in report.summary}
    assert report.feasible and report.violations == () and report.margin >= 0
    # the closest limit is the nearest permissible edge in parameter space, not the
    # smallest normalised margin (min tension, 0.0172: incomparable normalisations)
    assert "closest limit" not in report.feasibility
    assert "deployment.turns = 73.62 (retrieval), 3.62 turns away" in report.feasibility
    assert "deployment.duration = 47.54 s (retrieval), 2.46 s away" in report.feasibility
    slack = {r.constraint: r for r in report.limits}
    assert slack["min_tension"].unit == "N" and slack["min_tension"].slack == pytest.approx(
        77.588, abs=1e-3)
    assert report.version and report.simulation_rows
    (lo, hi), = report.ranges["deployment.turns"].intervals
    assert abs(lo - 55.08) < 0.01 and abs(hi - 73.62) < 0.01
    assert report.simulation == run[1]
    reg = report.figures.region
    assert reg.attrs["x"] == "deployment.turns" and reg["feasible"].dtype == bool
    assert bool(reg["feasible"].sel({"deployment.turns": 70.0, "deployment.duration": 50.0},
                                    method="nearest"))
    assert set(report.figures.margins) == {"deployment.turns", "deployment.duration"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.title = "changed"


def test_report_rendered_from_its_data(report, run, no_computing):
    from tetherdeploy.report import render_figures, render_html, render_markdown

    no_computing.setattr(type(run[0]), "summary", _boom)
    figs = render_figures(report)
    assert [f.name for f in figs] == ["law", "margins_turns", "margins_duration", "region",
                                      "spin_ripple", "trajectory_3d"]
    page = render_html(report, figs)
    assert "55.08 to 73.62" in page and page.count("data:image/png;base64,") == 6
    md = render_markdown(report, figs, "report_figures")
    assert "## Simulation" in md and "](report_figures/region.png)" in md


@pytest.fixture(scope="module")
def scan():
    return margins(BASE, {"deployment.turns": np.linspace(5, 100, 20)})  # singular ones too


def test_margins_dataset_feeds_the_1d_figure(scan, no_computing):
    from tetherdeploy.plotting import plot_margins_1d

    fig = plot_margins_1d(scan, "deployment.turns", mark=70.0)
    ax = fig.axes[0]
    assert ax.get_yscale() == "symlog"
    retrieval = next(line for line in ax.get_lines() if line.get_label() == "retrieval")
    assert np.array_equal(retrieval.get_ydata(), scan["margin_retrieval"].values,
                          equal_nan=True)
