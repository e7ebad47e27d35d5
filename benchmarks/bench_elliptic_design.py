"""An elliptic design against the circular one, side by side in one run (issue 17).

    python benchmarks/bench_elliptic_design.py [--repeat 20]

For the paper's baseline and the slow deployment (10 m -> 21 m, 0.02 -> 0.004 rad/s in
1500 s, ``EF = 100 N``), each on a massless cable and on 0.05 kg/m: the best of
``--repeat`` CPU times of :func:`tetherdeploy.design` in a circular orbit and at
``e = 0.05`` (``nu0 = 2``), the variants taking turns (compiled kernels loaded first),
and the ratio ellipse / circle.
"""

from __future__ import annotations

import argparse
import time

from tetherdeploy import Scenario, design

#: The slow deployment of docs/orbits.md.
SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.duration": 1500.0,
        "tether.axial_stiffness": 100.0}


def best_of(variants: dict, repeat: int) -> dict:
    """Best CPU time (s) of each of ``variants`` (name -> function), taking turns."""
    times: dict = {k: [] for k in variants}
    for _ in range(repeat):
        for k, fn in variants.items():
            t = time.process_time()
            fn()
            times[k].append(time.process_time() - t)
    return {k: min(v) for k, v in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    base = Scenario.default()
    print(f"{'case':<28} {'circle ms':>10} {'e=0.05 ms':>10} {'ratio':>7}")
    for name, over in (("baseline", {}), ("slow deployment", SLOW)):
        for rho in (0.0, 0.05):
            circle = base.with_overrides({**over, "tether.linear_density": rho})
            ellipse = circle.with_overrides({"orbit.eccentricity": 0.05,
                                             "orbit.true_anomaly": 2.0})
            variants = {"circle": lambda s=circle: design(s),
                        "ellipse": lambda s=ellipse: design(s)}
            for fn in variants.values():  # compile or load the kernels
                fn()
            t = best_of(variants, args.repeat)
            label = f"{name}, {rho:g} kg/m"
            print(f"{label:<28} {1e3 * t['circle']:10.3f} {1e3 * t['ellipse']:10.3f} "
                  f"{t['ellipse'] / t['circle']:7.1f}")


if __name__ == "__main__":
    main()
