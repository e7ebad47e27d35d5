"""Run the command-line interface: ``python -m tetherdeploy``.

Ctrl-C while the command line is still importing (NumPy, SciPy, Numba: about a second)
ends with one line and exit code 130, as it does once a command runs.
"""

import sys


def entry() -> int:
    """Import the command line and run it; Ctrl-C during the imports exits 130."""
    try:
        from tetherdeploy.cli import main
    except KeyboardInterrupt:
        sys.stderr.write("tetherdeploy: interrupted while starting\n")
        return 130
    try:
        return main()
    except KeyboardInterrupt:  # between main()'s own handlers (argument parsing)
        sys.stderr.write("tetherdeploy: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(entry())
