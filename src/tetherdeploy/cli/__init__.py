"""The ``tetherdeploy`` command line; it calls only the public API.

Exit codes: 0 done (design feasible), 1 done but infeasible, 2 bad input (one line on
stderr, no traceback; every argument is checked before any work), 3 an I/O or
infrastructure failure (disk full, permissions, a locked store, workers lost: one line),
130 interrupted by Ctrl-C, 143 by SIGTERM (one line, at any moment: see
:mod:`tetherdeploy.cli.interrupts`). ``tetherdeploy`` alone prints the command list on
stderr and exits 2; ``tetherdeploy --version`` prints the version. Every size option
has a cap (:data:`tetherdeploy.cli.common.SIZE_LIMITS`), checked before any work.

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
        compare_command,
        design_commands,
        export_command,
        montecarlo_command,
        optimize_command,
        simulate_command,
        study_commands,
    )

    return [design_commands, study_commands, simulate_command, montecarlo_command,
            optimize_command, compare_command, export_command]


def build_parser():
    """Return the argument parser (a :class:`~tetherdeploy.cli.common.OneLineParser`)."""
    from tetherdeploy import __version__
    from tetherdeploy.cli.common import OneLineParser

    parser = OneLineParser(
        prog="tetherdeploy",
        description="Design and verify the deployment of a rotating two-body space tether.",
        epilog="Exit codes: 0 done, 1 infeasible or missed, 2 bad input, 3 I/O or "
        "infrastructure failure, 130 interrupted (143 by SIGTERM). 'tetherdeploy COMMAND "
        "--help' "
        "describes a command.",
    )
    parser.add_argument("--version", action="version", version=f"tetherdeploy {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser,
                                metavar="COMMAND", title="commands")
    for module in command_modules():
        module.register(sub)
    from tetherdeploy.cli.common import document_size_limits

    document_size_limits(sub)
    return parser


def _compile_notice(args) -> None:
    """Say once on stderr, when compiling starts, what compiles and about how long."""
    from tetherdeploy.compile_cache import cache_dir, notify_before_compiling

    def say(plan) -> None:
        sys.stderr.write(f"tetherdeploy {args.command}: compiling {plan.describe()} for the "
                         f"first run on this machine, about {plan.seconds:.0f} s (cached in "
                         f"{cache_dir()['directory']}) ...\n")
        sys.stderr.flush()

    model = "elastic" if args.command == "run" else getattr(args, "model", None)
    notify_before_compiling(say, models=[model] if model else [])


#: A message longer than this is cut (a value is echoed capped where it is made; this
#: is the last guard).
_MESSAGE_LIMIT = 2000


def _error(command: str, message: str) -> None:
    if len(message) > _MESSAGE_LIMIT:
        message = f"{message[:_MESSAGE_LIMIT - 20]}... ({len(message)} characters)"
    sys.stderr.write(f"tetherdeploy {command}: error: {message}\n")


def _one_line_warnings(command: str):
    """Return a ``warnings.showwarning`` that writes each warning as one line."""
    from tetherdeploy.cli.common import one_line

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        stream = file if file is not None else sys.stderr
        try:
            stream.write(f"tetherdeploy {command}: warning: {one_line(message)}\n")
        except (OSError, ValueError):  # stderr closed: nothing to say it on
            pass

    return show


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Ctrl-C and SIGTERM handlers are installed here too when the entry point has not
    installed them (the console script and ``python -m tetherdeploy`` install them
    first), and put back on return.
    """
    from tetherdeploy.cli import interrupts

    previous = interrupts.install()
    try:
        return _main(argv)
    finally:
        if previous is None:  # the entry point's handlers: from here a signal is late
            interrupts.command_returned()
        interrupts.restore(previous)


def _main(argv: list[str] | None) -> int:
    import warnings

    from tetherdeploy.cli import interrupts

    try:
        parser = build_parser()
        from tetherdeploy.cli.common import (
            EXIT_IO,
            check_sizes,
            describe_os_error,
            flag_message,
        )
    except KeyboardInterrupt as exc:
        sys.stderr.write(interrupts.interrupted_line(None, exc).replace(
            ": interrupted", ": interrupted while starting"))
        return interrupts.exit_code(exc)
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:  # the command list, as a usage error (argparse's exit code)
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    args = parser.parse_args(argv)
    args.argv = argv  # for the command that resumes an interrupted study
    interrupts.set_command(args.command)
    shown = warnings.showwarning
    warnings.showwarning = _one_line_warnings(args.command)
    try:
        check_sizes(args)  # every size option within its cap, before any work
        _compile_notice(args)
        code = args.func(args)
        # A command that caught the interrupt itself (to say what is kept) returns 130.
        return interrupts.exit_code() if code == _EXIT_INTERRUPTED else code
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
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (interrupts.Terminated)
        sys.stderr.write(interrupts.interrupted_line(args.command, exc))
        return interrupts.exit_code(exc)
    finally:
        warnings.showwarning = shown
