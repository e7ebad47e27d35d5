"""What the massless law costs on a cable with mass: the paper's baseline, both laws flown.

    python benchmarks/massless_law_on_massive_cable.py [--density 0.01 0.05 0.2]
        [--segments 10] [--t-end 100]

For each ``[tether] linear_density`` the baseline (``Scenario.default()``) is flown in
the bead model twice: under the law of its own cable (``law="cable"``) and under the
law designed as if the cable were massless (``law="massless"``). Printed: the final
length error (mean over the free phase minus the final length of the cable's own law,
m) and the spin error (mean over the free phase minus ``deployment.final_spin_rate``,
rad/s) of both, and the slack events of each run.

Independent route for the massless law's errors: a straight rod (the cable as a
uniform rod between the bodies, docs/method.md "A cable with mass") flown on the
massless law's length program, its pitch integrated from
``d/dt [I (omega + theta')] = -3 omega^2 I sin theta cos theta`` by ``solve_ivp``
(DOP853) over the deployment and the free phase; its final length error is the gap of
the two laws' final lengths. The bead chain also bows and stretches along the cable,
so it agrees with the rod to the chain's own effects (a few mm and 1e-3 rad/s).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.integrate import solve_ivp

from tetherdeploy import Scenario, ScenarioError, design, simulate


def straight_rod_spin(s: Scenario, d, t_end: float) -> float:
    """Mean spin rate over ``(T_F, t_end]`` of a straight rod flown on ``d``'s length, rad/s.

    ``s`` carries the cable's density; ``d`` is the (massless) law whose length ``L(t)``
    and paid-out length ``l(t)`` the rod follows (held after ``T_F``).
    """
    om, m, rho = s.orbit.rate, s.tether.end_mass, s.tether.linear_density
    T_F = s.deployment.duration
    l0 = float(d.reel_length[0])

    def inertia(t):  # kg m^2, about the centre of mass
        L = np.interp(min(t, T_F), d.t, d.length)
        l = np.interp(min(t, T_F), d.t, d.reel_length)
        m1, mc = m - rho * (l - l0), rho * l
        return L**2 * (m1 * m + (m1 + m) * mc / 3 + mc**2 / 12) / (m1 + m + mc)

    def rhs(t, y):
        th, K = y
        I = inertia(t)
        return [K / I - om, -3.0 * om**2 * I * np.sin(th) * np.cos(th)]

    K0 = inertia(0.0) * (om + float(d.spin_rate[0]))
    t = np.linspace(T_F, t_end, 2001)
    sol = solve_ivp(rhs, (0.0, t_end), [float(d.pitch[0]), K0], method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=t, max_step=0.05)
    spin = sol.y[1] / np.array([inertia(x) for x in t]) - om
    return float(spin[1:].mean())


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--density", type=float, nargs="+", default=[0.01, 0.05, 0.2])
    ap.add_argument("--segments", type=int, default=10)
    ap.add_argument("--t-end", type=float, default=100.0)
    a = ap.parse_args(argv)
    print("| linear_density | law of this cable: length error (m) | spin error (rad/s) "
          "| slack | massless law: length error (m) | spin error (rad/s) | slack "
          "| straight rod: length (m) | spin (rad/s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for rho in a.density:
        s = Scenario.default().with_overrides({"tether.linear_density": rho,
                                               "tether.segments": a.segments})
        row = [f"{rho:g} kg/m"]
        try:
            own = design(s)
        except ScenarioError as exc:  # the deployer runs out of cable
            print(f"| {rho:g} kg/m | refused: {exc} |", flush=True)
            continue
        wF = s.deployment.final_spin_rate
        for law in ("cable", "massless"):
            sm = simulate(s, model="beads", t_end=a.t_end, law=law).summary()
            row += [f"{sm['final_length_error']:+.3e}", f"{sm['spin_rate_mean'] - wF:+.3e}",
                    f"{sm['slack_events']}"]
        light = design(s.with_overrides({"tether.linear_density": 0.0}))
        gap = float(light.scalars["final_length"]) - float(own.scalars["final_length"])
        rod = straight_rod_spin(s, light, a.t_end) - wF
        row += [f"{gap:+.3e}", f"{rod:+.3e}"]
        print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
