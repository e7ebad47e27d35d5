"""Vectorised design over a grid against ``design`` called in a Python loop.

Run by hand: ``python benchmarks/bench_design_batch.py [--turns N] [--durations N]
[--repeat N] [--no-parallel] [--compile] [--profile]``.

The baseline, measured in the same run, is :func:`tetherdeploy.design` called point by
point (singular points caught), each design dropped at once; the same loop keeping its
designs shows what holding the programs of a whole grid in memory costs. Against the
baseline are timed, over the whole grid:

* :func:`design_batch` on the compiled law (:mod:`tetherdeploy.core.deployment_law`),
  with the sampled programs (16 arrays of points x samples) and without them;
* the NumPy reference of the law (``tests/reference_law.py``, what ``design`` ran before
  the law was compiled), in blocks of ``BATCH_BLOCK`` designs;
* the compiled law alone, serial and on Numba's threads (wall clock);
* :func:`tetherdeploy.sweeps.sweep` without programs, serially and on local processes.

The variants take turns; each time is the best of ``--repeat`` runs (the median is
shown too), in CPU seconds of this process for the single-threaded variants (less
sensitive to a loaded machine) and in wall-clock seconds for the parallel ones. The
machine's load average is printed before and after.

``--compile`` times, in fresh processes with an empty Numba cache directory, the import
and the first ``design_batch`` (which compiles the kernel), then the same in a second
process that loads the kernel from that cache.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tetherdeploy import Scenario, SingularLawError, design, design_batch
from tetherdeploy.core import deployment_law
from tetherdeploy.executors import ProcessExecutor, default_workers
from tetherdeploy.feedforward import law_parameters
from tetherdeploy.sweeps import sweep

#: Designs per call of the NumPy reference: enough to amortise NumPy's per-call overhead,
#: few enough that its (designs x samples x nodes) temporaries stay in the CPU cache.
BATCH_BLOCK = 16


def reference_blocks(p: deployment_law.LawParameters) -> list:
    """Return the NumPy reference law of every design of ``p``, in blocks of BATCH_BLOCK."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import reference_law

    fields = deployment_law.LawParameters.__dataclass_fields__
    with np.errstate(all="ignore"):
        return [reference_law.law_batch(deployment_law.LawParameters(
            *(getattr(p, f)[i:i + BATCH_BLOCK] for f in fields)))
            for i in range(0, p.size, BATCH_BLOCK)]


def interleaved(variants: dict, repeat: int) -> dict:
    """Return ``{name: (best, median)}`` of ``repeat`` timings of each variant, s.

    A variant is ``(function, clock)``. The variants take turns, so that a machine
    whose load changes during the run slows them alike.
    """
    times: dict = {name: [] for name in variants}
    for _ in range(repeat):
        for name, (fn, clock) in variants.items():
            t = clock()
            fn()
            times[name].append(clock() - t)
    return {name: (min(ts), float(np.median(ts))) for name, ts in times.items()}


_FIRST_CALL = """
import time
t0 = time.perf_counter()
from tetherdeploy import Scenario, design_batch
t1 = time.perf_counter()
design_batch([Scenario.default()], programs=False)
t2 = time.perf_counter()
design_batch([Scenario.default()], programs=False)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def first_calls() -> list[tuple[str, float, float, float]]:
    """Return (label, import, first call, second call) s, cold and then from the cache."""
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("compile (empty cache)", "load (cached kernel)"):
            out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            rows.append((label, *map(float, out)))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--turns", type=int, default=46, help="turns from 45 to 90")
    ap.add_argument("--durations", type=int, default=11, help="durations from 30 to 80 s")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-parallel", action="store_true",
                    help="skip the threaded kernel (its first compile takes about 20 s)")
    ap.add_argument("--compile", action="store_true",
                    help="time the kernel's compile and cache load in fresh processes")
    ap.add_argument("--profile", action="store_true", help="print a profile of design_batch")
    args = ap.parse_args()

    load_before = os.getloadavg()
    base = Scenario.default()
    turns = np.linspace(45.0, 90.0, args.turns)
    durations = np.linspace(30.0, 80.0, args.durations)
    grid = {"deployment.turns": turns, "deployment.duration": durations}
    scenarios = [base.with_overrides({"deployment.turns": n, "deployment.duration": T})
                 for n in turns for T in durations]
    P = len(scenarios)
    params = law_parameters(scenarios)

    def loop() -> None:
        for s in scenarios:
            try:
                design(s)
            except SingularLawError:
                pass

    def loop_keep() -> list:
        kept = []
        for s in scenarios:
            try:
                kept.append(design(s))
            except SingularLawError:
                pass
        return kept

    cpu, wall = time.process_time, time.perf_counter
    variants = {
        "loop": (loop, cpu),
        "keep": (loop_keep, cpu),
        "batch": (lambda: design_batch(scenarios), cpu),
        "lean": (lambda: design_batch(scenarios, programs=False), cpu),
        "numpy": (lambda: reference_blocks(params), cpu),
        "kernel": (lambda: deployment_law.law_batch(params), wall),
        "sweep": (lambda: sweep(base, grid, programs=False, progress=False), cpu),
    }
    if not args.no_parallel:
        variants["kernel_par"] = (lambda: deployment_law.law_batch(params, parallel=True), wall)
    design_batch(scenarios[:4])  # warm caches, lazy imports, the compiled kernels
    design_batch(scenarios[:4], programs=False)
    if not args.no_parallel:
        deployment_law.law_batch(law_parameters(scenarios[:4]), parallel=True)
    t = interleaved(variants, args.repeat)
    workers = default_workers()
    with ProcessExecutor(workers) as ex:
        sweep(base, {"deployment.turns": [60, 70]}, executor=ex, progress=False)  # start
        t.update(interleaved(
            {"par": (lambda: sweep(base, grid, executor=ex, programs=False, progress=False),
                     wall)}, args.repeat))
    load_after = os.getloadavg()

    t_loop = t["loop"][0]
    print(f"grid: {args.turns} turns x {args.durations} durations = {P} points, "
          f"2001 samples each; {os.cpu_count()} CPUs, load average "
          f"{load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print(f"{'variant':<52} {'best [s]':>9} {'median':>8} {'per point [ms]':>15} "
          f"{'vs loop':>8}")
    rows = [
        ("design() in a Python loop (baseline)", "loop"),
        ("design() in a Python loop, keeping the designs", "keep"),
        ("design_batch, compiled kernel", "batch"),
        ("design_batch(programs=False), compiled kernel", "lean"),
        ("NumPy reference law (tests/reference_law.py)", "numpy"),
        ("kernel alone, with programs, 1 thread (wall)", "kernel"),
        (f"kernel alone, with programs, {deployment_law.numba.get_num_threads()} threads (wall)",
         "kernel_par"),
        ("sweep(programs=False), serial", "sweep"),
        (f"sweep(programs=False), {workers} processes (wall)", "par"),
    ]
    for name, key in rows:
        if key in t:
            best, med = t[key]
            print(f"{name:<52} {best:9.4f} {med:8.4f} {1e3 * best / P:15.3f} "
                  f"{t_loop / best:7.1f}x")
    if args.compile:
        print("\nfirst design_batch in a fresh process (s):")
        print(f"{'':<24} {'import':>8} {'1st call':>9} {'2nd call':>9}")
        for label, imp, first, second in first_calls():
            print(f"{label:<24} {imp:8.2f} {first:9.2f} {second:9.4f}")
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(design_batch, scenarios)
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
        print(buf.getvalue())


if __name__ == "__main__":
    main()
