"""Subcommands ``optimize`` and ``pareto``: the best design in a box, and trade-off fronts.

Exit codes: 0 a feasible optimum (a non-empty front) was found, 1 no point of the box
is feasible (the message says which constraint excludes most of it) or a ``--target`` is
out of reach of the box (one line, before any grid: the interval the target reaches, why
its ends end, what a final length needs by angular momentum), 2 bad input.
"""

from __future__ import annotations

import argparse
import re

from tetherdeploy import SUMMARY_UNITS, optimize, pareto
from tetherdeploy.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    NETCDF_SUFFIXES,
    add_quiet_option,
    add_scenario_options,
    check_output_file,
    load_scenario,
    print_json,
    progress_reporter,
    table,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import SUMMARY_LABELS
from tetherdeploy.netcdf_files import write_netcdf
from tetherdeploy.output_files import save_figure
from tetherdeploy.scenario import key_unit

#: Name endings of the front's figure.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def parse_vary(items: list[str]) -> dict:
    """Return ``{key: (lower, upper)}`` from ``--vary KEY=LO:HI`` options."""
    out: dict = {}
    for text in items:
        key, sep, spec = text.partition("=")
        parts = spec.split(":")
        if not sep or len(parts) != 2 or not key.strip():
            raise ScenarioError(f"--vary {text!r} is not allowed: expected KEY=LO:HI, e.g. "
                                "--vary deployment.turns=45:90")
        key = key.strip()
        if key in out:
            raise ScenarioError(f"--vary {key} is given twice: give each key once")
        out[key] = (parts[0].strip(), parts[1].strip())
    return out


def parse_targets(items: list[str]) -> dict:
    """Return ``{key: value}`` from ``--target KEY=VALUE`` options."""
    out: dict = {}
    for text in items:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--target {text!r} is not allowed: expected KEY=VALUE, e.g. "
                                "--target final_length=16")
        out[key.strip()] = value.strip()
    return out


def _flags(message: str, objective_flag: str) -> str:
    """Name the flags the user typed in a library message."""
    text = " ".join(str(message).split())
    text = re.sub(r"^vary\b", "--vary", text)
    text = re.sub(r"^target\b", "--target", text)
    text = re.sub(r"^objectives\b", "--objectives", text)
    text = re.sub(r"^objective\b", objective_flag, text)
    text = re.sub(r"^points =", "--points", text)
    return text


def _unit(key: str) -> str:
    if key in SUMMARY_UNITS:
        return SUMMARY_UNITS[key]
    unit = key_unit(key)
    return "" if unit == "1" else unit


def _label(key: str) -> str:
    return SUMMARY_LABELS.get(key, key)


def summary_text(r, vary: dict) -> str:
    """Return the readable summary of an optimum: value, parameters, binding, design."""
    from tetherdeploy.cli.design_commands import summary_text as design_text
    from tetherdeploy.optimization import binding_words

    verb = "Minimised" if r.sense == "min" else "Maximised"
    box = ", ".join(f"{k} in [{float(a):g}, {float(b):g}] {_unit(k)}".rstrip()
                    for k, (a, b) in vary.items())
    lines = [f"{verb} {_label(r.objective)} over {box}, within every [limits] constraint"
             + (" and the targets" if r.targets else "") + ":"]
    if not r.feasible:
        lines.append(f"NO FEASIBLE DESIGN: {r.reason}")
        if r.parameters:
            lines.append("the closest to feasible point found:")
            lines.append(table([(k, f"{v:.10g}", _unit(k)) for k, v in r.parameters.items()]))
        return "\n".join(lines)
    lines.append(table([(f"{_label(r.objective)} (optimum)", f"{r.value:.10g}",
                         _unit(r.objective))]))
    rows = [(k, f"{v:.10g}", _unit(k)) for k, v in r.parameters.items()]
    rows += [(f"{k} (target)", f"{v:.12g}", _unit(k)) for k, v in r.targets.items()]
    lines.append(table(rows, "at"))
    scenario = r.design.scenario if r.design is not None else None
    if r.binding or r.at_bounds:
        lines.append("Binding there:")
        for c in r.binding:
            words = binding_words(c, scenario) if scenario is not None else c
            lines.append(f"  - {c}: {words} (margin {r.margins[c]:.2g})")
        for k, side in r.at_bounds.items():
            a, b = vary[k]
            lines.append(f"  - {k} sits on the {side} bound of the box, "
                         f"{float(a if side == 'lower' else b):g} {_unit(k)}".rstrip())
    else:
        lines.append("Binding there: nothing (an interior optimum; every margin is positive)")
    finite = {c: m for c, m in r.margins.items() if m != float("inf")}
    if finite:
        lines.append("Margins (>= 0 feasible): "
                     + ", ".join(f"{c} {m:.3g}" for c, m in finite.items()))
    lines.append(f"Designs evaluated: {r.evaluations}")
    if r.design is not None:
        lines += ["", design_text(r.design)]
    return "\n".join(lines)


