"""The closed loop's load cell, checked by an independent route.

One definition for every model (docs/simulation.md, "Load cell"): the damped tension of
the cable at the reel, ``T = max(0, EF (L - l)/l + c (L' - l'))`` while taut. The
compiled loop identifies the stiffness as the least squares of ``T = EF (L - l)/l`` over
its re-plans; here the same least squares is recomputed in NumPy from the flown states
sampled at the re-plan instants (no code of the loop, of the law or of the integrator),
and must give the loop's ``stiffness_estimate``.
"""

from __future__ import annotations

import numpy as np
import pytest

from tetherdeploy import Scenario, design
from tetherdeploy.core.closed_loop import replan_times
from tetherdeploy.simulation import REPLAN_STOP, fly, prepare_flight

BASE = Scenario.default()
T_F = BASE.deployment.duration
# 1001 samples over T_F = 50 s: every re-plan instant k / 10 s is a sample (to rounding).
SAMPLES = 1001
ERRORS = {"stiffness": 0.1, "spin_rate": 0.01}
# Measured agreement 1.5e-11 (c = 50 N s/m) and 3.8e-11 (c = 500 N s/m) relative, set
# by the samples lying within rounding of the re-plan instants: 25 times that.
AGREEMENT = 1e-9


def _least_squares(v, t, first, true_stiffness, damping):
    """The stiffness the loop identifies, from the samples at its re-plan instants."""
    tk = replan_times(BASE.control.replan_rate, T_F, REPLAN_STOP)
    j = np.searchsorted(t, tk - 1e-9)
    assert np.allclose(t[j], tk, rtol=0.0, atol=1e-12)
    L, Ld = v["length"][j], v["length_rate"][j]
    l, ld = v["reel_length"][j].copy(), v["reel_speed"][j].copy()
    l[0], ld[0] = first  # before the first command: the design's push-off reel state
    T = np.where(L > l, np.maximum(true_stiffness * (L - l) / l + damping * (Ld - ld), 0.0),
                 0.0)
    strain = (L - l) / l
    used = (strain > 0.0) & (T > 0.0)
    return float(np.sum(T[used] * strain[used]) / np.sum(strain[used] ** 2))


@pytest.mark.parametrize("damping", [50.0, 500.0])
def test_the_loops_load_cell_is_the_damped_tension(damping):
    d = design(BASE)
    plan = prepare_flight(BASE, mode="closed", design=d, damping=damping, model="elastic",
                          t_end=T_F, samples=SAMPLES)
    run = fly(plan, ERRORS)
    assert run.status == 0 and run.report.replans > 100
    first = (d.programs["reel_length"][0], d.programs["reel_speed"][0])
    EF = BASE.tether.axial_stiffness * (1.0 + ERRORS["stiffness"])
    got = run.report.stiffness_estimate
    damped = _least_squares(run.variables, run.time, first, EF, damping)
    assert got == pytest.approx(damped, rel=AGREEMENT, abs=0.0)
    # The undamped load cell identifies another stiffness (1.7e-5 and 1.3e-4 relative
    # off, measured): the check above can tell the two apart.
    undamped = _least_squares(run.variables, run.time, first, EF, 0.0)
    assert abs(undamped / got - 1.0) > 1e3 * AGREEMENT
