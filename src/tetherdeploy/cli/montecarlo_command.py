"""Subcommand ``montecarlo``: dispersed runs of the design, open and closed loop.

Exit codes: 0 every run was flown (and, with ``--require P``, at least the fraction
``P`` of the runs is within limits), 1 some runs could not be flown (integration
failure or impossible hardware: the table counts them) or ``runs_within_limits`` is
below ``--require``, 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path

from tetherdeploy import REFERENCE_SET, monte_carlo
from tetherdeploy.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    MAX_SEED,
    NETCDF_SUFFIXES,
    add_ignore_cable_mass_option,
    add_quiet_option,
    add_scenario_options,
    check_output_dir,
    check_output_file,
    command_line,
    load_scenario,
    print_json,
    progress_reporter,
)
from tetherdeploy.cli.study_commands import (
    add_executor_options,
    check_executor_options,
    make_executor_from,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import parse_number

#: The models a Monte Carlo study flies: those with the reel of ``[reel]`` and every
#: dispersed error (``elastic`` for a massless cable, ``beads`` for one with mass).
MONTECARLO_MODELS = ("elastic", "beads")


def _positive_int(name: str, text: str) -> int:
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = -1
    if value < 0 or str(text).strip().lstrip("+") != str(value):
        raise ScenarioError(f"{name} {text!r} is not allowed: expected an integer >= 0")
    return value


def _fraction(name: str, text: str) -> float:
    """Return ``text`` as a number from 0 to 1, or refuse it naming ``name``."""
    shown = text if len(text) <= 40 else text[:40] + "..."
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not 0.0 <= value <= 1.0:
        raise ScenarioError(f"{name} {shown!r} is not allowed: expected a fraction of the "
                            "runs from 0 to 1 (e.g. 0.95)")
    return value


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    require = None if args.require is None else _fraction("--require", args.require)
    runs = _positive_int("--runs", args.runs)
    if runs < 1:
        raise ScenarioError(f"--runs {args.runs!r} is not allowed: expected an integer >= 1")
    seed = _positive_int("--seed", args.seed)
    if seed > MAX_SEED:
        raise ScenarioError(f"--seed {args.seed!r} is not allowed: expected an integer from 0 "
                            f"to {MAX_SEED}")
    check_executor_options(args)
    out = check_output_file("--out", args.out, NETCDF_SUFFIXES)
    if args.figures:
        check_output_dir("--figures", args.figures)
    scenario = load_scenario(args)
    if args.reference:
        scenario = scenario.with_overrides(REFERENCE_SET)
    options = {}
    if args.t_end is not None:
        options["t_end"] = parse_number("--t-end", args.t_end)
    if args.replan_stop is not None:
        options["replan_stop"] = parse_number("--replan-stop", args.replan_stop)
    figures = Path(args.figures) if args.figures else None
    executor = make_executor_from(args)
    try:
        with executor, warnings.catch_warnings(record=True) as caught, \
                progress_reporter(args) as progress:
            warnings.simplefilter("always", UserWarning)
            result = monte_carlo(
                scenario, runs, seed, closed_loop=True if args.closed_loop else None,
                compare=args.compare, executor=executor, output=args.out,
                restart=args.restart, batch_size=args.batch_size, progress=progress,
                model=args.model, ignore_cable_mass=args.ignore_cable_mass, **options)
        for w in caught:  # one line each, as every message of the tool
            sys.stderr.write(f"tetherdeploy montecarlo: warning: {w.message}\n")
    except KeyboardInterrupt:
        partial = out.with_name(out.name + ".partial")
        kept = (f"the finished runs are kept in {partial}/" if partial.is_dir()
                else "no run had finished")
        sys.stderr.write(f"tetherdeploy montecarlo: interrupted; {kept}. Run the same "
                         f"command again to resume: {command_line(args)}\n")
        return EXIT_INTERRUPTED
    written = [args.out]
    if figures is not None:
        from tetherdeploy.plotting.montecarlo import save_figures

        written += [str(p) for p in save_figures(result, figures)]
    stats = result.statistics()
    from tetherdeploy.montecarlo import cable_model

    failed = sum(stats[m]["failures"]["not_flown"] for m in result.modes)
    fraction = result.runs_within_limits()
    if args.json:
        print_json({"runs": runs, "seed": seed, "loops": list(result.modes),
                    "elapsed": result.elapsed, "runs_within_limits": fraction,
                    "runs_within_limits_by_loop": {m: result.runs_within_limits(m)
                                                   for m in result.modes},
                    "require": require, "model": result.model,
                    "cable_model": cable_model(result.model, result.scenario),
                    "statistics": stats, "written": written})
    else:
        print(result.summary_text())
        print("wrote " + ", ".join(written))
    if require is not None and fraction < require:
        loops = "" if len(result.modes) == 1 else " (the worse loop)"
        sys.stderr.write(f"tetherdeploy montecarlo: runs_within_limits {fraction:.4g}"
                         f"{loops} is below --require {require:g}\n")
        return EXIT_INFEASIBLE
    return EXIT_INFEASIBLE if failed else EXIT_OK


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``montecarlo`` subcommand."""
    p = sub.add_parser(
        "montecarlo",
        help="fly the design with dispersed hardware ([uncertainty]), open or closed loop",
        description="N simulations (the elastic model with the reel of [reel], or --model) "
        "with the errors "
        "of [uncertainty] drawn by seed; per-run summary and statistics to netCDF. "
        "Resumable: run the same command again after an interruption.",
    )
    p.add_argument("--runs", required=True, metavar="N", help="number of runs")
    p.add_argument("--seed", required=True, metavar="S", help="root seed (integer >= 0)")
    loop = p.add_mutually_exclusive_group()
    loop.add_argument("--closed-loop", action="store_true",
                      help="re-plan from the measured state (default: control.mode)")
    loop.add_argument("--compare", action="store_true",
                      help="fly open and closed loop on the same samples and compare them")
    p.add_argument("--reference", action="store_true",
                   help="use the reference uncertainty set (docs: Monte Carlo; on top of --set)")
    p.add_argument("--out", required=True, metavar="FILE.nc", help="netCDF file to write")
    p.add_argument("--restart", action="store_true",
                   help="discard partial results of an interrupted run of this study")
    p.add_argument("--figures", metavar="DIR", help="also write histograms and scatter plots")
    p.add_argument("--t-end", metavar="S", default=None,
                   help="end of each run, s, >= deployment.duration (default twice it)")
    p.add_argument("--replan-stop", metavar="S", default=None,
                   help="no re-planning in the last S seconds of the deployment (default 1)")
    p.add_argument("--model", default="elastic", choices=MONTECARLO_MODELS,
                   help="the model every run flies: elastic (massless cable, default) or "
                   "beads (the cable with mass of tether.linear_density)")
    add_ignore_cable_mass_option(p, " (with the elastic model)")
    add_scenario_options(p)
    add_executor_options(p)
    p.add_argument("--require", metavar="P", default=None,
                   help="exit 1 when the fraction of runs within every limit and tolerance "
                   "(runs_within_limits) is below P, 0 to 1")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_quiet_option(p)
    p.set_defaults(func=_cmd_montecarlo)
