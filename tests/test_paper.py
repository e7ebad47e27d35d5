"""The paper's reported numbers (Wang & Zakrzhevskyi), with the errata of the README.

Where the numbers differ the README explains why; the tolerances here are those
differences, in physical units.
"""

import numpy as np
import pytest

from tetherdeploy import Scenario, design, solve_for

BASE = Scenario.default()


@pytest.mark.parametrize("r0,paper_LF", [(2.0, 15.48), (2.9, 22.45)])
def test_final_lengths_fig_9(r0, paper_LF):
    LF = design(BASE.with_overrides({"deployment.initial_length": 2 * r0})).scalars[
        "final_length"]
    assert abs(LF - paper_LF) < 0.01  # m: the paper prints two decimals


def test_initial_tension_about_4500_N_and_elongation_centimetres():
    d = design(BASE)
    assert abs(d.scalars["initial_tension"] - 4500.0) < 1.0  # N
    assert 0.06 < d.scalars["max_elongation"] < 0.08  # m, "several centimetres"
    assert d.scalars["max_elongation_time"] == 0.0  # at the start, as the paper says


def test_initial_length_for_16_m():
    r = solve_for(BASE, "deployment.initial_length", "final_length", 16.0)
    assert abs(r.value - 4.1304) < 0.005  # m; ours is 4.13326 (see README)


def test_turns_qualitative_ranges():
    """Overshoot for few turns; mid-way spin-up (theta'' > 0) and retrieval for many."""
    for n in (45, 50):
        d = design(BASE.with_overrides({"deployment.turns": n}))
        assert d.scalars["overshoot"] > 1.0 and d.scalars["retrieval_length"] > 1.0
    d70 = design(BASE)
    assert d70.scalars["retrieval_length"] == 0 and np.all(d70.spin_accel <= 1e-12)
    for n in (85, 90):
        d = design(BASE.with_overrides({"deployment.turns": n}))
        assert np.max(d.spin_accel) > 0.01  # the spin must rise mid-way
        assert d.scalars["retrieval_length"] > 0.01
        assert d.scalars["overshoot"] < 1e-9  # no overshoot: the excess is mid-way
        assert d.scalars["max_tension"] > d.scalars["initial_tension"]  # Fig. 7


def test_pitch_and_tension_at_ends_do_not_depend_on_turns():
    """Fig. 7: the tension at both ends is the same for every n."""
    ds = [design(BASE.with_overrides({"deployment.turns": n})) for n in (60, 70, 80)]
    T0 = [d.scalars["initial_tension"] for d in ds]
    TF = [d.scalars["final_tension"] for d in ds]
    assert np.ptp(T0) < 1e-9 and np.ptp(TF) < 1e-3
