"""Re-planning: from the nominal state it reproduces the design; it holds L_F or wF."""

import math

import numpy as np
import pytest
from closed_loop_reference import plan_programs

from tetherdeploy import Scenario, design
from tetherdeploy.core.jets import derivatives
from tetherdeploy.core.pitch_program import pitch_jet
from tetherdeploy.core.replan import replan

BASE = Scenario.default()
D = design(BASE)
OM = BASE.orbit.rate


def _replan_at(t_k, d=D, spin_error=0.0, hold="length"):
    e = d.evaluate(np.array([t_k]))
    jerk = derivatives(pitch_jet(d.coefficients, np.array([t_k]), 3))[3, 0]
    return replan(
        t_k, e["pitch"][0], e["spin_rate"][0] + spin_error, e["length"][0],
        e["length_rate"][0], jerk, turns=70.0, duration=50.0, omega=OM,
        final_spin_rate=1.0, final_length=d.scalars["final_length"], hold=hold,
        gravity_left=d.programs["gravity_integral"][-1] - float(d.gravity_integral_at(t_k)),
    )


@pytest.mark.parametrize("t_k", [0.0, 12.3, 37.0, 49.0])
@pytest.mark.parametrize("hold", ["length", "spin"])
def test_replan_from_nominal_state_reproduces_the_design(t_k, hold):
    plan = _replan_at(t_k, hold=hold)
    s = np.linspace(0.0, 50.0 - t_k, 401)
    prog = plan_programs(plan, s, omega=OM, reduced_mass=5.0, axial_stiffness=2.6e5)
    ref = D.evaluate(t_k + s)
    for k, tol in (("pitch", 1e-8), ("spin_rate", 1e-9), ("length", 1e-8),
                   ("length_rate", 1e-9), ("tension", 1e-6), ("reel_length", 1e-8)):
        np.testing.assert_allclose(prog[k], ref[k], rtol=0, atol=tol, err_msg=k)
    assert abs(plan.final_spin_rate - 1.0) < 1e-6


def test_hold_length_with_spin_error_reaches_nominal_length():
    plan = _replan_at(0.0, spin_error=0.15, hold="length")  # +1 % of w0
    prog = plan_programs(plan, np.linspace(0, 50, 2001), omega=OM, reduced_mass=5.0,
                         axial_stiffness=2.6e5)
    assert abs(prog["length"][-1] - D.scalars["final_length"]) < 1e-6  # m
    # the spin is what angular momentum allows (gravity shrinks K by exp(-2 G_g))
    K = 5.0 * 16.0 * (OM + 15.15) * np.exp(-2 * D.programs["gravity_integral"][-1])
    assert abs(plan.final_spin_rate - (K / (5.0 * D.scalars["final_length"] ** 2) - OM)) < 1e-12
    assert plan.final_spin_rate > 1.0
    assert abs(prog["spin_rate"][-1] - plan.final_spin_rate) < 1e-9


def test_hold_spin_with_spin_error_lets_length_grow():
    plan = _replan_at(0.0, spin_error=0.15, hold="spin")
    prog = plan_programs(plan, np.linspace(0, 50, 2001), omega=OM, reduced_mass=5.0,
                         axial_stiffness=2.6e5)
    assert abs(prog["spin_rate"][-1] - 1.0) < 1e-9
    want = 4.0 * math.sqrt((OM + 15.15) / (OM + 1.0))
    assert abs(prog["length"][-1] - want) / want < 1e-5


def test_replanned_law_starts_at_the_measured_length_rate():
    e = D.evaluate(np.array([20.0]))
    jerk = derivatives(pitch_jet(D.coefficients, np.array([20.0]), 3))[3, 0]
    plan = replan(20.0, e["pitch"][0], e["spin_rate"][0], e["length"][0],
                  e["length_rate"][0] + 0.01, jerk, turns=70.0, duration=50.0, omega=OM,
                  final_spin_rate=1.0, final_length=D.scalars["final_length"], hold="spin")
    prog = plan_programs(plan, np.linspace(0, 30, 11), omega=OM, reduced_mass=5.0,
                         axial_stiffness=2.6e5)
    assert abs(prog["length_rate"][0] - (e["length_rate"][0] + 0.01)) < 1e-12
    assert abs(prog["length"][0] - e["length"][0]) < 1e-12
