"""Subcommand ``compare``: the paper's law against simpler reel programs.

Exit codes: 0 done (whatever the laws miss: the table says it), 2 bad input (an
unknown law, a law the model cannot fly, ``--runs`` without ``--seed``, ...).
"""

from __future__ import annotations

import argparse

from tetherdeploy.cli.common import (
    EXIT_OK,
    MAX_SEED,
    add_model_option,
    add_quiet_option,
    add_scenario_options,
    check_output_dir,
    load_scenario,
    print_json,
    progress_reporter,
)
from tetherdeploy.errors import ScenarioError


def _int_option(flag: str, text: str | None, low: int, high: int) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = low - 1
    if not low <= value <= high or str(text).strip().lstrip("+") != str(value):
        raise ScenarioError(f"{flag} {text!r} is not allowed: expected an integer from "
                            f"{low} to {high}")
    return value


def comparison_text(c) -> str:
    """Return the table of a :class:`~tetherdeploy.comparison.LawComparison`, one law a
    row, and the skipped laws."""
    dep = c.scenario.deployment
    lines = [f"Laws compared, {c.flown_by()}; L0 = {dep.initial_length:g} m, w0 = "
             f"{dep.initial_spin_rate:g} -> wF = {dep.final_spin_rate:g} rad/s, "
             f"{dep.turns:g} turns in {dep.duration:g} s (every law ends at the paper's "
             "L_F in T_F)"]
    head, body = c.table()
    rows = [head, *body]
    widths = [max(len(r[j]) for r in rows) for j in range(len(head))]
    for r in rows:
        lines.append("  ".join(cell.rjust(w) if j else cell.ljust(w)
                               for j, (cell, w) in enumerate(zip(r, widths, strict=True))))
    if c.runs:
        lines.append(f"p99: the 99th percentile over {c.runs} Monte Carlo runs per law "
                     f"(seed {c.seed}, the same samples), free-phase means")
    for law, why in c.skipped.items():
        lines.append(f"skipped {law}: {why}")
    return "\n".join(lines)


def _cmd_compare(args: argparse.Namespace) -> int:
    from tetherdeploy.comparison import compare_laws

    runs = _int_option("--runs", args.runs, 1, 100_000)
    seed = _int_option("--seed", args.seed, 0, MAX_SEED)
    if runs is not None and seed is None:
        raise ScenarioError("--runs is not allowed without --seed: the laws fly the same "
                            "Monte Carlo samples, drawn by --seed S")
    if seed is not None and runs is None:
        raise ScenarioError("--seed alone is not allowed: it seeds the Monte Carlo runs "
                            "(give --runs N with it)")
    out = check_output_dir("--out", args.out) if args.out else None
    t_end = None
    if args.t_end is not None:
        from tetherdeploy.scenario import parse_number

        t_end = parse_number("--t-end", args.t_end)
    scenario = load_scenario(args)
    with progress_reporter(args) as progress:
        c = compare_laws(scenario, laws=args.laws, model=args.model, runs=runs or 0,
                         seed=seed, t_end=t_end, progress=progress)
    written = []
    if out is not None:
        from tetherdeploy.output_files import save_figure
        from tetherdeploy.plotting import plot_law_comparison, plt

        out.mkdir(parents=True, exist_ok=True)
        c.to_csv(out / "comparison.csv")
        save_figure(plot_law_comparison(c), out / "comparison.png", dpi=120)
        plt.close("all")
        written = [out / "comparison.csv", out / "comparison.png"]
    if args.json:
        print_json(c.to_dict())
    else:
        print(comparison_text(c))
        if written:
            print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` subcommand."""
    from tetherdeploy.scenario import LAW_KINDS

    p = sub.add_parser(
        "compare", help="the paper's law against simpler reel programs, flown alike",
        description="Fly the paper's law and the simpler reel programs (each from L0 to "
        "the paper's L_F in the same T_F) and compare where they end: angle "
        "from the local vertical, spin and length at T_F, the cable's oscillation after, "
        "tension, reel speed, slack, feasibility (the design within its limits and the "
        "flight taut and within them) and why not. Exit 0, or 2 for bad input.")
    p.add_argument("--laws", default=None, metavar="LAW,...",
                   help="comma-separated laws, of " + ", ".join(LAW_KINDS) + " (default "
                   "every law the model can fly; the others are named as skipped)")
    add_model_option(p, default=None, help="dynamics model (default the elastic cable: "
                     "elastic for the length programs, elastic_reel for friction and "
                     "tension; the table's model column says which flew each law)")
    p.add_argument("--runs", default=None, metavar="N",
                   help="also fly N Monte Carlo runs per law on the same samples (in the "
                   "law's model; a tension law keeps its nominal gains) and give the 99th "
                   "percentiles of the misses")
    p.add_argument("--seed", default=None, metavar="S",
                   help="root seed of the Monte Carlo runs (with --runs)")
    p.add_argument("--t-end", metavar="S", default=None,
                   help="end of each run, s, >= deployment.duration (default twice it)")
    p.add_argument("--json", action="store_true",
                   help='print one JSON object, {"laws": {"paper": {...}, ...}}')
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write comparison.png (length, spin rate, tension of each law) "
                   "and comparison.csv (the table) to DIR")
    add_quiet_option(p)
    add_scenario_options(p)
    p.set_defaults(func=_cmd_compare)
