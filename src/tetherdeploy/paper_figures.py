"""The figures of the paper (Figs. 2 to 13), drawn from this project's computations.

Figs. 2-8 are the programs over the number of turns ``n`` in [45, 90]: each as the
paper draws it (a 3-D surface over ``(t, n)``) and as a readable 2-D colour map with
the permissible band of ``n`` marked (from :func:`~tetherdeploy.permissible_ranges`)
beside the paper's (60, 80). Figs. 9-10 are ``L(t)`` and ``L'(t)`` over
``r0 = L0 / 2`` in [2.0, 2.9] m, Fig. 11 the gravitational torque, Fig. 12 the spin
rate after deployment and Fig. 13 the 3-D path of the upper body (both from the
simulation). :func:`write_figures` writes them all with the numbers the paper reports
set beside ours.

References
----------
Wang & Zakrzhevskyi, Figs. 2-13; SPEC.md, "What the paper reports".
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tetherdeploy.plotting import _caption, plt
from tetherdeploy.scenario import Scenario

#: Figs. 2-8: program name, axis label with unit, paper figure number.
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

#: What the paper reports, for the comparison table (SPEC.md).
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


def _figure_3d(ax):
    if ax is None:
        fig = plt.figure(figsize=(8, 6), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    return ax.figure, ax


def _figure_2d(ax, size=(8, 5)):
    if ax is None:
        fig, ax = plt.subplots(figsize=size, layout="constrained")
    return ax.figure, ax


def _scenario_of(ds) -> Scenario:
    from tetherdeploy.scenario import tomllib

    return Scenario.from_dict(tomllib.loads(ds.attrs["scenario"]))


def _time_turns(ds, program: str):
    t = ds["time"].values
    n = ds["deployment.turns"].values
    return t, n, ds[program].values


def plot_turns_surface(ds, program: str, ax=None, *, label: str | None = None,
                       number: int | None = None):
    """Draw one program as a 3-D surface over time and turns, as the paper does.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`turns_study`.
    program : str
        A program of :data:`~tetherdeploy.core.deployment_law.PROGRAM_UNITS`.
    ax : mpl_toolkits.mplot3d.Axes3D, optional
    label : str, optional
        Axis label with unit (default from :data:`TURNS_FIGURES`).
    number : int, optional
        The paper's figure number, for the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure_3d(ax)
    t, n, z = _time_turns(ds, program)
    label = label or _program_label(program)
    tt, nn = np.meshgrid(t, n)
    ax.plot_surface(tt, nn, z, cmap="viridis", rcount=len(n), ccount=min(len(t), 120),
                    linewidth=0.1, edgecolor="k", alpha=0.95)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("turns n_rot")
    ax.set_zlabel(label)
    ax.view_init(elev=28, azim=-125)
    _title(fig, number, f"{label.split(' [')[0]} over time and turns (surface)",
           _scenario_of(ds))
    return fig


