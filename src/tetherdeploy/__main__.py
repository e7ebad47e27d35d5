"""Run the command-line interface: ``python -m tetherdeploy`` (and the console script).

The handlers of Ctrl-C (SIGINT) and SIGTERM are installed before anything else and kept
until the process ends (:mod:`tetherdeploy.cli.interrupts`): a signal at any moment,
while NumPy, SciPy and Numba load (about a second), while a command runs, or in the
moment after its last line, ends with one line and exit code 130 (143 for SIGTERM).
"""

import sys
from typing import NoReturn


def entry() -> NoReturn:
    """Run the command line and end the process with its exit code (never returns)."""
    from tetherdeploy.cli.interrupts import exit_code, finish, install, interrupted_line

    install()
    try:
        from tetherdeploy.cli import main

        code = main()
    except KeyboardInterrupt as exc:  # while importing, or between main()'s own handlers
        sys.stderr.write(interrupted_line(None, exc))
        code = exit_code(exc)
    except SystemExit as exc:  # argparse's --help, --version and usage errors
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        if not isinstance(exc.code, (int, type(None))):
            sys.stderr.write(f"{exc.code}\n")
    finish(code)


if __name__ == "__main__":
    raise SystemExit(entry())
