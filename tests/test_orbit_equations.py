"""The 3-D equations of relative motion in an elliptic orbit (docs/method.md, "The law in
an elliptic orbit") against REBOUND: the same cable (a spring paid out by the elliptic
law's reel program) from an initial state off the plane and off the law, integrated once
in the spherical coordinates of the orbital frame (SciPy's DOP853) and once as two
bodies in the inertial frame (IAS15, full Kepler gravity). They agree to the size of the
terms the equations leave out ((L/r)^2 ~ 1e-12 relative) and the integrators' errors.

The equations are the reference a model flying the orbit is to be held to.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import rebound
from scipy.integrate import solve_ivp
from scipy.interpolate import make_interp_spline

from tetherdeploy.core.orbit_law import orbit_law
from tetherdeploy.core.orbit_motion import orbit_state

MU, A, E, NU0, EF, MASS = 3.986004418e14, 7.0e6, 0.05, 2.0, 100.0, 10.0
M_STAR = MASS / 2
LAW = dict(initial_length=10.0, initial_spin_rate=0.02, final_spin_rate=0.004, turns=3,
           duration=1500.0, reduced_mass=M_STAR, axial_stiffness=EF, semi_major_axis=A,
           mu=MU, eccentricity=E, true_anomaly=NU0)
#: push-off off the law and off the plane: pitch, roll (rad), roll rate (rad/s), length
#: rate (m/s); the cable stays taut (a slack cable's kinks would cost the fixed-step
#: integrator its order, and the comparison its meaning)
PITCH0, ROLL0, ROLL_RATE0, LENGTH_RATE0 = 0.05, 0.1, 0.002, 0.0
T_END = 300.0


def _reel():
    law = orbit_law(**LAW)
    grid = np.linspace(0.0, T_END, 3001)
    return law, make_interp_spline(grid, law.evaluate(grid)["reel_length"], k=5)


def _tension(L: float, rest: float) -> float:
    return EF * (L - rest) / rest if L > rest else 0.0


def spherical_rates(t, y, reel):
    """docs/method.md's 3-D equations in the orbit: y = (L, L', theta, theta', phi, phi')."""
    L, Ld, th, thd, ph, phd = y
    o = orbit_state(t, semi_major_axis=A, eccentricity=E, mu=MU, true_anomaly=NU0)
    nu1, nu2, k = float(o.nu_dot), float(o.nu_ddot), float(o.gradient)
    w = thd + nu1
    st, ct, sp, cp = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
    T = _tension(L, float(reel(t)))
    return [Ld,
            L * (phd**2 + w * w * cp * cp + k * (3 * ct * ct * cp * cp - 1)) - T / M_STAR,
            thd,
            -nu2 - 2 * w * (Ld / L - phd * sp / cp) - 3 * k * st * ct,
            phd,
            -2 * (Ld / L) * phd - (w * w + 3 * k * ct * ct) * sp * cp]


def _inertial(reel, law):
    """REBOUND: the two bodies from the same initial state; returns L, theta, phi at T_END."""
    o = orbit_state(0.0, semi_major_axis=A, eccentricity=E, mu=MU, true_anomaly=NU0)
    r0, v_r, nu1 = float(o.r), float(o.r_dot), float(o.nu_dot)
    xh = np.array([math.cos(NU0), math.sin(NU0), 0.0])
    yh = np.array([-math.sin(NU0), math.cos(NU0), 0.0])
    zh = np.array([0.0, 0.0, 1.0])
    R, V = r0 * xh, v_r * xh + r0 * nu1 * yh
    L0, w = law.initial_length, law.coefficients[1]  # theta'(0) = w0
    th, ph = PITCH0, ROLL0
    u = math.cos(ph) * (math.cos(th) * xh + math.sin(th) * yh) + math.sin(ph) * zh
    # d/dt of u in the inertial frame: pitch rate about z (theta' + nu'), roll rate
    u_th = math.cos(ph) * (-math.sin(th) * xh + math.cos(th) * yh)
    u_ph = -math.sin(ph) * (math.cos(th) * xh + math.sin(th) * yh) + math.cos(ph) * zh
    u_dot = (w + nu1) * u_th + ROLL_RATE0 * u_ph
    d, d_dot = L0 * u, LENGTH_RATE0 * u + L0 * u_dot
    sim = rebound.Simulation()
    sim.G = 1.0
    sim.integrator = "ias15"
    sim.integrator.epsilon = 0.0
    sim.dt = 0.125
    sim.add(m=MU)
    for sign in (1.0, -1.0):
        x, v = R + sign * d / 2, V + sign * d_dot / 2
        sim.add(m=0.0, x=x[0], y=x[1], z=x[2], vx=v[0], vy=v[1], vz=v[2])
    sim.N_active = 1

    def cable(sim_pointer):
        s = sim_pointer.contents
        ps = s.particles
        dx, dy, dz = ps[2].x - ps[1].x, ps[2].y - ps[1].y, ps[2].z - ps[1].z
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        a = _tension(dist, float(reel(min(s.t, T_END)))) / (MASS * dist)
        ps[1].ax += a * dx
        ps[1].ay += a * dy
        ps[1].az += a * dz
        ps[2].ax -= a * dx
        ps[2].ay -= a * dy
        ps[2].az -= a * dz

    sim.additional_forces = cable
    sim.integrate(T_END, exact_finish_time=1)
    p1, p2 = sim.particles[1], sim.particles[2]
    x1, x2 = np.array([p1.x, p1.y, p1.z]), np.array([p2.x, p2.y, p2.z])
    c, dd = (x1 + x2) / 2, x1 - x2
    xh = c / np.linalg.norm(c)
    yh = np.cross([0.0, 0.0, 1.0], xh)
    L = float(np.linalg.norm(dd))
    return L, math.atan2(dd @ yh, dd @ xh), math.asin(dd[2] / L)


@pytest.mark.slow
def test_spherical_equations_in_the_orbit_match_rebound():
    law, reel = _reel()
    y0 = [law.initial_length, LENGTH_RATE0, PITCH0, law.coefficients[1], ROLL0, ROLL_RATE0]
    sol = solve_ivp(spherical_rates, (0.0, T_END), y0, args=(reel,), method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)
    t = np.linspace(0.0, T_END, 3001)
    assert np.min(sol.sol(t)[0] - reel(t)) > 1e-3  # taut throughout (measured 2.1e-3 m)
    L, th, ph = sol.y[0, -1], sol.y[2, -1], sol.y[4, -1]
    L_r, th_r, ph_r = _inertial(reel, law)
    th_r += 2 * math.pi * round((th - th_r) / (2 * math.pi))
    # measured: 1.8e-10 m, 2.6e-10 rad in pitch, 2.9e-11 rad in roll
    assert abs(L - L_r) < 1e-8
    assert abs(th - th_r) < 1e-8
    assert abs(ph - ph_r) < 1e-8
    assert abs(ph) > 0.05 and abs(th - law.evaluate(np.array([T_END]))["pitch"][0]) > 0.01
