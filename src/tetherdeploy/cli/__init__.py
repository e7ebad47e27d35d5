"""The ``tetherdeploy`` command line; it calls only the public API.

Exit codes: 0 done (design feasible), 1 done but infeasible, 2 bad input (one line on
stderr, no traceback; every argument is checked before any work), 3 an I/O or
infrastructure failure (disk full, permissions, a locked store, workers lost: one line),
130 interrupted. ``tetherdeploy`` alone prints the command list on stderr and exits 2;
``tetherdeploy --version`` prints the version.

The subcommands (and NumPy, SciPy, Numba behind them) are imported inside :func:`main`,
so that Ctrl-C while they load is one line and exit code 130 too.
"""

from __future__ import annotations

import os
import sys

from tetherdeploy.errors import EXIT_BAD_INPUT, TetherDeployError, exit_code_of

#: Exit code after Ctrl-C (128 + SIGINT), and after a closed output pipe (128 + SIGPIPE).
_EXIT_INTERRUPTED, _EXIT_PIPE = 130, 141


def command_modules() -> list:
    """Return the modules that each add their subcommands with ``register(subparsers)``."""
    from tetherdeploy.cli import (
        design_commands,
        montecarlo_command,
        optimize_command,
        simulate_command,
        study_commands,
    )

    return [design_commands, study_commands, simulate_command, montecarlo_command,
            optimize_command]


def build_parser():
    """Return the argument parser (a :class:`~tetherdeploy.cli.common.OneLineParser`)."""
    from tetherdeploy import __version__
    from tetherdeploy.cli.common import OneLineParser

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
    for module in command_modules():
        module.register(sub)
    return parser


def _compile_notice(args) -> None:
    """Say once on stderr, when compiling starts, what compiles and about how long."""
    from tetherdeploy.core.compile_cache import cache_dir, notify_before_compiling

    def say(plan) -> None:
        sys.stderr.write(f"tetherdeploy {args.command}: compiling {plan.describe()} for the "
                         f"first run on this machine, about {plan.seconds:.0f} s (cached in "
                         f"{cache_dir()['directory']}) ...\n")
        sys.stderr.flush()

    model = "elastic" if args.command == "run" else getattr(args, "model", None)
    notify_before_compiling(say, models=[model] if model else [])


def _error(command: str, message: str) -> None:
    sys.stderr.write(f"tetherdeploy {command}: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    try:
        parser = build_parser()
        from tetherdeploy.cli.common import EXIT_IO, describe_os_error, flag_message
    except KeyboardInterrupt:
        sys.stderr.write("tetherdeploy: interrupted while starting\n")
        return _EXIT_INTERRUPTED
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:  # the command list, as a usage error (argparse's exit code)
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    args = parser.parse_args(argv)
    args.argv = argv  # for the command that resumes an interrupted study
    _compile_notice(args)
    try:
        return args.func(args)
    except TetherDeployError as exc:  # bad input (2), or an I/O or infrastructure fault (3)
        _error(args.command, flag_message(exc, args.command))
        return exit_code_of(exc)
    except BrokenPipeError:  # the reader of stdout went away (`| head`): end quietly
        try:  # no "Exception ignored" when Python flushes stdout at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file (tests, embedding)
            pass
        return _EXIT_PIPE
    except OSError as exc:  # writing the results failed after the work: disk full, ...
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _error(args.command, f"I/O error: {where}{describe_os_error(exc)}")
        return EXIT_IO
    except KeyboardInterrupt:
        sys.stderr.write(f"tetherdeploy {args.command}: interrupted\n")
        return _EXIT_INTERRUPTED
