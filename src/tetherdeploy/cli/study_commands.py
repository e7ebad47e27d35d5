"""Subcommands of the studies: sweep, figures, report."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tetherdeploy.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    NETCDF_SUFFIXES,
    add_ignore_cable_mass_option,
    add_model_option,
    add_quiet_option,
    add_scenario_options,
    check_output_dir,
    check_output_file,
    check_scheduler,
    command_line,
    describe_os_error,
    load_scenario,
    progress_reporter,
)
from tetherdeploy.errors import ExecutorError, ScenarioError

__all__ = ["EXIT_INTERRUPTED", "add_executor_options", "check_executor_options",
           "make_executor_from", "register"]


def add_executor_options(p: argparse.ArgumentParser,
                         default: str = "local processes, one per core") -> None:
    """Add ``--workers N | --serial | --scheduler tcp://HOST:PORT | --dask-workers N``."""
    g = p.add_argument_group(f"execution (default: {default})")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--workers", type=int, metavar="N", help="local worker processes")
    x.add_argument("--serial", action="store_true", help="run in this process only")
    x.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster")
    x.add_argument("--dask-workers", type=int, metavar="N",
                   help="start a local Dask cluster with N workers")
    g.add_argument("--batch-size", type=int, metavar="N",
                   help="points per batch (default: several batches per worker)")


