"""Measure ``permissible_ranges`` (``tetherdeploy range``) over 45-90 turns.

Run by hand: ``python benchmarks/bench_range.py [--repeat 7]``. The baseline is the
former route, measured in the same run: every margin evaluation (the 201-value scan
and each Brent step) as a one-key sweep without programs
(:func:`tetherdeploy.region.margins`). The current route evaluates the scan with one
:func:`~tetherdeploy.feedforward.design_batch` call and each Brent step with a
single-design call. Both must give the same edges bit for bit.
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

import numpy as np

from tetherdeploy import Scenario, permissible
from tetherdeploy.region import margins


def margin_by_sweep(scenario, key, values):
    """The former :func:`tetherdeploy.permissible.margin_at`: a sweep per call."""
    ds = margins(scenario, {key: np.atleast_1d(np.asarray(values, dtype=float))})
    return ds["margin"].values, [str(b) for b in ds["binding"].values]


def best_of(repeat: int, fn) -> tuple[float, float, object]:
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), float(np.median(times)), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    s = Scenario.default()

    def run():
        return permissible.permissible_ranges(s, "deployment.turns", 45, 90)

    run()  # compile or load the kernel
    with mock.patch.object(permissible, "margin_at", margin_by_sweep):
        run()
        old_best, old_median, old = best_of(args.repeat, run)
    new_best, new_median, new = best_of(args.repeat, run)
    assert new.intervals == old.intervals and new.edges == old.edges
    print(f"band of turns {new.intervals}, edges {new.edges}")
    print(f"{'route':44s} {'best':>9s} {'median':>9s} {'ratio':>6s}")
    print(f"{'sweep per evaluation (former, baseline)':44s} {old_best * 1e3:7.1f}ms "
          f"{old_median * 1e3:7.1f}ms {1.0:6.2f}")
    print(f"{'design_batch scan + single-point Brent':44s} {new_best * 1e3:7.1f}ms "
          f"{new_median * 1e3:7.1f}ms {old_best / new_best:6.2f}")


if __name__ == "__main__":
    main()
