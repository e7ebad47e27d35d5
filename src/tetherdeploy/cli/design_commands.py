"""Subcommands of the deployment law: scenario, design, range, solve, run."""

from __future__ import annotations

import argparse

from tetherdeploy import MODELS, SUMMARY_UNITS, design, permissible_ranges, solve_for
from tetherdeploy.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    add_ignore_cable_mass_option,
    add_quiet_option,
    add_scenario_options,
    check_output_dir,
    load_scenario,
    print_json,
    progress_reporter,
    table,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import SUMMARY_LABELS
from tetherdeploy.laws import design_law
from tetherdeploy.netcdf_files import write_netcdf
from tetherdeploy.output_files import save_figure, write_text
from tetherdeploy.scenario import is_numeric, valid_keys


def check_numeric_key(flag: str, key: str) -> None:
    """Refuse a scenario key that is unknown or holds a word, not a number."""
    if key not in valid_keys():
        is_numeric(key)  # raises the ScenarioError that lists the valid keys
    if not is_numeric(key):
        numeric = ", ".join(k for k in valid_keys() if is_numeric(k))
        raise ScenarioError(f"{flag} {key!r} is not allowed: this key holds a word or a "
                            f"distribution, not a number; numeric keys are {numeric}")


def summary_text(d) -> str:
    """Return the readable summary of a design: a table with units, feasibility in words."""
    s = d.scenario.deployment
    rows = [(SUMMARY_LABELS[k], f"{d.scalars[k]:.6g}", SUMMARY_UNITS[k]) for k in SUMMARY_UNITS]
    kind = d.scenario.law.kind
    name = "Deployment law" if kind == "paper" else f"Length program law.kind = {kind!r}"
    head = (
        f"{name}: L0 = {s.initial_length:g} m, w0 = {s.initial_spin_rate:g} rad/s"
        f" -> wF = {s.final_spin_rate:g} rad/s, {s.turns:g} turns in {s.duration:g} s"
    )
    o = d.scenario.orbit
    head += (f"\nOrbit: semi-major axis {o.radius:.7g} m, eccentricity {o.eccentricity:g},"
             f" orbital rate {o.rate:.6g} rad/s, perigee and apogee altitudes"
             f" {o.perigee_altitude:.7g} m and {o.apogee_altitude:.7g} m")
    verdict = (
        "FEASIBLE: the reel only pays out, the cable stays taut and within its limits."
        if d.feasible
        else "INFEASIBLE:\n" + "\n".join(f"  - {v}" for v in d.violations)
    )
    return "\n".join([head, table(rows), verdict])


def _cmd_scenario(args: argparse.Namespace) -> int:
    print(load_scenario(args).to_toml(), end="")
    return EXIT_OK


def _design_of(scenario):
    """The paper's design, or the length program that ``law.kind`` chooses."""
    return design(scenario) if scenario.law.kind == "paper" else design_law(scenario)


def _cmd_design(args: argparse.Namespace) -> int:
    d = _design_of(load_scenario(args))
    if args.json:
        print_json(d.summary())
    else:
        print(summary_text(d))
    return EXIT_OK if d.feasible else EXIT_INFEASIBLE


def _cmd_range(args: argparse.Namespace) -> int:
    check_numeric_key("PARAM", args.parameter)
    r = permissible_ranges(
        load_scenario(args), args.parameter, args.lower, args.upper, grid=args.grid
    )
    if args.json:
        print_json(r.to_dict())
    else:
        if not r.intervals:
            print(f"{args.parameter}: no feasible value in [{args.lower}, {args.upper}]")
        for a, b in r.intervals:
            print(f"{args.parameter}: feasible from {a:.6g} to {b:.6g}")
        for v, c in r.edges:
            print(f"  edge at {v:.6g}, bound by {c}")
    return EXIT_OK if r.intervals else EXIT_INFEASIBLE


def _cmd_solve(args: argparse.Namespace) -> int:
    name, sep, value = args.target.partition("=")
    if not sep:
        raise ScenarioError(f"--target {args.target!r} is not allowed: expected NAME=VALUE")
    check_numeric_key("--for", args.parameter)
    if (args.lower is None) != (args.upper is None):
        given = "--from" if args.lower is not None else "--to"
        raise ScenarioError(f"{given} alone is not allowed: give --from and --to together "
                            "(the search interval of --for), or neither")
    bounds = None if args.lower is None else (args.lower, args.upper)
    r = solve_for(load_scenario(args), args.parameter, name.strip(), value.strip(),
                  bounds=bounds)
    d = design(r.scenario)
    if args.json:
        print_json(r.to_dict())
    else:
        print(f"{r.parameter} = {r.value:.10g} gives {r.target} = {r.achieved:.10g}"
              f" {SUMMARY_UNITS[r.target]}")
        print("the design there is " + ("feasible" if d.feasible else
                                         "INFEASIBLE: " + "; ".join(d.violations)))
    return EXIT_OK if d.feasible else EXIT_INFEASIBLE


