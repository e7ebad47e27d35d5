"""The plotting package draws from data it is given and computes nothing.

Every test prepares the data first, then makes the computations raise (design, batch
design, sweep, region map, permissible range, simulation, a trajectory's summary) and
draws.
"""

from __future__ import annotations

import re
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
    """Make every computation raise while the test draws.

    Every module is imported before any is patched: one imported while another's
    function is patched (``tetherdeploy.sweeps`` binds ``design_batch`` at import) would
    keep the patch for good.
    """
    import importlib

    for target in COMPUTATIONS:
        importlib.import_module(target.rpartition(".")[0])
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


# What a reader sees: one unit style, legends off the data, equal 3-D axes, the limits


#: A unit at the end of a label in another style than " [unit]" (", mm", "(m)", " m").
_OTHER_UNIT_STYLE = re.compile(
    r"(,|\(|\s)\s*(mm|m|ms|s|N|kg|rad|rad/s|m/s|%|J|Hz)\)?$")


def _labels(fig) -> list[str]:
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel()]
        if ax.name == "3d":
            out.append(ax.get_zlabel())
    return [s for s in out if s]


def _check_unit_style(fig) -> int:
    """Every axis label ends with ``[unit]`` or is unitless (no bracket, no unit in
    another style); returns how many labels were checked."""
    labels = _labels(fig)
    for s in labels:
        if re.search(r"\[[^\]]+\]$", s):
            assert s.count("[") == 1, s  # one unit, at the end
            continue
        assert "[" not in s and "]" not in s, s
        assert not _OTHER_UNIT_STYLE.search(s), s
    return len(labels)


def _fake_bead_run():
    """A trajectory-like object with the fields plot_cable_shape reads (3 nodes)."""
    from types import SimpleNamespace

    t = np.linspace(0.0, 10.0, 11)
    n = 3
    states = {}
    for j in range(n):
        for a, v in zip("xyz", (float(j), 0.01 * j * (2 - j), 0.002 * j), strict=True):
            states[f"{a}{j}"] = np.full_like(t, v)
    for j in range(n):
        for a in "xyz":
            states[f"v{a}{j}"] = np.zeros_like(t)
    scenario = BASE.with_overrides({"tether.linear_density": 0.01, "tether.segments": 2})
    return SimpleNamespace(states=states, time=t, scenario=scenario,
                           variables={"active_nodes": np.full(t.size, n)})


def _pareto_dataset() -> xr.Dataset:
    a = np.linspace(10.0, 20.0, 5)
    return xr.Dataset(
        {"final_length": ("point", a, {"long_name": "final length", "units": "m"}),
         "max_reel_speed": ("point", 0.1 * a, {"long_name": "peak reel speed",
                                               "units": "m/s"}),
         "deployment.turns": ("point", np.linspace(50, 80, 5)),
         "binding_first": ("point", ["none", "none", "retrieval", "retrieval", "none"])},
        attrs={"objectives": "final_length,max_reel_speed", "senses": "max,min",
               "varied": "deployment.turns", "bounds": "deployment.turns=50:80"})


def test_every_axis_label_in_one_unit_style(law, run, region, scan, paper, no_computing):
    from tetherdeploy.plotting import (
        histograms,
        plot_law,
        plot_margins_1d,
        plot_region,
        plot_spin_ripple,
        plot_trajectory_3d,
        scatter,
    )
    from tetherdeploy.plotting import paper as draw
    from tetherdeploy.plotting.beads import plot_cable_shape
    from tetherdeploy.plotting.pareto import plot_pareto

    traj, summary = run
    figures = [
        plot_law(law), plot_margins_1d(scan, "deployment.turns", mark=70.0),
        plot_region(region, mark=(70.0, 50.0)), plot_spin_ripple(traj, summary=summary),
        plot_trajectory_3d(traj), histograms(_study()),
        scatter(_study(), "reel_lag", "final_length_error"), plot_pareto(_pareto_dataset()),
        plot_cable_shape(_fake_bead_run(), times=[0.0, 10.0]),
        draw.plot_turns_surface(paper.turns, "length"),
        draw.plot_turns_map(paper.turns, "length_rate"),
        draw.plot_r0_programs(paper.r0, "length"), draw.plot_r0_surface(paper.r0, "length"),
        draw.plot_gravity_torque(paper.torque),
    ]
    checked = [_check_unit_style(f) for f in figures]
    assert all(n >= 1 for n in checked), checked
    # the unit moved out of the old styles
    shape = figures[8]
    assert shape.axes[0].get_ylabel() == "in-plane deflection [mm]"
    assert figures[7].axes[0].get_xlabel() == "final length (maximised) [m]"


def test_unit_style_check_catches_the_other_styles():
    from tetherdeploy.plotting import plt

    for bad in ("in-plane deflection, mm", "length (m)", "time t [s] (maximised)",
                "tension T [N] [kN]"):
        fig = plt.figure()
        fig.add_subplot().set_ylabel(bad)
        with pytest.raises(AssertionError):
            _check_unit_style(fig)


