"""The ``tetherdeploy`` command line; it calls only the public API.

Exit codes: 0 done (design feasible), 1 done but infeasible, 2 bad input (one line on
stderr, no traceback; every argument is checked before any work), 3 an I/O or
infrastructure failure (disk full, permissions, a locked store, workers lost: one line),
130 interrupted. ``tetherdeploy`` alone prints the command list on stderr and exits 2;
``tetherdeploy --version`` prints the version.
"""

from __future__ import annotations

import sys

from tetherdeploy import __version__
from tetherdeploy.cli import design_commands, montecarlo_command, simulate_command, study_commands
from tetherdeploy.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_IO,
    OneLineParser,
    describe_os_error,
    flag_message,
)
from tetherdeploy.errors import TetherDeployError, exit_code_of

#: Modules that each add their subcommands with ``register(subparsers)``.
COMMAND_MODULES = [design_commands, study_commands, simulate_command, montecarlo_command]


def build_parser() -> OneLineParser:
    """Return the argument parser with every subcommand."""
    parser = OneLineParser(
        prog="tetherdeploy",
        description="Design and verify the deployment of a rotating two-body space tether.",
        epilog="Exit codes: 0 done, 1 infeasible or missed, 2 bad input, 3 I/O or "
        "infrastructure failure, 130 interrupted. 'tetherdeploy COMMAND --help' "
        "describes a command.",
    )
    parser.add_argument("--version", action="version", version=f"tetherdeploy {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser,
                                metavar="COMMAND", title="commands")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def _error(command: str, message: str) -> None:
    sys.stderr.write(f"tetherdeploy {command}: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:  # the command list, as a usage error (argparse's exit code)
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    args = parser.parse_args(argv)
    args.argv = argv  # for the command that resumes an interrupted study
    try:
        return args.func(args)
    except TetherDeployError as exc:  # bad input (2), or an I/O or infrastructure fault (3)
        _error(args.command, flag_message(exc, args.command))
        return exit_code_of(exc)
    except OSError as exc:  # writing the results failed after the work: disk full, ...
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _error(args.command, f"I/O error: {where}{describe_os_error(exc)}")
        return EXIT_IO
    except KeyboardInterrupt:
        sys.stderr.write(f"tetherdeploy {args.command}: interrupted\n")
        return EXIT_INTERRUPTED
