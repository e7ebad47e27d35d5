"""Closed-loop re-planning of the bead chain (a cable with mass), each against another route.

* The massive law started mid-deployment (``segment_law_cable``): from the design's own
  state it is the design (the push-off law, computed from ``t = 0``); from a state off
  the design it conserves ``I (omega + theta') exp(2 G_g)`` with ``I = L^2 J(l)`` of the
  masses' bookkeeping and ``G_g`` by ``scipy.integrate.quad``; ``J`` against point
  masses.
* The loop on the chain: without errors it ends where the open loop ends (the open
  loop's only miss is the lumping's slow pitch drift, which the loop corrects); with a
  spin error of 0.15 rad/s it ends aligned at the designed length, where the open loop
  misses by 1.45 rad; a 20-ms reel lag is identified and led.

5 segments and 60 s: about 0.5 s a closed-loop run once compiled.
"""

from __future__ import annotations

import math
from math import comb

import numpy as np
import pytest
from scipy.integrate import quad

from tetherdeploy import Scenario, design, simulate
from tetherdeploy.core import deployment_law as dl
from tetherdeploy.core.closed_loop_beads import inertia_factor
from tetherdeploy.errors import ScenarioError

RHO = 0.05
BASE = Scenario.default().with_overrides({"tether.linear_density": RHO,
                                          "tether.segments": 5})


def _shifted(c, t0):
    """The polynomial ``c`` (ascending) in the local time ``s = t - t0``."""
    return np.array([sum(c[j] * comb(j, i) * t0 ** (j - i) for j in range(i, 8))
                     for i in range(8)])


def _law(c, s, L0, w0, scenario, l_push):
    out = np.empty((10, s.size))
    dl.segment_law_cable(np.ascontiguousarray(c), np.ascontiguousarray(s),
                         scenario.orbit.rate, L0, w0, scenario.tether.end_mass, RHO,
                         scenario.tether.axial_stiffness, l_push, dl._GL_X, dl._GL_W, out)
    return out


@pytest.mark.parametrize("t0", [13.7, 40.0])
def test_the_law_started_on_the_design_is_the_design(t0):
    d = design(BASE)
    P = d.programs
    c = np.asarray(d.coefficients, dtype=float)
    sel = d.t >= t0
    L0 = float(np.interp(t0, d.t, P["length"]))
    if t0 not in d.t:  # the design's own length there, not an interpolation
        L0 = float(d.evaluate(np.array([t0]))["length"][0])
    w0 = float(np.polynomial.polynomial.polyval(t0, np.polynomial.polynomial.polyder(c)))
    out = _law(_shifted(c, t0), d.t[sel] - t0, L0, w0, BASE, float(P["reel_length"][0]))
    for row, name, tol in ((0, "reel_length", 1e-9), (1, "reel_speed", 1e-10),
                           (4, "tension", 1e-8), (7, "length", 1e-9),
                           (9, "deployer_mass", 1e-12)):
        assert np.max(np.abs(out[row] - P[name][sel])) < tol, name


def test_the_law_started_off_the_design_conserves_angular_momentum():
    d = design(BASE)
    P = d.programs
    omega = BASE.orbit.rate
    t0 = 20.0
    c = _shifted(np.asarray(d.coefficients, dtype=float), t0)
    c[1] += 0.05  # a state off the design: spin, length and a re-planned polynomial
    L0 = float(d.evaluate(np.array([t0]))["length"][0]) * 1.01
    s = np.linspace(0.0, 5.0, 201)
    l_push = float(P["reel_length"][0])
    out = _law(c, s, L0, c[1], BASE, l_push)
    poly = np.polynomial.polynomial

    def spin(x):
        return poly.polyval(x, poly.polyder(c))

    def gravity(x):
        return quad(lambda u: 3.0 * omega ** 2 * math.sin(2.0 * poly.polyval(u, c))
                    / (4.0 * (omega + spin(u))), 0.0, x, epsabs=1e-14, epsrel=1e-13)[0]

    J = np.array([inertia_factor(lv, end_mass=BASE.tether.end_mass, linear_density=RHO,
                                 initial_paid_out=l_push)[0] for lv in out[0]])
    K = out[7] ** 2 * J * (omega + spin(s)) * np.exp(2.0 * np.array([gravity(x) for x in s]))
    assert np.max(np.abs(K / K[0] - 1.0)) < 1e-10
    assert abs(out[7, 0] - L0) < 1e-12 * L0  # it starts at the state given


def test_inertia_factor_against_point_masses():
    m, l0, l = 10.0, 4.0, 12.0
    J, dJ = inertia_factor(l, end_mass=m, linear_density=RHO, initial_paid_out=l0)
    L = 12.3  # any stretched length: I = L^2 J
    n = 20001
    x = (np.arange(n) + 0.5) / n * L  # the cable, midpoints
    masses = np.concatenate([[m - RHO * (l - l0)], np.full(n, RHO * l / n), [m]])
    pos = np.concatenate([[0.0], x, [L]])
    c = np.dot(masses, pos) / masses.sum()
    assert abs(np.dot(masses, (pos - c) ** 2) / (L * L * J) - 1.0) < 1e-8
    h = 1e-4
    fd = (inertia_factor(l + h, end_mass=m, linear_density=RHO, initial_paid_out=l0)[0]
          - inertia_factor(l - h, end_mass=m, linear_density=RHO, initial_paid_out=l0)[0]) / (
        2 * h)
    assert abs(dJ - fd) < 1e-9 * abs(J)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, extra in (("plain", {}), ("spin", {"initial_errors.spin_rate": 0.15}),
                        ("lag", {"initial_errors.spin_rate": 0.15, "reel.lag": 0.02})):
        s = BASE.with_overrides(extra)
        d = design(s)
        out[name] = {mode: simulate(s.with_overrides({"control.mode": mode}),
                                    model="beads", t_end=60.0, design=d)
                     for mode in ("open", "closed")}
    return out


