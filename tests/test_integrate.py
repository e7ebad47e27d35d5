"""Tests of the compiled DOP853 loop against closed forms and against scipy's DOP853.

The problems: a harmonic oscillator at the tether's axial frequency (114 rad/s) over
100 s, exponential decay, the Kepler orbit D3 of DETEST (solved through Kepler's
equation) and the Arenstorf orbit (periodic, Hairer I, II.0). The scipy reference runs
the same numba-compiled right-hand sides through a Python wrapper, so differences
between the routes are the integrators' alone.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np
import pytest
import scipy.integrate._ivp.dop853_coefficients as scipy_coefficients
from hypothesis import given, settings
from hypothesis import strategies as st

from tetherdeploy.core import integrate as integ
from tetherdeploy.core.integrate import (
    STATUS_MESSAGES,
    integrate,
    integrate_scipy,
    no_monitor,
)

# Most tests run the shared kernel: it is compiled once for all the problems here,
# where the default specialised kernel would cost one cold compile (about 6 s) per
# (rhs, monitor) pair. The specialised path has its own tests below; it runs the same
# code, and test_specialised_kernel_matches_shared_kernel checks that bit for bit.
run = functools.partial(integrate, specialise=False)

OMEGA_AXIAL = 114.0  # rad/s, axial frequency of the elastic tether at 4 m
NO_TABLE = np.zeros((1, 1))
KEPLER_E = 0.5  # eccentricity of DETEST problem D3
ARENSTORF_MU = 0.012277471  # Earth-Moon mass ratio of the Arenstorf orbit
ARENSTORF_PERIOD = 17.0652165601579625588917206249  # s (nondimensional time)
ARENSTORF_Y0 = np.array([0.994, 0.0, 0.0, -2.00158510637908252240537862224])


# ---- model functions, compiled and cached as a model module would have them ----


@numba.njit(cache=True)
def oscillator(t, y, params, table, dydt):
    """y'' = -w^2 y with w = params[0]."""
    dydt[0] = y[1]
    dydt[1] = -params[0] * params[0] * y[0]


@numba.njit(cache=True)
def position(t, y, params, table):
    """Monitor: the coordinate of the oscillator (cos t for y0 = [1, 0])."""
    return y[0]


@numba.njit(cache=True)
def decay(t, y, params, table, dydt):
    """y' = -k y with k = params[0]."""
    dydt[0] = -params[0] * y[0]


@numba.njit(cache=True)
def kepler(t, y, params, table, dydt):
    """Two-body problem with mu = 1, state (x, y, vx, vy)."""
    r3 = (y[0] * y[0] + y[1] * y[1]) ** 1.5
    dydt[0] = y[2]
    dydt[1] = y[3]
    dydt[2] = -y[0] / r3
    dydt[3] = -y[1] / r3


@numba.njit(cache=True)
def arenstorf(t, y, params, table, dydt):
    """Restricted three-body problem in the rotating frame, mass ratio params[0]."""
    mu = params[0]
    mu1 = 1.0 - mu
    d1 = ((y[0] + mu) ** 2 + y[1] ** 2) ** 1.5
    d2 = ((y[0] - mu1) ** 2 + y[1] ** 2) ** 1.5
    dydt[0] = y[2]
    dydt[1] = y[3]
    dydt[2] = y[0] + 2.0 * y[3] - mu1 * (y[0] + mu) / d1 - mu * (y[0] - mu1) / d2
    dydt[3] = y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - mu * y[1] / d2


@numba.njit(cache=True)
def square(t, y, params, table, dydt):
    """y' = y^2: from y(0) = 1 the solution 1 / (1 - t) blows up at t = 1."""
    dydt[0] = y[0] * y[0]


@numba.njit(cache=True)
def poisoned(t, y, params, table, dydt):
    """y' = 1 until t = params[0], NaN after: a model that leaves its domain."""
    dydt[0] = 1.0 if t < params[0] else np.nan


def python_rhs(rhs, params, table=NO_TABLE):
    """Wrap a compiled rhs into the ``f(t, y) -> array`` that solve_ivp wants."""
    params = np.asarray(params, dtype=float)

    def f(t, y):
        dydt = np.empty_like(y)
        rhs(t, np.ascontiguousarray(y, dtype=float), params, table, dydt)
        return dydt

    return f


