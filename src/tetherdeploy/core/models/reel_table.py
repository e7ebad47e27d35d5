"""Tabulated programs for the compiled right-hand sides: quintic Hermite interpolation.

The design samples its programs on a uniform grid over ``[0, T_F]`` with their first
and second time derivatives in closed form (no finite differences). A model's
right-hand side needs the program and its derivatives at arbitrary times inside the
integrator's stages, so :func:`build_table` turns the samples into the quintic Hermite
interpolant that matches value, first and second derivative at both ends of every
grid interval, stored as its six power-basis coefficients in the local variable
``s = (t - t_i) / h`` (one row per interval, six columns per program), and
:func:`program_at` evaluates it by Horner's rule: about fifteen multiplications, a
small part of a right-hand side. Its error is ``O(h^6)`` in the value, ``O(h^5)`` in the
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

__all__ = ["build_table", "fill_program", "program_at", "programs_at"]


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
    table : ndarray, shape (N, 6 k)
        Row ``i < N - 1``, columns ``6 j .. 6 j + 5``: coefficients ``c0 .. c5`` of
        program ``j`` on ``[t_i, t_i+1]`` in powers of ``s = (t - t_i) / h``; the last
        row holds the last value (``c0``) with zero slope and curvature.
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
    checked = []
    for j, triple in enumerate(programs):
        if len(triple) != 3:
            raise ValueError(f"program {j} must be (value, rate, acceleration)")
        arrays = [np.ascontiguousarray(a, dtype=float) for a in triple]
        for a in arrays:
            if a.shape != t.shape:
                raise ValueError(f"program {j} has shape {a.shape}, expected {t.shape}")
        checked.append(arrays)
    # The compiled fill writes the same numbers as the array form (tests/
    # test_closed_loop_compiled.py), without a dozen temporaries per program.
    table = np.empty((t.size, 6 * len(checked)))
    for j, (p, v, a) in enumerate(checked):
        fill_program(table, 6 * j, p, v, a, h)
    return table, np.array([t[0], h, float(t.size)])


@numba.njit(cache=True, nogil=True)
def program_at(table, column, t_first, h, n_nodes, t):
    """Return program ``column // 6`` and its two derivatives at ``t``.

    Parameters
    ----------
    table : ndarray, shape (N, 6 k)
        From :func:`build_table`.
    column : int
        First column of the program (``6 j``).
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
        After the grid the last value with zero derivatives (the reel stopped);
        before it, or at NaN, the first value with zero derivatives; on the last
        node itself the node's derivatives (the left limit).
    """
    last = int(n_nodes) - 1
    s = (t - t_first) / h
    if s > last:
        return table[last, column], 0.0, 0.0
    if not s >= 0.0:
        return table[0, column], 0.0, 0.0
    i = int(s)
    if i >= last:  # on the last node: the end of the last interval
        i = last - 1
    s -= i
    c1 = table[i, column + 1]
    c2 = table[i, column + 2]
    c3 = table[i, column + 3]
    c4 = table[i, column + 4]
    c5 = table[i, column + 5]
    value = table[i, column] + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    rate = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h
    accel = (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h)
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


@numba.njit(cache=True, nogil=True)
def fill_program(table, column, p, v, a, h):
    """Write the Hermite coefficients of one program into ``table`` (compiled).

    The block of :func:`build_table` for one program, in compiled code, so that a
    compiled caller (the closed loop, which tabulates a new segment every re-plan) can
    build its table without leaving compiled code: ``p``, ``v``, ``a`` are the value and
    its two time derivatives at ``N`` uniform nodes of spacing ``h`` (s); columns
    ``column .. column + 5`` of ``table`` (shape ``(N, 6 k)``) receive the same numbers
    as ``build_table`` writes, the last row the last value with zero slope and
    curvature.
    """
    n = p.size
    hh = h
    for i in range(n - 1):
        v0 = v[i] * hh
        v1 = v[i + 1] * hh
        a0 = a[i] * hh * hh
        a1 = a[i + 1] * hh * hh
        p0 = p[i]
        dp = p[i + 1] - p0
        table[i, column] = p0
        table[i, column + 1] = v0
        table[i, column + 2] = 0.5 * a0
        table[i, column + 3] = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1
        table[i, column + 4] = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1
        table[i, column + 5] = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1
    table[n - 1, column] = p[n - 1]
    for j in range(1, 6):
        table[n - 1, column + j] = 0.0
