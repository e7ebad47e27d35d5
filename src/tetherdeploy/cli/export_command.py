"""Subcommand ``export``: files for flight software and mission tools.

``--reel-table FILE.csv`` (or ``.nc``) writes the reel command table at ``--rate`` Hz;
``--oem DIR`` one CCSDS OEM per end body (:mod:`tetherdeploy.flight_products`). Both
come from one simulation in ``--model`` over the deployment and the hold to ``--t-end``.

Exit codes: 0 written, 1 the design is infeasible (nothing written: a flight file of a
design that breaks a limit is not made), 2 bad input.
"""

from __future__ import annotations

import argparse

from tetherdeploy import design, simulate
from tetherdeploy.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    NETCDF_SUFFIXES,
    add_model_option,
    add_quiet_option,
    add_scenario_options,
    check_output_dir,
    check_output_file,
    load_scenario,
    print_json,
    progress_reporter,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.flight_products import (
    check_exportable_orbit,
    check_table,
    reel_table,
    write_oem,
    write_reel_table,
)
from tetherdeploy.simulation import check_t_end

#: Endings of a reel table's file name: CSV, or netCDF.
_TABLE_SUFFIXES = (".csv", *NETCDF_SUFFIXES)


def _parse_rate(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value == value and 0 < value < float("inf")):
        raise ScenarioError(f"--rate {text!r} is not allowed: expected a finite number of "
                            "rows per second > 0 (Hz)")
    return value


def _cmd_export(args: argparse.Namespace) -> int:
    if args.reel_table is None and args.oem is None:
        raise ScenarioError("export needs --reel-table FILE.csv or --oem DIR (or both)")
    rate = _parse_rate(args.rate)
    if rate is not None and args.reel_table is None:
        raise ScenarioError(f"--rate {args.rate} is not allowed without --reel-table: it "
                            "is the reel table's rate")
    rate = 10.0 if rate is None else rate
    if args.reel_table is not None:
        check_output_file("--reel-table", args.reel_table, _TABLE_SUFFIXES)
    if args.oem is not None:
        check_output_dir("--oem", args.oem)
    scenario = load_scenario(args)
    t_end = check_t_end(args.t_end, scenario, "--t-end")
    if args.reel_table is not None:
        check_table(rate, t_end, "--rate")
    if args.oem is not None:
        check_exportable_orbit(scenario)
    d = design(scenario)
    if not d.feasible:
        print("INFEASIBLE design, nothing written:\n"
              + "\n".join(f"  - {v}" for v in d.violations))
        return EXIT_INFEASIBLE
    with progress_reporter(args) as progress:
        traj = simulate(scenario, model=args.model, t_end=t_end, design=d, samples="fine",
                        progress=progress)
    out: dict = {"model": args.model, "t_end": t_end,
                 "deployment_end": scenario.deployment.duration}
    if args.reel_table is not None:
        table = reel_table(scenario, rate=rate, trajectory=traj)
        write_reel_table(table, args.reel_table)
        out.update(reel_table=args.reel_table, rate=rate, rows=int(table.columns["time"].size))
    if args.oem is not None:
        paths = write_oem(traj, args.oem)
        out.update(oem=[str(p) for p in paths], states=int(traj.time.size))
    if args.json:
        print_json(out)
    else:
        hold = f"{scenario.deployment.duration:g} s deployment + hold to {t_end:g} s"
        if "reel_table" in out:
            print(f"wrote {out['reel_table']}: {out['rows']} rows at {rate:g} Hz ({hold}; "
                  f"expected state from the {args.model} model)")
        for p in out.get("oem", []):
            print(f"wrote {p}: {out['states']} states, EME2000, UTC, km and km/s ({hold}, "
                  f"{args.model} model)")
    return EXIT_OK


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``export`` subcommand."""
    p = sub.add_parser(
        "export",
        help="write the reel command table and CCSDS OEM ephemerides of the design",
        description="Write files for flight software and mission tools from the design and "
        "one simulation of it: the reel command table (--reel-table) and one CCSDS OEM per "
        "end body (--oem). Exit 1 (nothing written) when the design is infeasible.",
    )
    p.add_argument("--reel-table", metavar="FILE.csv",
                   help="write the reel command table: CSV (# header lines, then time, "
                   "reel_length, reel_speed, reel_accel, tension, length, pitch, "
                   "spin_rate in SI) or netCDF (.nc)")
    p.add_argument("--rate", metavar="HZ", default=None,
                   help="rows per second of the reel table (default 10)")
    p.add_argument("--oem", metavar="DIR",
                   help="write lower.oem and upper.oem (CCSDS OEM 2.0, KVN, EME2000, UTC, km "
                   "and km/s) into DIR (created if missing; its parent must exist)")
    add_model_option(p, default="elastic",
                     help="dynamics model of the simulated state (default elastic)")
    p.add_argument("--t-end", metavar="S", default=None,
                   help="end of the hold, s, >= deployment.duration (default twice it)")
    add_scenario_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_quiet_option(p)
    p.set_defaults(func=_cmd_export)