def test_margins_legend_outside_the_data(scan, no_computing):
    from tetherdeploy.plotting import plot_margins_1d

    fig = plot_margins_1d(scan, "deployment.turns", mark=70.0)
    fig.canvas.draw()
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    box, leg = ax.get_window_extent(renderer), ax.get_legend().get_window_extent(renderer)
    assert leg.x0 >= box.x1  # right of the axes: on no curve
    assert not box.overlaps(leg)
    assert leg.x1 <= fig.bbox.x1 + 1  # and on the figure


def test_trajectory_3d_axes_equal(run, no_computing):
    from tetherdeploy.plotting import plot_trajectory_3d

    traj, _ = run
    fig = plot_trajectory_3d(traj)
    ax = fig.axes[0]
    spans = np.array([np.diff(ax.get_xlim3d())[0], np.diff(ax.get_ylim3d())[0],
                      np.diff(ax.get_zlim3d())[0]])
    box = np.asarray(ax.get_box_aspect(), dtype=float)
    # one metre as long on every axis: the box in the ratio of the spans
    assert np.allclose(box / box.max(), spans / spans.max(), rtol=1e-9)
    x, y, z = ax.get_lines()[0].get_data_3d()
    for (lo, hi), d in zip((ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()), (x, y, z),
                           strict=True):
        assert lo <= np.nanmin(d) and np.nanmax(d) <= hi  # the path inside
    # x and y spans alike for a spiral about the centre of mass (not stretched apart)
    assert 0.5 < spans[0] / spans[1] < 2.0


def test_equal_spans_keep_a_visible_depth():
    from tetherdeploy.plotting.dynamics import equal_spans

    (x0, x1), (y0, y1), (z0, z1) = equal_spans([-2.0, 2.0], [-1.0, 1.0], [0.0, 0.0])
    assert x1 - x0 == pytest.approx(4.4) and y1 - y0 == pytest.approx(2.2)
    assert z1 - z0 == pytest.approx(0.15 * 4.4) and z0 == pytest.approx(-(z1))


def test_law_figure_draws_the_limits(law):
    from tetherdeploy.plotting import plot_law

    # limits near the curves are drawn as labelled lines at their values
    s = BASE.with_overrides({"limits.max_tension": 4600.0, "limits.max_reel_speed": 1.0,
                             "limits.min_tension": 20.0})
    fig = plot_law(design(s))
    rate, tension = fig.axes[1], fig.axes[3]

    def lines(ax):
        return {line.get_label(): line.get_ydata() for line in ax.get_lines()}

    drawn = lines(tension)
    assert np.all(np.asarray(drawn["limits.max_tension = 4600 N"]) == 4600.0)
    assert np.all(np.asarray(drawn["limits.min_tension = 20 N"]) == 20.0)
    assert np.all(np.asarray(lines(rate)["limits.max_reel_speed = 1 m/s"]) == 1.0)
    lo, hi = tension.get_ylim()
    assert lo < 20.0 and 4600.0 < hi  # on the axis
    words = [t.get_text() for t in tension.texts]  # each line labelled on the panel
    assert "limits.max_tension = 4600 N" in words and "limits.min_tension = 20 N" in words
    assert "limits.max_reel_speed = 1 m/s" in [t.get_text() for t in rate.texts]
    # the strain limit, T = 0.05 EF = 13000 N, far above 4500 N: named, off the axis
    assert tension.get_title(loc="right") == "strain limit 5 % (T = 13000 N), above the axis"
    assert hi < 13000.0
    # the defaults: no tension or reel speed limit (inf), no line; the cable stays taut
    fig = plot_law(law)
    assert [k for k in lines(fig.axes[3]) if k.startswith("limits.")] == [
        "limits.min_tension = 0 N"]
    assert not [k for k in lines(fig.axes[1]) if k.startswith("limits.")]


def test_region_labels_the_feasible_band_feasible(region, no_computing):
    from tetherdeploy.plotting import plot_region
    from tetherdeploy.plotting.region import FEASIBLE_WORDS

    fig = plot_region(region, mark=(70.0, 50.0))
    ax = fig.axes[0]
    words = [t.get_text() for t in ax.get_legend().get_texts()]
    assert words[0] == FEASIBLE_WORDS
    label, = [t for t in ax.texts if t.get_text() == "feasible"]
    x, y = label.xy
    assert bool(region["feasible"].sel({"deployment.turns": x, "deployment.duration": y},
                                       method="nearest"))
    # the star's own cell is coloured as feasible, not as the limit nearest to it
    from matplotlib.colors import to_rgba

    from tetherdeploy.plotting.region import FEASIBLE_COLOUR

    rgba = ax.get_images()[0].get_array()
    xs, ys = region["deployment.turns"].values, region["deployment.duration"].values
    i, j = int(np.argmin(abs(ys - 50.0))), int(np.argmin(abs(xs - 70.0)))
    assert np.allclose(rgba[i, j, :3], to_rgba(FEASIBLE_COLOUR)[:3])
