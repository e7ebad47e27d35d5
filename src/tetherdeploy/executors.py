"""Run batches of independent items serially, in local processes or on Dask.

The unit of work is a *batch function* ``fn(items) -> dict of arrays``: it receives a
``range`` of item indices and returns a mapping of names to NumPy arrays holding the
batch's items along axis 0. Every executor runs the same batch functions on the same
batches, so the results are bit-identical across executors, worker counts and batch
layouts as long as ``fn`` computes each item on its own (no reduction over axis 0, no
state kept between calls) and draws its random numbers from :func:`item_rngs`.

``fn`` is pickled and sent to the workers: it must be a module-level function (or a
:func:`functools.partial` of one with picklable arguments) in a module the workers can
import. Lambdas, closures and functions defined in a notebook cell fail in
:class:`ProcessExecutor`; a script's functions work when its entry point is guarded by
``if __name__ == "__main__":``.

Measured on the 2-core development machine (``benchmarks/bench_executors.py``, the
workers importing ``tetherdeploy`` take most of the start-up): :class:`ProcessExecutor`
costs 0.6-1.5 s to start and about 0.4 ms of wall time per batch with 2 workers; a local
:class:`DaskExecutor` 2-3.5 s to start and 4-11 ms per batch. Batches of 0.1 s (processes)
to 0.3 s (Dask) keep the overhead near 5 %; :func:`auto_batch_size` picks such a size
from the cost of one item, with several batches per worker so that progress is visible
and an interrupted run loses little work.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import multiprocessing
import multiprocessing.connection
import os
import pickle
import shutil
import signal
import tempfile
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from tetherdeploy.errors import ExecutorError, ScenarioError

__all__ = [
    "BatchFailure",
    "BatchFn",
    "DaskExecutor",
    "Executor",
    "ProcessExecutor",
    "SerialExecutor",
    "auto_batch_size",
    "batches",
    "default_workers",
    "item_rngs",
    "item_seed_sequences",
    "make_executor",
]

BatchFn = Callable[[range], Mapping[str, Any]]
"""A batch function: item indices in, a mapping of per-item arrays (axis 0) out."""

#: Exception names that mean a batch's worker died or was lost, not that the batch
#: failed: process pools, Dask workers and the Dask comms.
INFRASTRUCTURE_FAILURES = frozenset({
    "BrokenProcessPool", "KilledWorker", "CommClosedError", "CancelledError",
    "FutureCancelledError", "TimeoutError", "OSError", "ConnectionError",
    "ConnectionResetError", "ConnectionRefusedError", "BrokenPipeError",
})

#: Results whose pickle is at most this many bytes come back through the pool's pipe;
#: larger ones through a file (see :class:`ProcessExecutor`).
INLINE_RESULT_BYTES = 2048


@dataclass(frozen=True)
class BatchFailure:
    """An exception that escaped a whole batch, or a worker that died running it.

    Executors yield this in place of the batch's result so that the other batches go
    on; :func:`tetherdeploy.result_store.run_batched` reports it and a re-run retries it.

    Attributes
    ----------
    kind : str
        Name of the exception type (``"ZeroDivisionError"``, ``"BrokenProcessPool"``).
    message : str
        The exception's message.
    details : str
        The formatted traceback, remote part included where the executor gives it.
    infrastructure : bool
        The batch failed for no reason of its own: its worker died or was lost (killed,
        out of memory, a lost Dask worker or scheduler). Such a batch is never stored
        as failed points: :func:`tetherdeploy.result_store.run_batched` stops with an
        error once the other batches are saved, and running the study again completes
        it.
    """

    kind: str
    message: str
    details: str = ""
    infrastructure: bool = False

    @classmethod
    def from_exception(cls, exc: BaseException) -> BatchFailure:
        """Describe `exc`, keeping its traceback as text (tracebacks do not pickle)."""
        details = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        kind = type(exc).__name__
        return cls(kind, str(exc), details, infrastructure=kind in INFRASTRUCTURE_FAILURES)

    @property
    def reason(self) -> str:
        """Return the one-line reason, ``"Kind: message"``."""
        return f"{self.kind}: {self.message}" if self.message else self.kind


@runtime_checkable
class Executor(Protocol):
    """Run batch functions; the one interface behind serial, process and Dask runs.

    Attributes
    ----------
    workers : int
        How many batches run at once; sizes the automatic batches.
    """

    workers: int

    def map(self, fn: BatchFn, batches: Sequence[range]) -> Iterator[tuple[int, Any]]:
        """Run ``fn`` on every batch; yield ``(batch_index, result)`` as each completes.

        Every index is yielded exactly once, in completion order. An exception escaping
        ``fn``, or a worker dying, yields a :class:`BatchFailure` as that batch's result
        instead of stopping the run. Closing the iterator early (``KeyboardInterrupt``,
        ``break``) cancels the batches not yet finished.
        """
        ...

    def close(self) -> None:
        """Release the workers. Idempotent."""
        ...


class _Closing:
    """Context-manager support shared by the executors."""

    def close(self) -> None:
        """Release the workers. Idempotent."""

    def __enter__(self):
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def default_workers() -> int:
    """Return the number of CPU cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def batches(n_items: int, batch_size: int, start: int = 0) -> list[range]:
    """Split the items ``start .. start + n_items - 1`` into consecutive ranges.

    Parameters
    ----------
    n_items : int
        Number of items, >= 0.
    batch_size : int
        Items per batch, >= 1; the last batch may be shorter.
    start : int, optional
        Index of the first item.

    Returns
    -------
    list of range
    """
    if n_items < 0:
        raise ValueError(f"n_items must be >= 0, got {n_items}")
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    stop = start + n_items
    return [range(lo, min(lo + batch_size, stop)) for lo in range(start, stop, batch_size)]