def check_executor_options(args: argparse.Namespace) -> None:
    """Refuse bad options of :func:`add_executor_options`, before any work."""
    for name in ("workers", "dask_workers", "batch_size"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            flag = "--" + name.replace("_", "-")
            raise ScenarioError(f"{flag} {value} is not allowed: expected an integer >= 1")
    if args.scheduler is not None and not args.scheduler.strip():
        raise ScenarioError("--scheduler '' is not allowed: expected tcp://HOST:PORT")
    check_scheduler(args.scheduler)


def make_executor_from(args: argparse.Namespace):
    """Return the executor chosen by the options of :func:`add_executor_options`."""
    from tetherdeploy.executors import make_executor

    check_executor_options(args)
    if args.serial:
        return make_executor("serial")
    if args.scheduler or args.dask_workers:
        try:
            return make_executor("dask", scheduler=args.scheduler,
                                 dask_workers=args.dask_workers)
        except OSError as exc:  # no scheduler at that address: infrastructure (exit 3)
            raise ExecutorError(f"--scheduler {args.scheduler}: cannot connect "
                                f"({describe_os_error(exc)})") from None
    return make_executor("processes", workers=args.workers)


def _cmd_sweep(args: argparse.Namespace) -> int:
    # The store's errors (another study in the way: 2; locked, failed batches: 3) reach
    # main(), which prints them as one line with their exit codes and flag names.
    from tetherdeploy.sweeps import Grid, parse_param, sweep

    check_executor_options(args)
    out = check_output_file("--out", args.out, NETCDF_SUFFIXES)
    if args.time_samples < 0 or args.time_samples == 1:
        raise ScenarioError(f"--time-samples {args.time_samples} is not allowed: expected "
                            "an integer >= 2, or 0 for every computed sample")
    scenario = load_scenario(args)
    grid: dict = {}
    for text in args.param:
        key, values = parse_param(text)
        if key in grid:
            raise ScenarioError(f"--param {key} is given twice: give each key once")
        grid[key] = values
    g = Grid.build(scenario, grid)  # bad grids fail before any worker starts
    time_samples = None if args.time_samples == 0 else args.time_samples
    start = time.perf_counter()
    executor = make_executor_from(args)
    try:
        with progress_reporter(args) as progress:
            ds = sweep(scenario, grid, simulate=args.model, executor=executor, out=out,
                       restart=args.restart, batch_size=args.batch_size,
                       time_samples=time_samples, programs=not args.no_programs,
                       progress=progress)
    except KeyboardInterrupt:
        partial = out.with_name(out.name + ".partial")
        sys.stderr.write(
            f"tetherdeploy sweep: interrupted; the finished points are kept in {partial}/."
            f" Run the same command again to resume: {command_line(args)}\n")
        return EXIT_INTERRUPTED
    finally:
        executor.close()
    elapsed = time.perf_counter() - start
    status = ds["status"].values.ravel()
    feasible = int(ds["feasible"].values.sum())
    counts = {}
    from tetherdeploy.errors import Status

    for s in Status:
        n = int((status == int(s)).sum())
        if n:
            counts[s.name.lower()] = n
    shape = " x ".join(f"{k} ({n})" for k, n in zip(g.keys, g.shape, strict=True))
    print(f"swept {shape}: {g.size} points in {elapsed:.2f} s; {feasible} feasible; "
          + ", ".join(f"{k}: {n}" for k, n in counts.items()))
    print(f"wrote {out}")
    return EXIT_OK if feasible else EXIT_INFEASIBLE


def _cmd_figures(args: argparse.Namespace) -> int:
    check_executor_options(args)
    check_output_dir("--out", args.out)
    scenario = load_scenario(args)
    from tetherdeploy.paper_figures import write_figures

    start = time.perf_counter()
    chosen = args.serial or args.workers or args.scheduler or args.dask_workers
    # The figures' sweeps are small (56 points): serial unless an executor is asked for.
    executor = make_executor_from(args) if chosen else None
    try:
        with progress_reporter(args) as progress:
            res = write_figures(args.out, scenario, executor=executor, model=args.model,
                                formats=tuple(args.format), progress=progress)
    finally:
        if executor is not None:
            executor.close()
    figures = sorted({p.stem.split("_")[0] for p in res.paths if p.stem.startswith("fig")})
    print(f"wrote {len(res.paths)} files ({', '.join(figures)}) to {args.out} in "
          f"{time.perf_counter() - start:.1f} s")
    print(Path(args.out, "comparison.md").read_text(), end="")
    for number, why in res.missing.items():
        print(f"Fig. {number} not drawn: {why}", file=sys.stderr)
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    from tetherdeploy.feedforward import design
    from tetherdeploy.report import write_report

    check_output_dir("--out", args.out)
    scenario = load_scenario(args)
    d = design(scenario)
    traj = None
    if args.ignore_cable_mass and not args.model:
        raise ScenarioError("--ignore-cable-mass alone is not allowed: it applies to the "
                            "simulation, so give --model MODEL with it")
    with progress_reporter(args) as progress:
        if args.model:
            from tetherdeploy.simulation import simulate

            traj = simulate(scenario, model=args.model,
                            ignore_cable_mass=args.ignore_cable_mass, progress=progress)
        page = write_report(scenario, args.out, design=d, trajectory=traj,
                            progress=progress, compare=args.compare)
    print(f"wrote {page} and {page.with_suffix('.md')}")
    return EXIT_OK if d.feasible else EXIT_INFEASIBLE


def register(sub: argparse._SubParsersAction) -> None:
    """Add the study subcommands."""
    p = sub.add_parser(
        "sweep", help="design (and simulate) every point of a parameter grid, to netCDF",
        description="Design every point of a grid over one or more scenario keys and write "
        "an xarray/netCDF dataset. Resumable: run the same command again after an "
        "interruption to continue.")
    p.add_argument("--param", action="append", required=True, metavar="SECTION.KEY=SPEC",
                   help="a swept key with A:B:N (linear), log:A:B:N or a,b,c; repeatable, "
                   "e.g. --param deployment.turns=45:90:46")
    add_model_option(p, default=None, alias="--simulate",
                     help="also simulate every point with MODEL")
    p.add_argument("--out", required=True, metavar="FILE.nc", help="netCDF file to write")
    p.add_argument("--restart", action="store_true",
                   help="discard partial results of another study at --out")
    p.add_argument("--time-samples", type=int, default=201, metavar="N",
                   help="samples kept of each program (default 201; 0: all computed)")
    p.add_argument("--no-programs", action="store_true",
                   help="store only the per-point diagnostics")
    add_quiet_option(p)
    add_scenario_options(p)
    add_executor_options(p)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("figures", help="write Figs. 2-13 of the paper (PNG and PDF)")
    p.add_argument("--out", default="tetherdeploy-figures", metavar="DIR",
                   help="output folder (default ./tetherdeploy-figures)")
    add_model_option(p, default="elastic", help="dynamics model of Figs. 12-13 (default "
                     "elastic)")
    p.add_argument("--format", action="append", default=None, metavar="EXT",
                   help="file type, repeatable (default png and pdf)")
    add_quiet_option(p)
    add_scenario_options(p)
    add_executor_options(p, default="serial")
    p.set_defaults(func=_cmd_figures_defaults)

    p = sub.add_parser("report", help="write an HTML (and Markdown) report of a design")
    p.add_argument("--out", default="tetherdeploy-report", metavar="DIR",
                   help="output folder (default ./tetherdeploy-report)")
    add_model_option(p, default=None, alias="--simulate",
                     help="add a simulation with MODEL (spin ripple, trajectory)")
    add_ignore_cable_mass_option(p, " (with --model)")
    p.add_argument("--compare", action="store_true",
                   help="add the section 'Against simpler reel programs': the paper's law "
                   "and the simpler length programs flown in the elastic model")
    add_quiet_option(p)
    add_scenario_options(p)
    p.set_defaults(func=_cmd_report)


def _cmd_figures_defaults(args: argparse.Namespace) -> int:
    if args.format is None:
        args.format = ["png", "pdf"]
    bad = [f for f in args.format if f.lower() not in ("png", "pdf", "svg", "eps", "ps")]
    if bad:
        raise ScenarioError(f"--format {bad[0]!r} is not allowed: choose png, pdf, svg, eps "
                            "or ps")
    return _cmd_figures(args)
