"""Measure ``optimize`` and ``pareto`` against brute-force grids, ratios in one run.

Run by hand: ``python benchmarks/bench_optimize.py [--repeat 3] [--max-grid 401]``.

1. A two-parameter ``optimize`` warm: the shortest deployment with
   ``limits.max_reel_speed = 0.5`` over duration 20-150 s and turns 20-150 (best of
   ``--repeat`` runs after one warm-up).
2. The brute-force grids of the same box (N x N designs in ``design_batch`` chunks, the
   best feasible grid point), for N = 50, 100, 200, 400 (up to ``--max-grid``): their time
   and their error against a reference optimum (brute force refined by Brent's method
   along the duration and bounded minimisation over the turns, as in
   tests/test_optimization.py). The grid that reaches the optimiser's accuracy is
   extrapolated from the measured errors (error ~ C N^-p); the ratio is also given
   against the largest grid measured, which is less accurate than the optimiser.
3. A front of 200 points: duration against peak reel speed, duration 40-120 s and
   turns 40-160.

The budget (issue 11): 1 at most 5 s on 2 cores and at most 1/20 of the time of the
brute-force grid of the same accuracy; 3 at most 30 s.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from tetherdeploy import Scenario, design_batch, optimize, pareto

VARY = {"deployment.duration": (20.0, 150.0), "deployment.turns": (20.0, 150.0)}


def best_of(repeat: int, fn):
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def brute_grid(s: Scenario, n: int, chunk: int = 20_000) -> tuple[float, float, tuple]:
    """Return (time, best feasible duration, its point) of an n x n grid."""
    start = time.perf_counter()
    d = np.linspace(*VARY["deployment.duration"], n)
    t = np.linspace(*VARY["deployment.turns"], n)
    D, T = (a.ravel() for a in np.meshgrid(d, t, indexing="ij"))
    best, where = math.inf, None
    for i in range(0, D.size, chunk):
        sc = [s.with_overrides({"deployment.duration": a, "deployment.turns": b})
              for a, b in zip(D[i:i + chunk], T[i:i + chunk], strict=True)]
        out = design_batch(sc, programs=False)
        f = np.where(out["feasible"].astype(bool), D[i:i + chunk], np.inf)
        j = int(np.argmin(f))
        if f[j] < best:
            best, where = float(f[j]), (float(D[i + j]), float(T[i + j]))
    return time.perf_counter() - start, best, where


def reference(s: Scenario, near: tuple) -> float:
    """The shortest duration by Brent along the duration and bounded search in turns."""
    d0, n0 = near
    h = 130.0 / 100

    def margin(d, n):
        sc = s.with_overrides({"deployment.duration": d, "deployment.turns": n})
        return design_batch([sc], programs=False)["margin"][0]

    def shortest(n):
        ds = np.linspace(d0 - 4 * h, d0 + 2 * h, 25)
        out = design_batch([s.with_overrides({"deployment.duration": d,
                                              "deployment.turns": n}) for d in ds],
                           programs=False)
        ok = np.flatnonzero(out["feasible"])
        if not ok.size or ok[0] == 0:
            return np.inf
        return brentq(margin, ds[ok[0] - 1], ds[ok[0]], args=(n,), xtol=1e-13)

    return float(minimize_scalar(shortest, bounds=(n0 - 4 * h, n0 + 4 * h),
                                 method="bounded", options={"xatol": 1e-9}).fun)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-grid", type=int, default=400)
    parser.add_argument("--front-points", type=int, default=200)
    args = parser.parse_args()
    print(f"cores available: {len(os.sched_getaffinity(0))}")
    s = Scenario.default().with_overrides({"limits.max_reel_speed": 0.5})

    def run():
        return optimize(s, "deployment.duration", VARY)

    run()  # compile or load the kernel
    t_opt, r = best_of(args.repeat, run)
    ref = reference(s, (r.value, r.parameters["deployment.turns"]))
    err_opt = abs(r.value - ref)
    print(f"optimize (2 parameters, warm, best of {args.repeat}): {t_opt:.3f} s, "
          f"{r.evaluations} designs; T_F = {r.value:.9f} s at n = "
          f"{r.parameters['deployment.turns']:.6f}, binding {r.binding}")
    print(f"  reference optimum {ref:.9f} s: optimiser error {err_opt:.2e} s "
          f"({err_opt / 130.0:.1e} of the span)")
    rows = []
    n = 50  # not nested: each grid puts its lines elsewhere
    while n <= args.max_grid:
        t, v, where = brute_grid(s, n)
        rows.append((n, t, v - ref))
        print(f"brute force {n} x {n} = {n * n:>7} designs: {t:8.2f} s, best {v:.6f} s at "
              f"{where}, error {v - ref:.2e} s")
        n = 2 * n
    N = np.array([row[0] for row in rows], float)
    E = np.maximum(np.array([row[2] for row in rows]), 1e-300)
    per_design = rows[-1][1] / rows[-1][0] ** 2
    if len(rows) >= 2:
        p = -np.polyfit(np.log(N), np.log(E), 1)[0]
        C = E[-1] * N[-1] ** p
        target = max(err_opt, 1e-12 * ref)
        n_same = (C / target) ** (1.0 / p)
        t_same = per_design * n_same**2
        print(f"grid error ~ N^-{p:.2f}: the grid of the optimiser's accuracy "
              f"({target:.1e} s) is about {n_same:.3g} x {n_same:.3g} designs, "
              f"{t_same:.3g} s at {per_design * 1e3:.3f} ms a design")
        print(f"ratio optimize / brute force of the same accuracy: {t_opt / t_same:.2e} "
              f"(budget 1/20 = 5e-2)")
    print(f"ratio optimize / brute force {rows[-1][0]} x {rows[-1][0]} (less accurate, "
          f"error {rows[-1][2]:.1e} s): {t_opt / rows[-1][1]:.3f}")
    start = time.perf_counter()
    ds = pareto(Scenario.default(), ["deployment.duration", "max_reel_speed"],
                {"deployment.duration": (40.0, 120.0), "deployment.turns": (40.0, 160.0)},
                points=args.front_points)
    t_front = time.perf_counter() - start
    print(f"pareto ({args.front_points} levels): {t_front:.2f} s, {ds.sizes['point']} "
          f"non-dominated points, {ds.attrs['evaluations']} designs (budget 30 s)")


if __name__ == "__main__":
    main()