def auto_batch_size(
    n_items: int,
    workers: int,
    *,
    per_worker: int = 8,
    item_seconds: float | None = None,
    min_batch_seconds: float = 0.2,
    min_size: int = 1,
    max_size: int | None = None,
) -> int:
    """Choose a batch size giving about `per_worker` batches to each worker.

    Several batches per worker balance the load, move the progress bar and bound the
    work an interruption loses. Each batch must also last long enough to pay the
    executor's per-batch cost (on 2 cores about 1 ms of a worker's time for processes,
    5-20 ms for a local Dask cluster): give the cost of one item, `item_seconds`, and
    batches last at least `min_batch_seconds`.

    Parameters
    ----------
    n_items : int
        Number of items in the study.
    workers : int
        Number of batches that run at once.
    per_worker : int, optional
        Target number of batches per worker.
    item_seconds : float, optional
        Estimated compute time of one item, in seconds.
    min_batch_seconds : float, optional
        Shortest batch wanted when `item_seconds` is given, in seconds; 0.2 s keeps the
        overhead near 5 % for processes and under it from about 0.3 s on Dask.
    min_size, max_size : int, optional
        Bounds on the batch size, in items; `max_size` wins over the others.

    Returns
    -------
    int
        The batch size, from 1 to `n_items`.
    """
    size = math.ceil(n_items / max(1, workers * per_worker))
    if item_seconds is not None and item_seconds > 0:
        size = max(size, math.ceil(min_batch_seconds / item_seconds))
    size = min(max(size, min_size), max(n_items, 1))  # one batch at most
    if max_size is not None:
        size = min(size, max(1, max_size))
    return size


def item_seed_sequences(
    seed: int | Sequence[int] | np.random.SeedSequence, indices: Iterable[int]
) -> list[np.random.SeedSequence]:
    """Return the seed sequence of each item: child `i` of ``SeedSequence(seed)``.

    The result for item ``i`` equals ``np.random.SeedSequence(seed).spawn(n)[i]`` for any
    ``n > i``, but is built directly, so a worker needs only its own items' indices and
    an item's stream depends on nothing but ``(seed, i)``.

    Parameters
    ----------
    seed : int, sequence of int or numpy.random.SeedSequence
        The study's seed. ``None`` is refused: the study would not be reproducible.
    indices : iterable of int
        Item indices, >= 0.
    """
    if seed is None:
        raise ValueError("seed must be given (an int): a study without one cannot resume")
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [
        np.random.SeedSequence(
            root.entropy, spawn_key=(*root.spawn_key, int(i)), pool_size=root.pool_size
        )
        for i in indices
    ]


def item_rngs(
    seed: int | Sequence[int] | np.random.SeedSequence, indices: Iterable[int]
) -> list[np.random.Generator]:
    """Return one ``numpy.random.Generator`` per item, seeded by :func:`item_seed_sequences`."""
    return [np.random.default_rng(s) for s in item_seed_sequences(seed, indices)]


