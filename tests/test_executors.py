"""Executors: the same batches give bit-identical results serially, in processes and on Dask."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tetherdeploy.executors import (
    BatchFailure,
    DaskExecutor,
    Executor,
    ProcessExecutor,
    SerialExecutor,
    auto_batch_size,
    batches,
    item_rngs,
    item_seed_sequences,
    make_executor,
)
from tetherdeploy.result_store import run_batched

N_ITEMS = 37


def draws(items: range, seed: int = 2024) -> dict[str, np.ndarray]:
    """Return random and transcendental per-item values from each item's own stream."""
    rngs = item_rngs(seed, items)
    x = np.array([rng.normal(size=4) for rng in rngs])
    k = np.array([rng.integers(0, 1000) for rng in rngs])
    return {
        "x": x,
        "y": np.sin(x[:, 0]) * np.exp(x[:, 1]) + np.log1p(x[:, 2] ** 2),
        "k": k,
        "item": np.asarray(items),
        "label": np.array([f"item-{i}" * (i % 3) for i in items]),
    }


def fails_on_13(items: range) -> dict[str, np.ndarray]:
    """Return the items' indices, or raise when item 13 is in the batch."""
    if 13 in items:
        raise ZeroDivisionError("item 13 divides by zero")
    return {"item": np.asarray(items)}


def kills_worker(marker_dir: str, always: bool, items: range) -> dict[str, np.ndarray]:
    """Kill this worker process when item 13 is in the batch (once, or every time)."""
    marker = Path(marker_dir) / f"killed-{items.start}"
    if 13 in items and (always or not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"item": np.asarray(items)}


def collect(executor: Executor, fn, items: list[range]) -> dict[int, object]:
    """Run `fn` on `items` and return the results by batch index, checking each is once."""
    out: dict[int, object] = {}
    for index, result in executor.map(fn, items):
        assert index not in out
        out[index] = result
    assert sorted(out) == list(range(len(items)))
    return out


@pytest.fixture(scope="module")
def processes():
    with ProcessExecutor(workers=2) as executor:
        yield executor


@pytest.fixture(scope="module")
def dask():
    with DaskExecutor(workers=2) as executor:
        yield executor


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    """All items computed in one batch in this process."""
    return run_batched(draws, N_ITEMS, batch_size=N_ITEMS, progress=False)


