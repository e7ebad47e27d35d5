"""Benchmark Monte Carlo studies: 1000 elastic 100-s runs, open and closed loop.

The runs: the paper's baseline deployment (50 s) and 50 s of free phase, elastic model
at rtol = atol = 1e-10, with the errors of the README's reference set
(``tetherdeploy.REFERENCE_SET``: spin 1 %, pitch and roll 2 deg, roll rate 0.05 rad/s,
stiffness 10 %, mass mismatch 2 %, reel lag 0.05 s, 1-sigma). The reel lag puts the
reel states into every run (``elastic_reel``, eight states); ``--no-lag`` drops it, so
the runs fly the six-state elastic model.

The named baseline, measured in the same run: the compiled integration of one nominal
run alone (``core.integrate`` on the elastic model, two legs, no output processing),
the cost floor of a run. Reported: that baseline, one dispersed run end to end in this
process, and the whole study (design, sampling, workers' start-up, batches, summary,
statistics) on local processes, as runs/s and as a ratio to ``runs x baseline /
workers``. Run by hand::

    python benchmarks/bench_montecarlo.py                 # 1000 open-loop runs, 2 workers
    python benchmarks/bench_montecarlo.py --closed 100    # plus 100 closed-loop runs
    python benchmarks/bench_montecarlo.py --runs 200 --workers 1 --no-lag
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tetherdeploy import REFERENCE_SET, Scenario, monte_carlo
from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models import elastic
from tetherdeploy.core.models.protocol import model_parameters
from tetherdeploy.executors import make_executor
from tetherdeploy.hardware import build_plant
from tetherdeploy.simulation import fly, prepare_flight
from tetherdeploy.uncertainty import sample


def baseline_seconds(setup, repeats: int = 20) -> float:
    """Return the median time of the compiled integration of the nominal run, s."""
    s = setup.scenario
    p = build_plant(Scenario.default(), setup.design, None)
    params = model_parameters(s.orbit.rate, p.reduced_mass, p.axial_stiffness, 0.0,
                              setup.grid)
    y0 = elastic.initial_state(p.initial)
    t = setup.t_eval
    dep = t <= s.deployment.duration
    times = []
    for _ in range(repeats + 1):
        start = time.perf_counter()
        Y, *_ = integrate(elastic.rhs, elastic.monitor, 0.0, y0, t[dep], params, setup.table,
                          1e-10, 1e-10)
        integrate(elastic.rhs, elastic.monitor, s.deployment.duration, Y[-1], t[~dep],
                  params, setup.table, 1e-10, 1e-10)
        times.append(time.perf_counter() - start)
    return float(np.median(times[1:]))


def one_run_seconds(setup, repeats: int) -> float:
    """Return the median time of one dispersed run end to end (fly + summary), s."""
    s = setup.scenario
    errors = sample(s.uncertainty, repeats + 1, seed=1)
    times = []
    for i in range(repeats + 1):
        start = time.perf_counter()
        fly(setup, {k: float(v[i]) for k, v in errors.items()}).numbers()
        times.append(time.perf_counter() - start)
    return float(np.median(times[1:]))


def study(scenario, runs: int, workers: int, closed: bool, tol: float) -> tuple[float, object]:
    """Return the wall time of a whole study on local processes, s, and its result."""
    start = time.perf_counter()
    with make_executor("processes", workers=workers) as ex:
        result = monte_carlo(scenario, runs, seed=2026, closed_loop=closed, executor=ex,
                             rtol=tol, atol=tol)
    return time.perf_counter() - start, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="open-loop runs (default 1000)")
    ap.add_argument("--closed", type=int, default=0, help="closed-loop runs (default none)")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes")
    ap.add_argument("--no-lag", action="store_true", help="reference set without reel lag")
    ap.add_argument("--nominal", action="store_true", help="no dispersions at all")
    ap.add_argument("--tension-feedback", type=float, default=0.0, metavar="K",
                    help="control.tension_feedback, (m/s)/N (default 0)")
    ap.add_argument("--tol", type=float, default=1e-10, help="rtol = atol (default 1e-10)")
    args = ap.parse_args()

    overrides = {} if args.nominal else dict(REFERENCE_SET)
    if args.no_lag:
        overrides["uncertainty.reel_lag"] = "0"
    overrides["control.tension_feedback"] = args.tension_feedback
    scenario = Scenario.default().with_overrides(overrides)
    setups = {mode: prepare_flight(scenario, mode=mode, rtol=args.tol, atol=args.tol)
              for mode in ("open", "closed")}
    base = baseline_seconds(setups["open"])
    print(f"baseline (compiled integration of the nominal 100-s run): {base * 1e3:.1f} ms")
    for mode, n in (("open", 20), ("closed", 10)):
        if mode == "closed" and not args.closed:
            continue
        one = one_run_seconds(setups[mode], n)
        print(f"one dispersed {mode}-loop run in this process: {one * 1e3:.1f} ms "
              f"({one / base:.2f} x baseline)")
    for closed, n in ((False, args.runs), (True, args.closed)):
        if not n:
            continue
        wall, result = study(scenario, n, args.workers, closed, args.tol)
        floor = n * base / args.workers
        mode = result.modes[0]
        fails = result.statistics()[mode]["failures"]
        print(f"{n} {mode}-loop runs on {args.workers} workers: {wall:.2f} s, "
              f"{n / wall:.1f} runs/s, {wall / floor:.2f} x the baseline floor "
              f"({floor:.2f} s); failed to fly {fails['integration_failed']}, "
              f"slack in {fails['went_slack']}")


if __name__ == "__main__":
    main()