class SerialExecutor(_Closing):
    """Run the batches one after the other in this process (debugging, tiny studies)."""

    workers = 1

    def map(self, fn: BatchFn, batches: Sequence[range]) -> Iterator[tuple[int, Any]]:
        """Run ``fn`` on every batch in order; see :meth:`Executor.map`."""
        for index, items in enumerate(batches):
            try:
                result = fn(items)
            except Exception as exc:
                result = BatchFailure.from_exception(exc)
            yield index, result


def _default_context() -> str:
    # forkserver: workers forked from a clean server, not from a parent that may hold
    # Numba/BLAS threads or locks (unsafe with fork), and ~2x faster to start than spawn.
    available = multiprocessing.get_all_start_methods()
    return "forkserver" if "forkserver" in available else "spawn"


def _init_worker() -> None:
    # Ctrl-C reaches the whole process group; only the parent acts on it (it terminates
    # the workers), else each worker dies where it stands and the pool breaks.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, daemon=True).start()


@dataclass(frozen=True)
class _Spooled:
    """A batch result left in a file by the worker: only this small record is piped."""

    path: str


def _run_spooled(fn: BatchFn, spool: str, items: range) -> Any:
    """Run ``fn`` in a worker; return a small result as is, a large one through a file.

    The pool's result pipe then never carries a large message: a worker stopped (Ctrl-C,
    a kill) halfway through writing to it would leave a half message that the pool's
    reader thread waits on forever, and the process could not exit. Writes of a few
    kB to a pipe are atomic, and a half-written spool file is only a stray file.
    Exceptions come back as :class:`BatchFailure`, for the same reason (their
    tracebacks can be long).
    """
    try:
        result = fn(items)
        data = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        result = BatchFailure.from_exception(exc)
        data = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
    if len(data) <= INLINE_RESULT_BYTES:
        return result
    path = os.path.join(spool, f"{items.start}-{items.stop}-{os.getpid()}-{uuid.uuid4().hex}")
    with open(path + ".tmp", "wb") as f:
        f.write(data)
    os.replace(path + ".tmp", path)
    return _Spooled(path)


def _unspool(result: Any) -> Any:
    """Return the batch result that :func:`_run_spooled` returned, read back if spooled."""
    if not isinstance(result, _Spooled):
        return result
    try:
        with open(result.path, "rb") as f:
            return pickle.load(f)
    except OSError as exc:
        return BatchFailure("SpoolError", f"the result file of the batch is lost ({exc})",
                            infrastructure=True)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(result.path)


_SPOOL_PREFIX = "tetherdeploy-spool-"


def _new_spool() -> str:
    """Create this process's spool directory; remove those of processes that are gone."""
    root = tempfile.gettempdir()
    with contextlib.suppress(OSError):
        for name in os.listdir(root):
            if name.startswith(_SPOOL_PREFIX):
                pid = name[len(_SPOOL_PREFIX):].split("-")[0]
                if pid.isdigit() and not _pid_alive(int(pid)):
                    shutil.rmtree(os.path.join(root, name), ignore_errors=True)
    return tempfile.mkdtemp(prefix=f"{_SPOOL_PREFIX}{os.getpid()}-", dir=root)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # alive, another user's
        return True
    return True


def _exit_with_parent() -> None:
    # A pool's workers outlive a parent killed with SIGKILL and would idle forever. The
    # parent's sentinel (a pipe end only the parent holds) becomes ready when it dies,
    # even before it is reaped; under "fork" siblings inherit it and it may never fire.
    parent = multiprocessing.parent_process()
    if parent is not None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)


