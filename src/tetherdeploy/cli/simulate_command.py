"""Subcommand ``simulate``: fly the designed reel program in a dynamics model.

Exit codes: 0 the simulated deployment follows the design, 1 it misses it (slack,
final length or oscillation beyond the stated tolerance, integration failure: the
output says which), 2 bad input.
"""

from __future__ import annotations

import argparse
import math

from tetherdeploy import simulate
from tetherdeploy.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    MAX_SEED,
    NETCDF_SUFFIXES,
    add_ignore_cable_mass_option,
    add_model_option,
    add_quiet_option,
    add_scenario_options,
    check_output_file,
    load_scenario,
    print_json,
    progress_reporter,
    table,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.netcdf_files import write_netcdf
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.simulation import LAWS

#: Rows of the readable summary: (key, label, unit, scale, format).
_ROWS = [
    ("final_length_mean", "final length (mean after deployment)", "m", 1.0, ".6f"),
    ("design_final_length", "designed final length", "m", 1.0, ".6f"),
    ("final_length_amplitude", "length oscillation after deployment", "mm", 1e3, ".4g"),
    ("max_length_deviation", "largest length error during deployment", "mm", 1e3, ".4g"),
    ("spin_rate_mean", "spin rate (mean after deployment)", "rad/s", 1.0, ".6g"),
    ("spin_rate_ripple", "spin-rate ripple", "rad/s", 1.0, ".3g"),
    ("spin_ripple_frequency", "spin-ripple frequency", "rad/s", 1.0, ".4g"),
    ("tension_mean", "tension (mean after deployment)", "N", 1.0, ".6g"),
    ("tension_ripple", "tension ripple", "N", 1.0, ".3g"),
    ("pitch_error_at_end", "pitch error at T_F (vs 2 pi n)", "rad", 1.0, ".3g"),
    ("max_roll", "largest roll", "rad", 1.0, ".3g"),
    ("min_tension", "minimum tension", "N", 1.0, ".6g"),
    ("max_tension", "maximum tension", "N", 1.0, ".6g"),
    ("slack_events", "slack events", "", 1.0, "d"),
    ("min_clearance", "closest approach to the spacecraft", "m", 1.0, ".4g"),
    ("min_clearance_time", "  at", "s", 1.0, ".4g"),
]

#: Rows added when the reel model or the closed loop is flown.
_REEL_ROWS = [
    ("reel_tracking_error", "largest reel tracking error", "mm", 1e3, ".4g"),
    ("reel_saturated", "reel saturated", "", 1.0, ""),
    ("replans", "re-plans", "", 1.0, "d"),
]


def _format(value, scale: float, fmt: str) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return format(value * scale if scale != 1.0 else value, fmt)


def summary_text(traj, summary: dict) -> str:
    """Return the readable summary of a simulation: a table, then the verdict."""
    s = traj.scenario
    comp = {True: "compensated reel", False: "UNCOMPENSATED reel (l = L)", None: "rigid cable"}
    loop = "closed loop (re-planning)" if summary.get("mode") == "closed" else "open loop"
    reel = ", reel model" if traj.reel_model else ""
    law = ", MASSLESS law on this cable" if summary.get("law") == "massless" else ""
    head = (
        f"Simulation, {summary['model']} model{law}, {comp[summary['compensated']]}, "
        f"{loop}{reel}: "
        f"{s.deployment.duration:g} s deployment + {summary['t_end'] - s.deployment.duration:g}"
        f" s free, {summary['nsteps']} steps in {traj.elapsed * 1e3:.1f} ms"
    )
    rows = [(label, _format(summary[k], sc, f), u) for k, label, u, sc, f in _ROWS]
    rows += [(label, _format(summary[k], sc, f), u) for k, label, u, sc, f in _REEL_ROWS
             if k in summary]
    if summary["follows_design"] and summary.get("mode") == "closed":
        verdict = (f"FOLLOWS THE DESIGN (re-planned): no slack, aligned with 2 pi n at T_F, "
                   f"final length within {LENGTH_TOLERANCE * 1e3:g} mm of the design, spin "
                   "at the re-planned target.")
    elif summary["follows_design"]:
        verdict = (f"FOLLOWS THE DESIGN: no slack, length within {LENGTH_TOLERANCE * 1e3:g} mm "
                   "of the design throughout and after deployment.")
    else:
        verdict = "MISSES THE DESIGN:\n" + "\n".join(f"  - {m}" for m in summary["misses"])
    lines = [head, table(rows), verdict]
    lines += [f"note: {n}" for n in summary["notes"]]
    return "\n".join(lines)


def _cmd_simulate(args: argparse.Namespace) -> int:
    if not 0 <= args.seed <= MAX_SEED:
        raise ScenarioError(f"--seed {args.seed} is not allowed: expected an integer from 0 "
                            f"to {MAX_SEED}")
    if args.out is not None:
        check_output_file("--out", args.out, NETCDF_SUFFIXES)
    scenario = load_scenario(args)
    # A file is for plots: it gets the fine samples (the summary needs fewer). The
    # library's parameter names become flags in main() (common.flag_message).
    with progress_reporter(args) as progress:
        traj = simulate(scenario, model=args.model, t_end=args.t_end,
                        compensate=not args.no_compensate, seed=args.seed, law=args.law,
                        samples="fine" if args.out else None,
                        ignore_cable_mass=args.ignore_cable_mass, progress=progress)
    summary = traj.summary()
    if args.out:
        write_netcdf(traj.to_xarray(), args.out)
    if args.json:
        print_json(summary)
    else:
        print(summary_text(traj, summary))
        if args.out:
            print(f"wrote {args.out}")
    return EXIT_OK if summary["follows_design"] else EXIT_INFEASIBLE


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="simulate the designed deployment and a free phase in a dynamics model",
        description="Fly the designed reel program in a dynamics model; exit 1 when the "
        "simulated deployment misses the design (slack, or length off by more than "
        f"{LENGTH_TOLERANCE * 1e3:g} mm).",
    )
    add_model_option(p, default="elastic", help="dynamics model (default elastic)")
    p.add_argument("--no-compensate", action="store_true",
                   help="pay out l = L instead of the compensated unstretched length")
    p.add_argument("--law", choices=LAWS, default="cable",
                   help="the law flown: cable (default: the law of the scenario's cable) "
                   "or massless (designed as if tether.linear_density were 0, flown on "
                   "the real cable with --model beads; judged against the cable's own "
                   "law)")
    add_ignore_cable_mass_option(p)
    p.add_argument("--t-end", metavar="S", default=None,
                   help="end of the run, s, >= deployment.duration (default twice it)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the closed loop's measurement noise (default 0)")
    add_scenario_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="FILE.nc", help="write the trajectory as netCDF")
    add_quiet_option(p)
    p.set_defaults(func=_cmd_simulate)