def kepler_exact(t, e=KEPLER_E):
    """Return the D3 state at times t (period 2 pi) through Kepler's equation."""
    E = np.array(t, dtype=float)
    for _ in range(50):  # Newton on E - e sin E = t, converged long before 50
        E = E - (E - e * np.sin(E) - t) / (1.0 - e * np.cos(E))
    s = math.sqrt(1.0 - e * e)
    den = 1.0 - e * np.cos(E)
    return np.stack([np.cos(E) - e, s * np.sin(E), -np.sin(E) / den, s * np.cos(E) / den], -1)


# ---- the tableau ----


def test_tableau_is_scipys():
    for name in ("A", "B", "C", "D", "E3", "E5"):
        np.testing.assert_array_equal(getattr(integ, name), getattr(scipy_coefficients, name))
    # Consistency of the method: the weights sum to 1, each c_i is its row sum.
    assert math.isclose(integ.B.sum(), 1.0, rel_tol=1e-14)
    np.testing.assert_allclose(integ.A.sum(axis=1), integ.C, atol=1e-14)


# ---- exact solutions and agreement with scipy ----


@pytest.fixture(scope="module")
def oscillator_runs():
    """The 100-s run at w = 114 rad/s, rtol = atol = 1e-10, both routes."""
    t_eval = np.linspace(0.0, 100.0, 2001)
    args = (0.0, np.array([1.0, 0.0]), t_eval)
    ours = run(oscillator, no_monitor, *args, [OMEGA_AXIAL], NO_TABLE, 1e-10, 1e-10)
    theirs = integrate_scipy(python_rhs(oscillator, [OMEGA_AXIAL]), *args, 1e-10, 1e-10)
    return t_eval, ours, theirs


def test_oscillator_matches_exact_solution(oscillator_runs):
    t, (Y, nsteps, nfev, status, n_events, t_first), _ = oscillator_runs
    assert status == 0 and n_events == 0 and math.isnan(t_first)
    # 1800 periods at rtol 1e-10: the global phase error grows to about 1.2e-7.
    np.testing.assert_allclose(Y[:, 0], np.cos(OMEGA_AXIAL * t), rtol=0, atol=5e-7)
    np.testing.assert_allclose(
        Y[:, 1] / OMEGA_AXIAL, -np.sin(OMEGA_AXIAL * t), rtol=0, atol=5e-7
    )


def test_oscillator_agrees_with_scipy(oscillator_runs):
    _, (Y, nsteps, nfev, status, _, _), (Y_sp, nsteps_sp, nfev_sp, status_sp, _, _) = (
        oscillator_runs
    )
    assert status == status_sp == 0
    assert abs(nsteps - nsteps_sp) <= 2
    assert nfev <= nfev_sp + 12 * 2
    # Same steps, so the routes differ by summation order only: far below the 1e-7
    # error of either against the exact solution.
    np.testing.assert_allclose(Y, Y_sp, rtol=0, atol=1e-10)


def test_arenstorf_orbit_closes_and_agrees_with_scipy():
    t_eval = np.linspace(0.0, ARENSTORF_PERIOD, 9)
    args = (0.0, ARENSTORF_Y0, t_eval)
    Y, nsteps, nfev, status, _, _ = run(
        arenstorf, no_monitor, *args, [ARENSTORF_MU], NO_TABLE, 1e-10, 1e-10
    )
    Y_sp, nsteps_sp, nfev_sp, status_sp, _, _ = integrate_scipy(
        python_rhs(arenstorf, [ARENSTORF_MU]), *args, 1e-10, 1e-10
    )
    assert status == status_sp == 0
    assert abs(nsteps - nsteps_sp) <= 2
    # Periodic: back at the start after one period. The close approaches to the Earth
    # amplify the local errors to about 1.3e-6 at this tolerance (scipy: the same).
    np.testing.assert_allclose(Y[-1], ARENSTORF_Y0, rtol=0, atol=3e-6)
    # The same amplification acts on rounding differences (1e-9 measured): still
    # three decades below the error of either route.
    np.testing.assert_allclose(Y, Y_sp, rtol=0, atol=1e-8)


