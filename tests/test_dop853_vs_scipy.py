"""The compiled DOP853 takes exactly scipy's steps: counts equal, step times to 1e-12.

scipy's DOP853 sums its stages, its solution, its two error estimates and its dense
output with ``numpy.dot``, whose summation order is that of the CPU's OpenBLAS kernel;
the compiled loop sums in index order. The error estimate cancels about 10 digits, so
the two orders move the step size in its last digits (``tests/test_integrate.py``
measures that: counts equal, times within 1e-6 s). Here scipy's own ``DOP853`` runs with
one change, a ``dot`` that sums in index order, so every other line of its method, error
norm, step control and initial step is held to the compiled loop's to rounding: the
accepted steps must be the same, their times equal to 1e-12 s, on the oscillator and
the Kepler problems at rtol 1e-6, 1e-8 and 1e-10.
"""

from __future__ import annotations

import types

import numpy as np
import pytest
import scipy.integrate._ivp.rk as scipy_rk
from scipy.integrate import solve_ivp
from test_integrate import STEP_PROBLEMS, _step_times, python_rhs


def index_order_dot(a, b):
    """``numpy.dot`` of a matrix and a vector or matrix, summed in index order."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if b.ndim == 1:
        out = np.zeros(a.shape[0])
        for j in range(a.shape[1]):  # acc += a[i, j] * b[j], j ascending, from 0.0
            out = out + a[:, j] * b[j]
        return out
    out = np.zeros((a.shape[0], b.shape[1]))
    for j in range(a.shape[1]):
        out = out + a[:, j, None] * b[j]
    return out


def index_order_norm(x):
    """``numpy.linalg.norm`` of a vector, its squares summed in index order."""
    acc = 0.0
    for v in np.asarray(x, dtype=float):
        acc += float(v) * float(v)
    return np.sqrt(acc)


@pytest.fixture
def index_order_scipy(monkeypatch):
    """scipy's rk module with ``np.dot`` summing in index order (nothing else changed)."""
    proxy = types.SimpleNamespace(**{k: getattr(np, k) for k in dir(np) if not k.startswith("__")})
    proxy.dot = index_order_dot
    linalg = types.SimpleNamespace(norm=index_order_norm)
    proxy.linalg = linalg
    monkeypatch.setattr(scipy_rk, "np", proxy)


def test_index_order_dot_is_a_dot():
    rng = np.random.default_rng(1)
    a, v, m = rng.normal(size=(6, 13)), rng.normal(size=13), rng.normal(size=(13, 4))
    np.testing.assert_allclose(index_order_dot(a, v), a @ v, rtol=1e-13)
    np.testing.assert_allclose(index_order_dot(a, m), a @ m, rtol=1e-13)
    assert index_order_dot(np.array([[1e16, 1.0, -1e16]]), np.ones(3))[0] == 0.0  # in order


@pytest.mark.parametrize("tol", [1e-6, 1e-8, 1e-10])
@pytest.mark.parametrize("problem", list(STEP_PROBLEMS))
def test_steps_equal_scipys_to_1e12(problem, tol, index_order_scipy):
    rhs, y0, t_end, params = STEP_PROBLEMS[problem]
    ours = _step_times(rhs, np.array(y0, dtype=float), t_end, np.array(params), tol)
    sol = solve_ivp(python_rhs(rhs, params), (0.0, t_end), np.array(y0, dtype=float),
                    method="DOP853", rtol=tol, atol=tol)
    theirs = sol.t[1:]
    assert sol.status == 0
    assert ours.size == theirs.size  # the same number of accepted steps
    np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=1e-12)
