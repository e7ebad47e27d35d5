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
from tetherdeploy.scenario import Scenario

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
    "add_model_option",
    "add_scenario_options",
    "check_output_dir",
    "check_output_file",
    "check_scheduler",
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
        sys.stderr.write(f"{self.prog}: error: {one_line(message)}\n")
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
FLAGS: dict[str, dict[str, str]] = {
    "simulate": {"compensate = False": "--no-compensate", "t_end": "--t-end",
                 "model": "--model", "seed": "--seed", "law": "--law"},
    "sweep": {"restart=True": "--restart", "model": "--model",
              "time_samples": "--time-samples", **_EXECUTOR_FLAGS},
    # replan_stop keeps its name: the message names the closed loop's parameter.
    "montecarlo": {"restart=True": "--restart", "t_end": "--t-end", "runs": "--runs",
                   "seed": "--seed", **_EXECUTOR_FLAGS},
    "figures": {"model": "--model", "formats": "--format", **_EXECUTOR_FLAGS},
    "report": {"model": "--model"},
    "range": {"grid": "--grid", "lower": "--from", "upper": "--to",
              "parameter": "PARAM"},
    "solve": {"target": "--target", "parameter": "--for"},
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


def _huge_integer(data: Any, prefix: str = "") -> tuple[str, int] | None:
    """Return the first (key, value) of `data` holding an integer no float can hold."""
    if isinstance(data, dict):
        for k, v in data.items():
            found = _huge_integer(v, f"{prefix}{k}.")
            if found:
                return found
    elif isinstance(data, int) and not isinstance(data, bool):
        try:
            float(data)
        except OverflowError:
            return prefix.rstrip("."), data
    return None


def load_scenario(args: argparse.Namespace) -> Scenario:
    """Return the scenario selected by ``--config`` and ``--set``.

    Raises
    ------
    ScenarioError
        The file is missing, a folder, unreadable, not UTF-8, not TOML, or holds an
        integer too large for a float; or a ``--set`` is not ``SECTION.KEY=VALUE``, or
        the scenario refuses a value.
    """
    scenario = _read_config(args.config) if args.config else Scenario.default()
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise ScenarioError(f"--set {item!r} is not allowed: expected SECTION.KEY=VALUE")
        overrides[key.strip()] = value.strip()
    try:
        return scenario.with_overrides(overrides)
    except OverflowError:  # a number beyond any float
        raise ScenarioError("--set: a value is too large: expected a finite number") from None


def _read_config(path_text: str) -> Scenario:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib

    path = Path(path_text)
    where = f"--config {path_text!r}"
    if path.is_dir():
        raise ScenarioError(f"{where} is a folder: expected a scenario TOML file")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{where}: no such file") from None
    except OSError as exc:
        raise ScenarioError(f"{where} cannot be read: {describe_os_error(exc)}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{where} is not UTF-8 text (byte {exc.start}): expected a "
                            "scenario TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where} is not valid TOML: {one_line(exc)}") from None
    huge = _huge_integer(data)
    if huge:
        key, value = huge
        digits = len(str(abs(value)))
        raise ScenarioError(f"{where}: {key} = an integer of {digits} digits is not allowed: "
                            "expected a finite number")
    try:
        return Scenario.from_dict(data)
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