def test_kepler_dense_output_at_arbitrary_times():
    # Times that fall anywhere inside the steps, irregularly spaced.
    t_eval = np.sort(np.random.default_rng(1).uniform(0.0, 20.0, 300))
    t_eval[-1] = 20.0
    y0 = kepler_exact(0.0)
    Y, nsteps, nfev, status, _, _ = run(
        kepler, no_monitor, 0.0, y0, t_eval, [0.0], NO_TABLE, 1e-11, 1e-11
    )
    assert status == 0
    assert nsteps < t_eval.size  # several t_eval per step: the dense output did it
    np.testing.assert_allclose(Y, kepler_exact(t_eval), rtol=0, atol=1e-8)


def test_exponential_decay_and_t_eval_at_t0():
    t_eval = np.array([0.0, 0.0, 0.3, 1.0, 1.0, 2.5])  # repeated times are allowed
    Y, nsteps, _, status, _, _ = run(
        decay, no_monitor, 0.0, [2.0], t_eval, [1.5], NO_TABLE, 1e-12, 1e-14
    )
    assert status == 0
    assert Y[0, 0] == Y[1, 0] == 2.0  # exactly the initial state
    np.testing.assert_allclose(Y[:, 0], 2.0 * np.exp(-1.5 * t_eval), rtol=1e-11)


def test_no_integration_when_t_eval_is_t0():
    Y, nsteps, nfev, status, _, _ = run(
        decay, no_monitor, 3.0, [2.0], [3.0, 3.0], [1.0], NO_TABLE, 1e-8, 1e-8
    )
    assert (status, nsteps, nfev) == (0, 0, 1)
    np.testing.assert_array_equal(Y, [[2.0], [2.0]])


@settings(max_examples=25, deadline=None)
@given(
    rate=st.floats(0.1, 20.0),
    t_end=st.floats(0.05, 5.0),
    y0=st.floats(-1e3, 1e3).filter(lambda v: abs(v) > 1e-3),
)
def test_decay_property(rate, t_end, y0):
    # atol = 0: pure relative control, so the relative error is bounded everywhere.
    Y, _, _, status, _, _ = run(
        decay, no_monitor, 0.0, [y0], [0.5 * t_end, t_end], [rate], NO_TABLE, 1e-10, 0.0
    )
    assert status == 0
    exact = y0 * np.exp(-rate * np.array([0.5, 1.0]) * t_end)
    np.testing.assert_allclose(Y[:, 0], exact, rtol=1e-8)


# ---- convergence ----


def test_error_decreases_with_rtol():
    errors = []
    for tol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
        Y, *_ = run(
            kepler, no_monitor, 0.0, kepler_exact(0.0), [20.0], [0.0], NO_TABLE, tol, tol
        )
        errors.append(np.abs(Y[-1] - kepler_exact(20.0)).max())
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)
    # Tolerance proportionality: about one decade of error per decade of tolerance
    # (two decades of tolerance per step of the sweep).
    slopes = np.diff(np.log10(errors)) / -2.0
    assert np.all((slopes > 0.6) & (slopes < 1.4)), slopes


def test_fixed_step_order_is_eight():
    # Tolerances so loose that every step is accepted: the step is max_step throughout
    # and the global error shrinks as h^8.
    errors = []
    steps = (0.5, 0.25, 0.125)
    for h in steps:
        Y, nsteps, *_ = run(
            oscillator, no_monitor, 0.0, [1.0, 0.0], [10.0], [1.0], NO_TABLE, 1e3, 1e3,
            max_step=h, first_step=h,
        )
        assert nsteps == round(10.0 / h)
        errors.append(abs(Y[-1, 0] - math.cos(10.0)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 7.5) & (orders < 8.7)), orders


# ---- status codes ----


def test_status_messages_cover_all_codes():
    assert set(STATUS_MESSAGES) == {0, 1, 2, 3}
    assert all(isinstance(m, str) and m.endswith(".") for m in STATUS_MESSAGES.values())


def test_max_steps_returns_status_1():
    t_eval = np.linspace(0.0, 100.0, 11)
    Y, nsteps, _, status, _, _ = run(
        oscillator, no_monitor, 0.0, [1.0, 0.0], t_eval, [OMEGA_AXIAL], NO_TABLE,
        1e-10, 1e-10, max_steps=100,
    )
    assert status == 1 and nsteps == 100
    assert np.all(np.isfinite(Y[0])) and np.all(np.isnan(Y[1:]))


def test_blow_up_returns_failure_not_exception():
    t_eval = np.array([0.0, 0.5, 0.9, 1.5, 2.0])
    Y, nsteps, _, status, _, _ = run(
        square, no_monitor, 0.0, [1.0], t_eval, [0.0], NO_TABLE, 1e-10, 1e-10
    )
    assert status in (2, 3)
    np.testing.assert_allclose(Y[:3, 0], 1.0 / (1.0 - t_eval[:3]), rtol=1e-8)
    assert np.all(np.isnan(Y[3:]))