def plot_turns_map(ds, program: str, ax=None, *, band: Sequence[tuple[float, float]] = (),
                   label: str | None = None, number: int | None = None):
    """Draw one program as a colour map over time and turns, the permissible band marked.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`turns_study`.
    program : str
    ax : matplotlib.axes.Axes, optional
    band : sequence of (float, float)
        Feasible intervals of ``n`` (this project's), drawn as solid lines; the
        paper's (60, 80) is drawn dotted.
    label : str, optional
    number : int, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure_2d(ax)
    t, n, z = _time_turns(ds, program)
    label = label or _program_label(program)
    cmap, norm = "viridis", None
    signed = program in ("length_rate", "spin_accel")
    if signed:
        import matplotlib.colors as mcolors

        # A sign change means retrieval (L' < 0) or spin-up (theta'' > 0); the retrieval
        # at many turns is small, so a symmetric log scale keeps it visible.
        lim = float(np.nanmax(np.abs(z)))
        cmap, norm = "RdBu_r", mcolors.SymLogNorm(1e-3 * lim, vmin=-lim, vmax=lim)
    mesh = ax.pcolormesh(t, n, z, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    fig.colorbar(mesh, ax=ax, label=label)
    if signed:
        # Both ends are zero by design: contour the interior only.
        inner = slice(1, -1)
        cs = ax.contour(t[inner], n, z[:, inner], levels=[0.0], colors="k", linewidths=0.8)
        ax.clabel(cs, fmt={0.0: "0"}, fontsize=7)
    for i, (lo, hi) in enumerate(band):
        for v in (lo, hi):
            ax.axhline(v, color="w", lw=2.2)
            ax.axhline(v, color="k", lw=1.0,
                       label="permissible band (this project)" if i == 0 and v == lo else None)
            ax.annotate(f"n = {v:.2f}", (1.0, v), xycoords=("axes fraction", "data"),
                        xytext=(-4, 2), textcoords="offset points", ha="right",
                        va="bottom", fontsize=7, color="k",
                        bbox={"fc": "w", "ec": "none", "alpha": 0.7, "pad": 0.5})
    for v in PAPER["turns_band"]:
        ax.axhline(v, color="m", lw=1.2, ls=":",
                   label="band the paper names (60, 80)" if v == PAPER["turns_band"][0] else None)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("turns n_rot")
    if band or PAPER["turns_band"]:
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    _title(fig, number, f"{label.split(' [')[0]} over time and turns (map)", _scenario_of(ds))
    return fig


def _program_label(program: str) -> str:
    for name, label in (*TURNS_FIGURES.values(), ("gravity_torque", "torque M [N m]")):
        if name == program:
            return label
    from tetherdeploy.core.deployment_law import PROGRAM_UNITS

    return f"{program} [{PROGRAM_UNITS[program]}]"


def _title(fig, number: int | None, what: str, scenario: Scenario) -> None:
    head = f"Fig. {number}: {what}" if number else what
    fig.suptitle(f"{head}\nscenario: {_caption(scenario)}", fontsize=9)


def plot_r0_programs(ds, program: str, ax=None, *, number: int | None = None):
    """Draw ``L(t)`` or ``L'(t)`` for every ``r0`` of :func:`r0_study`, one line each."""
    fig, ax = _figure_2d(ax)
    t = ds["time"].values
    r0 = ds["r0"].values
    colours = plt.get_cmap("plasma")(np.linspace(0.0, 0.85, len(r0)))
    for i, r in enumerate(r0):
        ax.plot(t, ds[program].values[i], color=colours[i], lw=1.2, label=f"r0 = {r:.1f} m")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(_program_label(program))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    _title(fig, number, f"{_program_label(program).split(' [')[0]} over r0 = L0/2",
           _scenario_of(ds))
    return fig


def plot_r0_surface(ds, program: str, ax=None, *, number: int | None = None):
    """Draw ``L(t)`` or ``L'(t)`` over time and ``r0`` as a 3-D surface."""
    fig, ax = _figure_3d(ax)
    t, r0 = ds["time"].values, ds["r0"].values
    tt, rr = np.meshgrid(t, r0)
    ax.plot_surface(tt, rr, ds[program].values, cmap="plasma", rcount=len(r0),
                    ccount=min(len(t), 120), linewidth=0.1, edgecolor="k")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("r0 = L0/2 [m]")
    ax.set_zlabel(_program_label(program))
    ax.view_init(elev=25, azim=-125)
    _title(fig, number, f"{_program_label(program).split(' [')[0]} over time and r0",
           _scenario_of(ds))
    return fig


