"""Extrema and monotonicity measures of sampled programs, refined between samples.

A plain maximum over samples is off by ``O(dt^2)``; root finding on a feasibility
margin (permissible ranges) needs margins that vary smoothly with the parameters, so
extrema are refined by a parabola through the three samples around them, and the
retrieval length uses the cubic Hermite interpolant of ``L`` and ``L'``.

These are the definitions of the diagnostics in docs/method.md, for sampled arrays;
the compiled law (:mod:`tetherdeploy.core.deployment_law`) computes a design's
diagnostics by the same rules in its own pass, and the tests' NumPy reference uses
these functions.
"""

from __future__ import annotations

import numpy as np


def refined_max(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the maximum of ``y`` along its last axis and its time.

    Parameters
    ----------
    t : ndarray, shape (..., N)
        Uniformly spaced times, s.
    y : ndarray, shape (..., N)

    Returns
    -------
    value, time : ndarray, shape (...)
    """
    t, y = np.broadcast_arrays(t, y)
    n = y.shape[-1]
    i = np.argmax(y, axis=-1)
    j = np.clip(i, 1, n - 2)[..., None]
    ym, y0, yp = (np.take_along_axis(y, j + k, axis=-1)[..., 0] for k in (-1, 0, 1))
    tj = np.take_along_axis(t, j, axis=-1)[..., 0]
    dt = t[..., 1] - t[..., 0]
    curv = yp - 2.0 * y0 + ym
    interior = (i > 0) & (i < n - 1) & (curv < 0)
    safe = np.where(interior, curv, -1.0)
    shift = np.where(interior, 0.5 * (ym - yp) / safe, 0.0)
    value = np.where(interior, y0 - 0.125 * (yp - ym) ** 2 / safe, np.max(y, axis=-1))
    time = np.where(interior, tj + shift * dt, np.take_along_axis(t, i[..., None], -1)[..., 0])
    return value, time


def refined_min(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the minimum of ``y`` along its last axis and its time."""
    value, time = refined_max(t, -np.asarray(y))
    return -value, time


def _hermite_turns(t: np.ndarray, y: np.ndarray, dy: np.ndarray):
    """Return, per sample interval, whether ``dy`` changes sign, and the turning value/time.

    The turning point is where the cubic Hermite interpolant of ``(y, dy)`` has zero
    slope, approximated at the linear root of ``dy``; since the slope vanishes there,
    the value error is second order in the root error.
    """
    h = t[..., 1:] - t[..., :-1]
    y0, y1, d0, d1 = y[..., :-1], y[..., 1:], dy[..., :-1], dy[..., 1:]
    crossing = (d0 * d1) < 0
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(crossing, d0 / (d0 - d1), 0.5)
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    y_turn = h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1
    return crossing, y_turn, t[..., :-1] + s * h


def hermite_max(t: np.ndarray, y: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the maximum of ``y`` and its time, refined with the derivative ``dy``."""
    t, y, dy = np.broadcast_arrays(t, y, dy)
    crossing, y_turn, t_turn = _hermite_turns(t, y, dy)
    cand = np.concatenate([y, np.where(crossing & (dy[..., :-1] > 0), y_turn, -np.inf)], -1)
    times = np.concatenate([t, t_turn], -1)
    i = np.argmax(cand, axis=-1)[..., None]
    return np.take_along_axis(cand, i, -1)[..., 0], np.take_along_axis(times, i, -1)[..., 0]


def retrieval_length(
    t: np.ndarray, L: np.ndarray, L_rate: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``integral max(0, -L') dt`` and the span of times where ``L' < 0``.

    The integral is the total decrease of ``L``; inside an interval where ``L'``
    changes sign the turning value comes from the cubic Hermite interpolant.

    Parameters
    ----------
    t, L, L_rate : ndarray, shape (..., N)
        Uniform times (s), length (m) and its rate (m/s).

    Returns
    -------
    length : ndarray, shape (...)
        Cable that must be reeled back in, m.
    t_start, t_end : ndarray, shape (...)
        First and last time with ``L' < 0`` (NaN where there is none), s.
    """
    t, L, Ld = np.broadcast_arrays(t, L, L_rate)
    L0, L1, d0 = L[..., :-1], L[..., 1:], Ld[..., :-1]
    crossing, L_turn, _ = _hermite_turns(t, L, Ld)
    drop = np.where(
        crossing,
        np.where(d0 > 0, L_turn - L1, L0 - L_turn),
        np.maximum(0.0, L0 - L1),
    )
    drop = np.maximum(drop, 0.0)
    total = np.sum(drop, axis=-1)
    # rounding leaves |L'| ~ 1e-13 m/s at the ends, where L' = 0 by construction
    noise = 1e-9 * np.max(np.abs(Ld), axis=-1, keepdims=True)
    negative = Ld < -noise
    any_neg = np.any(negative, axis=-1)
    first = np.argmax(negative, axis=-1)
    last = L.shape[-1] - 1 - np.argmax(negative[..., ::-1], axis=-1)
    t_start = np.where(any_neg, np.take_along_axis(t, first[..., None], -1)[..., 0], np.nan)
    t_end = np.where(any_neg, np.take_along_axis(t, last[..., None], -1)[..., 0], np.nan)
    return total, t_start, t_end
