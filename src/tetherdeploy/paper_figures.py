"""The figures of the paper (Figs. 2 to 13), drawn from this project's computations.

Figs. 2-8 are the programs over the number of turns ``n`` in [45, 90]: each as the
paper draws it (a 3-D surface over ``(t, n)``) and as a readable 2-D colour map with
the permissible band of ``n`` marked (from :func:`~tetherdeploy.permissible_ranges`)
beside the paper's (60, 80). Figs. 9-10 are ``L(t)`` and ``L'(t)`` over
``r0 = L0 / 2`` in [2.0, 2.9] m, Fig. 11 the gravitational torque, Fig. 12 the spin
rate after deployment and Fig. 13 the 3-D path of the upper body (both from the
simulation). :func:`write_figures` writes them all with the numbers the paper reports
set beside ours.

This module computes: :func:`figure_data` designs, sweeps, solves and simulates into a
:class:`PaperFigureData`; :func:`draw_figures` hands it to
:mod:`tetherdeploy.plotting.paper`, which draws and computes nothing.

References
----------
Wang & Zakrzhevskyi, Figs. 2-13; the README, "The paper's numbers, reproduced".
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.progress import ProgressCallback, ProgressStage, progress_callback
from tetherdeploy.scenario import Scenario

#: Figs. 2-8: paper figure number -> (program name, axis label with unit).
TURNS_FIGURES = {
    2: ("length", "length L [m]"),
    3: ("length_rate", "length rate L' [m/s]"),
    4: ("pitch", "pitch θ [rad]"),
    5: ("spin_rate", "spin rate θ' [rad/s]"),
    6: ("spin_accel", "spin acceleration θ'' [rad/s²]"),
    7: ("tension", "tension T [N]"),
    8: ("elongation", "elongation ΔL [m]"),
}

#: Figs. 9-10: programs over ``r0``.
R0_FIGURES = {9: ("length", "length L [m]"), 10: ("length_rate", "length rate L' [m/s]")}

#: What the paper reports, for the comparison table (read with the errata of the README).
PAPER = {
    "turns_band": (60.0, 80.0),
    "r0_final_lengths": (15.48, 22.45),
    "initial_length_for_16_m": 4.1304,
    "tension_ripple": 2e-4,
}

#: Turns of Figs. 2-8 and ``r0`` values of Figs. 9-10 (the paper's ranges).
TURNS = np.linspace(45.0, 90.0, 46)
R0 = np.linspace(2.0, 2.9, 10)


def turns_study(scenario: Scenario | None = None, turns: Sequence[float] = TURNS, *,
                executor=None, time_samples: int = 401, progress: bool = False):
    """Return the sweep of Figs. 2-8: every program over ``turns`` (xarray Dataset)."""
    from tetherdeploy.sweeps import sweep

    return sweep(scenario or Scenario.default(), {"deployment.turns": list(turns)},
                 executor=executor, time_samples=time_samples, progress=progress,
                 desc="Figs. 2-8")


def r0_study(scenario: Scenario | None = None, r0: Sequence[float] = R0, *, executor=None,
             time_samples: int = 401, progress: bool = False):
    """Return the sweep of Figs. 9-10 over ``r0 = L0 / 2`` (m), with an ``r0`` coordinate."""
    from tetherdeploy.sweeps import sweep

    L0 = [2.0 * float(r) for r in r0]
    ds = sweep(scenario or Scenario.default(), {"deployment.initial_length": L0},
               executor=executor, time_samples=time_samples, progress=progress,
               desc="Figs. 9-10")
    return ds.assign_coords(r0=("deployment.initial_length", np.asarray(r0, float),
                                {"units": "m", "long_name": "initial half-length r0"}))


@dataclass(frozen=True)
class GravityTorque:
    """The data of Fig. 11: the gravitational torque and its envelope.

    Attributes
    ----------
    t : ndarray
        s.
    torque : ndarray
        ``M = -3 omega^2 m* L^2 sin theta cos theta``, N m (``mu / r(t)^3`` for
        ``omega^2`` in an elliptic orbit).
    envelope : ndarray
        ``1.5 omega^2 m* L^2``, the amplitude at every instant, N m (likewise).
    scenario : Scenario
    """

    t: np.ndarray
    torque: np.ndarray
    envelope: np.ndarray
    scenario: Scenario


def gravity_torque(design) -> GravityTorque:
    """Return the data of Fig. 11 from a design (best sampled finely)."""
    s = design.scenario
    m_star = s.tether.end_mass / 2.0
    o = s.orbit
    if o.eccentricity == 0.0:
        gradient = o.rate**2
    else:  # the gradient at the distance of the day, as the torque program has it
        from tetherdeploy.core.orbit_motion import orbit_state

        gradient = orbit_state(design.t, semi_major_axis=o.radius, eccentricity=o.eccentricity,
                               mu=o.mu, true_anomaly=o.true_anomaly).gradient
    envelope = 1.5 * gradient * m_star * design.programs["length"] ** 2
    return GravityTorque(t=design.t, torque=design.programs["gravity_torque"],
                         envelope=envelope, scenario=s)


def simulation_for_figures(scenario: Scenario, *, model: str = "elastic",
                           t_end: float | None = None):
    """Simulate ``scenario`` for Figs. 12-13, or return ``(None, reason)``.

    Returns
    -------
    (Trajectory or None, str)
        The run (deployment, then ``t_end - T_F`` seconds with the reel stopped) and an
        empty reason, or None and why there is no run.
    """
    from tetherdeploy.simulation import simulate

    try:
        return simulate(scenario, model=model, t_end=t_end, samples="fine"), ""
    except Exception as exc:  # noqa: BLE001 - a figure that cannot be drawn is reported
        return None, f"the {model} simulation failed: {type(exc).__name__}: {exc}"


@dataclass
class FigureSet:
    """What :func:`write_figures` wrote.

    Attributes
    ----------
    paths : list of Path
        Every file written (PNG and PDF of each figure, the comparison files).
    comparison : dict
        This project's numbers beside the paper's (``comparison.json``).
    missing : dict of int to str
        Figures that could not be drawn, with the reason.
    """

    paths: list = field(default_factory=list)
    comparison: dict = field(default_factory=dict)
    missing: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SimulatedRun:
    """The data of Fig. 12 or Fig. 13: a simulated run, or why there is none.

    Attributes
    ----------
    number : int
        12 or 13.
    stem : str
        File name without extension.
    what : str
        Title of the figure.
    scenario : Scenario
        The scenario flown.
    trajectory : Trajectory or None
    summary : dict or None
        ``trajectory.summary()``.
    missing : str
        Why there is no run (empty when there is).
    """

    number: int
    stem: str
    what: str
    scenario: Scenario
    trajectory: Any = None
    summary: dict | None = None
    missing: str = ""


@dataclass(frozen=True)
class PaperFigureData:
    """Everything Figs. 2-13 draw, computed once (:func:`figure_data`).

    Attributes
    ----------
    scenario : Scenario
        The baseline.
    turns : xarray.Dataset
        The sweep of Figs. 2-8 over ``deployment.turns`` (:func:`turns_study`).
    band : RangeResult
        The permissible range of the turns over the sweep's span.
    r0 : xarray.Dataset
        The sweep of Figs. 9-10 over ``r0`` (:func:`r0_study`).
    torque : GravityTorque
        Fig. 11.
    solved : SolveResult
        The initial length giving a 16 m final length (Fig. 13).
    runs : tuple of SimulatedRun
        Figs. 12 and 13.
    comparison : dict
        This project's numbers beside the paper's (``comparison.json``).
    """

    scenario: Scenario
    turns: Any
    band: Any
    r0: Any
    torque: GravityTorque
    solved: Any
    runs: tuple
    comparison: dict


def _check_model(model: str) -> None:
    from tetherdeploy.errors import ScenarioError
    from tetherdeploy.simulation import MODELS

    if not isinstance(model, str) or model not in MODELS:
        raise ScenarioError(
            f"model = {model!r} is not allowed: expected one of {', '.join(MODELS)}")


def figure_data(
    scenario: Scenario | None = None,
    *,
    executor=None,
    model: str = "elastic",
    turns: Sequence[float] = TURNS,
    r0: Sequence[float] = R0,
    progress: ProgressCallback | bool | None = None,
) -> PaperFigureData:
    """Compute the data of Figs. 2-13: the sweeps, the designs, the solve, the runs.

    Parameters are those of :func:`write_figures`.

    Returns
    -------
    PaperFigureData

    Raises
    ------
    ScenarioError
        When ``model`` is not a dynamics model.
    """
    from tetherdeploy.feedforward import design
    from tetherdeploy.inverse_design import solve_for
    from tetherdeploy.permissible import permissible_ranges

    _check_model(model)
    scenario = scenario or Scenario.default()
    bar = ProgressStage(progress, "figures' data", 6, "step")
    band = permissible_ranges(scenario, "deployment.turns", min(turns), max(turns))
    turns_ds = turns_study(scenario, turns, executor=executor)
    bar.advance()
    r0_ds = r0_study(scenario, r0, executor=executor)
    bar.advance()
    fine = design(scenario, samples=20001)
    torque = gravity_torque(fine)
    bar.advance()
    solved = solve_for(scenario, "deployment.initial_length", "final_length", 16.0)
    comparison = _comparison(scenario, band, r0_ds, fine, solved)
    bar.advance()
    runs = []
    # Fig. 12: the paper's baseline after deployment; Fig. 13: the 16 m deployment.
    for number, scn, stem, what in (
        (12, scenario, "fig12_spin_ripple", "spin rate after deployment"),
        (13, solved.scenario, "fig13_trajectory_3d",
         f"trajectory of the upper body, L0 = {solved.value:.4f} m for L_F = 16 m"),
    ):
        traj, why = simulation_for_figures(scn, model=model)
        summary = traj.summary() if traj is not None else None
        runs.append(SimulatedRun(number, stem, what, scn, traj, summary, why))
        if summary is not None:
            comparison[f"fig{number}_simulation"] = _simulation_comparison(summary)
        bar.advance()
    comparison["missing_figures"] = {str(r.number): r.missing for r in runs if r.missing}
    comparison["paper"] = {k: list(v) if isinstance(v, tuple) else v for k, v in PAPER.items()}
    return PaperFigureData(scenario=scenario, turns=turns_ds, band=band, r0=r0_ds,
                           torque=torque, solved=solved, runs=tuple(runs),
                           comparison=comparison)


def _save(fig, out: Path, stem: str, formats: Sequence[str], paths: list) -> None:
    from tetherdeploy.output_files import save_figure
    from tetherdeploy.plotting import plt

    for ext in formats:
        path = out / f"{stem}.{ext}"
        save_figure(fig, path, dpi=130)
        paths.append(path)
    plt.close(fig)


def draw_figures(data: PaperFigureData, out_dir: str | Path,
                 formats: Sequence[str] = ("png", "pdf"), *,
                 progress: ProgressCallback | bool | None = None) -> list[Path]:
    """Draw every figure of ``data`` into ``out_dir``; return the files written.

    Computes nothing: :mod:`tetherdeploy.plotting.paper` draws the data as it is;
    `progress` gets the figures drawn (stage ``"figures"``).
    """
    from tetherdeploy.plotting import paper as draw

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    bar = ProgressStage(progress, "figures", len(TURNS_FIGURES) + len(R0_FIGURES) + 1
                        + len(data.runs), "figure")
    for number, (program, label) in TURNS_FIGURES.items():
        stem = f"fig{number:02d}_{program}"
        _save(draw.plot_turns_surface(data.turns, program, label=label, number=number), out,
              stem + "_surface", formats, paths)
        _save(draw.plot_turns_map(data.turns, program, band=data.band.intervals,
                                  paper_band=PAPER["turns_band"], label=label, number=number),
              out, stem + "_map", formats, paths)
        bar.advance()
    for number, (program, _) in R0_FIGURES.items():
        stem = f"fig{number:02d}_r0_{program}"
        _save(draw.plot_r0_programs(data.r0, program, number=number), out, stem, formats,
              paths)
        _save(draw.plot_r0_surface(data.r0, program, number=number), out, stem + "_surface",
              formats, paths)
        bar.advance()
    _save(draw.plot_gravity_torque(data.torque), out, "fig11_gravity_torque", formats, paths)
    bar.advance()
    for run in data.runs:
        if run.trajectory is not None:
            if run.number == 12:
                fig = draw.plot_spin_ripple_figure(run.trajectory, run.summary,
                                                   number=run.number)
            else:
                fig = draw.plot_path_figure(run.trajectory, number=run.number, what=run.what)
            _save(fig, out, run.stem, formats, paths)
        bar.advance()
    return paths


def write_figures(
    out_dir: str | Path,
    scenario: Scenario | None = None,
    *,
    executor=None,
    formats: Sequence[str] = ("png", "pdf"),
    model: str = "elastic",
    turns: Sequence[float] = TURNS,
    r0: Sequence[float] = R0,
    progress: ProgressCallback | bool | None = None,
) -> FigureSet:
    """Write Figs. 2-13 of the paper and ``comparison.json`` / ``comparison.md``.

    Computes the figures' data (:func:`figure_data`), then draws it
    (:func:`draw_figures`).

    Parameters
    ----------
    out_dir : str or path
        Folder (created if needed).
    scenario : Scenario, optional
        The baseline (default: the paper's). Figs. 2-8 vary its turns, Figs. 9-10 its
        initial length; Fig. 13 uses the initial length giving a 16 m final length.
    executor : Executor, optional
        For the sweeps; default serial.
    formats : sequence of str
        File types (matplotlib names).
    model : str
        Dynamics model of Figs. 12-13 (a key of :data:`tetherdeploy.simulation.MODELS`).
    turns : sequence of float
        Turns of Figs. 2-8 (default the paper's 45 to 90, step 1).
    r0 : sequence of float
        Initial half-lengths of Figs. 9-10, m (default 2.0 to 2.9, step 0.1).
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` of the steps of
        the data (stage ``"figures' data"``) and of the figures drawn (``"figures"``);
        True: the command line's :class:`~tetherdeploy.progress.ProgressReporter`.
        Default none.

    Returns
    -------
    FigureSet

    Raises
    ------
    ScenarioError
        When ``model`` is not a dynamics model (the message names ``model``).
    """
    from tetherdeploy.feedforward import refuse_baseline

    if scenario is not None:  # the paper's figures are of its law: law.kind = "paper"
        refuse_baseline(scenario)
    progress = progress_callback(progress)
    data = figure_data(scenario, executor=executor, model=model, turns=turns, r0=r0,
                       progress=progress)
    out = Path(out_dir)
    res = FigureSet(comparison=data.comparison,
                    missing={r.number: r.missing for r in data.runs if r.missing})
    res.paths += draw_figures(data, out, formats, progress=progress)
    from tetherdeploy.output_files import write_text

    write_text(out / "comparison.json", json.dumps(  # strict JSON: inf, nan as "inf", "nan"
        json.loads(json.dumps(data.comparison, default=float),
                   parse_constant=lambda c: str(float(c))), indent=2, allow_nan=False))
    write_text(out / "comparison.md", comparison_markdown(data.comparison))
    res.paths += [out / "comparison.json", out / "comparison.md"]
    return res


def _comparison(scenario, band, r0, fine, solved) -> dict:
    """Return this project's figures' numbers beside the paper's."""
    from tetherdeploy.feedforward import design

    # The paper's band edges, whether or not they are on the grid of the figures.
    at = {n: design(scenario.with_overrides({"deployment.turns": n})).scalars
          for n in PAPER["turns_band"]}
    lf = r0["final_length"].values
    amp = float(np.max(np.abs(fine.programs["gravity_torque"])))
    return {
        "scenario": scenario.flat(),
        "turns_band": {
            "this_project": [[float(a), float(b)] for a, b in band.intervals],
            "binding_at_edges": [c for _, c in band.edges],
            "paper": list(PAPER["turns_band"]),
            "retrieval_length_at_60_turns_m": at[60.0]["retrieval_length"],
            "retrieval_length_at_80_turns_m": at[80.0]["retrieval_length"],
            "overshoot_at_60_turns_m": at[60.0]["overshoot"],
            "retrieval_tolerance_m": scenario.limits.retrieval_tolerance,
        },
        "r0_final_lengths_m": {
            "this_project": [float(lf[0]), float(lf[-1])],
            "paper": list(PAPER["r0_final_lengths"]),
            "r0_m": [float(r0["r0"].values[0]), float(r0["r0"].values[-1])],
            "all": [float(v) for v in lf],
        },
        "initial_length_for_16_m": {
            "this_project_m": solved.value,
            "linear_interpolation_fig9_m": float(np.interp(16.0, lf, 2 * r0["r0"].values)),
            "paper_m": PAPER["initial_length_for_16_m"],
        },
        "initial_tension_N": fine.scalars["initial_tension"],
        "max_elongation_m": fine.scalars["max_elongation"],
        "max_gravity_torque_N_m": amp,
    }


def _simulation_comparison(summary: dict) -> dict:
    """Return the numbers of a simulation the paper reports (SI units)."""
    keep = ("model", "final_length_mean", "final_length_amplitude", "spin_rate_mean",
            "spin_rate_ripple", "spin_ripple_frequency", "tension_ripple", "follows_design")
    return {k: summary[k] for k in keep if k in summary}


def comparison_markdown(c: dict) -> str:
    """Return the comparison table of :func:`write_figures` as Markdown."""
    band = c["turns_band"]
    ours = ", ".join(f"({a:.2f}, {b:.2f})" for a, b in band["this_project"]) or "none"
    r0 = c["r0_final_lengths_m"]
    l16 = c["initial_length_for_16_m"]
    rows = [
        ("permissible band of turns (Figs. 2-8)", ours, "(60, 80)"),
        ("cable to retrieve at n = 60 / 80",
         f"{band['retrieval_length_at_60_turns_m']:.3g} m / "
         f"{band['retrieval_length_at_80_turns_m']:.3g} m", "none (read off the figures)"),
        ("final length, r0 = 2.0 -> 2.9 m (Fig. 9)",
         f"{r0['this_project'][0]:.2f} -> {r0['this_project'][1]:.2f} m", "15.48 -> 22.45 m"),
        ("L0 for L_F = 16 m", f"{l16['this_project_m']:.4f} m "
         f"(interpolating Fig. 9: {l16['linear_interpolation_fig9_m']:.4f} m)", "4.1304 m"),
        ("initial tension", f"{c['initial_tension_N']:.0f} N", "~4500 N (implied)"),
        ("maximum elongation (Fig. 8)", f"{100 * c['max_elongation_m']:.1f} cm",
         "several centimetres"),
        ("maximum gravitational torque (Fig. 11)", f"{c['max_gravity_torque_N_m']:.3g} N m",
         "insignificant"),
    ]
    sim = c.get("fig12_simulation")
    if sim:
        rows.append(("spin-rate ripple after deployment (Fig. 12)",
                     f"+-{sim['spin_rate_ripple']:.3g} rad/s at "
                     f"{sim['spin_ripple_frequency']:.4g} rad/s", "at twice the spin rate"))
        rows.append(("tension ripple after deployment",
                     f"+-{sim['tension_ripple']:.2g} N", "about 0.0002 N"))
    sim = c.get("fig13_simulation")
    if sim:
        rows.append(("final length of the 16 m deployment (Fig. 13)",
                     f"{sim['final_length_mean']:.4f} m ({sim['model']} model)", "16 m"))
    lines = ["| quantity | this project | paper |", "| --- | --- | --- |"]
    lines += [f"| {a} | {b} | {p} |" for a, b, p in rows]
    for k, v in c.get("missing_figures", {}).items():
        lines.append(f"\nFig. {k} not drawn: {v}")
    return "\n".join(lines) + "\n"
