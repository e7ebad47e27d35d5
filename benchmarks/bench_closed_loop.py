"""Cost of the closed loop against the open loop, on the elastic model and the bead chain.

    python benchmarks/bench_closed_loop.py [--segments 5] [--density 0.05] [--repeat 3]
                                           [--cpu] [--elastic-only]

For each model: the best of ``--repeat`` times of the integration of a 100-s run of the
baseline flown open loop and closed loop (``control.mode = "closed"``, compiled kernels
loaded first), measured side by side in the same loop, and the ratio closed / open. By
default the wall-clock time ``Trajectory.elapsed``; with ``--cpu`` the process's CPU
time of the same span (the flight's integration, re-planning and outputs), which a
machine shared with other work leaves far steadier. The elastic model flies the
baseline's massless cable, the chain ``[tether] linear_density`` in ``--segments``.
"""

from __future__ import annotations

import argparse
import time

import tetherdeploy.simulation as simulation
from tetherdeploy import Scenario, design, simulate


def _cpu_clock():
    """Wrap the flight's integration to record its CPU time; return the record."""
    spans = []
    integrate = simulation._integrate

    def timed(*args, **kwargs):
        start = time.process_time()
        try:
            return integrate(*args, **kwargs)
        finally:
            spans.append(time.process_time() - start)

    simulation._integrate = timed
    return spans


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--segments", type=int, default=5)
    ap.add_argument("--density", type=float, default=0.05)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--cpu", action="store_true", help="CPU time instead of wall-clock")
    ap.add_argument("--elastic-only", action="store_true", help="skip the bead chain")
    a = ap.parse_args(argv)
    spans = _cpu_clock() if a.cpu else None

    def cost(scenario, d, kw):
        run = simulate(scenario, t_end=a.t_end, design=d, **kw)
        return (spans[-1] if spans is not None else run.elapsed), run

    chain = Scenario.default().with_overrides({"tether.linear_density": a.density,
                                               "tether.segments": a.segments})
    runs = {"elastic": (Scenario.default(), {"model": "elastic"})}
    if not a.elastic_only:
        runs[f"beads ({a.segments} segments, {a.density:g} kg/m)"] = (chain,
                                                                       {"model": "beads"})
    clock = "CPU" if a.cpu else "wall-clock"
    print(f"| model | open loop (s, {clock}) | closed loop (s, {clock}) | closed / open "
          "| re-plans |")
    print("| --- | --- | --- | --- | --- |")
    for name, (s, kw) in runs.items():
        closed = s.with_overrides({"control.mode": "closed"})
        d = design(s)
        for sc in (s, closed):  # load the kernels
            simulate(sc, t_end=a.t_end, design=d, **kw)
        t_open, t_closed = [], []
        for _ in range(a.repeat):
            t_open.append(cost(s, d, kw)[0])
            seconds, c = cost(closed, d, kw)
            t_closed.append(seconds)
        print(f"| {name} | {min(t_open):.4f} | {min(t_closed):.4f} | "
              f"{min(t_closed) / min(t_open):.2f} | {c.report.replans} |", flush=True)


if __name__ == "__main__":
    main()
