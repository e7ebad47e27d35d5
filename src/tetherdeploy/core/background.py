"""The hook through which the core waits for a kernel compiling in another process.

The core starts no process: :mod:`tetherdeploy.compile_cache` (above the core) compiles a
model's kernels in child processes and sets the waiter here when it starts one; the core's
``compile_kernel`` functions call :func:`wait_for` before compiling a kernel themselves,
which does nothing while no waiter is set.
"""

from __future__ import annotations

from collections.abc import Callable

_waiter: list[Callable] = []


def set_waiter(waiter: Callable | None) -> None:
    """Make :func:`wait_for` call ``waiter(rhs)`` (None: wait for nothing)."""
    _waiter[:] = [] if waiter is None else [waiter]


def wait_for(rhs) -> None:
    """Wait for another process compiling the kernels of the model of ``rhs``, if any."""
    for waiter in _waiter:
        waiter(rhs)
