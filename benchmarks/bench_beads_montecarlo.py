"""Bead-chain Monte Carlo of the baseline on a cable with mass, extrapolated to 1000 runs.

    python benchmarks/bench_beads_montecarlo.py [--runs 50] [--density 0.05]
        [--workers 2] [--profile] [--rtol 1e-10]

Issue 16's goal: 1000 bead runs of the baseline at 0.05 kg/m with the reference
dispersions (``REFERENCE_SET``) in at most 5 minutes on 2 cores. This measures
``--runs`` runs (wall clock, kernels loaded first by a one-run study) serially and on
``--workers`` local processes, and states the extrapolation to 1000 runs (linear in the
runs: the design and the command table are made once per study, each run flies alone).
The elastic model's study of the same runs on the same cable, its mass ignored, is timed
in the same run as the baseline. ``--profile`` prints the 15 costliest functions of the
serial bead study (cProfile, cumulative), to see what is Python-side per run.
``--rtol`` is the bead studies' ``rtol = atol`` (the elastic study keeps 1e-10).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

from tetherdeploy import REFERENCE_SET, Scenario, monte_carlo
from tetherdeploy.executors import ProcessExecutor


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--density", type=float, default=0.05)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--rtol", type=float, default=1e-10)
    a = ap.parse_args(argv)
    tol = {"rtol": a.rtol, "atol": a.rtol}
    s = Scenario.default().with_overrides({**REFERENCE_SET,
                                           "tether.linear_density": a.density})
    monte_carlo(s, 1, 0, model="beads", **tol)  # load the kernels
    monte_carlo(s, 1, 0, ignore_cable_mass=True)
    elastic = timed(lambda: monte_carlo(s, a.runs, 1, ignore_cable_mass=True))
    serial = timed(lambda: monte_carlo(s, a.runs, 1, model="beads", **tol))
    with ProcessExecutor(a.workers) as ex:
        monte_carlo(s, a.workers, 0, model="beads", executor=ex, **tol)  # workers warm
        pooled = timed(lambda: monte_carlo(s, a.runs, 1, model="beads", executor=ex,
                                           **tol))
    k = 1000.0 / a.runs
    print(f"{a.runs} runs, {int(s.tether.segments)} segments, {a.density:g} kg/m, "
          f"reference dispersions, bead rtol = atol = {a.rtol:g} (wall clock, s)")
    print("| study | measured (s) | per run (s) | 1000 runs, extrapolated (s) |")
    print("| --- | --- | --- | --- |")
    for name, t in (("elastic, mass ignored (baseline)", elastic), ("beads, serial", serial),
                    (f"beads, {a.workers} processes", pooled)):
        print(f"| {name} | {t:.2f} | {t / a.runs:.3f} | {t * k:.0f} |")
    print(f"beads / elastic (serial): {serial / elastic:.0f}x; goal: 1000 bead runs in "
          f"300 s on 2 cores ({'met' if pooled * k <= 300.0 else 'not met'})")
    if a.profile:
        prof = cProfile.Profile()
        prof.enable()
        monte_carlo(s, a.runs, 1, model="beads", **tol)
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(15)
        print(buf.getvalue())


if __name__ == "__main__":
    main()
