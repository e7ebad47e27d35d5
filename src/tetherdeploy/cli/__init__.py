"""The ``tetherdeploy`` command line; it calls only the public API.

Exit codes: 0 done (design feasible), 1 done but infeasible, 2 bad input (one line on
stderr, no traceback).
"""

from __future__ import annotations

import sys

from tetherdeploy.cli import design_commands, montecarlo_command, simulate_command, study_commands
from tetherdeploy.cli.common import EXIT_BAD_INPUT, OneLineParser
from tetherdeploy.errors import TetherDeployError

#: Modules that each add their subcommands with ``register(subparsers)``.
COMMAND_MODULES = [design_commands, study_commands, simulate_command, montecarlo_command]


def build_parser() -> OneLineParser:
    """Return the argument parser with every subcommand."""
    parser = OneLineParser(
        prog="tetherdeploy",
        description="Design and verify the deployment of a rotating two-body space tether.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except TetherDeployError as exc:
        sys.stderr.write(f"tetherdeploy {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write(f"tetherdeploy {args.command}: interrupted\n")
        return 130