def test_without_errors_the_loop_ends_where_the_open_loop_ends(runs):
    op, cl = (runs["plain"][m] for m in ("open", "closed"))
    a, b = op.summary(), cl.summary()
    assert b["status"] == 0 and b["slack_events"] == 0 and b["replans"] == 490
    assert b["replans_rejected"] == 0
    # measured: final length -1.9e-5 m (open) and +2.7e-5 m (closed) from the design,
    # spin means 6e-6 rad/s apart
    assert abs(a["final_length_error"]) < 1e-4 and abs(b["final_length_error"]) < 1e-4
    assert abs(a["spin_rate_mean"] - b["spin_rate_mean"]) < 2e-5
    # the first 10 s within 4.4 mm (measured); the loop then corrects the lumping's
    # pitch drift (5 segments: the chain turns 0.4 % slow), which the open loop keeps
    t = op.time
    early = t < 10.0
    assert np.max(np.abs(op.variables["length"][early] - cl.variables["length"][early])) \
        < 6e-3
    assert abs(a["pitch_error_at_end"]) > 1.0 > 1e-3 > abs(b["pitch_error_at_end"])


@pytest.mark.parametrize("case", ["spin", "lag"])
def test_a_spin_error_ends_aligned_at_the_designed_length(runs, case):
    op, cl = (runs[case][m].summary() for m in ("open", "closed"))
    assert cl["status"] == 0 and cl["slack_events"] == 0 and cl["replans"] > 0
    # measured: pitch 1.3e-5 rad (open loop 1.45 rad), length 1.8e-5 m ("spin");
    # 5.5e-5 rad (open 1.73 rad) and -3.8e-6 m ("lag")
    # Bounds: ten times the larger measured value.
    assert abs(cl["pitch_error_at_end"]) < 6e-4 < 1.0 < abs(op["pitch_error_at_end"])
    assert abs(cl["final_length_error"]) < 2e-4


def test_the_reel_lag_is_identified(runs):
    rep = runs["lag"]["closed"].report
    assert abs(rep.lag_estimate - 0.02) < 2e-3
    assert abs(rep.stiffness_estimate / BASE.tether.axial_stiffness - 1.0) < 0.01


def test_closed_loop_settings_the_chain_cannot_honour_are_refused():
    s = BASE.with_overrides({"control.mode": "closed"})
    with pytest.raises(ScenarioError, match=r"law = 'massless' is not allowed"):
        simulate(s, model="beads", law="massless")
    with pytest.raises(ScenarioError, match=r"tether.linear_density = 0.05 is not allowed"):
        simulate(s, model="elastic", ignore_cable_mass=True)
    with pytest.raises(ScenarioError, match=r"length_source = 'measured' is not allowed: "
                                            r"the bead chain"):
        simulate(s, model="beads", length_source="measured")


@pytest.mark.parametrize("args, key", [
    (["--law", "massless"], "law = 'massless' is not allowed"),
    (["--model", "elastic"], "tether.linear_density = 0.05 is not allowed"),
])
def test_cli_refuses_what_the_closed_loop_cannot_fly(capsys, args, key):
    from tetherdeploy.cli import main

    code = main(["simulate", "--model", "beads", "--set", "control.mode=closed",
                 "--set", f"tether.linear_density={RHO}", *args])
    err = capsys.readouterr().err
    assert code == 2 and key in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_the_measured_length_rate_is_fed_through_the_massive_pitch_equation():
    s = BASE.with_overrides({"control.mode": "closed", "initial_errors.spin_rate": 0.15})
    sm = simulate(s, model="beads", t_end=60.0, length_rate="measured").summary()
    # measured: pitch 9.7e-5 rad, length 2.0e-5 m (bounds: ten times those)
    assert sm["status"] == 0 and sm["slack_events"] == 0
    assert abs(sm["pitch_error_at_end"]) < 1e-3 and abs(sm["final_length_error"]) < 2e-4


def test_mesh_parameters_equal_to_the_table_change_nothing():
    from bead_setup import design_table

    from tetherdeploy.core.models import beads
    from tetherdeploy.core.models.protocol import InitialConditions

    d, table, base = design_table(BASE)
    P = d.programs
    p = beads.bead_parameters(base, linear_density=RHO, segments=5)
    q = beads.bead_parameters(base, linear_density=RHO, segments=5,
                              segment_length=float(table[-1, 0]) / 5,
                              initial_paid_out=float(table[0, 0]))
    ic = InitialConditions(P["length"][0], P["length_rate"][0], 0.0, P["spin_rate"][0],
                           0.0, 0.0)
    t = np.linspace(0.0, 50.0, 51)
    Ya, Yb = (beads.integrate_flight(beads.initial_state(ic, x, table), t, 50.0, x, table,
                                     1e-10, 1e-10, 10 ** 7)[0] for x in (p, q))
    assert np.all(np.isfinite(Ya)) and np.array_equal(Ya, Yb)
