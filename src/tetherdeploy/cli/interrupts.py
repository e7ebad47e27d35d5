"""Ctrl-C and SIGTERM at any moment of a command: one line, exit code 130 or 143.

:func:`install` runs first in the entry point and its handlers stay until the process
ends. SIGINT raises :class:`KeyboardInterrupt` and SIGTERM raises :class:`Terminated`
(a ``KeyboardInterrupt``), so every ``except KeyboardInterrupt`` of the command line
handles both: the worker pools are shut down on the way out and the command says, in
one line, what is kept.

After the command has returned, :func:`finish` ends the process itself: it joins the
threads and runs the exit functions (worker pools, semaphores, temporary files) while
the handlers only *record* a signal, then reports a recorded signal in one line and
leaves with :func:`os._exit`. Python's own shutdown, which gives the signals back to
their default actions before it tears the modules down (a few tenths of a second after
the last line, in which Ctrl-C used to kill the process silently), never runs.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType
from typing import Any, NoReturn

__all__ = ["EXIT_INTERRUPTED", "EXIT_TERMINATED", "Terminated", "exit_code", "finish",
           "install", "restore", "set_command"]

#: Exit codes: 128 + SIGINT (Ctrl-C), 128 + SIGTERM.
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread where Ctrl-C raises ``KeyboardInterrupt``."""


#: The process's handlers: its pid, the last signal, whether the command has returned
#: (``finishing``), the signals that came after that (``late``), the subcommand, the code.
_state: dict[str, Any] = {"pid": None, "last": None, "finishing": False, "late": [],
                          "command": None, "code": 0}


def _handler(signum: int, frame: FrameType | None) -> None:
    if os.getpid() != _state["pid"]:  # a forked child: the default action
        signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT
                      else signal.SIG_DFL)
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        os.kill(os.getpid(), signum)
        return
    _state["last"] = signum
    if _state["finishing"]:  # after the command: recorded, reported by finish()
        _state["late"].append(signum)
        if len(_state["late"]) > 1:  # a second signal while the exit hangs: leave now
            _report_and_exit()
        return
    if signum == signal.SIGTERM:
        raise Terminated
    raise KeyboardInterrupt


def install() -> dict[int, Any] | None:
    """Install the handlers of SIGINT and SIGTERM; return the previous ones.

    Returns ``None`` (and installs nothing) outside the main thread, or when they are
    installed already.
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    if all(signal.getsignal(s) is _handler for s in _SIGNALS) and \
            _state["pid"] == os.getpid():
        return None
    previous = {s: signal.getsignal(s) for s in _SIGNALS}
    _state.update(pid=os.getpid(), last=None, finishing=False, late=[])
    for s in _SIGNALS:
        signal.signal(s, _handler)
    return previous


def restore(previous: dict[int, Any] | None) -> None:
    """Put back the handlers that :func:`install` returned (``None``: nothing to do)."""
    if not previous:
        return
    for s, handler in previous.items():
        signal.signal(s, handler if handler is not None else signal.SIG_DFL)


def set_command(command: str | None) -> None:
    """Name the running subcommand, for the line after a late signal."""
    _state["command"] = command


def exit_code(exc: BaseException | None = None) -> int:
    """Return 143 after SIGTERM (or for a :class:`Terminated`), else 130."""
    if isinstance(exc, Terminated) or _state["last"] == signal.SIGTERM:
        return EXIT_TERMINATED
    return EXIT_INTERRUPTED


def interrupted_line(command: str | None, exc: BaseException | None = None) -> str:
    """Return the one line that says the command was interrupted (or terminated)."""
    who = f"tetherdeploy {command}" if command else "tetherdeploy"
    what = "terminated (SIGTERM)" if exit_code(exc) == EXIT_TERMINATED else "interrupted"
    return f"{who}: {what}\n"


def _write(text: str) -> None:
    try:
        os.write(2, text.encode("utf-8", "replace"))
    except OSError:
        pass


def _report_and_exit() -> NoReturn:
    code = _state["code"]
    if _state["late"]:
        signum = _state["late"][0]
        who = f"tetherdeploy {_state['command']}" if _state["command"] else "tetherdeploy"
        what = "terminated (SIGTERM)" if signum == signal.SIGTERM else "interrupted"
        done = "; it had finished, its output is complete" if code in (0, 1) else ""
        _write(f"{who}: {what} as it exited{done}\n")
        code = EXIT_TERMINATED if signum == signal.SIGTERM else EXIT_INTERRUPTED
    os._exit(code)


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more to say
            pass


def command_returned() -> None:
    """Say that the command has returned: a signal from now on is late.

    Called by :func:`tetherdeploy.cli.main` as it returns under the entry point's
    handlers, so that a signal in the moment before :func:`finish` takes over (the return
    to the entry point, the call of :func:`finish`) is recorded and reported by
    :func:`finish` in one line, instead of raised where nothing catches it any more.
    """
    if _state["pid"] == os.getpid() and signal.getsignal(signal.SIGTERM) is _handler:
        _state["finishing"] = True


def finish(code: int) -> NoReturn:
    """End the process with `code`, or 130/143 with one line if a signal came late.

    Joins the non-daemon threads (the worker pools' managers) and runs the exit
    functions (``atexit``: the pools' processes, semaphores, temporary folders) as
    Python's shutdown would, while a signal is only recorded; then flushes the output
    and leaves by :func:`os._exit` before the signals return to their defaults.
    """
    _state["code"] = code
    _state["finishing"] = True
    try:
        shutdown = getattr(threading, "_shutdown", None)
        if shutdown is not None:
            shutdown()
        import atexit

        run_exitfuncs = getattr(atexit, "_run_exitfuncs", None)
        if run_exitfuncs is not None:
            run_exitfuncs()
    except BaseException:  # noqa: BLE001 - an exit function failed: exit all the same
        pass
    _flush()
    _report_and_exit()
