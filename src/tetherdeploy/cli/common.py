"""Pieces every subcommand shares: scenario options, exit codes, JSON and tables.

The command-line contract lives here: every argument is checked before any work
(paths with :func:`check_output_file` / :func:`check_output_dir`, the Dask address with
:func:`check_scheduler`, the scenario with :func:`load_scenario`), and every refusal is
one line on stderr whose parameter names are the flags the user typed
(:func:`flag_message`).
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import re
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Any

from tetherdeploy.errors import EXIT_INFRASTRUCTURE, ScenarioError
from tetherdeploy.scenario import ECHO_LIMIT, Scenario, echo, read_toml

#: Exit codes of the command-line contract: done, done but infeasible (or missed),
#: bad input, I/O or infrastructure failure, interrupted (128 + SIGINT).
EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2
EXIT_IO = EXIT_INFRASTRUCTURE
EXIT_INTERRUPTED = 130

#: Name endings of the netCDF files that ``simulate``, ``sweep`` and ``montecarlo`` write.
NETCDF_SUFFIXES = (".nc", ".nc4", ".h5", ".netcdf")
#: Seeds are stored in the netCDF files as 64-bit integers.
MAX_SEED = 2**63 - 1

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INFEASIBLE",
    "EXIT_INTERRUPTED",
    "EXIT_IO",
    "EXIT_OK",
    "FLAGS",
    "MAX_SEED",
    "NETCDF_SUFFIXES",
    "OneLineParser",
    "add_ignore_cable_mass_option",
    "add_model_option",
    "add_scenario_options",
    "check_output_dir",
    "check_output_file",
    "check_scheduler",
    "check_sizes",
    "document_size_limits",
    "probe_scheduler",
    "command_line",
    "describe_os_error",
    "flag_message",
    "load_scenario",
    "one_line",
    "print_json",
    "strict_json",
    "table",
]


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse API
        # argparse quotes the value it refuses: echo at most ~60 characters of it.
        message = re.sub(rf"'([^']{{{ECHO_LIMIT + 1},}})'",
                         lambda m: echo(m.group(1)), one_line(message))
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def one_line(text: str) -> str:
    """Return `text` with every run of white space (newlines included) made one space."""
    return " ".join(str(text).split())


# --- parameter names -> flags -----------------------------------------------------
#: Per subcommand: how the library's messages name a parameter -> the flag that sets
#: it. A plain name (``t_end``) is replaced where it is followed by ``=``, a quote, a
#: number or an address (``t_end = 10``, ``model 'foo'``, ``scheduler tcp://...``),
#: never inside a word or a scenario key
#: (``control.replan_stop``) and never in prose; an entry with other characters
#: (``restart=True``) is replaced verbatim.
_EXECUTOR_FLAGS = {"scheduler": "--scheduler", "workers": "--workers",
                   "dask_workers": "--dask-workers", "batch_size": "--batch-size"}
#: The commands without ``--ignore-cable-mass`` name the one that has it.
_NO_IGNORE_MASS = {"(--ignore-cable-mass)": "(`tetherdeploy simulate --ignore-cable-mass`)"}
FLAGS: dict[str, dict[str, str]] = {
    "simulate": {"compensate = False": "--no-compensate", "t_end": "--t-end",
                 "model": "--model", "seed": "--seed", "law": "--law"},
    "sweep": {"restart=True": "--restart", "model": "--model",
              "time_samples": "--time-samples", **_EXECUTOR_FLAGS, **_NO_IGNORE_MASS},
    # replan_stop keeps its name: the message names the closed loop's parameter.
    "montecarlo": {"restart=True": "--restart", "t_end": "--t-end", "runs": "--runs",
                   "seed": "--seed", **_EXECUTOR_FLAGS, **_NO_IGNORE_MASS},
    "figures": {"model": "--model", "formats": "--format", **_EXECUTOR_FLAGS,
                **_NO_IGNORE_MASS},
    "report": {"model": "--model"},
    "range": {"grid": "--grid", "lower": "--from", "upper": "--to",
              "parameter": "PARAM"},
    "solve": {"target": "--target", "parameter": "--for", "lower": "--from",
              "upper": "--to"},
    "compare": {"laws": "--laws", "model": "--model", "runs": "--runs", "seed": "--seed",
                "t_end": "--t-end"},
    "design": {}, "scenario": {}, "run": {},
}

_FOLLOWS = r"(?=\s*=|\s+['\"]|\s+[-+]?\d|\s+\w+://)"


def flag_message(exc: BaseException | str, command: str) -> str:
    """Return the message of `exc` (one line) with parameter names made flags.

    Parameters
    ----------
    exc : exception or str
        A library error, whose message names parameters as the Python API does
        (``t_end = 10 is not allowed``).
    command : str
        The subcommand: its entry of :data:`FLAGS` says which flag sets which parameter.

    Returns
    -------
    str
        The message with the flags the user typed: ``--t-end = 10 is not allowed``.
    """
    text = one_line(str(exc))
    for name, flag in FLAGS.get(command, {}).items():
        if re.fullmatch(r"\w+", name):
            text = re.sub(rf"(?<![\w.\-']){name}{_FOLLOWS}", flag, text)
        else:
            text = text.replace(name, flag)
    return text


# --- scenario ---------------------------------------------------------------------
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
    """Return the scenario selected by ``--config`` and ``--set``.

    Raises
    ------
    ScenarioError
        The file is missing, a folder, not a regular file, over 1 MiB, unreadable, not
        UTF-8, not TOML, or holds a key the scenario does not know or a value of the
        wrong type (text where a number goes); or a ``--set`` is not
        ``SECTION.KEY=VALUE``, or the scenario refuses a value.
    """
    scenario = _read_config(args.config) if args.config else Scenario.default()
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise ScenarioError(f"--set {echo(item)} is not allowed: expected "
                                "SECTION.KEY=VALUE")
        overrides[key.strip()] = value.strip()  # text: read as a number where one goes
    try:
        scenario = scenario.with_overrides(overrides)
    except OverflowError:  # a number beyond any float
        raise ScenarioError("--set: a value is too large: expected a finite number") from None
    _refuse_baseline(scenario, getattr(args, "command", None))
    if getattr(args, "command", None) not in ORBIT_COMMANDS:
        from tetherdeploy.feedforward import orbit_cable_problem  # the law's modules: on use

        problem = orbit_cable_problem(scenario)  # refused before a study reads it as infeasible
        if problem is not None:
            raise ScenarioError(problem)
    return scenario


#: The commands that judge the scenario's orbit and cable themselves (the design refuses
#: what it cannot design, a sweep marks such a point invalid with its reason, the flight
#: refuses what it cannot fly); the others search over designs (``run`` too: its report
#: gives the permissible ranges and the region map) and refuse at once an orbit and cable
#: that they do not take (:func:`~tetherdeploy.feedforward.orbit_cable_problem`).
ORBIT_COMMANDS = ("scenario", "design", "sweep", "simulate", "montecarlo", "compare",
                  "export")


#: The commands that design and fly any ``law.kind``; the others study the paper's law.
LAW_COMMANDS = ("scenario", "design", "run", "simulate", "montecarlo", "compare")


def _refuse_baseline(scenario: Scenario, command: str | None) -> None:
    """Refuse a baseline ``law.kind`` in a command that studies the paper's law only."""
    kind = scenario.law.kind
    if kind == "paper" or command is None or command in LAW_COMMANDS:
        return
    also = " (report --compare compares it with the paper's)" if command == "report" else ""
    raise ScenarioError(
        f"law.kind = {kind!r} is not allowed with {command}: it studies the paper's law "
        f"only{also}; expected 'paper' (the baselines fly in "
        + ", ".join(c for c in LAW_COMMANDS if c != "scenario") + ")")


