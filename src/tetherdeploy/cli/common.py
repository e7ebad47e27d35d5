"""Pieces every subcommand shares: scenario options, exit codes, JSON and tables."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import Scenario

#: Exit codes of the command-line contract.
EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse API
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    """Add ``--config FILE`` and repeatable ``--set section.key=value``."""
    p.add_argument("--config", metavar="FILE", help="scenario TOML file (default: built-in)")
    p.add_argument(
        "--set",
        metavar="SECTION.KEY=VALUE",
        action="append",
        default=[],
        help="override one scenario value (repeatable), e.g. --set deployment.turns=80",
    )


def load_scenario(args: argparse.Namespace) -> Scenario:
    """Return the scenario selected by ``--config`` and ``--set``."""
    scenario = Scenario.from_toml(args.config) if args.config else Scenario.default()
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise ScenarioError(f"--set {item!r} is not allowed: expected SECTION.KEY=VALUE")
        overrides[key.strip()] = value.strip()
    return scenario.with_overrides(overrides)


def _json_default(x: Any) -> Any:
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"cannot encode {type(x).__name__}")


def _finite(obj: Any) -> Any:
    """Replace non-finite floats (not valid JSON) by strings "inf", "-inf", "nan"."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout."""
    print(json.dumps(_finite(obj), default=_json_default, indent=2))


def table(rows: list[tuple[str, str, str]], title: str = "") -> str:
    """Return a plain-text table of (quantity, value, unit) rows."""
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [title] if title else []
    lines += [f"  {a:<{w0}}  {b:>{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)
