"""The compiled law at arbitrary times and over re-plan segments, against the reference.

``segment_law`` (re-plans) and ``law_arrays`` (``Design.evaluate``) run the passes of
the design kernel; here they are held to the NumPy route of ``reference_law.py``, with
the jets carried to ``L^(5)`` for the reel jerk. Tolerances, relative to each row's
largest magnitude: measured below 4e-15 on these segments (the old NumPy-free segment
code agreed to 3e-14); tested at 1e-13. Where the nodes are dense the compiled law
integrates ``G_g`` by the Hermite rule, the reference by Gauss-Legendre: both are
exact far below this tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
import reference_law as ref

from tetherdeploy import Scenario, design
from tetherdeploy.core import deployment_law as dl
from tetherdeploy.core.pitch_program import pitch_jet
from tetherdeploy.core.replan import replan
from tetherdeploy.feedforward import law_parameters

BASE = Scenario.default()
D = design(BASE)
OM = BASE.orbit.rate
RTOL = 1e-13


def _plan(t_k: float, spin_factor: float):
    e = D.evaluate(np.array([t_k]))
    jerk = ref.derivatives(pitch_jet(D.coefficients, np.array([t_k]), 3))[3, 0]
    return replan(t_k, e["pitch"][0], e["spin_rate"][0] * spin_factor, e["length"][0],
                  e["length_rate"][0], jerk, turns=70.0, duration=50.0, omega=OM,
                  final_spin_rate=1.0, final_length=D.scalars["final_length"], hold="length")


@pytest.mark.parametrize("t_k,factor", [(0.0, 1.0), (20.0, 1.01), (45.0, 0.98)])
@pytest.mark.parametrize("nodes", ["whole", "short", "offset", "dense"])
def test_segment_law_matches_the_reference(t_k, factor, nodes):
    plan = _plan(t_k, factor)
    tau = 50.0 - t_k
    s = {"whole": np.linspace(0.0, tau, 101),  # Gauss-Legendre between nodes
         "short": np.linspace(0.0, 0.1, 5),  # a closed-loop segment (Hermite rule)
         "offset": np.linspace(0.0, 0.1, 5) + 0.3,  # a plan in force for 0.3 s already
         "dense": np.linspace(0.0, 1.0, 401)}[nodes]
    kw = dict(omega=OM, initial_length=plan.initial_length,
              initial_spin_rate=plan.initial_spin_rate, reduced_mass=5.0,
              axial_stiffness=2.6e5)
    got = dl.segment_programs(plan.coefficients, s, **kw)
    want = ref.segment_arrays(plan.coefficients, s, **kw)
    assert list(got) == list(dl.SEGMENT_ROWS)
    for k, v in want.items():
        np.testing.assert_allclose(got[k], v, rtol=0, atol=RTOL * np.max(np.abs(v)), err_msg=k)


def test_segment_law_of_a_design_is_the_design():
    """A design is the segment from t0 = 0 with L0, w0: the same programs."""
    got = dl.segment_programs(D.coefficients, D.t, omega=OM, initial_length=4.0,
                              initial_spin_rate=BASE.deployment.initial_spin_rate,
                              reduced_mass=BASE.tether.end_mass / 2.0,
                              axial_stiffness=BASE.tether.axial_stiffness)
    for k in ("length", "tension", "tension_rate", "reel_length", "reel_speed", "reel_accel"):
        np.testing.assert_array_equal(got[k], D.programs[k], err_msg=k)


def test_segment_law_is_callable_from_compiled_code():
    import numba

    @numba.njit
    def call(c, s, out):
        dl.segment_law(c, s, OM, 4.0, 15.0, 5.0, 2.6e5, dl._GL_X, dl._GL_W, out)

    s = np.linspace(0.0, 1.0, 11)
    out = np.empty((8, s.size))
    call(D.coefficients, s, out)
    want = dl.segment_programs(D.coefficients, s, omega=OM, initial_length=4.0,
                               initial_spin_rate=15.0, reduced_mass=5.0, axial_stiffness=2.6e5)
    np.testing.assert_array_equal(out, np.array(list(want.values())))


def test_programs_at_arbitrary_times_match_the_reference():
    t = np.array([[50.0, 0.0, 17.3], [3.3e-3, 25.0, 49.99]])  # any shape and order
    got = D.evaluate(t)
    G = ref.gravity_integral_at(t, D.t, D.programs["gravity_integral"], D.coefficients, OM)
    np.testing.assert_allclose(D.gravity_integral_at(t), G, rtol=0, atol=1e-16)
    lp = law_parameters([BASE])
    p = dl.LawParameters(*(getattr(lp, f)[0] for f in dl.LawParameters.__dataclass_fields__))
    want = ref.law_arrays(p, D.coefficients[:, None, None], t, G)
    assert list(got) == list(dl.PROGRAM_UNITS)
    for k, v in want.items():
        assert got[k].shape == t.shape, k
        scale = np.max(np.abs(D.programs[k]))
        if k == "elongation":
            scale = np.max(D.programs["length"])
        np.testing.assert_allclose(got[k], v, rtol=0, atol=RTOL * scale, err_msg=k)


def test_law_arrays_takes_one_design_only():
    p = dl.LawParameters(*(np.ones(2) for _ in dl.LawParameters.__dataclass_fields__))
    with pytest.raises(ValueError, match="one design"):
        dl.law_arrays(p, D.coefficients, np.zeros(3), np.zeros(3))
