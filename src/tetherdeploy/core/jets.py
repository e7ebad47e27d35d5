"""Truncated Taylor arithmetic: exact time derivatives without finite differences.

A *jet* of order K is an array ``f`` of shape ``(K + 1, ...)`` holding the normalised
Taylor coefficients ``f[k] = f^(k)(t) / k!`` at every time of the trailing axes.
Sums and scalar products of jets are plain array operations; the functions here
propagate products, quotients, powers and the elementary functions with the standard
recurrences (Griewank & Walther, *Evaluating Derivatives*, ch. 13), so the length,
tension and reel programs get their derivatives to rounding error.
"""

from __future__ import annotations

import math

import numpy as np


def mul(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Return the jet of ``f * g`` (Cauchy product, truncated)."""
    K = min(len(f), len(g))
    return np.stack([sum(f[j] * g[k - j] for j in range(k + 1)) for k in range(K)])


def div(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Return the jet of ``f / g``."""
    K = min(len(f), len(g))
    h: list[np.ndarray] = []
    for k in range(K):
        acc = f[k] - sum(g[j] * h[k - j] for j in range(1, k + 1))
        h.append(acc / g[0])
    return np.stack(h)


def power(f: np.ndarray, a: float) -> np.ndarray:
    """Return the jet of ``f ** a`` for real ``a`` (``f[0]`` must be positive)."""
    h = [f[0] ** a]
    for k in range(1, len(f)):
        acc = sum(((a + 1.0) * j - k) * f[j] * h[k - j] for j in range(1, k + 1))
        h.append(acc / (k * f[0]))
    return np.stack(h)


def exp(f: np.ndarray) -> np.ndarray:
    """Return the jet of ``exp(f)``."""
    h = [np.exp(f[0])]
    for k in range(1, len(f)):
        h.append(sum(j * f[j] * h[k - j] for j in range(1, k + 1)) / k)
    return np.stack(h)


def sin_cos(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the jets of ``sin(f)`` and ``cos(f)``."""
    s = [np.sin(f[0])]
    c = [np.cos(f[0])]
    for k in range(1, len(f)):
        s.append(sum(j * f[j] * c[k - j] for j in range(1, k + 1)) / k)
        c.append(-sum(j * f[j] * s[k - j] for j in range(1, k + 1)) / k)
    return np.stack(s), np.stack(c)


def derivative(f: np.ndarray) -> np.ndarray:
    """Return the jet of ``df/dt`` (one order lower)."""
    k = np.arange(1, len(f)).reshape((-1,) + (1,) * (f.ndim - 1))
    return f[1:] * k


def integral(f: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Return the jet of the antiderivative of ``f`` whose value is ``value``."""
    k = np.arange(1, len(f) + 1).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.concatenate([np.asarray(value)[None] * np.ones_like(f[:1]), f / k])


def constant(value: float | np.ndarray, order: int, like: np.ndarray) -> np.ndarray:
    """Return the jet of a constant, shaped like the trailing axes of ``like``."""
    out = np.zeros((order + 1,) + np.shape(like[0]))
    out[0] = value
    return out


def derivatives(f: np.ndarray) -> np.ndarray:
    """Return ``f, f', f'', ...`` (unnormalised) from a jet."""
    k = np.array([math.factorial(i) for i in range(len(f))], dtype=float)
    return f * k.reshape((-1,) + (1,) * (f.ndim - 1))
