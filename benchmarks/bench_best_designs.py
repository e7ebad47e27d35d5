"""Measure the report's best designs on a cable with mass against the massless search.

Run by hand: ``python benchmarks/bench_best_designs.py [--repeat 2] [--density 0.05]``.

The baseline scenario (with ``limits.max_reel_speed = 0.7`` m/s, so that the shortest
duration sits on an edge), its two searches (:func:`tetherdeploy.optimization.best_designs`)
without cable mass and at ``--density`` kg/m, each timed warm (best of ``--repeat``)

- with the scan at each design's own sample count (what ships), and
- with the scan at the batch's common count (the route before: set by the fastest
  spin and the longest duration of the grid, 14001 samples here).

The ratios are in one run. The optima of the two routes are compared (the route
before is the reference: a full scan of the cable's law at the common count): their
difference in each parameter, relative to the span of the search.

Goal (issue 16 §4): the search on a cable with mass within 3 times the massless one.
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

from tetherdeploy import Scenario
from tetherdeploy import optimization as opt

_OWN = opt._Problem.evaluate


def _common(self, U, own_samples=False):
    return _OWN(self, U, own_samples=False)


def timed(s: Scenario, route: str, repeat: int) -> tuple[float, list]:
    fn = _OWN if route == "own" else _common
    times, rows = [], []
    with mock.patch.object(opt._Problem, "evaluate", fn):
        for _ in range(repeat):
            start = time.perf_counter()
            rows = opt.best_designs(s)
            times.append(time.perf_counter() - start)
    return min(times), rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--density", type=float, default=0.05)
    a = ap.parse_args()
    base = Scenario.default().with_overrides({"limits.max_reel_speed": 0.7})
    heavy = base.with_overrides({"tether.linear_density": a.density})
    opt.best_designs(heavy.with_overrides({"deployment.turns": 7.0,
                                           "deployment.duration": 5.0}))  # compile
    t = {}
    rows = {}
    for name, s in (("massless", base), ("cable", heavy)):
        for route in ("own", "common"):
            t[name, route], rows[name, route] = timed(s, route, a.repeat)
            print(f"{name:8s} scan at the {route:6s} count: {t[name, route]:6.2f} s",
                  flush=True)
    ratios = {
        "cable / massless (both at own counts)": t["cable", "own"] / t["massless", "own"],
        "cable (own) / massless (common, the route before)":
            t["cable", "own"] / t["massless", "common"],
        "cable: common / own": t["cable", "common"] / t["cable", "own"],
    }
    for what, r in ratios.items():
        print(f"{what}: {r:.2f}")
    for name in ("massless", "cable"):
        for own, ref in zip(rows[name, "own"], rows[name, "common"], strict=True):
            vary = own["result"].parameters
            worst = 0.0
            for k in vary:
                lo, hi = {"deployment.duration": (0.2, 2.0),
                          "deployment.turns": (0.2, 2.5) if "duration" in own["objective"]
                          else (0.5, 2.0)}[k]
                span = (hi - lo) * float(base.get(k))
                worst = max(worst, abs(own["parameters"][k] - ref["parameters"][k]) / span)
            dv = abs(own["value"] - ref["value"]) / max(abs(ref["value"]), 1e-300)
            print(f"{name:8s} {own['objective']:20s} {own['value']:.12g} {own['unit']}: "
                  f"value {dv:.1e} relative, parameters {worst:.1e} of the span from the "
                  f"route before; binding {own['binding']} ({ref['binding']})")


if __name__ == "__main__":
    main()