def _read_config(path_text: str) -> Scenario:
    where = f"--config {echo(path_text)}"
    data = read_toml(path_text, where)
    try:
        return Scenario.from_dict(data, where=where)
    except OverflowError:
        raise ScenarioError(f"{where}: a value is too large: expected a finite number") \
            from None


def add_model_option(p: argparse.ArgumentParser, *, default: str | None, help: str,
                     alias: str | None = None) -> None:
    """Add ``--model MODEL`` (choices: :data:`tetherdeploy.MODELS`), maybe with an alias.

    The alias (``--simulate`` on ``sweep`` and ``report``) is the older spelling; it
    sets the same option and still works.
    """
    from tetherdeploy import MODELS

    names = ["--model"] + ([alias] if alias else [])
    help = f"{help}; MODEL is one of {', '.join(MODELS)}"
    if alias:
        help += f" ({alias} MODEL is the older spelling of --model and still works)"
    p.add_argument(*names, dest="model", choices=list(MODELS), default=default,
                   metavar="MODEL", help=help)


# --- sizes ------------------------------------------------------------------------
#: The largest value of each size option (its ``dest``: flag, cap), checked by
#: :func:`check_sizes` before any work: beyond them a study would not fit in memory or
#: in any sensible time (``range --grid 1000000000000`` asked for 7.28 TiB).
SIZE_LIMITS: dict[str, tuple[str, int]] = {
    "grid": ("--grid", 100_000),
    "points": ("--points", 10_000),
    "time_samples": ("--time-samples", 100_000),
    "workers": ("--workers", 1024),
    "dask_workers": ("--dask-workers", 1024),
    "batch_size": ("--batch-size", 10_000_000),
}


