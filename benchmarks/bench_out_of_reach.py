"""Measure the time to answer an impossible ask: 1 m to 40 m at 0.3 rad/s (issue 15).

Run by hand: ``python benchmarks/bench_out_of_reach.py [--cable] [--repeat 3]``; run it
with ``PYTHONPATH`` on another checkout to measure that one (before/after).

A three-parameter ``optimize`` (``deployment.initial_spin_rate`` 5-30 rad/s,
``deployment.turns`` 30-120, ``deployment.duration`` 30-120 s, ``--target
final_length=40``) and a ``solve`` for the initial spin, with
``deployment.initial_length = 1 m`` and ``deployment.final_spin_rate = 0.3 rad/s``;
``--cable`` gives the CubeSat of the issue (two 4-kg bodies, 1 g/m, 550 km), whose
designs take the cable-mass kernel. Warm (one design first), best of ``--repeat``;
wall and CPU seconds, and the designs computed.
"""

from __future__ import annotations

import argparse
import time

from tetherdeploy import Scenario, design, optimize, solve_for
from tetherdeploy.errors import TetherDeployError

VARY = {"deployment.initial_spin_rate": (5.0, 30.0), "deployment.turns": (30.0, 120.0),
        "deployment.duration": (30.0, 120.0)}


def measure(fn, repeat: int):
    best = None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        try:
            out = fn()
        except TetherDeployError as exc:
            out = exc
        w, c = time.perf_counter() - w, time.process_time() - c
        if best is None or w < best[0]:
            best = (w, c, out)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cable", action="store_true", help="the CubeSat's cable with mass")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    over = {"deployment.initial_length": 1.0, "deployment.final_spin_rate": 0.3}
    if args.cable:
        over.update({"tether.end_mass": 4.0, "tether.linear_density": 0.001,
                     "orbit.radius": 6378137.0 + 550e3})
    s = Scenario.default().with_overrides(over)
    design(s)  # compiled and warm
    for name, fn in (
        ("optimize (3 parameters)",
         lambda: optimize(s, "max_reel_speed", VARY, targets={"final_length": 40.0})),
        ("solve --for deployment.initial_spin_rate",
         lambda: solve_for(s, "deployment.initial_spin_rate", "final_length", 40.0)),
    ):
        w, c, out = measure(fn, args.repeat)
        reach = getattr(out, "reach", None)
        designs = reach.designs if reach is not None else getattr(out, "evaluations", "")
        print(f"{name}: {w:.2f} s wall, {c:.2f} s CPU, designs {designs}: "
              f"{type(out).__name__}: {str(getattr(out, 'reason', out))[:160]}")


if __name__ == "__main__":
    main()
