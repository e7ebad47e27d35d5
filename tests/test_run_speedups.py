"""The compiled shortcuts of a run's tabulation and summary give NumPy's numbers."""

import warnings

import numpy as np

from tetherdeploy import Scenario, design
from tetherdeploy.core.models.reel_table import build_table, programs_at
from tetherdeploy.core.run_reductions import reel_reductions
from tetherdeploy.core.sampled import gradient, program_values
from tetherdeploy.run_metrics import argmax_time


def test_gradient_is_numpy_gradient_bit_for_bit():
    rng = np.random.default_rng(0)
    d = design(Scenario.default())
    for name, v in d.programs.items():
        np.testing.assert_array_equal(gradient(v, d.t), np.gradient(v, d.t), err_msg=name)
    for n in (2, 3, 5, 100, 2001):
        grids = (np.linspace(0.0, 7.3, n), np.sort(rng.uniform(0.0, 10.0, n)), 0.5 * np.arange(n))
        for x in grids:
            f = rng.standard_normal(n)
            np.testing.assert_array_equal(gradient(f, x), np.gradient(f, x))


def test_program_values_are_the_first_row_of_programs_at():
    d = design(Scenario.default())
    P = d.programs
    table, grid = build_table(d.t, [(P["length"], P["length_rate"], P["length_accel"])])
    times = np.concatenate([np.linspace(-1.0, 60.0, 30001), [50.0, 0.0, np.nan]])
    np.testing.assert_array_equal(program_values(table, grid, 0, times),
                                  programs_at(table, grid, 0, times)[0])


def _reel_reference(t, err, speed, length, speed_sat, accel_sat):
    ok = np.isfinite(length)
    e, e_time = argmax_time(t, np.abs(err))
    top = float(np.nanmax(np.abs(speed))) if ok.any() else np.nan
    return e, e_time, top, int(np.any(speed_sat)), int(np.any(accel_sat))


def _samples(rng, n, ties):
    """Samples with NaN and inf among them (repeated values where ``ties``)."""
    x = rng.choice([-2.0, 0.0, 1.0, 3.0, -3.0], n) if ties else rng.standard_normal(n)
    u = rng.random(n)
    x[u < 0.2] = np.nan
    x[(u > 0.2) & (u < 0.25)] = np.inf
    return x


def test_reel_reductions_are_the_numpy_definitions():
    rng = np.random.default_rng(1)
    for trial in range(2000):
        n = int(rng.integers(1, 40))
        t = np.sort(rng.uniform(0.0, 10.0, n))

        err, speed, length = (_samples(rng, n, ties=bool(trial % 2)) for _ in range(3))
        if trial % 5 == 0:
            length[:] = np.nan
        if trial % 7 == 0:
            err[:] = np.nan
        if trial % 11 == 0:
            speed[:] = np.nan
        flags = rng.random(n) < 0.05, rng.random(n) < 0.05
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # nanmax of all-NaN
            expected = _reel_reference(t, err, speed, length, *flags)
        got = reel_reductions(t, err, speed, length, *flags)
        np.testing.assert_array_equal(np.array(got, float), np.array(expected, float))
