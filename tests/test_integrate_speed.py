"""The unrolled DOP853 arithmetic of core/integrate.py is bit for bit scipy's loop.

``_rk_step``, ``_error_norm``, ``_dense_coefficients`` and ``_dense_eval`` are written
out term by term from the tableau, without its zero coefficients. The generic loops
below (the former implementation: every coefficient of a row, zeros included, in
scipy's order) are the reference: the unrolled code must give the same bits on finite
stages, and a non-finite result exactly where the generic loop gives one (so that the
same trials are rejected). Correctness only; the speed is measured in
benchmarks/bench_integrate.py and benchmarks/bench_simulate.py.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from tetherdeploy.core import integrate as integ
from tetherdeploy.core.integrate import E3, E5, A, C, D

N_STAGES = integ.N_STAGES
N_EXT = integ.N_STAGES_EXTENDED
POWER = integ.INTERPOLATOR_POWER


@numba.njit
def _generic_combine(row, K, y, h, out):
    for i in range(y.size):
        acc = 0.0
        for j in range(row):
            acc += A[row, j] * K[j, i]
        out[i] = y[i] + acc * h


@numba.njit(error_model="numpy")
def _nonlinear(t, y, params, table, dydt):
    n = y.size
    for i in range(n):
        dydt[i] = params[0] * math.sin(y[i]) * (1.0 + t) - y[(i + 1) % n] * params[1]


@numba.njit
def _generic_rk_step(t, y, h, params, table, K, y_stage, y_new):
    for s in range(1, N_STAGES):
        _generic_combine(s, K, y, h, y_stage)
        _nonlinear(t + C[s] * h, y_stage, params, table, K[s])
    _generic_combine(N_STAGES, K, y, h, y_new)
    _nonlinear(t + h, y_new, params, table, K[N_STAGES])


@numba.njit
def _unrolled_rk_step(t, y, h, params, table, K, y_stage, y_new):
    integ._rk_step(_nonlinear, y.size, t, y, h, params, table, K, y_stage, y_new)


@numba.njit
def _generic_error_norm(K, y, y_new, h, rtol, atol):
    e5_sq = 0.0
    e3_sq = 0.0
    for i in range(y.size):
        scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        e5 = 0.0
        e3 = 0.0
        for j in range(N_STAGES + 1):
            e5 += E5[j] * K[j, i]
            e3 += E3[j] * K[j, i]
        e5 /= scale
        e3 /= scale
        e5_sq += e5 * e5
        e3_sq += e3 * e3
    # scipy squares np.linalg.norm, sqrt(sum of squares): the same two roundings here.
    e5_norm = math.sqrt(e5_sq)
    e3_norm = math.sqrt(e3_sq)
    e5_sq = e5_norm * e5_norm
    e3_sq = e3_norm * e3_norm
    if e5_sq == 0.0 and e3_sq == 0.0:
        return 0.0
    denominator = e5_sq + 0.01 * e3_sq
    return abs(h) * e5_sq / math.sqrt(denominator * y.size)


@numba.njit
def _generic_dense(t_old, y_old, y_new, h, params, table, K, y_stage, F):
    for s in range(N_STAGES + 1, N_EXT):
        _generic_combine(s, K, y_old, h, y_stage)
        _nonlinear(t_old + C[s] * h, y_stage, params, table, K[s])
    for i in range(y_old.size):
        delta = y_new[i] - y_old[i]
        F[0, i] = delta
        F[1, i] = h * K[0, i] - delta
        F[2, i] = 2.0 * delta - h * (K[N_STAGES, i] + K[0, i])
    for k in range(POWER - 3):
        for i in range(y_old.size):
            acc = 0.0
            for j in range(N_EXT):
                acc += D[k, j] * K[j, i]
            F[3 + k, i] = h * acc


@numba.njit
def _unrolled_dense(t_old, y_old, y_new, h, params, table, K, y_stage, F):
    integ._dense_coefficients(_nonlinear, y_old.size, t_old, y_old, y_new, h, params,
                              table, K, y_stage, F)


@numba.njit
def _generic_dense_eval(t, t_old, h, y_old, F, out):
    x = (t - t_old) / h
    for i in range(y_old.size):
        acc = 0.0
        for k in range(POWER):
            acc += F[POWER - 1 - k, i]
            if k % 2 == 0:
                acc *= x
            else:
                acc *= 1.0 - x
        out[i] = acc + y_old[i]


def _bits_equal(a, b):
    """True when two float arrays hold the same bits (signed zeros and NaNs included)."""
    a = np.ascontiguousarray(a)
    b = np.ascontiguousarray(b)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


def _state(rng, n, zeros):
    y = rng.standard_normal(n) * 10.0 ** rng.integers(-3, 3, n)
    if zeros:
        y[rng.integers(0, n, max(1, n // 2))] = rng.choice([0.0, -0.0])
    return y


PARAMS = np.array([1.3, 0.7])
TABLE = np.zeros((1, 1))


@pytest.mark.parametrize("n", [1, 2, 4, 6, 8, 13])
@pytest.mark.parametrize("seed", range(6))
def test_rk_step_and_error_norm_are_the_generic_loops(n, seed):
    rng = np.random.default_rng(seed)
    y = _state(rng, n, zeros=seed % 2 == 1)
    h = float(rng.uniform(1e-4, 0.3)) * (-1.0 if seed == 5 else 1.0)
    t = float(rng.uniform(0.0, 10.0))
    Ks = [np.zeros((N_EXT, n)) for _ in range(2)]
    for K in Ks:
        _nonlinear(t, y, PARAMS, TABLE, K[0])
    outs = [(np.empty(n), np.empty(n)) for _ in range(2)]
    _generic_rk_step(t, y, h, PARAMS, TABLE, Ks[0], *outs[0])
    _unrolled_rk_step(t, y, h, PARAMS, TABLE, Ks[1], *outs[1])
    assert _bits_equal(Ks[0], Ks[1])
    assert _bits_equal(outs[0][1], outs[1][1])
    for rtol, atol in ((1e-10, 1e-10), (1e-6, 1e-300), (0.0, 1e-8)):
        generic = _generic_error_norm(Ks[0], y, outs[0][1], h, rtol, atol)
        unrolled = integ._error_norm(n, Ks[1], y, outs[1][1], h, rtol, atol)
        assert _bits_equal(np.array([generic]), np.array([unrolled]))
    # Dense output of the step, then the interpolant at interior points and the ends.
    Fs = [np.empty((POWER, n)) for _ in range(2)]
    _generic_dense(t, y, outs[0][1], h, PARAMS, TABLE, Ks[0], outs[0][0], Fs[0])
    _unrolled_dense(t, y, outs[1][1], h, PARAMS, TABLE, Ks[1], outs[1][0], Fs[1])
    assert _bits_equal(Ks[0], Ks[1])
    assert _bits_equal(Fs[0], Fs[1])
    for x in (0.0, 1e-9, 0.25, 0.5, 0.7311, 1.0 - 1e-12, 1.0):
        a = np.empty(n)
        b = np.empty(n)
        _generic_dense_eval(t + x * h, t, h, y, Fs[0], a)
        integ._dense_eval(n, t + x * h, t, h, y, Fs[1], b)
        assert _bits_equal(a, b)


@pytest.mark.parametrize("stage", range(N_STAGES + 1))
@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_a_non_finite_stage_rejects_the_trial_as_the_generic_loop_does(stage, bad):
    # A trial is rejected when its error norm or y_new is not finite. Stages 0..12 as
    # the integrator holds them after a trial, one entry replaced by inf or NaN.
    rng = np.random.default_rng(stage)
    n = 6
    y = _state(rng, n, zeros=False)
    h = 0.01
    K = rng.standard_normal((N_EXT, n))
    K[stage, 2] = bad
    generic = np.empty(n)
    unrolled = np.empty(n)
    _generic_combine(N_STAGES, K, y, h, generic)
    _y_new_only(K, y, h, unrolled)
    assert _bits_equal(generic, unrolled)  # y_new keeps all 12 terms
    assert np.isfinite(generic).all() == (stage == N_STAGES)
    g = _generic_error_norm(K, y, generic, h, 1e-10, 1e-10)
    u = integ._error_norm(n, K, y, unrolled, h, 1e-10, 1e-10)
    assert not np.isfinite(g)
    assert np.isfinite(u) == (stage in (1, 2, 3, 4))  # E5, E3 are 0 there; y_new is not
    rejected = [not (np.isfinite(norm) and np.isfinite(ynew).all())
                for norm, ynew in ((g, generic), (u, unrolled))]
    assert rejected == [True, True]


@numba.njit
def _keep(t, y, params, table, dydt):
    pass


@numba.njit
def _y_new_only(K, y, h, y_new):
    # _rk_step with a rhs that writes nothing: the stage rows stay as given and y_new
    # is the 12-term combination of the given stages.
    y_stage = np.empty(y.size)
    K2 = K.copy()
    integ._rk_step(_keep, y.size, 0.0, y, h, np.zeros(1), np.zeros((1, 1)), K2, y_stage,
                   y_new)