def _cmd_optimize(args: argparse.Namespace) -> int:
    flag = "--minimize" if args.minimize is not None else "--maximize"
    objective = args.minimize if args.minimize is not None else args.maximize
    sense = "min" if args.minimize is not None else "max"
    vary = parse_vary(args.vary)
    targets = parse_targets(args.target)
    scenario = load_scenario(args)
    try:
        with progress_reporter(args) as progress:
            r = optimize(scenario, objective, vary, sense, targets, progress=progress)
    except ScenarioError as exc:
        raise ScenarioError(_flags(exc, flag)) from None
    if args.json:
        print_json(r.to_dict())
    else:
        print(summary_text(r, vary))
    return EXIT_OK if r.feasible else EXIT_INFEASIBLE


def front_text(ds) -> str:
    """Return the readable summary of a front: its size, ends and binding segments."""
    ka, kb = ds.attrs["objectives"].split(",")
    n = ds.sizes["point"]
    if n == 0:
        return f"NO FEASIBLE DESIGN: {ds.attrs.get('reason', '')}"
    lines = [f"front of {n} non-dominated designs ({ds.attrs['senses'].replace(',', ', ')}"
             f" of {ka}, {kb}); {ds.attrs['evaluations']} designs evaluated"]
    for k in (ka, kb):
        v = ds[k].values
        lines.append(f"  {_label(k)}: from {v.min():.6g} to {v.max():.6g} {_unit(k)}".rstrip())
    first = [str(s) for s in ds["binding_first"].values]
    start = 0
    lines.append("binding along the front (by " + _label(kb) + "):")
    for i in range(1, n + 1):
        if i == n or first[i] != first[start]:
            lo, hi = ds[kb].values[start], ds[kb].values[i - 1]
            lines.append(f"  points {start}-{i - 1} ({_label(kb)} {lo:.6g} to {hi:.6g}"
                         f" {_unit(kb)}): {first[start]}".replace(" )", ")"))
            start = i
    return "\n".join(lines)


def _cmd_pareto(args: argparse.Namespace) -> int:
    out = check_output_file("--out", args.out, NETCDF_SUFFIXES)
    figure = (check_output_file("--figure", args.figure, FIGURE_SUFFIXES)
              if args.figure else None)
    vary = parse_vary(args.vary)
    targets = parse_targets(args.target)
    scenario = load_scenario(args)
    objectives = [o.strip() for o in args.objectives.split(",")]
    try:
        with progress_reporter(args) as progress:
            ds = pareto(scenario, objectives, vary, targets, points=args.points,
                        progress=progress)
    except ScenarioError as exc:
        raise ScenarioError(_flags(exc, "--objectives")) from None
    write_netcdf(ds, out)
    written = [str(out)]
    if figure is not None and ds.sizes["point"]:
        from tetherdeploy.plotting import plt
        from tetherdeploy.plotting.pareto import plot_pareto

        fig = plot_pareto(ds)
        save_figure(fig, figure, dpi=120)
        plt.close(fig)
        written.append(str(figure))
    if args.json:
        ka, kb = ds.attrs["objectives"].split(",")
        print_json({"objectives": [ka, kb], "senses": ds.attrs["senses"].split(","),
                    "points": int(ds.sizes["point"]),
                    "evaluations": int(ds.attrs["evaluations"]),
                    "binding": [str(s) for s in ds["binding_first"].values],
                    "files": written})
    else:
        print(front_text(ds))
        print("wrote " + ", ".join(written))
    return EXIT_OK if ds.sizes["point"] else EXIT_INFEASIBLE


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vary", action="append", required=True, metavar="KEY=LO:HI",
                   help="a varied numeric scenario key with its bounds; one to four, e.g. "
                   "--vary deployment.turns=45:90")
    p.add_argument("--target", action="append", default=[], metavar="KEY=VALUE",
                   help="an equality constraint on a design key, met to 1e-9 relative "
                   "(repeatable), e.g. --target final_length=16")
    add_scenario_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_quiet_option(p)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the optimisation subcommands."""
    p = sub.add_parser(
        "optimize", help="the best feasible design over a box of one to four parameters",
        description="Minimise or maximise a design key (or a varied parameter) over a box "
        "of one to four scenario keys, within every [limits] constraint: a grid finds the "
        "basins, SLSQP refines on the constraint margins to 1e-6 of each span. A --target "
        "out of reach of the box is refused first, in one line. Exit 0 feasible optimum, "
        "1 nothing feasible in the box or a target out of reach, 2 bad input.")
    x = p.add_mutually_exclusive_group(required=True)
    x.add_argument("--minimize", metavar="KEY", help="the key to minimise, e.g. max_reel_speed")
    x.add_argument("--maximize", metavar="KEY", help="the key to maximise")
    _add_common(p)
    p.set_defaults(func=_cmd_optimize)

    p = sub.add_parser(
        "pareto", help="the trade-off front of two objectives, to netCDF (and a figure)",
        description="The non-dominated feasible designs of two objectives (each minimised; "
        "a leading '-' maximises it) over a box of one to four scenario keys.")
    p.add_argument("--objectives", required=True, metavar="A,B",
                   help="two keys, e.g. deployment.duration,max_reel_speed (-KEY maximises)")
    p.add_argument("--out", required=True, metavar="FILE.nc", help="netCDF file to write")
    p.add_argument("--figure", metavar="FILE.png", help="figure of the front to write")
    p.add_argument("--points", type=int, default=200, metavar="N",
                   help="levels along the front (default 200)")
    _add_common(p)
    p.set_defaults(func=_cmd_pareto)