def check_sizes(args: argparse.Namespace) -> None:
    """Refuse a size option above its cap in :data:`SIZE_LIMITS`, before any work."""
    for dest, (flag, cap) in SIZE_LIMITS.items():
        value = getattr(args, dest, None)
        if isinstance(value, int) and not isinstance(value, bool) and value > cap:
            raise ScenarioError(f"{flag} {echo(value)} is not allowed: expected at most "
                                f"{cap}")


def document_size_limits(subparsers: argparse._SubParsersAction) -> None:
    """Add "(at most N)" to the help of every size option of every subcommand."""
    for parser in subparsers.choices.values():
        for action in parser._actions:
            limit = SIZE_LIMITS.get(action.dest)
            if limit and action.option_strings and action.help and \
                    "at most" not in action.help:
                action.help += f" (at most {limit[1]})"


def add_ignore_cable_mass_option(p: argparse.ArgumentParser, what: str = "") -> None:
    """Add ``--ignore-cable-mass`` (the Python API's ``ignore_cable_mass``)."""
    p.add_argument("--ignore-cable-mass", action="store_true",
                   help="fly a cable with mass (tether.linear_density > 0) in a massless "
                   "model anyway, to see what the massless approximation costs (a note says "
                   "so); refused without it" + what)

# --- progress ---------------------------------------------------------------------
def add_quiet_option(p: argparse.ArgumentParser) -> None:
    """Add ``--quiet``: no progress on stderr."""
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (a bar on a terminal, a line every 10 %% "
                   "otherwise)")


def progress_reporter(args: argparse.Namespace):
    """Return the command's :class:`~tetherdeploy.progress.ProgressReporter` on stderr.

    Silent with ``--quiet``. Use it as a context manager around one long call, so that
    its bar is cleared before the command prints.
    """
    from tetherdeploy.progress import ProgressReporter

    return ProgressReporter(enabled=not getattr(args, "quiet", False))


# --- paths ------------------------------------------------------------------------
def describe_os_error(exc: OSError) -> str:
    """Return an OS error in words, one line: ``No space left on device``."""
    if exc.errno:
        words = os.strerror(exc.errno)
    else:
        words = one_line(exc) or type(exc).__name__
    return words


