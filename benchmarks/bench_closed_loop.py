"""Cost of the closed loop against the open loop, on the elastic model and the bead chain.

    python benchmarks/bench_closed_loop.py [--segments 5] [--density 0.05] [--repeat 3]

For each model: the best of ``--repeat`` wall-clock times of the integration
(``Trajectory.elapsed``, compiled kernels loaded first) of a 100-s run of the baseline
flown open loop and closed loop (``control.mode = "closed"``), measured side by side in
the same loop, and the ratio closed / open. The elastic model flies the baseline's
massless cable, the chain ``[tether] linear_density`` in ``--segments``.
"""

from __future__ import annotations

import argparse

from tetherdeploy import Scenario, design, simulate


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--segments", type=int, default=5)
    ap.add_argument("--density", type=float, default=0.05)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=100.0)
    a = ap.parse_args(argv)
    chain = Scenario.default().with_overrides({"tether.linear_density": a.density,
                                               "tether.segments": a.segments})
    runs = {"elastic": (Scenario.default(), {"model": "elastic"}),
            f"beads ({a.segments} segments, {a.density:g} kg/m)": (chain, {"model": "beads"})}
    print("| model | open loop (s) | closed loop (s) | closed / open | re-plans |")
    print("| --- | --- | --- | --- | --- |")
    for name, (s, kw) in runs.items():
        closed = s.with_overrides({"control.mode": "closed"})
        d = design(s)
        for sc in (s, closed):  # load the kernels
            simulate(sc, t_end=a.t_end, design=d, **kw)
        t_open, t_closed = [], []
        for _ in range(a.repeat):
            t_open.append(simulate(s, t_end=a.t_end, design=d, **kw).elapsed)
            c = simulate(closed, t_end=a.t_end, design=d, **kw)
            t_closed.append(c.elapsed)
        print(f"| {name} | {min(t_open):.4f} | {min(t_closed):.4f} | "
              f"{min(t_closed) / min(t_open):.1f} | {c.report.replans} |", flush=True)


if __name__ == "__main__":
    main()