def _cmd_run(args: argparse.Namespace) -> int:
    out = check_output_dir("--out", args.out)
    scenario = load_scenario(args)
    from tetherdeploy.progress import ProgressStage

    written = [out / n for n in ("scenario.toml", "law.csv", "law.nc", "law.png")]
    with progress_reporter(args) as progress:
        steps = ProgressStage(progress, "run: the design and its files", 5, "step")
        import matplotlib.pyplot as plt

        from tetherdeploy import simulate, write_report
        from tetherdeploy.cli.simulate_command import summary_text as simulation_text
        from tetherdeploy.plotting import plot_law, plot_spin_ripple, plot_trajectory_3d

        d = _design_of(scenario)
        steps.advance()
        out.mkdir(exist_ok=True)
        write_text(written[0], scenario.to_toml())
        steps.advance()
        d.to_csv(written[1])
        steps.advance()
        write_netcdf(d.to_xarray(), written[2])
        steps.advance()
        save_figure(plot_law(d), written[3], dpi=120)
        plt.close("all")
        steps.advance()
    print(summary_text(d))
    # A cable with mass is flown as the bead chain (as the elastic cable, its mass
    # ignored, with --ignore-cable-mass); the massless one as the elastic cable.
    massive = scenario.tether.linear_density > 0
    chain = massive and not args.ignore_cable_mass  # the model that carries the mass
    model = (next(n for n, m in MODELS.items() if m.capabilities.cable_mass) if chain
             else "elastic")  # the command line's default model
    cable = "bead-chain" if chain else (
        "elastic, its mass ignored" if massive else "elastic")
    print(f"\nSimulating the design ({cable} cable, {2 * scenario.deployment.duration:g} s)"
          " ...", flush=True)
    more = [out / n for n in ("simulation.nc", "fig12_spin_ripple.png",
                              "fig13_trajectory_3d.png")]
    with progress_reporter(args) as progress:
        traj = simulate(scenario, model=model, design=d, samples="fine",
                        ignore_cable_mass=bool(args.ignore_cable_mass), progress=progress)
        steps = ProgressStage(progress, "run: the simulation's files", 4, "step")
        s = traj.summary()
        steps.advance()
        write_netcdf(traj.to_xarray(), more[0])
        steps.advance()
        save_figure(plot_spin_ripple(traj), more[1], dpi=120)
        steps.advance()
        save_figure(plot_trajectory_3d(traj), more[2], dpi=120)
        plt.close("all")
        steps.advance()
    print(simulation_text(traj, s))
    written += more
    if scenario.law.kind == "paper":
        print("\nWriting the report (permissible ranges of turns and duration) ...",
              flush=True)
        with progress_reporter(args) as progress:
            page = write_report(scenario, out, design=d, trajectory=traj, progress=progress)
        written += [page, page.with_suffix(".md")]
    else:
        print(f"\nNo report: it describes the paper's law (its permissible ranges); "
              f"law.kind = {scenario.law.kind!r} is compared with it by "
              "'tetherdeploy compare' and 'tetherdeploy report --compare'.")
    print("\nwrote " + ", ".join(str(p) for p in written))
    return EXIT_OK if d.feasible and s["follows_design"] else EXIT_INFEASIBLE


def register(sub: argparse._SubParsersAction) -> None:
    """Add the deployment-law subcommands."""
    p = sub.add_parser("scenario", help="print the effective scenario as TOML")
    add_scenario_options(p)
    p.set_defaults(func=_cmd_scenario)

    p = sub.add_parser("design", help="design the feedforward law and check feasibility")
    add_scenario_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_design)

    p = sub.add_parser("range", help="permissible range of one parameter")
    p.add_argument("parameter", help="scenario key, e.g. deployment.turns")
    p.add_argument("--from", dest="lower", required=True, help="lower bound")
    p.add_argument("--to", dest="upper", required=True, help="upper bound")
    p.add_argument("--grid", type=int, default=201, help="values in the bracketing scan")
    add_scenario_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_range)

    p = sub.add_parser("solve", help="inverse design: the parameter value giving a target")
    p.add_argument("--target", required=True, help="NAME=VALUE, e.g. final_length=16")
    p.add_argument("--for", dest="parameter", required=True,
                   help="scenario key to solve for, e.g. deployment.initial_length")
    p.add_argument("--from", dest="lower", default=None, metavar="LO",
                   help="lower bound of the search, in the unit of --for (with --to; "
                   "default: a bracket grown from the scenario's value)")
    p.add_argument("--to", dest="upper", default=None, metavar="HI",
                   help="upper bound of the search (with --from)")
    add_scenario_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_solve)

    p = sub.add_parser(
        "run", help="main job: design, simulate, write CSV, netCDF, figures and a report"
    )
    add_scenario_options(p)
    p.add_argument("--out", default="tetherdeploy-out", metavar="DIR",
                   help="output folder (default ./tetherdeploy-out)")
    add_ignore_cable_mass_option(p, "; by default a cable with mass flies the bead model")
    add_quiet_option(p)
    p.set_defaults(func=_cmd_run)