def _probe_write(flag: str, folder: Path, what: str) -> None:
    """Create and remove a file in `folder`; refuse (bad input) when that fails."""
    try:
        fd, name = tempfile.mkstemp(prefix=".tetherdeploy-probe-", dir=folder)
    except OSError as exc:
        why = describe_os_error(exc)
        if exc.errno == errno.EROFS:
            why = "the file system is read-only"
        raise ScenarioError(f"{flag} {what}: cannot write into folder {str(folder)!r} "
                            f"({why})") from None
    os.close(fd)
    os.unlink(name)


def _existing_parent(flag: str, path: Path, what: str) -> Path:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise ScenarioError(f"{flag} {what}: folder {str(parent)!r} does not exist; "
                            "create it first")
    if not parent.is_dir():
        raise ScenarioError(f"{flag} {what}: {str(parent)!r} is a file, not a folder")
    return parent


def check_output_file(flag: str, path_text: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Check, before any work, that a file can be written at `path_text`.

    Parameters
    ----------
    flag : str
        The option, for the message (``--out``).
    path_text : str
        The path the user gave.
    suffixes : tuple of str, optional
        Allowed name endings (lower case, with the dot), e.g. ``(".nc",)``.

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        The path is a folder, has the wrong ending, its folder does not exist (the tool
        never creates a missing folder), or nothing can be written there (permissions,
        a read-only file system); or the file exists and cannot be overwritten.
    """
    path = Path(path_text)
    what = repr(path_text)
    if not path_text.strip():
        raise ScenarioError(f"{flag} '' is not allowed: expected a file name")
    if path.is_dir():
        raise ScenarioError(f"{flag} {what} is a folder: expected the name of a file to "
                            "write")
    if suffixes and path.suffix.lower() not in suffixes:
        raise ScenarioError(f"{flag} {what} is not allowed: expected a file name ending in "
                            + " or ".join(suffixes))
    parent = _existing_parent(flag, path, what)
    if path.exists() and not os.access(path, os.W_OK):
        raise ScenarioError(f"{flag} {what}: the file exists and is read-only")
    _probe_write(flag, parent, what)
    return path


def check_output_dir(flag: str, path_text: str) -> Path:
    """Check, before any work, that files can be written into the folder `path_text`.

    The folder itself is created when missing (by the command, after the checks); its
    parent folder must exist.

    Raises
    ------
    ScenarioError
        The path is a file, its parent folder does not exist, or nothing can be written
        there (permissions, a read-only file system).
    """
    path = Path(path_text)
    what = repr(path_text)
    if not path_text.strip():
        raise ScenarioError(f"{flag} '' is not allowed: expected a folder")
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"{flag} {what} is a file: expected a folder")
    if path.is_dir():
        _probe_write(flag, path, what)
    else:
        _probe_write(flag, _existing_parent(flag, path, what), what)
    return path


#: Address schemes of a Dask scheduler (those of ``distributed``'s comms).
SCHEDULER_SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://")


def check_scheduler(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is not ``tcp://HOST:PORT`` (or tls, ucx, inproc)."""
    if address is None:
        return
    rest = address.split("://", 1)[1] if "://" in address else ""
    if not address.startswith(SCHEDULER_SCHEMES) or not rest.strip():
        raise ScenarioError(f"--scheduler {address!r} is not allowed: expected the address "
                            "of a Dask scheduler, tcp://HOST:PORT (or tls://, ucx://, "
                            "inproc://)")
    if address.startswith(("tcp://", "tls://")):
        host, sep, port = rest.rstrip("/").rpartition(":")
        if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ScenarioError(f"--scheduler {address!r} is not allowed: expected "
                                "tcp://HOST:PORT with a port from 1 to 65535")
    if address.startswith("tcp://"):
        probe_scheduler(address)


#: Seconds a ``--scheduler`` host has to send the first bytes of a Dask handshake.
SCHEDULER_PROBE_TIMEOUT = 5.0
#: A Dask handshake is a few hundred bytes; a first frame beyond this is not one.
_HANDSHAKE_MAX_BYTES = 1 << 20


def _receive(sock, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Check that the host at a ``tcp://`` `address` speaks Dask, before any work.

    A Dask scheduler sends its handshake (one length-prefixed message) as soon as it
    accepts a connection. A host that sends something else is refused at once, instead
    of the client reading its bytes as a length ("Unable to allocate 3.07 EiB").

    Raises
    ------
    ScenarioError
        The host sent bytes that are not a Dask handshake, or closed the connection.
    ExecutorError
        The host accepted the connection but sent nothing within `timeout` (default
        :data:`SCHEDULER_PROBE_TIMEOUT`). A host that refuses the connection or does not
        answer is left to the executor, which says so (exit 3).
    """
    import socket
    import struct

    from tetherdeploy.errors import ExecutorError

    timeout = SCHEDULER_PROBE_TIMEOUT if timeout is None else timeout
    host, _, port = address.split("://", 1)[1].rstrip("/").rpartition(":")
    host = host.strip("[]")
    try:
        sock = socket.create_connection((host, int(port)), timeout=timeout)
    except OSError:  # refused, unreachable, unknown host: the executor reports it
        return
    not_dask = (f"--scheduler {address}: the host there is not a Dask scheduler (it "
                "answered {what}); expected the address of a running `dask scheduler`")
    with sock:
        try:
            header = _receive(sock, 8)
            size = struct.unpack("Q", header)[0] if len(header) == 8 else None
            if size is None:
                raise ScenarioError(not_dask.format(
                    what=f"{len(header)} bytes and closed the connection"))
            if not 16 <= size <= _HANDSHAKE_MAX_BYTES:
                raise ScenarioError(not_dask.format(
                    what=f"bytes that are no Dask message: {echo(header)}"))
            body = _receive(sock, min(size, 8 + 8 * 64))
        except TimeoutError:
            raise ExecutorError(f"--scheduler {address}: the host accepted the connection "
                                f"but sent no Dask handshake within {timeout:g} s; is it a "
                                "Dask scheduler?") from None
        except OSError as exc:
            raise ScenarioError(not_dask.format(
                what=f"then failed: {describe_os_error(exc)}")) from None
    frames = struct.unpack("Q", body[:8])[0] if len(body) >= 8 else 0
    if not 1 <= frames <= 64 or 8 * (1 + frames) > size:
        raise ScenarioError(not_dask.format(
            what=f"a message that is no Dask handshake: {echo(header + body[:16])}"))


def command_line(args: argparse.Namespace | None = None) -> str:
    """Return the command as the user typed it, quoted for a shell (to resume it).

    The arguments are those :func:`tetherdeploy.cli.main` parsed (``args.argv``), else
    ``sys.argv``.
    """
    argv = getattr(args, "argv", None)
    argv = sys.argv[1:] if argv is None else argv
    return "tetherdeploy " + " ".join(shlex.quote(a) for a in argv)


# --- output -----------------------------------------------------------------------
def _json_default(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return _finite(x.tolist())
    if hasattr(x, "item"):
        return _finite(x.item())
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"cannot encode {type(x).__name__}")


def _finite(obj: Any) -> Any:
    """Replace non-finite floats (not valid JSON) by strings "inf", "-inf", "nan"."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(float(obj))
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def strict_json(obj: Any, indent: int | None = 2) -> str:
    """Return `obj` as strict JSON: non-finite floats become "inf", "-inf", "nan"."""
    return json.dumps(_finite(obj), default=_json_default, indent=indent, allow_nan=False)


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout."""
    print(strict_json(obj))


def table(rows: list[tuple[str, str, str]], title: str = "") -> str:
    """Return a plain-text table of (quantity, value, unit) rows."""
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [title] if title else []
    lines += [f"  {a:<{w0}}  {b:>{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)
