"""The README's open- versus closed-loop table under the reference uncertainty set.

Flies the same ``--runs`` samples of ``tetherdeploy.REFERENCE_SET`` (seed ``--seed``)
open and closed loop, without and with a tension feedback on the reel rate
(``control.tension_feedback = 1e-3 (m/s)/N``), and prints the Markdown table of the
tails (99th percentile of every per-run metric, 1st where low values are the danger)
and the slack and failure counts. Writes each study to ``--out DIR`` (netCDF, with
figures). Run by hand::

    python benchmarks/reference_comparison.py --runs 1000 --workers 2 --out reference
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from tetherdeploy import REFERENCE_SET, Scenario, comparison_table, monte_carlo
from tetherdeploy.executors import make_executor
from tetherdeploy.plotting.montecarlo import save_figures

FEEDBACK = 1e-3  # (m/s)/N


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="reference-comparison", metavar="DIR")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    with make_executor("processes", workers=args.workers) as ex:
        for k in (0.0, FEEDBACK):
            s = Scenario.default().with_overrides({**REFERENCE_SET,
                                                   "control.tension_feedback": k})
            start = time.perf_counter()
            r = monte_carlo(s, args.runs, args.seed, compare=True, executor=ex,
                            output=out / f"reference_k{k:g}.nc", restart=True)
            print(f"tension_feedback = {k:g}: {args.runs} runs x 2 loops in "
                  f"{time.perf_counter() - start:.1f} s")
            save_figures(r, out / f"figures_k{k:g}")
            results[k] = r
    columns = [("open loop", results[0.0], "open"), ("closed loop", results[0.0], "closed"),
               (f"open, feedback {FEEDBACK:g}", results[FEEDBACK], "open"),
               (f"closed, feedback {FEEDBACK:g}", results[FEEDBACK], "closed")]
    print(comparison_table(results[0.0], columns, markdown=True))
    for title, r, mode in columns:
        print(title, r.statistics()[mode]["failures"])


if __name__ == "__main__":
    main()