def test_nonfinite_derivative_returns_status_3():
    Y, _, _, status, _, _ = run(
        poisoned, no_monitor, 0.0, [0.0], [0.25, 1.0], [0.5], NO_TABLE, 1e-8, 1e-8
    )
    assert status == 3
    assert math.isclose(Y[0, 0], 0.25, rel_tol=1e-12) and np.isnan(Y[1, 0])


def test_nonfinite_initial_state_returns_status_3():
    _, nsteps, _, status, _, _ = run(
        decay, no_monitor, 0.0, [np.nan], [1.0], [1.0], NO_TABLE, 1e-8, 1e-8
    )
    assert (status, nsteps) == (3, 0)


# ---- events ----


def test_monitor_counts_downward_crossings():
    # cos t goes from > 0 to <= 0 at pi/2 + 2 pi k: three times in [0, 20].
    t_eval = np.array([20.0])
    _, _, _, status, n_events, t_first = run(
        oscillator, position, 0.0, [1.0, 0.0], t_eval, [1.0], NO_TABLE, 1e-10, 1e-10
    )
    assert status == 0 and n_events == 3
    assert math.isclose(t_first, 0.5 * math.pi, rel_tol=0, abs_tol=1e-9)
    # scipy's direction -1 events see the same crossings.
    _, _, _, _, n_sp, t_sp = integrate_scipy(
        python_rhs(oscillator, [1.0]), 0.0, [1.0, 0.0], t_eval, 1e-10, 1e-10,
        monitor_python=lambda t, y: y[0],
    )
    assert n_sp == n_events and math.isclose(t_sp, t_first, abs_tol=1e-9)


def test_monitor_many_crossings_at_tether_frequency():
    # 100 s at 114 rad/s: floor((100 w / (2 pi)) + 3/4) downward crossings.
    _, _, _, status, n_events, t_first = run(
        oscillator, position, 0.0, [1.0, 0.0], [100.0], [OMEGA_AXIAL], NO_TABLE,
        1e-10, 1e-10,
    )
    assert status == 0
    assert n_events == math.floor(100.0 * OMEGA_AXIAL / (2.0 * math.pi) + 0.75)
    assert math.isclose(t_first, 0.5 * math.pi / OMEGA_AXIAL, rel_tol=1e-9)


# ---- input checks ----


@pytest.mark.parametrize(
    "change, match",
    [
        ({"t_eval": [1.0, 0.5]}, "sorted"),
        ({"t_eval": [-1.0, 1.0]}, "t_eval\\[0\\]"),
        ({"t_eval": []}, "at least one"),
        ({"rtol": -1.0}, "rtol"),
        ({"max_step": 0.0}, "max_step"),
        ({"first_step": 5.0}, "first_step"),
        ({"max_steps": 1.5}, "max_steps"),
        ({"y0": [[1.0]]}, "y0"),
    ],
)
def test_bad_arguments_raise_value_error(change, match):
    kwargs = dict(
        t0=0.0, y0=[1.0], t_eval=[0.0, 1.0], params=[1.0], table=NO_TABLE, rtol=1e-8,
        atol=1e-8,
    )
    kwargs.update(change)
    with pytest.raises(ValueError, match=match):
        run(decay, no_monitor, **kwargs)


def test_python_function_is_refused():
    with pytest.raises(TypeError, match="numba.njit"):
        run(
            lambda t, y, p, tab, d: None, no_monitor, 0.0, [1.0], [1.0], [1.0], NO_TABLE,
            1e-8, 1e-8,
        )


# ---- the specialised kernel (the default route) ----


def test_specialised_kernel_matches_shared_kernel(oscillator_runs):
    t_eval, shared, _ = oscillator_runs
    ours = integrate(
        oscillator, no_monitor, 0.0, [1.0, 0.0], t_eval, [OMEGA_AXIAL], NO_TABLE, 1e-10, 1e-10
    )
    # Same code with rhs inlined instead of called through a pointer; no fast-math,
    # so the same floating-point operations in the same order.
    np.testing.assert_array_equal(ours[0], shared[0])
    assert ours[1:5] == shared[1:5]


