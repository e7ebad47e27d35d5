"""The law in an elliptic orbit flown by an outside authority: REBOUND's IAS15, the two
end bodies in the inertial frame under the full Kepler gravity of the central body, the
cable a spring along the line between them with the designed unstretched length
(``reel_length``) as its rest length, added through ``sim.additional_forces``.

The spring is soft (``EF = 100 N``, period ~4 s, elongation ~6e-4 m: the reel program's
elastic part matters at 1e-6 m) and undamped: started on the law, it stays on it. IAS15
with a fixed step of 0.25 s (``epsilon = 0``): halving it changes the ends by 3e-9 m and
1e-10 rad. Terms left out of the law and kept here: the gravity beyond the gradient,
relative (L/r)^2 ~ 1e-11 for two equal bodies, and the drift of the centre of mass off
the Kepler orbit it causes (1e-4 m over 1500 s, 1e-11 rad of the local vertical).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import rebound
from scipy.interpolate import make_interp_spline

from tetherdeploy.core.orbit_law import OrbitLaw, orbit_law

MU, A, EF, MASS = 3.986004418e14, 7.0e6, 100.0, 10.0
SLOW = dict(initial_length=10.0, initial_spin_rate=0.02, final_spin_rate=0.004, turns=3,
            duration=1500.0, reduced_mass=MASS / 2, axial_stiffness=EF, semi_major_axis=A,
            mu=MU)


def fly(law: OrbitLaw, e: float, nu0: float, dt: float = 0.25) -> tuple[float, float, float]:
    """Fly the law's reel program in the orbit (a, e) from true anomaly ``nu0``.

    Returns, at ``T_F``, the distance between the bodies (m), the angle of the tether
    from the local vertical (rad, in (-pi, pi]) and its spin rate relative to the
    orbital frame (rad/s: the line's rate less the centre of mass's ``nu'``).
    """
    T = law.duration
    grid = np.linspace(0.0, T, 15001)  # quintic spline: error ~ h^6 l^(6), below 1e-15 m
    reel = make_interp_spline(grid, law.evaluate(grid)["reel_length"], k=5)
    sim = rebound.Simulation()
    sim.G = 1.0
    sim.integrator = "ias15"
    sim.integrator.epsilon = 0.0  # fixed step
    sim.dt = dt
    sim.add(m=MU)  # the central body; the end bodies are test particles
    p = A * (1 - e * e)
    r0 = p / (1 + e * math.cos(nu0))
    vr, vt = math.sqrt(MU / p) * e * math.sin(nu0), math.sqrt(MU / p) * (1 + e * math.cos(nu0))
    u = np.array([math.cos(nu0), math.sin(nu0)])  # local vertical at push-off
    w = np.array([-u[1], u[0]])
    R, V = r0 * u, vr * u + vt * w
    spin = vt / r0 + law.coefficients[1]  # nu'(0) + w0, aligned (theta = 0), L' = 0
    half = law.initial_length / 2
    for sign in (1.0, -1.0):
        x, v = R + sign * half * u, V + sign * half * spin * w
        sim.add(m=0.0, x=x[0], y=x[1], vx=v[0], vy=v[1])
    sim.N_active = 1

    def cable(sim_pointer):
        s = sim_pointer.contents
        ps = s.particles
        dx, dy = ps[2].x - ps[1].x, ps[2].y - ps[1].y
        d = math.hypot(dx, dy)
        rest = float(reel(min(s.t, T)))
        a = (EF * (d - rest) / rest if d > rest else 0.0) / (MASS * d)
        ps[1].ax += a * dx
        ps[1].ay += a * dy
        ps[2].ax -= a * dx
        ps[2].ay -= a * dy

    sim.additional_forces = cable
    sim.integrate(T, exact_finish_time=1)
    ps = sim.particles
    x1, x2 = np.array([ps[1].x, ps[1].y]), np.array([ps[2].x, ps[2].y])
    v1, v2 = np.array([ps[1].vx, ps[1].vy]), np.array([ps[2].vx, ps[2].vy])
    centre, d = (x1 + x2) / 2, x1 - x2
    vc, vd = (v1 + v2) / 2, v1 - v2
    angle = math.atan2(centre[0] * d[1] - centre[1] * d[0], centre @ d)
    spin = ((d[0] * vd[1] - d[1] * vd[0]) / (d @ d)
            - (centre[0] * vc[1] - centre[1] * vc[0]) / (centre @ centre))
    return float(np.linalg.norm(d)), angle, float(spin)


@pytest.mark.slow
def test_designed_law_ends_aligned_in_rebound_and_the_circular_law_misses():
    e, nu0 = 0.05, 2.0
    law = orbit_law(eccentricity=e, true_anomaly=nu0, **SLOW)
    L_F = float(law.evaluate(np.array([law.duration]))["length"][0])
    length, angle, spin = fly(law, e, nu0)
    # measured: 2e-9 m, 1e-9 rad and 5e-14 rad/s
    assert abs(length - L_F) < 1e-6
    assert abs(angle) < 1e-6
    assert abs(spin - SLOW["final_spin_rate"]) < 1e-8
    # the law written for the circle of the same semi-major axis, in the same orbit:
    # measured 0.090 rad off the vertical and 0.113 m short
    circular = orbit_law(eccentricity=0.0, true_anomaly=nu0, **SLOW)
    length, angle, _ = fly(circular, e, nu0)
    assert abs(angle) > 0.05
    assert abs(length - L_F) > 0.05