class ProcessExecutor(_Closing):
    """Run the batches in a pool of local worker processes (the default executor).

    The pool starts on the first :meth:`map` and is reused by later ones until
    :meth:`close`. A worker that dies (killed, segfault, out of memory) breaks the pool:
    it is restarted, and the batches that were running are retried one at a time so the
    culprit is found; a batch that kills its worker when running alone is given up as a
    :class:`BatchFailure` with ``infrastructure=True`` (never stored as failed points).

    Results larger than :data:`INLINE_RESULT_BYTES` come back through files in a spool
    directory under :func:`tempfile.gettempdir` (removed on :meth:`close`), not through
    the pool's pipe: stopping the pool (Ctrl-C) while a worker sends a large result
    would otherwise hang the process for ever.

    Parameters
    ----------
    workers : int, optional
        Number of worker processes; default :func:`default_workers`.
    context : {"forkserver", "spawn", "fork"}, optional
        Multiprocessing start method; default ``"forkserver"`` where available, else
        ``"spawn"``. ``"fork"`` is unsafe once Numba or BLAS threads exist.
    max_crashes : int, optional
        A batch is given up after it was running during this many pool breaks (the
        last of them alone).
    """

    def __init__(
        self, workers: int | None = None, *, context: str | None = None, max_crashes: int = 2
    ) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if max_crashes < 1:
            raise ValueError(f"max_crashes must be >= 1, got {max_crashes}")
        self.workers = workers or default_workers()
        self.context = context or _default_context()
        self.max_crashes = max_crashes
        self._pool: ProcessPoolExecutor | None = None
        self._spool: str | None = None

    def _start(self, fn: BatchFn) -> ProcessPoolExecutor:
        if self._spool is None:
            self._spool = _new_spool()
        if self._pool is None:
            context = multiprocessing.get_context(self.context)
            if self.context == "forkserver":
                # The server imports these once and forks ready workers from it: a
                # restart then costs ~50 ms instead of every worker importing SciPy
                # again (~1 s). Only the first call in a process takes effect.
                module = getattr(getattr(fn, "func", fn), "__module__", None)
                preload = ["__main__", "tetherdeploy", module]
                context.set_forkserver_preload([m for m in preload if m])
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=context,
                initializer=_init_worker,
            )
        return self._pool

    def _kill(self) -> None:
        """Stop the pool now, running batches included (Ctrl-C, broken pool)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # The executor offers no way to stop running calls: terminate its processes.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5.0)

    def close(self) -> None:
        """Shut the pool down, waiting for its workers to exit. Idempotent."""
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        spool, self._spool = self._spool, None
        if spool is not None:
            shutil.rmtree(spool, ignore_errors=True)

    def map(self, fn: BatchFn, batches: Sequence[range]) -> Iterator[tuple[int, Any]]:
        """Run ``fn`` on every batch in the pool; see :meth:`Executor.map`."""
        queue = collections.deque(range(len(batches)))
        suspects: set[int] = set()  # running when the pool broke; retried one at a time
        crashes: collections.Counter[int] = collections.Counter()
        running: dict[Future, int] = {}
        # A short queue per worker keeps the workers busy and bounds what a break hits.
        depth = 2 * self.workers
        idle_restarts = 0  # restarts of a pool that broke with nothing running
        finished = False
        try:
            while queue or running:
                limit = 1 if suspects else depth
                while queue and len(running) < limit:
                    index = queue.popleft()
                    pool = self._start(fn)
                    try:
                        future = pool.submit(_run_spooled, fn, self._spool, batches[index])
                    except BrokenProcessPool:
                        # It broke since the last wait: the running batches are about
                        # to fail with it, and are handled below like any break.
                        queue.appendleft(index)
                        if not running:
                            self._kill()
                            idle_restarts += 1
                            if idle_restarts > self.max_crashes:
                                raise ExecutorError(
                                    "the worker processes die as they start (the pool "
                                    f"broke {idle_restarts} times with no batch running); "
                                    "check that the batch function's module imports "
                                    "in a fresh process"
                                ) from None
                            continue
                        break
                    idle_restarts = 0
                    running[future] = index
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                broken = False
                for future in done:
                    index = running.pop(future)
                    exc = future.exception()
                    if isinstance(exc, BrokenProcessPool):
                        broken = True
                        running[future] = index  # handled with the rest below
                        continue
                    suspects.discard(index)
                    if exc is None:
                        yield index, _unspool(future.result())
                    else:
                        yield index, BatchFailure.from_exception(exc)
                if not broken:
                    continue
                # Every batch still running died with the pool; results that arrived
                # before the break are kept.
                lost = []
                for future, index in running.items():
                    if future.done() and not future.cancelled() and future.exception() is None:
                        suspects.discard(index)
                        yield index, _unspool(future.result())
                    else:
                        lost.append(index)
                running.clear()
                self._kill()
                for index in sorted(lost, reverse=True):
                    crashes[index] += 1
                    alone = len(lost) == 1
                    if crashes[index] >= self.max_crashes and (alone or index in suspects):
                        suspects.discard(index)
                        yield (
                            index,
                            BatchFailure(
                                "BrokenProcessPool",
                                f"the worker process died running items "
                                f"{batches[index].start}..{batches[index].stop - 1} "
                                f"({crashes[index]} times)",
                                infrastructure=True,
                            ),
                        )
                    else:
                        suspects.add(index)
                        queue.appendleft(index)
            finished = True
        finally:
            if not finished:  # interrupted or closed early: running batches are unwanted
                self._kill()


class DaskExecutor(_Closing):
    """Run the batches on a Dask cluster: an existing one, or a local one started here.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler, ``"tcp://HOST:PORT"``. The cluster is left
        running on :meth:`close`; its workers must be able to import ``fn``'s module.
    workers : int, optional
        Without `scheduler`: number of local worker processes (one thread each) of a
        ``distributed.LocalCluster`` started now (about 1 s) and stopped on
        :meth:`close`; default :func:`default_workers`.

    timeout : float, optional
        Seconds to wait for the scheduler to answer and, on an existing cluster, for
        its first worker; default 5.

    Raises
    ------
    ScenarioError
        `scheduler` is not an address ``tcp://HOST:PORT`` (or ``tls://``, ``ucx://``,
        ``inproc://``).
    ExecutorError
        No scheduler answers at `scheduler` within `timeout`, or it has no workers.

    Attributes
    ----------
    lost_after : float
        Seconds that the client may be disconnected from the scheduler in the middle
        of a :meth:`map` before it raises :class:`~tetherdeploy.errors.ExecutorError`
        (default 2; a lost scheduler takes every task with it, so waiting 30 s for a
        reconnection gains nothing). The client's own log records of the lost
        connection are silenced during :meth:`map`: the error is the one line.
    close_timeout : float
        Seconds :meth:`close` waits for the client to close (default 2).

    Notes
    -----
    Dask retries a batch whose worker died on another worker
    (``distributed.scheduler.allowed-failures``, 3 by default) before reporting
    ``KilledWorker``, which is yielded as a :class:`BatchFailure` with
    ``infrastructure=True``.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, *,
                 timeout: float = 5.0) -> None:
        from distributed import Client, LocalCluster

        if scheduler is not None and workers is not None:
            raise ValueError(
                "give either scheduler (an existing cluster) or workers (a local one), "
                f"not both: scheduler={scheduler!r}, workers={workers}"
            )
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.client = None
        self._cluster = None
        self.lost_after = 2.0
        self.close_timeout = 2.0
        if scheduler is not None:
            self.client = _connect(scheduler, timeout)
            self.workers = max(1, sum(self.client.nthreads().values()))
            return
        self._cluster = LocalCluster(
            n_workers=workers or default_workers(),
            threads_per_worker=1,  # Numba/NumPy code holds the GIL: scale by processes
            processes=True,
            # The scheduler serves HTTP anyway; a free local port avoids clashing
            # with another cluster on 8787.
            dashboard_address="127.0.0.1:0",
        )
        self.client = Client(self._cluster)
        self.workers = max(1, sum(self.client.nthreads().values()))

    def close(self) -> None:
        """Close the client, and the local cluster if this executor started it."""
        client, self.client = getattr(self, "client", None), None
        if client is not None:
            # Bounded: a client whose scheduler is gone would wait to reconnect.
            with _quiet_connection_logs(), contextlib.suppress(Exception):
                client.close(timeout=self.close_timeout)
        cluster, self._cluster = self._cluster, None
        if cluster is not None:
            cluster.close()

    def map(self, fn: BatchFn, batches: Sequence[range]) -> Iterator[tuple[int, Any]]:
        """Run ``fn`` on every batch on the cluster; see :meth:`Executor.map`."""
        if self.client is None:
            raise RuntimeError("this DaskExecutor is closed")
        with _quiet_connection_logs():
            yield from self._map(fn, batches)

    def _map(self, fn: BatchFn, batches: Sequence[range]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        # One map call, not a submit per batch: ~0.05 ms per batch instead of ~1.5 ms.
        # pure=False: two runs of a batch must not be merged into one cached task.
        submitted = self.client.map(fn, list(batches), pure=False)
        futures = {future: index for index, future in enumerate(submitted)}
        completed = as_completed(futures, with_results=True, raise_errors=False)
        try:
            for future, result in self._watched(completed, len(futures)):
                index = futures.pop(future)
                if future.status == "error":
                    _, exc, tb = result
                    result = BatchFailure.from_exception(exc.with_traceback(tb))
                elif future.status == "cancelled":
                    if not self._connected():
                        raise self._lost()
                    result = BatchFailure("CancelledError", "the batch was cancelled",
                                          infrastructure=True)
                future.release()
                yield index, result
        finally:
            if futures and self._connected():  # interrupted or closed early
                with contextlib.suppress(Exception):
                    self.client.cancel(list(futures))

    def _connected(self) -> bool:
        client = self.client
        return client is not None and client.status == "running"

    def _watched(self, completed, n: int) -> Iterator[tuple[Any, Any]]:
        """Yield what `completed` yields, checking the scheduler while waiting.

        A lost scheduler takes every task with it, and the client would try to
        reconnect for ``distributed.comm.timeouts.connect`` (30 s) and then yield the
        futures as cancelled: stop within :attr:`lost_after` seconds instead.
        """
        lost_since = None
        for _ in range(n):
            while not completed.has_ready():
                if completed.is_empty():
                    return
                if self._connected():
                    lost_since = None
                else:
                    now = time.monotonic()
                    lost_since = lost_since or now
                    if now - lost_since > self.lost_after:
                        raise self._lost()
                with completed.thread_condition:
                    if not completed.has_ready():
                        completed.thread_condition.wait(timeout=0.2)
            yield next(completed)

    def _lost(self) -> ExecutorError:
        return ExecutorError(
            f"the Dask scheduler {self._address()} was lost in mid-run (the client is "
            f"{self.client.status if self.client else 'closed'}); the batches that "
            "finished are kept: start the cluster again and run again to resume")

    def _address(self) -> str:
        with contextlib.suppress(Exception):
            return str(self.client.scheduler.address)
        return "?"


class _ConnectionNoise(logging.Filter):
    """Drop the client's log records of a lost connection: the executor reports it."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        if exc is not None and (type(exc).__name__ in INFRASTRUCTURE_FAILURES
                                or isinstance(exc, OSError)):
            return False
        text = record.getMessage().lower()
        return not any(w in text for w in ("reconnect", "connection", "scheduler broken"))


@contextlib.contextmanager
def _quiet_connection_logs():
    noise = _ConnectionNoise()
    loggers = [logging.getLogger(name) for name in (
        "distributed.client", "distributed.comm", "distributed.core", "tornado.application")]
    for logger in loggers:
        logger.addFilter(noise)
    try:
        yield
    finally:
        for logger in loggers:
            logger.removeFilter(noise)


_SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://")


def _connect(address: str, timeout: float):
    """Return a client of the scheduler at `address` that has a worker, within `timeout`."""
    from distributed import Client

    if not isinstance(address, str) or not address.startswith(_SCHEMES) or \
            not address.split("://", 1)[1].strip():
        raise ScenarioError(
            f"scheduler {address!r} is not allowed: expected the address of a Dask "
            "scheduler, tcp://HOST:PORT"
        )
    try:
        client = Client(address, timeout=timeout)
    except Exception as exc:  # OSError, TimeoutError, ValueError of a bad host or port
        what = " ".join(str(exc).split()) or type(exc).__name__
        raise ExecutorError(
            f"scheduler {address}: no Dask scheduler answered within {timeout:g} s ({what})"
        ) from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except Exception:  # noqa: BLE001 - TimeoutError, or the scheduler went away
        client.close()
        raise ExecutorError(
            f"scheduler {address}: the cluster has no workers (none joined within "
            f"{timeout:g} s); start some with `dask worker {address}`"
        ) from None
    return client


def make_executor(
    kind: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    dask_workers: int | None = None,
    timeout: float = 5.0,
) -> Executor:
    """Build an executor from command-line style options.

    Parameters
    ----------
    kind : {"processes", "serial", "dask"}, optional
        The executor. `scheduler` or `dask_workers` imply ``"dask"``.
    workers : int, optional
        Worker processes for ``"processes"``; default :func:`default_workers`.
    scheduler : str, optional
        Address ``tcp://HOST:PORT`` of an existing Dask scheduler.
    dask_workers : int, optional
        Worker processes of a local Dask cluster.
    timeout : float, optional
        Seconds to wait for an existing Dask scheduler and its first worker.

    Returns
    -------
    Executor
        Use it as a context manager, or call its ``close()``.
    """
    if scheduler is not None or dask_workers is not None:
        if kind not in ("processes", "dask"):
            raise ValueError(f"scheduler/dask_workers need kind 'dask', got kind={kind!r}")
        kind = "dask"
    if kind == "serial":
        return SerialExecutor()
    if kind == "processes":
        return ProcessExecutor(workers)
    if kind == "dask":
        if scheduler is None and dask_workers is None:
            dask_workers = workers
        return DaskExecutor(scheduler=scheduler, workers=dask_workers, timeout=timeout)
    raise ValueError(f"kind must be 'processes', 'serial' or 'dask', got {kind!r}")