def test_specialised_cache_keys_tell_models_apart(tmp_path):
    # Building the dispatchers compiles nothing; their cache keys are what matters.
    kernels = [
        integ._specialise(oscillator, no_monitor),
        integ._specialise(decay, no_monitor),
        integ._specialise(oscillator, position),
        integ._specialise(oscillator, no_monitor, 2),  # the state size is in the key
    ]
    keys = [kernel._cache._model_key for kernel in kernels]
    assert len(set(keys)) == 4
    assert keys[0][0][:2] == (__name__, "oscillator")
    # The key holds the digest of the model's file: an edit gives a new key.
    model = tmp_path / "model.py"
    model.write_text("W = 1.0\n")
    before = integ._file_digest(model)
    model.write_text("W = 2.0\n")
    assert integ._file_digest(model) != before


def test_function_without_source_file_uses_shared_kernel():
    namespace = {}
    exec(  # noqa: S102 (a model with no file behind it, as typed in a notebook)
        "import numba\n"
        "@numba.njit\n"
        "def rhs(t, y, params, table, dydt):\n"
        "    dydt[0] = -y[0]\n",
        namespace,
    )
    assert integ._specialise(namespace["rhs"], no_monitor) is None
    Y, _, _, status, _, _ = integrate(
        namespace["rhs"], no_monitor, 0.0, [1.0], [1.0], [0.0], NO_TABLE, 1e-10, 1e-10
    )
    assert status == 0 and math.isclose(Y[0, 0], math.exp(-1.0), rel_tol=1e-9)


# ---- the step sequence against scipy's, step by step ----


@numba.njit(cache=True)
def step_recorder(t, y, params, table):
    """Monitor recording every accepted step's end into ``table[1:, 0]`` (count in [0, 0]).

    The integrator calls the monitor once at ``t0`` and once per accepted step, so this
    gets the step times out of the compiled loop at no cost to the integrator itself.
    """
    k = int(table[0, 0]) + 1
    table[k, 0] = t
    table[0, 0] = k
    return 1.0


def _step_times(rhs, y0, t_end, params, tol):
    record = np.zeros((200_000, 1))
    _, nsteps, *_ = run(rhs, step_recorder, 0.0, y0, [t_end], params, record, tol, tol)
    count = int(record[0, 0])
    assert count == nsteps + 1  # t0, then one entry per accepted step
    return record[2:count + 1, 0]


STEP_PROBLEMS = {
    "oscillator": (oscillator, [1.0, 0.0], 100.0, [OMEGA_AXIAL]),
    "kepler": (kepler, list(kepler_exact(0.0)), 20.0, [0.0]),
}


def _scipy_step_times(rhs, y0, t_end, params, tol):
    from scipy.integrate import solve_ivp

    sol = solve_ivp(python_rhs(rhs, params), (0.0, t_end), np.array(y0, dtype=float),
                    method="DOP853", rtol=tol, atol=tol)
    return sol.t[1:]


@pytest.mark.parametrize("tol", [1e-6, 1e-8, 1e-10])
@pytest.mark.parametrize("problem", list(STEP_PROBLEMS))
def test_steps_are_scipys(problem, tol):
    """The same accepted steps as scipy's DOP853: equal counts, equal times to rounding.

    The times agree to 1e-6 s, not to 1e-12: numpy's ``dot`` (the
    stages, the solution and the two error estimates of scipy's step) sums in the order
    of OpenBLAS's gemv kernel for the CPU, the compiled loop in index order, and the
    error estimate cancels some 10 digits, so that its last digits, and through the
    step-size factor ``err^(-1/8)`` the next step (by up to 1e-5 relative on the first
    steps), differ (measured: counts equal in all six runs, times within 3.4e-7 s).
    """
    rhs, y0, t_end, params = STEP_PROBLEMS[problem]
    ours = _step_times(rhs, np.array(y0, dtype=float), t_end, np.array(params), tol)
    theirs = _scipy_step_times(rhs, y0, t_end, params, tol)
    assert ours.size == theirs.size
    np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=1e-6)
    assert ours[-1] == theirs[-1] == t_end
    # The initial step selection is scipy's formula; its norms go through numpy (BLAS on
    # the CPU's kernels), the compiled loop sums in index order: a few ulp apart at most.
    np.testing.assert_allclose(ours[0], theirs[0], rtol=8 * np.finfo(float).eps, atol=0.0)