def plot_gravity_torque(design, ax=None, *, number: int | None = 11):
    """Draw the gravitational torque on the tether during deployment (Fig. 11).

    Parameters
    ----------
    design : Design
        Best sampled finely (the torque oscillates at twice the spin).
    ax : matplotlib.axes.Axes, optional
    number : int, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure_2d(ax, size=(9, 4.5))
    t, M = design.t, design.programs["gravity_torque"]
    ax.plot(t, M, lw=0.5, color="tab:blue", label="M(t)")
    # Envelope = -3 omega^2 m* L^2 / 2: what the amplitude would be at every instant.
    omega = design.scenario.orbit.rate
    amp = 1.5 * omega**2 * design.scenario.tether.end_mass / 2.0 * design.programs["length"]**2
    ax.plot(t, amp, color="k", lw=1.0, ls="--", label="envelope 1.5 ω² m* L²")
    ax.plot(t, -amp, color="k", lw=1.0, ls="--")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("gravitational torque M [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    _title(fig, number, "gravitational torque during deployment", design.scenario)
    return fig


def simulation_for_figures(scenario: Scenario, *, model: str = "elastic",
                           t_end: float | None = None):
    """Simulate ``scenario`` for Figs. 12-13, or return ``(None, reason)``.

    Returns
    -------
    (Trajectory or None, str)
        The run (deployment, then ``t_end - T_F`` seconds with the reel stopped) and an
        empty reason, or None and why there is no run.
    """
    try:
        from tetherdeploy.simulation import simulate
    except ImportError as exc:
        return None, f"tetherdeploy.simulation is not available ({exc})"
    try:
        return simulate(scenario, model=model, t_end=t_end), ""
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


def _save(fig, out: Path, stem: str, formats: Sequence[str], paths: list) -> None:
    for ext in formats:
        path = out / f"{stem}.{ext}"
        fig.savefig(path, dpi=130)
        paths.append(path)
    plt.close(fig)


def write_figures(
    out_dir: str | Path,
    scenario: Scenario | None = None,
    *,
    executor=None,
    formats: Sequence[str] = ("png", "pdf"),
    model: str = "elastic",
    turns: Sequence[float] = TURNS,
    r0: Sequence[float] = R0,
    progress: bool = True,
) -> FigureSet:
    """Write Figs. 2-13 of the paper and ``comparison.json`` / ``comparison.md``.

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
        Dynamics model of Figs. 12-13.
    turns : sequence of float
        Turns of Figs. 2-8 (default the paper's 45 to 90, step 1).
    r0 : sequence of float
        Initial half-lengths of Figs. 9-10, m (default 2.0 to 2.9, step 0.1).
    progress : bool
        Progress bar on stderr for runs over a second.

    Returns
    -------
    FigureSet
    """
    from tqdm.auto import tqdm

    from tetherdeploy.feedforward import design
    from tetherdeploy.inverse_design import solve_for
    from tetherdeploy.permissible import permissible_ranges

    scenario = scenario or Scenario.default()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = FigureSet()
    bar = tqdm(total=15, desc="figures", unit="fig", delay=1.0, disable=not progress)
    band = permissible_ranges(scenario, "deployment.turns", min(turns), max(turns))
    turns = turns_study(scenario, turns, executor=executor)
    for number, (program, label) in TURNS_FIGURES.items():
        stem = f"fig{number:02d}_{program}"
        _save(plot_turns_surface(turns, program, label=label, number=number), out,
              stem + "_surface", formats, res.paths)
        _save(plot_turns_map(turns, program, band=band.intervals, label=label, number=number),
              out, stem + "_map", formats, res.paths)
        bar.update()
    r0 = r0_study(scenario, r0, executor=executor)
    for number, (program, _) in R0_FIGURES.items():
        stem = f"fig{number:02d}_r0_{program}"
        _save(plot_r0_programs(r0, program, number=number), out, stem, formats, res.paths)
        _save(plot_r0_surface(r0, program, number=number), out, stem + "_surface", formats,
              res.paths)
        bar.update()
    fine = design(scenario, samples=20001)
    _save(plot_gravity_torque(fine), out, "fig11_gravity_torque", formats, res.paths)
    bar.update()
    solved = solve_for(scenario, "deployment.initial_length", "final_length", 16.0)
    comparison = _comparison(scenario, band, r0, fine, solved)
    # Fig. 12: the paper's baseline after deployment; Fig. 13: the 16 m deployment.
    for number, scn, name in ((12, scenario, "fig12_spin_ripple"),
                              (13, solved.scenario, "fig13_trajectory_3d")):
        traj, why = simulation_for_figures(scn, model=model)
        if traj is None:
            res.missing[number] = why
            continue
        from tetherdeploy import plotting_dynamics as pdyn

        fig = (pdyn.plot_spin_ripple(traj) if number == 12 else pdyn.plot_trajectory_3d(traj))
        what = ("spin rate after deployment" if number == 12 else
                f"trajectory of the upper body, L0 = {solved.value:.4f} m for L_F = 16 m")
        _title(fig, number, what, scn)
        _save(fig, out, name, formats, res.paths)
        comparison[f"fig{number}_simulation"] = _simulation_comparison(traj)
    bar.update(2)
    bar.close()
    comparison["missing_figures"] = {str(k): v for k, v in res.missing.items()}
    comparison["paper"] = {k: list(v) if isinstance(v, tuple) else v for k, v in PAPER.items()}
    res.comparison = comparison
    (out / "comparison.json").write_text(json.dumps(comparison, indent=2, default=float))
    (out / "comparison.md").write_text(comparison_markdown(comparison))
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


def _simulation_comparison(traj) -> dict:
    """Return the numbers of a simulation the paper reports (SI units)."""
    keep = ("model", "final_length_mean", "final_length_amplitude", "spin_rate_mean",
            "spin_rate_ripple", "spin_ripple_frequency", "tension_ripple", "follows_design")
    summary = traj.summary()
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
