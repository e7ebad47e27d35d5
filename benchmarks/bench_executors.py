"""Measure what each executor costs: start-up, per batch, and the batch length it needs.

Run by hand: ``python benchmarks/bench_executors.py [--workers 2]``. The baseline is
:class:`~tetherdeploy.executors.SerialExecutor` calling the same batch function in a
loop in this process, measured in the same run. Reported:

* start-up: from building the executor to the first result of a tiny batch;
* overhead per batch: wall time per tiny batch with every worker busy, and the CPU time
  that is per worker (wall x workers / batches);
* efficiency for batches that compute for ``d`` seconds (a busy loop):
  ideal time ``n d / workers`` over measured wall time, and the shortest ``d`` that
  keeps the overhead under 5 %. Divide it by the cost of one item to get the smallest
  batch size (``min_size`` of :func:`~tetherdeploy.executors.auto_batch_size`);
* the cost of :class:`~tetherdeploy.result_store.ResultStore` per saved batch.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tetherdeploy.executors import (
    DaskExecutor,
    ProcessExecutor,
    SerialExecutor,
    batches,
)
from tetherdeploy.result_store import ResultStore, run_batched


def tiny(items: range) -> dict[str, np.ndarray]:
    """Return a few small arrays per item, computing nothing."""
    idx = np.asarray(items)
    return {"x": idx * 0.5, "y": np.stack([idx, idx], axis=1), "status": np.zeros(len(idx), int)}


def large(mb: float, items: range) -> dict[str, np.ndarray]:
    """Return `mb` MB per batch, like a sweep that keeps its programs."""
    return {"x": np.full((len(items), int(mb * 1e6 / 8)), float(items.start))}


def busy(seconds: float, items: range) -> dict[str, np.ndarray]:
    """Keep one core busy for `seconds`, then return like :func:`tiny`."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass
    return tiny(items)


def drain(executor, fn, parts) -> float:
    """Return the wall time to run `fn` on every batch of `parts`."""
    t0 = time.perf_counter()
    for _ in executor.map(fn, parts):
        pass
    return time.perf_counter() - t0


def start_up(make) -> tuple[object, float]:
    t0 = time.perf_counter()
    executor = make()
    drain(executor, tiny, batches(1, 1))
    return executor, time.perf_counter() - t0


def main() -> None:
    import functools

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tasks", type=int, default=400, help="tiny batches per executor")
    args = parser.parse_args()
    w = args.workers
    parts = batches(args.tasks, 1)

    serial = SerialExecutor()
    base = drain(serial, tiny, parts) / len(parts)
    print(f"baseline SerialExecutor: {base * 1e6:.1f} us per tiny batch")

    makers = {
        f"ProcessExecutor({w})": lambda: ProcessExecutor(workers=w),
        f"DaskExecutor(workers={w})": lambda: DaskExecutor(workers=w),
    }
    durations = [1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1]
    for name, make in makers.items():
        executor, startup = start_up(make)
        try:
            drain(executor, tiny, parts[: 4 * w])  # warm
            wall = drain(executor, tiny, parts) / len(parts)
            print(f"\n{name}: start-up {startup:.2f} s")
            print(
                f"  tiny batch: {wall * 1e3:.3f} ms wall, {wall * w * 1e3:.3f} ms per worker "
                f"({wall / base:.0f}x the serial call); under 5 % overhead from batches of "
                f"{19 * wall * w * 1e3:.0f} ms (19x the per-worker cost)"
            )
            needed = None
            for d in durations:
                n = max(8 * w, min(400, int(w / d)))  # about 1 s of work, or 400 batches
                fn = functools.partial(busy, d)
                elapsed = drain(executor, fn, batches(n, 1))
                efficiency = (n * d / w) / elapsed
                print(f"  batches of {d * 1e3:6.1f} ms: efficiency {efficiency:6.1%}")
                if needed is None and efficiency >= 0.95:
                    needed = d
            if needed is None:
                print("  measured: overhead under 5 % needs batches longer than 300 ms")
            else:
                print(f"  measured: overhead under 5 % from batches of about {needed * 1e3:.0f} ms")
        finally:
            t0 = time.perf_counter()
            executor.close()
            print(f"  close: {time.perf_counter() - t0:.2f} s")

    # Large results come back through spool files (Ctrl-C cannot hang on a half-sent
    # pipe message); baseline: the same results through the pool's pipe, same run.
    import tetherdeploy.executors as executors_module

    fn = functools.partial(large, 8.0)
    with ProcessExecutor(workers=w) as executor:
        drain(executor, fn, batches(2 * w, 1))  # warm
        spooled = min(drain(executor, fn, batches(40, 1)) for _ in range(3)) / 40
        inline_limit = executors_module.INLINE_RESULT_BYTES
        executors_module.INLINE_RESULT_BYTES = 1 << 40  # everything through the pipe
        try:
            piped = min(drain(executor, fn, batches(40, 1)) for _ in range(3)) / 40
        finally:
            executors_module.INLINE_RESULT_BYTES = inline_limit
    print(f"\nProcessExecutor({w}), 8 MB results: {spooled * 1e3:.1f} ms per batch through "
          f"the spool, {piped * 1e3:.1f} ms through the pipe (baseline; ratio "
          f"{spooled / piped:.2f})")

    with tempfile.TemporaryDirectory() as tmp:
        n = 400
        t_plain = time.perf_counter()
        run_batched(tiny, n, batch_size=1, progress=False)
        t_plain = time.perf_counter() - t_plain
        store = ResultStore(Path(tmp) / "bench.nc", "bench")
        t_store = time.perf_counter()
        run_batched(tiny, n, batch_size=1, store=store, progress=False)
        t_store = time.perf_counter() - t_store
        store.close()
    print(
        f"\nResultStore: {(t_store - t_plain) / n * 1e3:.2f} ms per saved batch "
        f"(run_batched serial without a store: {t_plain / n * 1e3:.3f} ms per batch)"
    )


if __name__ == "__main__":
    main()
