"""Every registered model against its declared capabilities and its invariants.

Parametrised over :data:`tetherdeploy.core.models.REGISTRY`: a model added there is
covered here without a new line. Each run is short (the deployment of the default
scenario, a 5-segment chain for the cable with mass).

* Without gravity (``orbit.mu = 0``) the angular momentum about the centre of mass is
  conserved: 1e-9 relative (the issue's requirement), at ``rtol = atol = 1e-11``. The
  drift is the integration's (the chain's node insertions give it back to 1e-12): at
  the default 1e-10 it reaches 6.4e-10 on the chain (7.4e-10 on cartesian with a spin
  error), too near the requirement; at 1e-11 it is 8.8e-11 on the chain, at most 7e-12
  on the others (the push-off rolled).
* The Jacobi-like energy is conserved in the free phase (constant unstretched length,
  no damping): 1e-9 relative, about 5 times the largest measured (cartesian, 1.9e-10;
  the chain 7e-13, the others 1e-11 to 2e-11).
* The reel model and the closed loop fly where the capabilities say so, and are
  refused with one line naming the key where not.
* A cable with mass: the trajectory's design tension is the design's own (the law with
  cable mass), not the massless formula.
"""

from __future__ import annotations

import numpy as np
import pytest

from tetherdeploy import Scenario, ScenarioError, design, simulate
from tetherdeploy.core.models import NAMES, get_model

BASE = Scenario.default()
T_F = BASE.deployment.duration
PERTURBED = {"initial_errors.roll": 0.01, "initial_errors.spin_rate": 0.05}
#: The cable with mass of the chain's runs (kg/m) and its segments.
CABLE = {"tether.linear_density": 0.05, "tether.segments": 5}


def _scenario(name: str, overrides: dict) -> Scenario:
    caps = get_model(name).capabilities
    extra = CABLE if caps.cable_mass else {}
    if caps.tension_law:  # it flies a law whose output is the tension
        extra = {**extra, "law.kind": "tension"}
    return BASE.with_overrides({**PERTURBED, **extra, **overrides})


@pytest.mark.parametrize("name", NAMES)
def test_angular_momentum_is_conserved_without_gravity(name):
    r = simulate(_scenario(name, {"orbit.mu": 0.0, "initial_errors.spin_rate": 0.0}),
                 model=name, t_end=T_F + 5.0, rtol=1e-11, atol=1e-11)
    K = r.angular_momentum()
    assert r.status == 0 and np.all(np.isfinite(K))
    assert np.max(np.abs(K / K[0] - 1.0)) < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_jacobi_integral_is_conserved_in_the_free_phase(name):
    r = simulate(_scenario(name, {}), model=name, t_end=T_F + 10.0)
    J = r.jacobi_integral()[r.free_phase]
    assert r.status == 0 and J.size > 100
    assert np.ptp(J) / abs(np.mean(J)) < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_the_reel_model_flies_where_declared_and_is_refused_elsewhere(name):
    s = _scenario(name, {"reel.lag": 0.02})
    if get_model(name).capabilities.reel_model:
        r = simulate(s, model=name, t_end=T_F)
        assert r.status == 0 and r.reel_model
        assert np.max(np.abs(r.tracking_error)) > 0.0  # the lag is flown
    else:
        with pytest.raises(ScenarioError, match=r"^reel\.lag = 0\.02 is not allowed: "
                           rf"model = '{name}' flies an ideal reel") as info:
            simulate(s, model=name)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize("name", NAMES)
def test_the_closed_loop_flies_where_declared_and_is_refused_elsewhere(name):
    s = _scenario(name, {"control.mode": "closed", "control.replan_rate": 0.5})
    if get_model(name).capabilities.closed_loop:
        r = simulate(s, model=name, t_end=T_F)
        assert r.status == 0 and r.mode == "closed" and r.report.replans > 10
    else:
        with pytest.raises(ScenarioError, match=r"^control\.mode = 'closed' is not "
                           rf"allowed: model = '{name}'") as info:
            simulate(s, model=name)
        assert "\n" not in str(info.value)


def test_the_design_tension_of_a_cable_with_mass_is_the_laws_own():
    name = next(n for n in NAMES if get_model(n).capabilities.cable_mass)
    s = BASE.with_overrides(CABLE)
    d = design(s)
    # one sample at each node of the design (uniform): the interpolated program is the
    # law's own sample there, to the rounding of the Hermite polynomial
    r = simulate(s, model=name, design=d, t_end=T_F, samples=d.t.size)
    assert np.allclose(r.time, d.t, rtol=0, atol=1e-12)
    T = r.design_programs["tension"]
    peak = np.max(d.programs["tension"])
    assert np.max(np.abs(T - d.programs["tension"])) < 1e-9 * peak
    # the massless formula (the paper's (20)) is off by 1e-3 of the peak on this cable
    m = s.tether.end_mass / 2.0
    P = d.programs
    omega = s.orbit.rate
    massless = m * (-P["length_accel"] + P["length"] * ((omega + P["spin_rate"]) ** 2
                    + 3 * omega**2 * np.cos(P["pitch"]) ** 2 - omega**2))
    assert np.max(np.abs(massless - P["tension"])) > 1e-4 * peak


@pytest.mark.parametrize("name", NAMES)
def test_the_extra_outputs_are_the_declared_keys(name):
    """What ``extra_outputs`` returns is what ``extra_output_units`` declares (a sweep
    stores the declared keys per point)."""
    spec = get_model(name)
    declared = dict(spec.extra_output_units)
    if spec.extra_outputs is None:
        assert declared == {}
        return
    variables = {"transverse_deflection": np.array([0.0, 2e-3, 1e-3])}
    assert set(spec.extra_summary(variables)) == set(declared)