def assert_identical(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for name in a:
        assert a[name].dtype == b[name].dtype, name
        assert np.array_equal(a[name], b[name]), name


@given(st.integers(0, 500), st.integers(1, 600), st.integers(0, 10**6))
def test_batches_tile_the_items(n_items, batch_size, start):
    parts = batches(n_items, batch_size, start=start)
    flat = [i for part in parts for i in part]
    assert flat == list(range(start, start + n_items))
    assert all(1 <= len(p) <= batch_size for p in parts)


@given(st.integers(0, 10**6), st.integers(1, 64), st.integers(1, 100))
def test_auto_batch_size_gives_several_batches_per_worker(n_items, workers, min_size):
    size = auto_batch_size(n_items, workers, min_size=min_size)
    assert size >= min(min_size, max(n_items, 1)) and size <= max(n_items, 1)
    if min_size < size < n_items:  # not clipped: about 8 batches per worker
        assert len(batches(n_items, size)) <= 8 * workers
        assert len(batches(n_items, size - 1)) > 8 * workers
    assert auto_batch_size(n_items, workers, min_size=min_size, max_size=3) <= 3


def test_auto_batch_size_pays_the_overhead_of_cheap_items():
    assert auto_batch_size(1000, 2) == 63  # 16 batches
    assert auto_batch_size(1000, 2, item_seconds=0.015) == 63  # already ~1 s each
    assert auto_batch_size(506, 2, item_seconds=5e-5) == 506  # all in one batch
    assert auto_batch_size(10**6, 2, item_seconds=1e-4, min_batch_seconds=0.5) == 62500


def test_item_streams_are_the_children_of_spawn():
    children = np.random.SeedSequence(99).spawn(10)
    for i, seq in zip([7, 2, 9], item_seed_sequences(99, [7, 2, 9]), strict=True):
        assert seq.generate_state(4).tolist() == children[i].generate_state(4).tolist()
    a = [rng.random() for rng in item_rngs(99, range(3, 6))]
    b = [rng.random() for rng in item_rngs(99, [5, 4, 3])][::-1]
    assert a == b
    with pytest.raises(ValueError, match="seed must be given"):
        item_seed_sequences(None, [0])


@pytest.mark.parametrize("batch_size", [1, 5, 16, None])
@pytest.mark.parametrize("kind", ["serial", "processes", "dask"])
def test_bit_identical_across_executors_and_batch_sizes(
    kind, batch_size, reference, processes, dask
):
    executor = {"serial": SerialExecutor(), "processes": processes, "dask": dask}[kind]
    result = run_batched(draws, N_ITEMS, executor=executor, batch_size=batch_size, progress=False)
    assert_identical(reference, result)


def test_bit_identical_with_one_worker(reference):
    with ProcessExecutor(workers=1) as executor:
        assert executor.workers == 1
        assert_identical(reference, run_batched(draws, N_ITEMS, executor=executor, progress=False))


@pytest.mark.parametrize("kind", ["serial", "processes", "dask"])
def test_an_exception_fails_only_its_batch(kind, processes, dask):
    executor = {"serial": SerialExecutor(), "processes": processes, "dask": dask}[kind]
    parts = batches(30, 4)
    out = collect(executor, fails_on_13, parts)
    for index, items in enumerate(parts):
        if 13 in items:
            assert isinstance(out[index], BatchFailure)
            assert out[index].reason == "ZeroDivisionError: item 13 divides by zero"
            assert "fails_on_13" in out[index].details
            assert not out[index].infrastructure
        else:
            assert np.array_equal(out[index]["item"], np.asarray(items))


def test_a_killed_worker_is_replaced_and_its_batch_retried(tmp_path):
    import functools

    fn = functools.partial(kills_worker, str(tmp_path), False)
    parts = batches(40, 3)
    with ProcessExecutor(workers=2) as executor:
        out = collect(executor, fn, parts)
        # The pool works on after the restart.
        assert not isinstance(collect(executor, fn, parts[:2])[0], BatchFailure)
    assert (tmp_path / "killed-12").exists()
    for index, items in enumerate(parts):
        assert np.array_equal(out[index]["item"], np.asarray(items))


def test_a_batch_that_always_kills_its_worker_is_given_up_alone(tmp_path):
    import functools

    fn = functools.partial(kills_worker, str(tmp_path), True)
    parts = batches(40, 3)
    with ProcessExecutor(workers=2) as executor:
        out = collect(executor, fn, parts)
    for index, items in enumerate(parts):
        if 13 in items:
            assert isinstance(out[index], BatchFailure)
            assert out[index].kind == "BrokenProcessPool"
            assert "12..14" in out[index].message
            assert out[index].infrastructure  # never stored as failed points
        else:
            assert np.array_equal(out[index]["item"], np.asarray(items))


def test_dask_retries_a_batch_whose_worker_died(tmp_path, dask):
    import functools

    fn = functools.partial(kills_worker, str(tmp_path), False)
    parts = batches(20, 4)
    out = collect(dask, fn, parts)
    assert (tmp_path / "killed-12").exists()
    for index, items in enumerate(parts):
        assert np.array_equal(out[index]["item"], np.asarray(items))
    dask.client.wait_for_workers(2, timeout=30)


def test_closing_map_early_stops_the_pool_and_it_starts_again():
    parts = batches(200, 1)
    with ProcessExecutor(workers=2) as executor:
        results = executor.map(draws, parts)
        next(results)
        processes = list(executor._pool._processes.values())
        results.close()
        assert executor._pool is None
        assert all(not p.is_alive() for p in processes)
        out = collect(executor, draws, parts[:3])
    assert np.array_equal(out[2]["item"], [2])


def test_dask_map_closed_early_cancels_the_rest(dask):
    results = dask.map(draws, batches(50, 1))
    next(results)
    results.close()
    assert not isinstance(collect(dask, draws, batches(3, 1))[0], BatchFailure)


def test_make_executor_kinds():
    assert isinstance(make_executor("serial"), SerialExecutor)
    with make_executor(workers=3) as executor:
        assert isinstance(executor, ProcessExecutor) and executor.workers == 3
        assert isinstance(executor, Executor)
    with pytest.raises(ValueError, match="kind must be"):
        make_executor("threads")
    with pytest.raises(ValueError, match="need kind 'dask'"):
        make_executor("serial", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="workers must be >= 1"):
        ProcessExecutor(workers=0)
    with pytest.raises(ValueError, match="not both"):
        DaskExecutor(scheduler="tcp://127.0.0.1:1", workers=2)


def test_dask_executor_joins_an_existing_cluster_by_address(dask):
    address = dask.client.scheduler.address
    assert address.startswith("tcp://")
    with make_executor(scheduler=address) as executor:
        assert executor.workers == 2
        result = run_batched(draws, 9, executor=executor, progress=False)
    assert np.array_equal(result["item"], np.arange(9))
    # Closing a client of an existing cluster leaves the cluster running.
    assert len(dask.client.nthreads()) == 2


def large(items: range) -> dict[str, np.ndarray]:
    """Return about 8 MB per item: more than the pool's pipe carries inline."""
    return {"x": np.full((len(items), 1_000_000), float(items.start))}


def test_large_results_come_back_through_the_spool_and_it_is_removed():
    from tetherdeploy.executors import INLINE_RESULT_BYTES

    with ProcessExecutor(workers=2) as executor:
        out = collect(executor, large, batches(4, 1))
        spool = Path(executor._spool)
        assert spool.is_dir() and not list(spool.iterdir())  # read back and removed
        small = collect(executor, draws, batches(3, 1))
    assert not spool.exists()
    assert out[3]["x"].nbytes > INLINE_RESULT_BYTES and np.all(out[3]["x"] == 3.0)
    assert np.array_equal(small[2]["item"], [2])


def test_a_bad_scheduler_address_fails_at_once_with_one_line():
    import time

    from tetherdeploy.errors import EXIT_INFRASTRUCTURE, ExecutorError, ScenarioError

    for address in ["foo", "udp://127.0.0.1:8786", "tcp://"]:
        with pytest.raises(ScenarioError, match="expected the address of a Dask scheduler"):
            make_executor(scheduler=address)
    start = time.monotonic()
    with pytest.raises(ExecutorError, match="no Dask scheduler answered within 1 s") as info:
        make_executor(scheduler="tcp://127.0.0.1:9", timeout=1.0)
    assert time.monotonic() - start < 5
    assert "\n" not in str(info.value) and info.value.exit_code == EXIT_INFRASTRUCTURE


def test_a_scheduler_without_workers_fails_within_seconds():
    import time

    from distributed import LocalCluster

    from tetherdeploy.errors import ExecutorError

    with LocalCluster(n_workers=0, processes=False, dashboard_address="127.0.0.1:0") as cluster:
        start = time.monotonic()
        with pytest.raises(ExecutorError, match="has no workers.*dask worker"):
            DaskExecutor(scheduler=cluster.scheduler_address, timeout=1.0)
        assert time.monotonic() - start < 5


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_scheduler_lost_in_mid_run_ends_the_sweep_in_seconds_with_one_line(tmp_path):
    """Kill a real ``dask scheduler`` while a sweep runs: exit 3, one line, store kept."""
    import shutil
    import subprocess
    import sys
    import time

    dask_cli = shutil.which("dask")
    if dask_cli is None:
        pytest.skip("the dask command is not installed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port",
                                  str(port), "--no-dashboard"], **quiet)
    worker = subprocess.Popen([dask_cli, "worker", address, "--nworkers", "1", "--nthreads",
                               "1", "--no-dashboard", "--host", "127.0.0.1"], **quiet)
    out = tmp_path / "s.nc"
    partial = tmp_path / "s.nc.partial"
    sweep = None
    try:
        sweep = subprocess.Popen(
            [sys.executable, "-m", "tetherdeploy", "sweep", "--param",
             "deployment.turns=50:80:4000", "--no-programs", "--batch-size", "40",
             "--scheduler", address, "--out", str(out), "--quiet"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and sweep.poll() is None:
            if partial.exists() and len(list(partial.glob("items-*.npz"))) >= 2:
                break
            time.sleep(0.05)
        assert sweep.poll() is None, "the sweep ended before the scheduler could be killed"
        scheduler.kill()
        killed = time.monotonic()
        try:
            _, err = sweep.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            sweep.kill()
            raise AssertionError("the sweep did not end after its scheduler was lost") from None
        assert time.monotonic() - killed < 10
        assert sweep.returncode == 3, err
        assert err.count("\n") == 1 and "scheduler" in err and "lost" in err, err
        assert len(list(partial.glob("items-*.npz"))) >= 2 and not out.exists()
    finally:
        for proc in (sweep, worker, scheduler):
            if proc is not None and proc.poll() is None:
                proc.kill()
            if proc is not None:
                proc.wait(timeout=30)


# --- every study that takes --scheduler, on a real cluster ------------------------------
def _commands_taking_scheduler() -> list[str]:
    from tetherdeploy.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sorted(name for name, p in sub.choices.items()
                  if "--scheduler" in p._option_string_actions)


#: Per study: its arguments (tiny sizes; OUT is the output) and the output compared.
STUDIES = {
    "montecarlo": (["--runs", "3", "--seed", "7", "--reference", "--batch-size", "1",
                    "--out", "OUT/mc.nc", "--quiet"], "mc.nc"),
    "sweep": (["--param", "deployment.turns=55,62.5,70", "--batch-size", "1",
               "--out", "OUT/sweep.nc", "--quiet"], "sweep.nc"),
    "figures": (["--out", "OUT", "--format", "png", "--model", "rigid", "--quiet"],
                "comparison.json"),
}


def test_every_study_that_takes_a_scheduler_is_tested_on_a_cluster():
    assert _commands_taking_scheduler() == sorted(STUDIES)


@pytest.fixture(scope="module")
def cluster():
    """A real local cluster, two worker processes of one thread, on 127.0.0.1 only."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as c:
        yield c


def _run_study(command: str, out: Path, executor: list[str]) -> Path:
    from tetherdeploy.cli import main

    out.mkdir(parents=True, exist_ok=True)
    args, name = STUDIES[command]
    argv = [command, *[a.replace("OUT", str(out)) for a in args], *executor]
    assert main(argv) == 0, argv
    return out / name


def _assert_same_output(a: Path, b: Path) -> None:
    """The same numbers bit for bit (the executors' determinism); timings aside."""
    if a.suffix == ".json":
        assert a.read_text() == b.read_text()
        return
    import xarray as xr

    with xr.open_dataset(a, engine="h5netcdf") as x, xr.open_dataset(b, engine="h5netcdf") as y:
        assert sorted(x.data_vars) == sorted(y.data_vars)
        assert x.sizes == y.sizes
        for k in x.data_vars:
            np.testing.assert_array_equal(x[k].values, y[k].values, err_msg=k)
        for k in set(x.attrs) - {"elapsed"}:
            assert str(x.attrs[k]) == str(y.attrs[k]), k


def test_a_dataset_is_encoded_in_memory_while_a_cluster_client_is_open(cluster):
    """xarray takes its write lock from the active Dask scheduler: under a distributed
    client a ``distributed.Lock`` named after the target, which for an in-memory buffer
    the scheduler does not know ("Semaphore or Lock '<_io.BytesIO ...>' not known")."""
    import io

    import xarray as xr
    from distributed import Client

    from tetherdeploy.netcdf_files import encode_netcdf

    ds = xr.Dataset({"x": ("run", np.arange(5.0))}, attrs={"runs": 5})
    with Client(cluster.scheduler_address, timeout=30):
        data = encode_netcdf(ds)
    with xr.open_dataset(io.BytesIO(data), engine="h5netcdf") as back:
        np.testing.assert_array_equal(back["x"].values, ds["x"].values)


@pytest.fixture
def no_drawing(monkeypatch):
    """figures: the data of every figure computed (the sweeps on the executor), none drawn.

    The executor runs only the sweeps; drawing 23 files takes a minute and is the same
    code in this process whichever executor ran them.
    """
    import tetherdeploy.paper_figures as pf

    monkeypatch.setattr(pf, "draw_figures", lambda data, out, formats, progress=False: [])


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(STUDIES))
def test_a_study_on_a_real_cluster_writes_the_serial_result(command, cluster, tmp_path,
                                                            no_drawing):
    """``--scheduler`` on a real cluster: the file is written and equals the serial one.

    Monte Carlo on Dask computed every batch and then wrote no file (xarray took a
    cluster-wide lock named after the in-memory buffer the dataset is encoded into).
    """
    on_dask = _run_study(command, tmp_path / "dask",
                         ["--scheduler", cluster.scheduler_address])
    serial = _run_study(command, tmp_path / "serial", ["--serial"])
    assert on_dask.is_file() and not Path(str(on_dask) + ".partial").exists()
    _assert_same_output(on_dask, serial)


@pytest.mark.slow
def test_montecarlo_on_a_local_cluster_of_its_own_writes_its_file(tmp_path):
    """``--dask-workers 2`` starts a cluster for the study: the file is written."""
    on_dask = _run_study("montecarlo", tmp_path / "dask", ["--dask-workers", "2"])
    serial = _run_study("montecarlo", tmp_path / "serial", ["--serial"])
    _assert_same_output(on_dask, serial)
