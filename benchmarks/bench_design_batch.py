"""Vectorised design over a grid against ``design`` called in a Python loop.

Run by hand: ``python benchmarks/bench_design_batch.py [--turns N] [--durations N]``.
The baseline, measured in the same run, is :func:`tetherdeploy.design` called point by
point (singular points caught); against it are timed :func:`design_batch` over the whole
grid, and :func:`tetherdeploy.sweeps.sweep` without programs, serially and on local
processes. Every time is the best of ``--repeat`` runs, in CPU seconds of this process
for the single-process variants (less sensitive to a loaded machine) and in wall-clock
seconds for the parallel one. A profile of one block of :func:`design_batch` follows.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

import numpy as np

from tetherdeploy import Scenario, SingularLawError, design, design_batch
from tetherdeploy.executors import ProcessExecutor, default_workers
from tetherdeploy.sweeps import sweep


def interleaved(variants: dict, repeat: int, clock=time.process_time) -> dict:
    """Return the shortest of ``repeat`` timings of each variant, s.

    The variants take turns, so that a machine whose load changes during the run
    slows them alike.
    """
    times: dict = {name: [] for name in variants}
    for _ in range(repeat):
        for name, fn in variants.items():
            t = clock()
            fn()
            times[name].append(clock() - t)
    return {name: min(ts) for name, ts in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--turns", type=int, default=46, help="turns from 45 to 90")
    ap.add_argument("--durations", type=int, default=11, help="durations from 30 to 80 s")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="print a profile of design_batch")
    args = ap.parse_args()

    base = Scenario.default()
    turns = np.linspace(45.0, 90.0, args.turns)
    durations = np.linspace(30.0, 80.0, args.durations)
    grid = {"deployment.turns": turns, "deployment.duration": durations}
    scenarios = [base.with_overrides({"deployment.turns": n, "deployment.duration": T})
                 for n in turns for T in durations]
    P = len(scenarios)

    def loop() -> None:
        for s in scenarios:
            try:
                design(s)
            except SingularLawError:
                pass

    design_batch(scenarios[:4])  # warm caches and lazy imports
    t = interleaved({
        "loop": loop,
        "batch": lambda: design_batch(scenarios),
        "sweep": lambda: sweep(base, grid, programs=False, progress=False),
    }, args.repeat)
    t_loop, t_batch, t_sweep = t["loop"], t["batch"], t["sweep"]
    workers = default_workers()
    with ProcessExecutor(workers) as ex:
        sweep(base, {"deployment.turns": [60, 70]}, executor=ex, progress=False)  # start
        t_par = interleaved(
            {"par": lambda: sweep(base, grid, executor=ex, programs=False, progress=False)},
            args.repeat, clock=time.perf_counter)["par"]

    print(f"grid: {args.turns} turns x {args.durations} durations = {P} points, "
          f"2001 samples each")
    print(f"{'variant':<44} {'time [s]':>9} {'per point [ms]':>15} {'vs loop':>8}")
    rows = [
        ("design() in a Python loop (baseline)", t_loop),
        ("design_batch(all points), one process", t_batch),
        ("sweep(programs=False), serial", t_sweep),
        (f"sweep(programs=False), {workers} processes (wall)", t_par),
    ]
    for name, t in rows:
        print(f"{name:<44} {t:9.3f} {1e3 * t / P:15.3f} {t_loop / t:7.2f}x")
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(design_batch, scenarios)
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
        print(buf.getvalue())


if __name__ == "__main__":
    main()
