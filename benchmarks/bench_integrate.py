"""Benchmark the compiled DOP853 loop against scipy's DOP853 on the tether's frequency.

The problem: a harmonic oscillator at the axial frequency of the elastic tether,
w = 114 rad/s, over 100 s at rtol = atol = 1e-10, sampled at 1001 times. Both routes run
in this process: :func:`tetherdeploy.core.integrate.integrate` with a compiled
right-hand side, and the named baseline ``scipy.integrate.solve_ivp(method="DOP853")``
with a plain-Python right-hand side. Run by hand::

    python benchmarks/bench_integrate.py          # speed ratios and step counts
    python benchmarks/bench_integrate.py --cache  # cold compile and cached load

Two compiled routes are timed: the default kernel specialised for this right-hand
side (inlined), and the shared kernel calling it through a function pointer
(``specialise=False``).

``--cache`` starts two fresh processes on an empty temporary ``NUMBA_CACHE_DIR`` (the
real caches stay untouched): the first compiles everything, the second loads it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

from tetherdeploy.core.integrate import integrate, integrate_scipy, no_monitor

OMEGA = 114.0  # rad/s, axial frequency of the elastic tether at 4 m
T_END = 100.0  # s
TOL = 1e-10  # rtol and atol
Y0 = np.array([1.0, 0.0])  # m, m/s
T_EVAL = np.linspace(0.0, T_END, 1001)
PARAMS = np.array([OMEGA])
TABLE = np.zeros((1, 1))


@numba.njit(cache=True)
def oscillator(t, y, params, table, dydt):
    """Write the derivative of (x, v) for x'' = -w^2 x, w = params[0] in rad/s."""
    dydt[0] = y[1]
    dydt[1] = -params[0] * params[0] * y[0]


def oscillator_python(t, y):
    """Return the derivative of (x, v): the plain-Python right-hand side of the baseline."""
    return np.array([y[1], -OMEGA * OMEGA * y[0]])


def best_time(function, repeat):
    """Return the shortest wall time of ``repeat`` calls, s, and the last result."""
    best = np.inf
    result = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def run_compiled(specialise=True):
    """Run a compiled route once."""
    return integrate(
        oscillator, no_monitor, 0.0, Y0, T_EVAL, PARAMS, TABLE, TOL, TOL,
        specialise=specialise,
    )


def run_scipy():
    """Run the baseline once."""
    return solve_ivp(
        oscillator_python, (0.0, T_END), Y0, method="DOP853", t_eval=T_EVAL, rtol=TOL, atol=TOL
    )


def first_call():
    """Print the cost of the first call of each route in this (fresh) process, s."""
    costs = []
    for specialise in (True, False):
        start = time.perf_counter()
        run_compiled(specialise)
        costs.append(time.perf_counter() - start)
    print(" ".join(f"{cost:.3f}" for cost in costs))


def measure_cache():
    """Print the first-call cost of a cold process and of a second one on its cache."""
    with tempfile.TemporaryDirectory() as cache_dir:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
        for label in ("cold (compile, empty cache)", "second process (cache load)"):
            start = time.perf_counter()
            out = subprocess.run(
                [sys.executable, __file__, "--first-call"],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            total = time.perf_counter() - start
            specialised, shared = (float(v) for v in out.stdout.split())
            print(
                f"{label:28s}: first call specialised {specialised:5.2f} s, "
                f"shared {shared:5.2f} s; whole process {total:5.2f} s"
            )


def main(argv=None):
    """Run the benchmark and print times, step counts and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of the baseline")
    parser.add_argument("--cache", action="store_true", help="measure compile and load")
    parser.add_argument("--first-call", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.first_call:
        first_call()
        return
    if args.cache:
        measure_cache()
        return

    start = time.perf_counter()
    run_compiled(True)
    run_compiled(False)
    warmup = time.perf_counter() - start
    t_spec, (Y, nsteps, nfev, status, _, _) = best_time(run_compiled, 10 * args.repeat)
    t_shared, (Y_shared, *_) = best_time(lambda: run_compiled(False), 10 * args.repeat)
    t_scipy, solution = best_time(run_scipy, args.repeat)
    # Step count of the baseline: an untimed rerun with a step-counting event.
    _, nsteps_scipy, nfev_scipy, _, _, _ = integrate_scipy(
        oscillator_python, 0.0, Y0, T_EVAL, TOL, TOL
    )
    exact = np.cos(OMEGA * T_EVAL)
    print(f"harmonic oscillator w = {OMEGA} rad/s, {T_END} s, rtol = atol = {TOL}")
    print(f"numba {numba.__version__}; first calls in this process {warmup:.3f} s")
    rows = [
        ("integrate (specialised)", t_spec, nsteps, nfev, status, Y[:, 0]),
        ("integrate (shared)", t_shared, nsteps, nfev, status, Y_shared[:, 0]),
        ("scipy solve_ivp DOP853", t_scipy, nsteps_scipy, nfev_scipy, solution.status,
         solution.y[0]),
    ]
    for label, seconds, steps, evaluations, code, x in rows:
        print(
            f"{label:24s}: {seconds * 1e3:9.2f} ms  steps {steps:6d}  nfev {evaluations:7d}"
            f" ({seconds / evaluations * 1e9:5.1f} ns each)  status {code}"
            f"  max error {np.abs(x - exact).max():.2e} m"
        )
    print(
        f"speed ratio scipy / integrate: specialised {t_scipy / t_spec:.0f}, "
        f"shared {t_scipy / t_shared:.0f}"
    )
    print(f"max difference between the routes: {np.abs(Y.T - solution.y).max():.2e} m")


if __name__ == "__main__":
    main()
