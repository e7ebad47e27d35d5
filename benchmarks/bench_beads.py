"""Cost of the bead model against the elastic model, side by side, and its convergence.

    python benchmarks/bench_beads.py [--segments 5 10 20 40] [--density 0.05] [--repeat 3]
        [--rtol 1e-10]

For each segment count: the best of ``--repeat`` wall-clock times of the integration
(``Trajectory.elapsed``, compiled kernels loaded first) of a 100-s run of the baseline
with ``[tether] linear_density``, the elastic run of the same design measured in the
same loop, the ratio, the steps, and the final length and spin (the convergence table).
``--rtol`` is the chain's ``rtol = atol`` (the elastic run keeps the default 1e-10); the
last column is the chain's final pitch, to compare runs at two tolerances.
"""

from __future__ import annotations

import argparse

from tetherdeploy import Scenario, design, simulate


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--segments", type=int, nargs="+", default=[5, 10, 20, 40])
    ap.add_argument("--density", type=float, default=0.05)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--rtol", type=float, default=1e-10)
    a = ap.parse_args(argv)
    tol = {"rtol": a.rtol, "atol": a.rtol}
    print("| segments | beads (s) | elastic (s) | ratio | steps | final length (m) "
          "| spin (rad/s) | max deflection (m) | slack events | final pitch (rad) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for n in a.segments:
        s = Scenario.default().with_overrides({"tether.linear_density": a.density,
                                               "tether.segments": n})
        d = design(s)
        simulate(s, model="beads", t_end=a.t_end, design=d, **tol)  # load the kernels
        simulate(s, model="elastic", t_end=a.t_end, design=d, ignore_cable_mass=True)
        tb, te = [], []
        for _ in range(a.repeat):
            b = simulate(s, model="beads", t_end=a.t_end, design=d, **tol)
            e = simulate(s, model="elastic", t_end=a.t_end, design=d,
                         ignore_cable_mass=True)
            tb.append(b.elapsed)
            te.append(e.elapsed)
        sm = b.summary()
        print(f"| {n} | {min(tb):.3f} | {min(te):.4f} | {min(tb) / min(te):.0f} | "
              f"{b.nsteps} | {sm['final_length_mean']:.6f} | {sm['spin_rate_mean']:.6f} | "
              f"{sm['max_transverse_deflection']:.4f} | {sm['slack_events']} | "
              f"{b.variables['pitch'][-1]:.9f} |", flush=True)
    es = e.summary()
    print(f"elastic (massless cable, same design): final length {es['final_length_mean']:.6f}"
          f" m, spin {es['spin_rate_mean']:.6f} rad/s; design {sm['design_final_length']:.6f}"
          f" m, {sm['design_final_spin_rate']:g} rad/s")


if __name__ == "__main__":
    main()
