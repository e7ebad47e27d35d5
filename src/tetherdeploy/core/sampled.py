"""Compiled shortcuts of a flight's tabulation: the same numbers as the NumPy forms.

:func:`gradient` is ``np.gradient`` of 1-D samples and :func:`program_values` the value
row of :func:`tetherdeploy.core.models.reel_table.programs_at`, each in one compiled
loop without the temporaries of the array forms (tests/test_run_speedups.py compares
them bit for bit). Kept out of ``reel_table``: the models inline its ``program_at``,
and Numba does not see an edit of that file in their cached kernels.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["gradient", "program_values"]


@numba.njit(cache=True, nogil=True)
def _values_at(table, column, t_first, h, n_nodes, times, out):
    for k in range(times.size):  # reel_table.program_at's value: the same operations
        last = int(n_nodes) - 1
        s = (times[k] - t_first) / h
        if s > last:
            out[k] = table[last, column]
            continue
        if not s >= 0.0:
            out[k] = table[0, column]
            continue
        i = int(s)
        if i >= last:
            i = last - 1
        s -= i
        out[k] = table[i, column] + s * (table[i, column + 1] + s * (
            table[i, column + 2] + s * (table[i, column + 3] + s * (
                table[i, column + 4] + s * table[i, column + 5]))))


def program_values(table: np.ndarray, grid: np.ndarray, column: int, times) -> np.ndarray:
    """Return row 0 of :func:`programs_at` (the program's value), without its rates."""
    times = np.ascontiguousarray(np.atleast_1d(np.asarray(times, dtype=float)))
    out = np.empty(times.size)
    _values_at(np.ascontiguousarray(table), int(column), float(grid[0]), float(grid[1]),
               float(grid[2]), times, out)
    return out


@numba.njit(cache=True, nogil=True)
def _gradient(f, x, out):
    n = f.size
    uniform = True
    d0 = x[1] - x[0]
    for i in range(1, n - 1):
        if x[i + 1] - x[i] != d0:
            uniform = False
            break
    if uniform:
        for i in range(1, n - 1):
            out[i] = (f[i + 1] - f[i - 1]) / (2.0 * d0)
        out[0] = (f[1] - f[0]) / d0
        out[n - 1] = (f[n - 1] - f[n - 2]) / d0
        return
    for i in range(1, n - 1):
        dx1 = x[i] - x[i - 1]
        dx2 = x[i + 1] - x[i]
        a = -dx2 / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        out[i] = a * f[i - 1] + b * f[i] + c * f[i + 1]
    out[0] = (f[1] - f[0]) / (x[1] - x[0])
    out[n - 1] = (f[n - 1] - f[n - 2]) / (x[n - 1] - x[n - 2])


def gradient(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Return ``np.gradient(f, x)`` of 1-D samples (at least 2), the same numbers.

    NumPy's formulas (second-order interior, first-order edges; the uniform-spacing
    form when every spacing equals the first) in one compiled loop, without the
    dozen temporaries of the array form (units of ``f`` per unit of ``x``).
    """
    f = np.ascontiguousarray(f, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    if f.ndim != 1 or f.shape != x.shape or f.size < 2:
        raise ValueError("gradient needs 1-D samples and coordinates of one size >= 2")
    out = np.empty(f.size)
    if f.size == 2:
        out[:] = (f[1] - f[0]) / (x[1] - x[0])
        return out
    _gradient(f, x, out)
    return out
