"""The compiled law against the NumPy reference, and design/design_batch on top of it.

The package computes the law once, compiled (``tetherdeploy.core.deployment_law``);
``reference_law.py`` (in this directory) is the readable NumPy route of the same law,
kept here as the independent check.

Tolerances, as measured on 600 random valid designs (the strategy below) at the default
sampling, and why they are not zero:

* ``t``, ``pitch``, ``spin_rate``, ``spin_accel``: bit for bit (the same operations).
* every other program and every scalar value: within 6e-15 of its scale. The scale is
  the program's largest magnitude, and for a scalar that of the program it comes from
  (``min_tension`` of ``tension``, and so on). It is the length scale, if larger, for
  ``elongation``, ``retrieval_length``, ``overshoot`` and ``max_elongation``, which
  are small differences of lengths, and the integral of ``|T L'|`` for ``reel_work``.
  A value near zero (a cable near slack) is no more accurate than its scale. The reel
  command ``l = L / (1 + T/EF)`` and its derivatives get a further factor
  ``1/min(1 + T/EF)**3``, which matters only for a tension near ``-EF``. The kernel
  rounds differently: other summation orders, reciprocals instead of divisions,
  ``sin 2theta`` by rotation between library calls, a Hermite rule instead of
  Gauss-Legendre for the gravity integral. Tested at ``RTOL = 1e-13``.
* ``gravity_integral``: within 2e-17 absolute (it enters ``L`` as ``exp(-G_g)``, so this
  is also the relative change of ``L``). Tested at ``1e-15``.
* the times of refined extrema: within 1.1e-5 of a sample interval. A parabola through
  three samples moves its vertex by ``(dy / curvature) dt`` when its values move by
  ``dy``: flat extrema amplify the 1e-15 of the values. Tested at ``1e-3`` of an
  interval plus that shift for ``dy`` at the tolerance of the values.
* ``retrieval_start``, ``retrieval_end``: the same sample, or (not seen) the next one.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import reference_law
from hypothesis import given, settings
from scenario_strategies import scenarios

from tetherdeploy import Scenario, design, design_batch
from tetherdeploy.core import deployment_law, feasibility
from tetherdeploy.core.pitch_program import closed_form_coefficients, spin_zero_crossing
from tetherdeploy.feedforward import _singular_times, law_parameters, limit_arrays

BASE = Scenario.default()
RTOL = 1e-13
G_ATOL = 1e-15
TIME_TOL = 1e-3  # sample intervals
BIT_EXACT = ("t", "pitch", "spin_rate", "spin_accel")
PEAKED = {  # the program whose refined extremum each time locates
    "min_tension_time": lambda d, i: d["tension"][i],
    "max_tension_time": lambda d, i: d["tension"][i],
    "max_elongation_time": lambda d, i: d["elongation"][i],
    "max_reel_speed_time": lambda d, i: np.abs(d["reel_speed"][i]),
    "overshoot_time": lambda d, i: d["length"][i],
    "payout_time": lambda d, i: d["reel_length"][i],
}
LENGTH_TIMES = ("max_elongation_time", "overshoot_time", "payout_time")
REEL = ("elongation", "reel_length", "reel_speed", "reel_accel")
LENGTH_SCALED = ("elongation", "retrieval_length", "overshoot", "max_elongation",
                 "final_length", "payout")


def _singular(p):
    c = closed_form_coefficients(p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration,
                                 p.omega)
    return np.array([spin_zero_crossing(c[:, i], p.omega[i], p.duration[i]) is not None
                     for i in range(p.size)])


def _numpy_route(p, samples):
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return reference_law.law_batch(p, samples)


def assert_same_law(ref: dict, got: dict, rows) -> None:
    """Assert the kernel's ``got`` equals the NumPy route's ``ref`` on designs ``rows``."""
    assert list(got) == list(ref)
    for k in ref:
        assert got[k].shape == ref[k].shape and got[k].dtype == ref[k].dtype, k
    assert np.array_equal(got["coefficients"], ref["coefficients"])
    for i in rows:
        dt = ref["t"][i, 1] - ref["t"][i, 0]
        L_scale = np.max(np.abs(ref["length"][i]))
        # l = L / (1 + T/EF) amplifies rounding by 1/(1 + T/EF) with each derivative:
        # large where the tension nears -EF (a cable compressed to nothing; unphysical,
        # but inside the random ranges below)
        stretch = ref["length"][i] / ref["reel_length"][i]
        reel = max(1.0, np.max(1.0 / np.abs(stretch))) ** 3
        for k in (*deployment_law.PROGRAM_UNITS, "t", "gravity_integral"):
            a, b = ref[k][i], got[k][i]
            if k in BIT_EXACT:
                assert np.array_equal(a, b), k
            elif k == "gravity_integral":
                np.testing.assert_allclose(b, a, rtol=0, atol=G_ATOL, err_msg=k)
            else:
                scale = max(L_scale, np.max(np.abs(a))) if k in LENGTH_SCALED else np.max(
                    np.abs(a))
                if k in REEL:
                    scale *= reel
                np.testing.assert_allclose(b, a, rtol=0, atol=RTOL * scale, err_msg=k)
        power = np.abs(ref["tension"][i] * ref["length_rate"][i])
        for k in deployment_law.SCALARS:
            a, b = float(ref[k][i]), float(got[k][i])
            if math.isnan(a) or math.isnan(b):
                assert math.isnan(a) and math.isnan(b), k
            elif k in ("retrieval_start", "retrieval_end"):
                # the first or last sample with L' below -1e-9 max|L'|: one whose L'
                # sits on that threshold may flip by rounding
                assert abs(b - a) <= dt * (1 + 1e-9), k
            elif k.endswith("_time"):
                y = PEAKED[k](ref, i)
                j = min(max(int(np.argmin(np.abs(ref["t"][i] - a))), 1), y.size - 2)
                curv = abs(y[j + 1] - 2 * y[j] + y[j - 1])
                dy = RTOL * max(np.max(np.abs(y)), L_scale if k in LENGTH_TIMES else 0.0)
                assert abs(b - a) <= (TIME_TOL + dy / curv) * dt, (k, a, b)
            else:
                scale = (max(L_scale, abs(a)) * (reel if k in ("max_elongation", "payout") else 1.0)
                         if k in LENGTH_SCALED
                         else np.sum(power) * dt if k == "reel_work"
                         else np.max(np.abs(ref["tension"][i])) if "tension" in k
                         else np.max(np.abs(ref["reel_speed"][i])) * reel)
                assert abs(b - a) <= RTOL * scale, (k, a, b)


# --- the pieces --------------------------------------------------------------------
@pytest.mark.parametrize("m", [5, 7])
def test_hermite_rule_is_exact_to_its_degree(m):
    b = deployment_law.hermite_weights(m)
    h = 0.37
    for i in range(2 * m + 3):  # f = t^i: F_k(0) = [i == k], F_k(h) = C(i, k) h^(i-k)
        rule = sum(b[k] * h ** (k + 1) * ((i == k) + (-1) ** k * math.comb(i, k) * h ** (i - k))
                   for k in range(min(i, m) + 1))
        exact = h ** (i + 1) / (i + 1)
        if i <= 2 * m + 1:
            assert rule == pytest.approx(exact, rel=1e-14), i
        else:
            assert abs(rule / exact - 1) > 1e-6


def test_short_series_match_the_library():
    x = np.linspace(-deployment_law.XMAX, deployment_law.XMAX, 1001)
    eps = np.finfo(float).eps
    assert max(abs(deployment_law._sin_small(v) - math.sin(v)) for v in x) <= 2 * eps
    assert max(abs(deployment_law._cos_small(v) - math.cos(v)) for v in x) <= 2 * eps
    for v in x * (deployment_law.XEXP / deployment_law.XMAX):
        assert abs(deployment_law._exp_small(v) / math.exp(v) - 1) <= 2 * eps


# --- against the NumPy route ---------------------------------------------------------
def test_kernel_matches_numpy_route_on_the_baseline():
    p = law_parameters([BASE])
    assert_same_law(_numpy_route(p, None), deployment_law.law_batch(p), [0])


def test_kernel_matches_numpy_route_over_a_grid_and_skips_singular_points():
    scen = [BASE.with_overrides({"deployment.turns": n, "deployment.duration": T})
            for n in (10.0, 45.0, 55.0, 70.0, 85.0, 90.0) for T in (30.0, 50.0, 80.0)]
    p = law_parameters(scen)
    sing = _singular(p)
    assert 0 < sing.sum() < len(scen)
    ref = _numpy_route(p, 2001)
    got = deployment_law.law_batch(p, 2001, skip=sing)
    assert_same_law(ref, got, np.flatnonzero(~sing))
    for k, v in got.items():
        if k not in ("t", "coefficients"):
            assert np.all(np.isnan(v[..., sing] if k == "coefficients" else v[sing])), k
    assert np.array_equal(got["t"], ref["t"])


def test_singular_design_without_skip_gives_non_finite_numbers_not_an_error():
    p = law_parameters([BASE.with_overrides({"deployment.turns": 10.0})])
    assert _singular(p)[0]
    out = deployment_law.law_batch(p, 2001)
    assert not np.all(np.isfinite(out["length"]))


@pytest.mark.parametrize("samples", [3, 4, 201, 2000, 2001])
def test_odd_even_and_few_samples(samples):  # Simpson's end rule for even counts
    p = law_parameters([BASE, BASE.with_overrides({"deployment.turns": 50.0})])
    assert_same_law(_numpy_route(p, samples), deployment_law.law_batch(p, samples), [0, 1])


@pytest.mark.parametrize("samples,rule", [(2001, "hermite 5"), (701, "hermite 7"),
                                          (401, "gauss-legendre"), (41, "gauss-legendre")])
def test_each_gravity_quadrature_matches_on_coarser_grids(samples, rule):
    p = law_parameters([BASE])
    ref = _numpy_route(p, samples)
    phase = np.max(np.abs(np.diff(2 * ref["pitch"][0])))
    assert rule == ("hermite 5" if phase <= deployment_law.XMAX else "hermite 7"
                    if phase <= deployment_law.PHASE_HERMITE else "gauss-legendre")
    assert_same_law(ref, deployment_law.law_batch(p, samples), [0])




@settings(max_examples=40, deadline=None)
@given(scenarios)
def test_kernel_matches_numpy_route_over_random_valid_scenarios(s):
    p = law_parameters([s])
    if _singular(p)[0]:
        return
    assert_same_law(_numpy_route(p, None), deployment_law.law_batch(p), [0])


# --- batches ---------------------------------------------------------------------------
GRID = [BASE.with_overrides({"deployment.turns": n, "deployment.duration": T})
        for n in np.linspace(45.0, 90.0, 7) for T in (40.0, 55.0)]


def test_batch_split_and_programs_flag_do_not_change_a_bit():
    p = law_parameters(GRID)
    whole = deployment_law.law_batch(p, 2001)
    scalars = deployment_law.law_batch(p, 2001, programs=False)
    assert set(scalars) == {"coefficients", *deployment_law.SCALARS}
    for i in range(p.size):
        one = law_parameters([GRID[i]])
        single = deployment_law.law_batch(one, 2001)
        for k, v in whole.items():
            if k != "coefficients":
                assert np.array_equal(v[i], single[k][0], equal_nan=True), k
    for k in deployment_law.SCALARS:
        assert np.array_equal(scalars[k], whole[k], equal_nan=True), k


@pytest.mark.slow
def test_parallel_kernel_gives_the_same_bits():
    p = law_parameters(GRID)
    serial = deployment_law.law_batch(p, 2001)
    parallel = deployment_law.law_batch(p, 2001, parallel=True)
    for k, v in serial.items():
        assert np.array_equal(parallel[k], v, equal_nan=True), k


def test_batched_singular_times_are_spin_zero_crossing_bit_for_bit():
    rng = np.random.default_rng(3)
    scen = [BASE.with_overrides({"deployment.turns": n, "deployment.duration": T})
            for n in np.linspace(5.0, 90.0, 35) for T in (20.0, 50.0, 80.0)]
    for _ in range(300):
        w0, ratio, T = rng.uniform(0.5, 30), rng.uniform(0.02, 0.9), rng.uniform(10, 300)
        scen.append(BASE.with_overrides({
            "deployment.initial_spin_rate": w0, "deployment.final_spin_rate": w0 * ratio,
            "deployment.duration": T,
            "deployment.turns": rng.uniform(0.1, 1.5) * w0 * (1 + ratio) / 2 * T / (2 * np.pi),
        }))
    # c7 = 0 without gravity at n = (w0 + wF) T / (4 pi): np.roots trims the polynomial
    scen.append(BASE.with_overrides({"orbit.mu": 0.0, "deployment.turns": 16 * 50 / (4 * np.pi)}))
    p = law_parameters(scen)
    c = closed_form_coefficients(p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration,
                                 p.omega)
    expected = [spin_zero_crossing(c[:, i], float(p.omega[i]), float(p.duration[i]))
                for i in range(p.size)]
    assert 100 < sum(t is not None for t in expected) < len(scen) - 100
    assert _singular_times(c, p.omega, p.duration) == expected


def test_design_batch_and_design_are_one_law():
    scen = [BASE.with_overrides({"deployment.turns": n}) for n in (10.0, 45.0, 70.0, 88.0)]
    fast = design_batch(scen)
    p = law_parameters(scen)
    ref = _numpy_route(p, None)
    for k in ("coefficients", "t"):
        assert np.array_equal(fast[k], ref[k]), k
    m = feasibility.margins(ref, limit_arrays(scen), _singular(p))
    margin, binding = feasibility.overall_margin(m)
    assert np.array_equal(binding, fast["binding"])
    assert np.array_equal(margin >= 0, fast["feasible"])
    assert_same_law({k: ref[k] for k in fast if k in ref},
                    {k: fast[k] for k in fast if k in ref}, [1, 2, 3])
    # design() is the same compiled law: the batch's bits
    for i, s in enumerate(scen[1:], start=1):
        d = design(s)
        for k, v in d.scalars.items():
            assert np.array_equal(fast[k][i], v, equal_nan=True), k
        for k, v in d.programs.items():
            assert np.array_equal(fast[k][i], v), k
    # without programs: the same scalars, no (P, N) arrays
    lean = design_batch(scen, programs=False)
    assert "length" not in lean and "t" not in lean
    assert [k for k in fast if k in lean] == list(lean)
    for k, v in lean.items():
        assert np.array_equal(v, fast[k], equal_nan=True) if v.dtype != object else \
            list(v) == list(fast[k]), k
