"""Tabulated programs for the compiled right-hand sides: quintic Hermite interpolation.

The design samples its programs on a uniform grid over ``[0, T_F]`` with their first
and second time derivatives in closed form (no finite differences). A model's
right-hand side needs the program and its derivatives at arbitrary times inside the
integrator's stages, so the samples go into a ``table`` of shape ``(N, 3 k)`` (value,
first and second derivative of each of ``k`` programs, one row per grid node), and
:func:`program_at` evaluates the quintic Hermite interpolant that matches all three at
both ends of the grid interval. Its error is ``O(h^6)`` in the value, ``O(h^5)`` in the
first and ``O(h^4)`` in the second derivative, and the interpolant is twice
continuously differentiable, so the integrator sees a smooth input.

After the last node (``t > T_F``) every program holds its last value with zero
derivatives: the reel is stopped and the free phase needs nothing new. Before the
first node the first value is held.

The grid is described by three entries of the model's ``params`` vector, starting at
the index the model chooses: ``t_first`` (s), ``h`` (s, the node spacing) and the node
count ``N`` (stored as a float).

Numba's disk cache keys a compiled function on its own file only: the models that
inline :func:`program_at` do not see an edit of this file until their caches are
deleted (``find src -name "*.nbi" -delete``). An installed release is unaffected.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["build_table", "program_at", "programs_at"]


def build_table(t: np.ndarray, programs: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):
    """Return the table and grid of sampled programs for :func:`program_at`.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Uniform sample times, s (``t[0]`` to ``t[-1]``, at least 2 nodes).
    programs : list of (value, first derivative, second derivative)
        Each a sampled program with its time derivatives (arrays of shape ``(N,)``,
        SI units: for instance m, m/s, m/s^2).

    Returns
    -------
    table : ndarray, shape (N, 3 k)
        Columns ``3 j, 3 j + 1, 3 j + 2``: value and derivatives of program ``j``.
    grid : ndarray, shape (3,)
        ``t_first`` (s), ``h`` (s), ``N``: to be copied into the model's ``params``.

    Raises
    ------
    ValueError
        If the grid is not uniform or the arrays do not match it.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D grid of at least 2 times, got shape {t.shape}")
    h = (t[-1] - t[0]) / (t.size - 1)
    if not h > 0 or np.max(np.abs(np.diff(t) - h)) > 1e-9 * h:
        raise ValueError("t must be a uniform, increasing grid")
    columns = []
    for j, triple in enumerate(programs):
        if len(triple) != 3:
            raise ValueError(f"program {j} must be (value, rate, acceleration)")
        for a in triple:
            a = np.asarray(a, dtype=float)
            if a.shape != t.shape:
                raise ValueError(f"program {j} has shape {a.shape}, expected {t.shape}")
            columns.append(a)
    table = np.ascontiguousarray(np.column_stack(columns))
    return table, np.array([t[0], h, float(t.size)])


@numba.njit(cache=True, nogil=True)
def program_at(table, column, t_first, h, n_nodes, t):
    """Return program ``column // 3`` and its two derivatives at ``t``.

    Parameters
    ----------
    table : ndarray, shape (N, 3 k)
        From :func:`build_table`.
    column : int
        First column of the program (``3 j``).
    t_first, h : float
        First node and node spacing, s.
    n_nodes : float
        Number of nodes ``N``.
    t : float
        Time, s.

    Returns
    -------
    (float, float, float)
        Value, first and second time derivative (units of the program per s, s^2).
        Outside the grid the nearest end value with zero derivatives; on the last
        node itself the node's derivatives (the left limit).
    """
    last = int(n_nodes) - 1
    s_total = (t - t_first) / h
    if s_total > last:  # after the grid: the reel is stopped
        return table[last, column], 0.0, 0.0
    if not s_total >= 0.0:  # before the grid, or NaN: hold the first value
        return table[0, column], 0.0, 0.0
    i = int(s_total)
    if i >= last:  # rounding at the last node
        i = last - 1
    s = s_total - i
    p0 = table[i, column]
    v0 = table[i, column + 1] * h
    a0 = table[i, column + 2] * h * h
    p1 = table[i + 1, column]
    v1 = table[i + 1, column + 1] * h
    a1 = table[i + 1, column + 2] * h * h
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    # Quintic Hermite basis on [0, 1] (value, slope, curvature at each end); the value
    # basis of the left node, 1 - h3, is folded into the difference p1 - p0 below.
    h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
    h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    h3 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5
    h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
    h5 = 0.5 * s3 - s4 + 0.5 * s5
    d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4
    d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4
    d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4
    d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4
    d5 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4
    e0 = -60.0 * s + 180.0 * s2 - 120.0 * s3
    e1 = -36.0 * s + 96.0 * s2 - 60.0 * s3
    e2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3
    e4 = -24.0 * s + 84.0 * s2 - 60.0 * s3
    e5 = 3.0 * s - 12.0 * s2 + 10.0 * s3
    # Differences p1 - p0 keep the rounding of the value small on long, large programs.
    dp = p1 - p0
    value = p0 + h1 * v0 + h2 * a0 + h3 * dp + h4 * v1 + h5 * a1
    rate = (-d0 * dp + d1 * v0 + d2 * a0 + d4 * v1 + d5 * a1) / h
    accel = (-e0 * dp + e1 * v0 + e2 * a0 + e4 * v1 + e5 * a1) / (h * h)
    return value, rate, accel


@numba.njit(cache=True, nogil=True)
def _programs_at(table, column, t_first, h, n_nodes, times, out):
    for k in range(times.size):
        v, r, a = program_at(table, column, t_first, h, n_nodes, times[k])
        out[0, k] = v
        out[1, k] = r
        out[2, k] = a


def programs_at(table: np.ndarray, grid: np.ndarray, column: int, times) -> np.ndarray:
    """Return the interpolated program at many times, shape ``(3, len(times))``.

    Rows: value, first and second derivative (see :func:`program_at`).
    """
    times = np.ascontiguousarray(np.atleast_1d(np.asarray(times, dtype=float)))
    out = np.empty((3, times.size))
    _programs_at(np.ascontiguousarray(table), int(column), float(grid[0]), float(grid[1]),
                 float(grid[2]), times, out)
    return out
