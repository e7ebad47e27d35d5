"""Resumable studies: finished batches survive Ctrl-C and kills, and resume to the same result."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from tetherdeploy.executors import BatchFailure, ProcessExecutor, SerialExecutor, item_rngs
from tetherdeploy.result_store import (
    BatchFailedError,
    FingerprintMismatchError,
    ResultStore,
    StoreLockedError,
    fingerprint,
    run_batched,
)

# A study as a caller writes one: a module-level batch function reporting per-item
# outcomes, a store next to the netCDF output, an executor, finalize() writing the file.
STUDY = textwrap.dedent(
    """
    import functools, os, signal, sys, time, uuid
    from pathlib import Path

    import numpy as np
    import xarray as xr

    from tetherdeploy.executors import ProcessExecutor, item_rngs
    from tetherdeploy.result_store import ResultStore, fingerprint, run_batched

    N_ITEMS, SEED = 60, 11


    def simulate(calls_dir, pause, gate, items):
        # One marker per call, so the test can count what each run computed.
        Path(calls_dir, f"{items.start}-{items.stop}-{os.getpid()}-{uuid.uuid4().hex}").touch()
        time.sleep(pause)
        # Items from 12 on wait for the gate to open: a run given a gate that never opens
        # cannot finish before the test stops it, however slow the machine.
        while gate and items.start >= 12 and not os.path.exists(gate):
            time.sleep(0.05)
        x = np.array([rng.normal(size=2) for rng in item_rngs(SEED, items)])
        status = np.array([3 if i % 17 == 5 else 0 for i in items])
        return {
            "x": x,
            "norm": np.hypot(x[:, 0], x[:, 1]),
            "status": status,
            "reason": [f"diverged at item {i}" if s else "" for i, s in zip(items, status)],
        }


    def to_dataset(arrays):
        return xr.Dataset({k: (("run", "axis")[: v.ndim], v) for k, v in arrays.items()})


    if __name__ == "__main__":
        # Ctrl-C as a shell gives it, whatever the test process left to its children.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        out, calls, pause = sys.argv[1], sys.argv[2], float(sys.argv[3])
        gate = sys.argv[4] if len(sys.argv) > 4 else ""
        fn = functools.partial(simulate, calls, pause, gate)
        store = ResultStore(out, fingerprint("demo study", N_ITEMS, SEED))
        with ProcessExecutor(workers=2) as executor:
            arrays = run_batched(fn, N_ITEMS, executor=executor, store=store, batch_size=3)
        store.finalize(lambda path: to_dataset(arrays).to_netcdf(path, engine="h5netcdf"))
    """
)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Write the study script; return its path and its module loaded in this process."""
    path = tmp_path_factory.mktemp("study") / "study.py"
    path.write_text(STUDY)
    spec = importlib.util.spec_from_file_location("resumable_study", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return path, module


def straight_run(module, calls_dir: Path) -> dict[str, np.ndarray]:
    """Run the study uninterrupted, serially, in this process."""
    import functools

    calls_dir.mkdir(exist_ok=True)
    fn = functools.partial(module.simulate, str(calls_dir), 0.0, "")
    return run_batched(fn, module.N_ITEMS, batch_size=7, progress=False)


def calls(calls_dir: Path) -> list[range]:
    """Return the item ranges the study's batch function was called on."""
    out = []
    for marker in calls_dir.iterdir():
        start, stop = marker.name.split("-")[:2]
        out.append(range(int(start), int(stop)))
    return out


def worker_pids(calls_dir: Path) -> set[int]:
    return {int(marker.name.split("-")[2]) for marker in calls_dir.iterdir()}


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False
    except OSError:  # no /proc
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def saved_batches(partial: Path) -> set[range]:
    out = set()
    for path in partial.glob("items-*.npz"):
        _, start, stop = path.stem.split("-")
        out.add(range(int(start), int(stop)))
    return out


def start_study(script: Path, out: Path, calls_dir: Path, pause: float,
                gate: Path | None = None) -> subprocess.Popen:
    calls_dir.mkdir()
    return subprocess.Popen(
        [sys.executable, str(script), str(out), str(calls_dir), str(pause),
         str(gate) if gate else ""],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def interrupt_and_resume(study, tmp_path: Path, sig: signal.Signals) -> None:
    """Stop the study with `sig` mid-way, run it again, check nothing is redone."""
    import xarray as xr

    script, module = study
    out = tmp_path / "study.nc"
    partial = tmp_path / "study.nc.partial"
    # The gate never opens: batches from item 12 on wait, so the first run is still
    # running when the signal comes (items 0..11 are 4 batches of 3).
    first = start_study(script, out, tmp_path / "calls1", pause=0.05,
                        gate=tmp_path / "never")
    try:
        wait_for(lambda: len(saved_batches(partial)) >= 4, 60, "4 batches on disk")
        first.send_signal(sig)
        _, stderr = first.communicate(timeout=20)
    finally:
        first.kill()
    assert first.returncode != 0
    if sig == signal.SIGINT:
        assert "KeyboardInterrupt" in stderr
    # The workers go too: at once on Ctrl-C, within about a second of a SIGKILL.
    pids = worker_pids(tmp_path / "calls1")
    wait_for(lambda: not any(alive(pid) for pid in pids), 10, f"workers {pids} to exit")
    done_before = saved_batches(partial)
    assert len(done_before) == 4 and not out.exists()

    second = start_study(script, out, tmp_path / "calls2", pause=0.0)
    _, stderr = second.communicate(timeout=120)
    assert second.returncode == 0, stderr
    assert out.exists() and not partial.exists()

    # Only the missing items were computed, each once; a kill between a batch file's
    # rename and its journal line leaves that batch unrecorded (no checksum vouches for
    # it), so at most one batch on disk (3 items) is computed again as well.
    redone = sorted(i for items in calls(tmp_path / "calls2") for i in items)
    done = {i for items in done_before for i in items}
    missing = set(range(module.N_ITEMS)) - done
    assert len(redone) == len(set(redone)) and missing <= set(redone)
    again = set(redone) - missing
    assert not again or any(again == set(batch) for batch in done_before), sorted(again)

    expected = straight_run(module, tmp_path / "calls-straight")
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        for name, value in expected.items():
            assert np.array_equal(ds[name].values, value), name
        assert ds["status"].values[5] == 3 and ds["reason"].values[5] == "diverged at item 5"


@pytest.mark.slow
def test_a_killed_study_resumes_to_the_uninterrupted_result(study, tmp_path):
    interrupt_and_resume(study, tmp_path, signal.SIGKILL)


@pytest.mark.slow
def test_ctrl_c_keeps_finished_batches_and_stops_the_workers(study, tmp_path):
    interrupt_and_resume(study, tmp_path, signal.SIGINT)


LARGE_STUDY = textwrap.dedent(
    """
    import signal
    import sys

    import numpy as np

    from tetherdeploy.executors import ProcessExecutor
    from tetherdeploy.result_store import ResultStore, run_batched


    def programs(items):
        # About 24 MB a batch, as a sweep that keeps its programs returns.
        return {"x": np.full((len(items), 3_000_000), float(items.start))}


    if __name__ == "__main__":
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as a shell gives it
        store = ResultStore(sys.argv[1], "large results")
        with ProcessExecutor(workers=2) as executor:
            run_batched(programs, 40, executor=executor, store=store, batch_size=1,
                        progress=False)
    """
)


@pytest.mark.slow
def test_ctrl_c_with_large_results_ends_within_seconds(tmp_path):
    """Ctrl-C while workers send large results: the process ends, every time."""
    script = tmp_path / "large.py"
    script.write_text(LARGE_STUDY)
    for attempt, delay in enumerate([0.05, 0.25]):
        out = tmp_path / f"large{attempt}.nc"
        run = subprocess.Popen([sys.executable, str(script), str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            partial = out.with_name(out.name + ".partial")
            wait_for(lambda partial=partial: saved_batches(partial), 60, "a batch on disk")
            time.sleep(delay)
            run.send_signal(signal.SIGINT)
            start = time.monotonic()
            _, stderr = run.communicate(timeout=15)
            assert time.monotonic() - start < 10
        finally:
            run.kill()
        assert run.returncode != 0 and "KeyboardInterrupt" in stderr


class Counted:
    """A batch function that records its calls and can stop the run after some."""

    def __init__(self, stop_after: int | None = None, fail_item: int | None = None):
        self.calls: list[range] = []
        self.stop_after = stop_after
        self.fail_item = fail_item

    def __call__(self, items: range) -> dict[str, np.ndarray]:
        if self.stop_after is not None and len(self.calls) == self.stop_after:
            raise KeyboardInterrupt
        self.calls.append(items)
        if self.fail_item in items:
            raise RuntimeError(f"solver blew up at item {self.fail_item}")
        x = np.array([rng.random() for rng in item_rngs(5, items)])
        status = np.array([2 if i % 10 == 3 else 0 for i in items])
        return {
            "x": x,
            "x2": np.stack([x, 2 * x], axis=1),
            "status": status,
            "reason": ["singular law" if s else "" for s in status],
        }


def test_failing_items_carry_status_and_reason():
    result = run_batched(Counted(), 25, batch_size=4, progress=False)
    assert result["status"].dtype == np.int32
    assert result["status"].tolist() == [2 if i % 10 == 3 else 0 for i in range(25)]
    assert result["reason"][13] == "singular law" and result["reason"][14] == ""
    assert result["x2"].shape == (25, 2)


def test_status_and_reason_are_added_when_absent():
    result = run_batched(lambda items: {"i": np.asarray(items)}, 5, progress=False)
    assert result["status"].tolist() == [0] * 5
    assert result["reason"].tolist() == [""] * 5


def test_interrupted_run_resumes_without_recomputing(tmp_path):
    store = ResultStore(tmp_path / "out.nc", fingerprint("study", 1))
    first = Counted(stop_after=3)
    with pytest.raises(KeyboardInterrupt):
        run_batched(first, 30, store=store, batch_size=4, progress=False)
    assert len(saved_batches(store.directory)) == 3
    # Resume with another batch size: only the missing items are computed.
    second = Counted()
    result = run_batched(second, 30, store=store, batch_size=5, progress=False)
    first_items = [i for items in first.calls for i in items]
    second_items = [i for items in second.calls for i in items]
    assert first_items == list(range(12)) and second_items == list(range(12, 30))
    expected = run_batched(Counted(), 30, batch_size=30, progress=False)
    for name in expected:
        assert np.array_equal(result[name], expected[name]), name
    # A finished study resumed again computes nothing.
    third = Counted()
    run_batched(third, 30, store=store, progress=False)
    assert third.calls == []
    store.finalize(lambda path: path.write_text("final"))
    assert (tmp_path / "out.nc").read_text() == "final" and not store.directory.exists()


def test_finalize_refuses_to_drop_the_only_copy(tmp_path):
    store = ResultStore(tmp_path / "out.nc", fingerprint("x"))
    run_batched(Counted(), 4, store=store, progress=False)
    with pytest.raises(FileNotFoundError, match="only copy"):
        store.finalize()
    assert store.directory.exists()


def test_other_inputs_are_refused_unless_restarting(tmp_path):
    out = tmp_path / "sweep.nc"
    with ResultStore(out, fingerprint({"turns": 60.0})) as store, pytest.raises(KeyboardInterrupt):
        run_batched(Counted(stop_after=1), 10, store=store, batch_size=3, progress=False)
    with pytest.raises(FingerprintMismatchError, match="other inputs.*restart=True"):
        run_batched(Counted(), 10, store=ResultStore(out, fingerprint({"turns": 61.0})))
    with pytest.raises(FingerprintMismatchError, match="of 10 items, not 11"):
        run_batched(Counted(), 11, store=ResultStore(out, fingerprint({"turns": 60.0})))
    restarted = Counted()
    store = ResultStore(out, fingerprint({"turns": 61.0}), restart=True)
    run_batched(restarted, 10, store=store, batch_size=3, progress=False)
    assert sorted(i for items in restarted.calls for i in items) == list(range(10))
    store.close()


def test_two_runs_cannot_share_a_store(tmp_path):
    with ResultStore(tmp_path / "a.nc", "f") as store:
        store.open(3)
        with pytest.raises(StoreLockedError, match=f"pid {os.getpid()}"):
            ResultStore(tmp_path / "a.nc", "f").open(3)
    ResultStore(tmp_path / "a.nc", "f").open(3)  # released on close


def test_a_failed_batch_is_reported_after_the_rest_and_retried(tmp_path):
    store = ResultStore(tmp_path / "out.nc", fingerprint("failing"))
    fn = Counted(fail_item=9)
    with pytest.raises(BatchFailedError, match=r"1 of 5 batches failed \(items 8..11: Runt"):
        run_batched(fn, 20, store=store, batch_size=4, progress=False)
    assert len(fn.calls) == 5 and len(saved_batches(store.directory)) == 4
    assert "solver blew up" in next(store.directory.glob("failed-*.txt")).read_text()
    retry = Counted()
    result = run_batched(retry, 20, store=store, batch_size=4, progress=False)
    assert retry.calls == [range(8, 12)]
    assert not list(store.directory.glob("failed-*.txt"))
    assert np.array_equal(result["x"], run_batched(Counted(), 20, progress=False)["x"])


def test_fill_keeps_a_failed_batch_as_failed_points():
    result = run_batched(
        Counted(fail_item=9),
        20,
        batch_size=4,
        progress=False,
        on_batch_error="fill",
        failed_status=5,
    )
    failed = slice(8, 12)
    assert np.all(np.isnan(result["x"][failed])) and result["x2"].shape == (20, 2)
    assert np.all(result["status"][failed] == 5)
    assert result["reason"][9] == "RuntimeError: solver blew up at item 9"
    assert not np.isnan(result["x"][12])


def test_a_crashed_worker_batch_fails_alone_in_processes(tmp_path):
    import functools

    store = ResultStore(tmp_path / "out.nc", fingerprint("crash"))
    with ProcessExecutor(workers=2) as executor, pytest.raises(BatchFailedError) as info:
        run_batched(
            functools.partial(kills_worker, str(tmp_path), True),
            24,
            executor=executor,
            store=store,
            batch_size=4,
            progress=False,
        )
    [(items, failure)] = info.value.failures
    assert items == range(12, 16) and isinstance(failure, BatchFailure)
    assert len(saved_batches(store.directory)) == 5


def kills_worker(marker_dir: str, always: bool, items: range) -> dict[str, np.ndarray]:
    """Kill this worker process when item 13 is in the batch (once, or every time)."""
    marker = Path(marker_dir) / f"killed-{items.start}"
    if 13 in items and (always or not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"item": np.asarray(items)}


def test_bad_results_are_named():
    with pytest.raises(ValueError, match="'x' with shape \\(2,\\) for the 3 items 0..2"):
        run_batched(lambda items: {"x": np.zeros(2)}, 3, batch_size=3, progress=False)
    with pytest.raises(TypeError, match="object array"):
        run_batched(lambda items: {"x": np.array([None] * len(items))}, 3, progress=False)


def test_an_unreadable_batch_file_is_recomputed(tmp_path):
    store = ResultStore(tmp_path / "out.nc", fingerprint("torn"))
    run_batched(Counted(), 8, store=store, batch_size=4, progress=False)
    store.close()
    (store.directory / "items-000000004-000000008.npz").write_bytes(b"PK\x03\x04 torn")
    again = Counted()
    with pytest.warns(UserWarning, match="checksum does not match"):
        result = run_batched(again, 8, store=store, batch_size=4, progress=False)
    assert again.calls == [range(4, 8)]
    assert np.array_equal(result["x"], run_batched(Counted(), 8, progress=False)["x"])
    # And the next run trusts the recomputed batch.
    store.close()
    third = Counted()
    run_batched(third, 8, store=store, batch_size=4, progress=False)
    assert third.calls == []


def test_a_well_formed_batch_with_wrong_content_is_recomputed(tmp_path):
    store = ResultStore(tmp_path / "out.nc", fingerprint("tampered"))
    expected = run_batched(Counted(), 8, store=store, batch_size=4, progress=False)
    store.close()
    batch = store.directory / "items-000000000-000000004.npz"
    with np.load(batch) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["a0"] = arrays["a0"] + 1.0  # "x", well formed and wrong
    with open(batch, "wb") as f:
        np.savez(f, **arrays)
    # A batch file that no manifest entry vouches for (a run killed before recording it).
    stray = store.directory / "items-000000008-000000009.npz"
    stray.write_bytes(batch.read_bytes())
    with open(store.directory / "manifest.journal", "a") as f:
        f.write("items-000000008-000000009.npz 3f")  # a line torn by a kill
    again = Counted()
    with pytest.warns(UserWarning, match="discarding batch file") as warned:
        result = run_batched(again, 8, store=store, batch_size=4, progress=False)
    assert again.calls == [range(0, 4)] and not stray.exists()
    assert any("not in the manifest" in str(w.message) for w in warned)
    assert np.array_equal(result["x"], expected["x"])


def test_a_killed_worker_never_makes_failed_points(tmp_path):
    """An infrastructure failure stops the run with the store kept; a re-run completes it."""
    import functools

    from tetherdeploy.errors import EXIT_INFRASTRUCTURE, exit_code_of

    store = ResultStore(tmp_path / "out.nc", fingerprint("killed"))
    with ProcessExecutor(workers=2) as executor, pytest.raises(BatchFailedError) as info:
        run_batched(functools.partial(kills_worker, str(tmp_path), True), 24,
                    executor=executor, store=store, batch_size=4, progress=False,
                    on_batch_error="fill", failed_status=5)
    assert exit_code_of(info.value) == EXIT_INFRASTRUCTURE
    assert "worker process died" in str(info.value) and "\n" not in str(info.value)
    assert len(saved_batches(store.directory)) == 5  # everything else is kept
    with ProcessExecutor(workers=2) as executor:
        result = run_batched(functools.partial(kills_worker, str(tmp_path), False),  # killed-12
                             24, executor=executor, store=store, batch_size=4,
                             progress=False, on_batch_error="fill")
    assert result["item"].tolist() == list(range(24))
    assert result["status"].tolist() == [0] * 24


def test_a_full_disk_on_the_final_write_is_one_line_and_keeps_the_store(tmp_path):
    import errno

    from tetherdeploy.errors import StoreError

    store = ResultStore(tmp_path / "out.nc", fingerprint("full"))
    run_batched(Counted(), 8, store=store, batch_size=4, progress=False)

    def full(path):
        Path(path).write_bytes(b"half a netCDF file")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(StoreError, match="the disk is full; the results are kept") as info:
        store.finalize(full)
    assert "\n" not in str(info.value) and info.value.exit_code == 3
    assert not (tmp_path / "out.nc").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc.partial"]
    assert not list(store.directory.glob("*.writing"))
    with pytest.raises(StoreError, match="needs about 1.0 TB"):
        store.finalize(lambda path: Path(path).write_text("x"), expected_bytes=10**12)
    # Space freed: run again, nothing is computed, and the file is written.
    again = Counted()
    run_batched(again, 8, store=store, batch_size=4, progress=False)
    store.finalize(lambda path: Path(path).write_text("final"), expected_bytes=10)
    assert again.calls == [] and (tmp_path / "out.nc").read_text() == "final"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


def test_a_full_disk_while_saving_a_batch_is_a_store_error(tmp_path, monkeypatch):
    import errno

    from tetherdeploy.errors import StoreError

    store = ResultStore(tmp_path / "out.nc", fingerprint("full batch"))

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    with pytest.raises(StoreError, match=r"cannot save items 0..3 .*the disk is full"):
        run_batched(Counted(), 8, store=store, batch_size=4, progress=False)
    assert not [p for p in store.directory.iterdir() if p.name.endswith(".tmp")]


def test_no_stray_writing_files_after_a_kill(tmp_path):
    store = ResultStore(tmp_path / "out.nc", fingerprint("kill while writing"))
    run_batched(Counted(), 4, store=store, progress=False)
    store.close()
    # What runs killed while writing the final file leave: this format, and the former.
    (store.directory / "final.writing").write_text("half")
    legacy = tmp_path / ".out.nc.999999999.writing"
    legacy.write_text("half")
    run_batched(Counted(), 4, store=store, progress=False)
    assert not (store.directory / "final.writing").exists() and not legacy.exists()
    store.finalize(lambda path: Path(path).write_text("final"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


def test_unwritable_outputs_are_refused_before_any_work(tmp_path):
    from tetherdeploy.errors import StoreError

    (tmp_path / "dir.nc").mkdir()
    fn = Counted()
    with pytest.raises(StoreError, match="is a directory"):
        run_batched(fn, 4, store=ResultStore(tmp_path / "dir.nc", "f"), progress=False)
    with pytest.raises(StoreError, match="does not exist"):
        run_batched(fn, 4, store=ResultStore(tmp_path / "no" / "x.nc", "f"), progress=False)
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(StoreError, match="permission denied"):
            run_batched(fn, 4, store=ResultStore(locked / "x.nc", "f"), progress=False)
    assert fn.calls == []


def test_progress_only_when_asked_and_from_the_start(capsys):
    def quick(items):
        return {"i": np.asarray(items)}

    run_batched(quick, 4, batch_size=1, desc="default")  # the library prints nothing
    run_batched(quick, 4, batch_size=1, desc="silent", progress=False)
    assert capsys.readouterr().err == ""
    run_batched(quick, 4, batch_size=1, desc="sweep", progress=True)  # the CLI's lines
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("sweep: 0/4 items (0 %)")
    assert lines[-1].startswith("sweep: 4/4 items (100 %)") and len(lines) == 5


@dataclasses.dataclass(frozen=True)
class Params:
    turns: float
    model: str


def test_fingerprint_tells_values_apart():
    base = fingerprint(Params(60.0, "rigid"), np.arange(3.0), {"a": 1, "b": [1, 2]})
    assert base == fingerprint(Params(60.0, "rigid"), np.arange(3.0), {"b": [1, 2], "a": 1})
    for other in [
        fingerprint(Params(60.0 + 1e-12, "rigid"), np.arange(3.0), {"a": 1, "b": [1, 2]}),
        fingerprint(Params(60.0, "elastic"), np.arange(3.0), {"a": 1, "b": [1, 2]}),
        fingerprint(Params(60.0, "rigid"), np.arange(3), {"a": 1, "b": [1, 2]}),
        fingerprint(Params(60.0, "rigid"), np.arange(3.0), {"a": 1.0, "b": [1, 2]}),
    ]:
        assert other != base
    with pytest.raises(TypeError, match="cannot fingerprint a object"):
        fingerprint(object())
    assert fingerprint(1) != fingerprint(1.0) != fingerprint(True)
    assert fingerprint(0.0) != fingerprint(-0.0)
    assert fingerprint([1, 2]) != fingerprint((1, 2))
    assert len(base) == 32 and int(base, 16) >= 0


def test_fingerprint_is_the_same_in_another_process():
    code = (
        "import numpy as np, dataclasses;"
        "from tetherdeploy.result_store import fingerprint;"
        "from tetherdeploy.scenario import Scenario;"
        "from tetherdeploy.errors import Status;"
        "print(fingerprint('sweep', Scenario.default(), Scenario.default().to_dict(),"
        " np.linspace(45, 90, 46), Status.OK, None, True, {'b': [1, 2.5], 'a': 'x'}))"
    )
    from tetherdeploy.errors import Status
    from tetherdeploy.scenario import Scenario

    here = fingerprint("sweep", Scenario.default(), Scenario.default().to_dict(),
                       np.linspace(45, 90, 46), Status.OK, None, True,
                       {"a": "x", "b": [1, 2.5]})
    there = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout.strip()
    assert here == there


def test_serial_executor_and_default_give_the_same(tmp_path):
    a = run_batched(Counted(), 9, executor=SerialExecutor(), progress=False)
    b = run_batched(Counted(), 9, progress=False)
    assert all(np.array_equal(a[k], b[k]) for k in a)


# --- crafted or damaged stores, links --------------------------------------------------
def _batch_arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _vouch(store: ResultStore, path: Path) -> None:
    """Record `path`'s checksum in the manifest (and its journal), as a tamperer would."""
    import hashlib
    import json

    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    manifest_path = store.directory / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["batches"][path.name] = digest
    manifest_path.write_text(json.dumps(manifest))
    with open(store.directory / "manifest.journal", "a") as f:
        f.write(f"{path.name} {digest}\n")


def _stored_study(tmp_path: Path, name: str, n: int = 12) -> tuple[ResultStore, dict]:
    store = ResultStore(tmp_path / f"{name}.nc", fingerprint(name))
    expected = run_batched(Counted(), n, store=store, batch_size=4, progress=False)
    store.close()
    return store, expected


class _Plants:
    """Unpickling this runs code: it creates the file `marker`."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def test_a_batch_holding_a_pickle_is_discarded_unread(tmp_path):
    store, expected = _stored_study(tmp_path, "pickle")
    batch = store.directory / "items-000000004-000000008.npz"
    arrays = _batch_arrays(batch)
    marker = tmp_path / "code-ran"
    arrays["a0"] = np.array([_Plants(str(marker))] * 4, dtype=object)
    np.savez(batch, **arrays)
    _vouch(store, batch)
    again = Counted()
    with pytest.warns(UserWarning, match="pickled objects"):
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert again.calls == [range(4, 8)] and not marker.exists()
    assert np.array_equal(result["x"], expected["x"])


@pytest.mark.parametrize("name", ["items-000000100-000000104.npz",
                                  "items-000000010-000000014.npz",
                                  "items-000000005-000000005.npz"])
def test_a_batch_naming_items_beyond_the_run_is_discarded(tmp_path, name):
    store, expected = _stored_study(tmp_path, "beyond")
    crafted = store.directory / name
    crafted.write_bytes((store.directory / "items-000000000-000000004.npz").read_bytes())
    _vouch(store, crafted)
    again = Counted()
    with pytest.warns(UserWarning, match="outside the study's 12 items|not those of its"):
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert again.calls == [] and not crafted.exists()
    assert all(np.array_equal(result[k], expected[k]) for k in expected)


def test_a_batch_of_nan_that_says_ok_is_recomputed_and_a_failed_one_kept(tmp_path):
    store, expected = _stored_study(tmp_path, "nan")
    batch = store.directory / "items-000000004-000000008.npz"
    arrays = _batch_arrays(batch)
    for i in range(len(arrays["names"])):
        if arrays[f"a{i}"].dtype.kind == "f":
            arrays[f"a{i}"] = np.full_like(arrays[f"a{i}"], np.nan)
    np.savez(batch, **arrays)
    _vouch(store, batch)
    again = Counted()
    with pytest.warns(UserWarning, match="says OK .status 0. and holds only NaN"):
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert again.calls == [range(4, 8)]
    assert np.array_equal(result["x"], expected["x"])

    # NaN of items that failed (their status says so) is a result: kept on resume.
    def failing(items):
        return {"x": np.full(len(items), np.nan), "status": np.full(len(items), 4)}

    other = ResultStore(tmp_path / "failed.nc", fingerprint("failed points"))
    run_batched(failing, 8, store=other, batch_size=4, progress=False)
    other.close()
    calls = []
    kept = run_batched(lambda items: calls.append(items) or failing(items), 8, store=other,
                       batch_size=4, progress=False)
    assert calls == [] and kept["status"].tolist() == [4] * 8


def test_an_overlapping_or_renamed_copy_is_discarded(tmp_path):
    store, expected = _stored_study(tmp_path, "overlap")
    # A copy of batch 4..7 renamed as 0..3, its checksum recorded: the items it names
    # inside are not its name's.
    source = store.directory / "items-000000004-000000008.npz"
    renamed = store.directory / "items-000000000-000000004.npz"
    renamed.write_bytes(source.read_bytes())
    _vouch(store, renamed)
    # And a self-consistent batch of items 2..5 over batches 0..3 and 4..7 (which of
    # them holds the true items 2..5 cannot be told: all go).
    arrays = _batch_arrays(store.directory / "items-000000008-000000012.npz")
    arrays["items"] = np.array([2, 6, 12], dtype=np.int64)
    overlapping = store.directory / "items-000000002-000000006.npz"
    np.savez(overlapping, **arrays)
    _vouch(store, overlapping)
    again = Counted()
    with pytest.warns(UserWarning) as warned:
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    messages = " ".join(str(w.message) for w in warned)
    assert "not those of its name" in messages and "overlap another batch" in messages
    assert again.calls == [range(0, 4), range(4, 8)] and not overlapping.exists()
    assert all(np.array_equal(result[k], expected[k]) for k in expected)


def test_a_batch_of_other_types_is_discarded(tmp_path):
    store, expected = _stored_study(tmp_path, "types")
    batch = store.directory / "items-000000004-000000008.npz"
    arrays = _batch_arrays(batch)
    arrays["a0"] = arrays["a0"].astype(np.float32)  # "x"
    np.savez(batch, **arrays)
    _vouch(store, batch)
    again = Counted()
    with pytest.warns(UserWarning, match="'x' is <f4"):
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert again.calls == [range(4, 8)] and result["x"].dtype == np.float64
    assert np.array_equal(result["x"], expected["x"])


@pytest.mark.parametrize("damage", ["garbage", "deleted", "empty", "a list", "foreign",
                                    "bad batches", "deep"])
def test_a_lost_manifest_is_rebuilt_from_the_batches(tmp_path, damage):
    store, expected = _stored_study(tmp_path, "manifest")
    manifest = store.directory / "manifest.json"
    if damage == "deleted":
        manifest.unlink()
    else:
        manifest.write_text({"garbage": "{\x00not json", "empty": "",
                              "a list": "[1, 2]", "foreign": '{"format": "x"}',
                              "bad batches": '{"format": "tetherdeploy-partial", '
                                             '"batches": [1]}',
                              "deep": "[" * 100_000}[damage])
    again = Counted()
    with pytest.warns(UserWarning, match="missing or unreadable: rebuilt from the 3 batch"):
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert again.calls == []
    assert all(np.array_equal(result[k], expected[k]) for k in expected)
    store.close()
    third = Counted()  # and the rebuilt manifest is trusted next time, silently
    import warnings as _warnings

    with _warnings.catch_warnings():
        _warnings.simplefilter("error")
        run_batched(third, 12, store=store, batch_size=4, progress=False)
    assert third.calls == []


def test_a_lost_manifest_with_another_studys_batches_says_restart(tmp_path):
    store, _ = _stored_study(tmp_path, "mine")
    (store.directory / "manifest.json").unlink()
    other = ResultStore(store.output, fingerprint("another"))
    with pytest.raises(FingerprintMismatchError,
                       match="none of its 3 batch files is of this study: run with "
                             "restart=True, which discards them"):
        run_batched(Counted(), 12, store=other, batch_size=4, progress=False)
    again = Counted()
    run_batched(again, 12, store=ResultStore(store.output, fingerprint("another"),
                                             restart=True), batch_size=4, progress=False)
    assert len(again.calls) == 3


def test_restart_with_the_partial_folder_a_link_deletes_nothing_outside(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for name in ("thesis.tex", "manifest.json", "items-000000000-000000004.npz", "lock"):
        (elsewhere / name).write_text(f"keep {name}")
    out = tmp_path / "run" / "study.nc"
    out.parent.mkdir()
    partial = out.with_name("study.nc.partial")
    partial.symlink_to(elsewhere, target_is_directory=True)
    from tetherdeploy.errors import StoreError

    with pytest.raises(StoreError, match="is a symbolic link.*restart=True, which removes "
                                         "the link"):
        run_batched(Counted(), 8, store=ResultStore(out, "f"), progress=False)
    store = ResultStore(out, "f", restart=True)
    run_batched(Counted(), 8, store=store, batch_size=4, progress=False)
    assert not partial.is_symlink() and partial.is_dir()
    store.finalize(lambda path: Path(path).write_text("final"))
    assert out.read_text() == "final" and not partial.exists()
    for name in ("thesis.tex", "manifest.json", "items-000000000-000000004.npz", "lock"):
        assert (elsewhere / name).read_text() == f"keep {name}"


def test_links_planted_in_the_partial_folder_are_never_followed(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    victims = {name: outside / name for name in ("lock", "journal", "batch", "final")}
    for name, path in victims.items():
        path.write_text(f"keep {name}")
    store, expected = _stored_study(tmp_path, "planted")
    run_batched(Counted(), 12, store=store, batch_size=4, progress=False)  # folds the journal
    store.close()
    d = store.directory
    (d / "lock").unlink()
    (d / "lock").symlink_to(victims["lock"])
    (d / "manifest.journal").symlink_to(victims["journal"])
    (d / "items-000000004-000000008.npz").unlink()
    (d / "items-000000004-000000008.npz").symlink_to(victims["batch"])
    store.output.symlink_to(victims["final"])
    again = Counted()
    with pytest.warns(UserWarning, match="not a regular file"):
        result = run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert again.calls == [range(4, 8)]
    assert all(np.array_equal(result[k], expected[k]) for k in expected)
    store.finalize(lambda path: Path(path).write_text("final"))
    assert not store.output.is_symlink() and store.output.read_text() == "final"
    for name, path in victims.items():
        assert path.read_text() == f"keep {name}", name


def test_restart_and_finalize_delete_only_the_stores_files(tmp_path):
    store, _ = _stored_study(tmp_path, "foreign")
    notes = store.directory / "my-notes.txt"
    notes.write_text("keep")
    store = ResultStore(store.output, fingerprint("foreign"), restart=True)
    again = Counted()
    run_batched(again, 12, store=store, batch_size=4, progress=False)
    assert len(again.calls) == 3 and notes.read_text() == "keep"
    with pytest.warns(UserWarning, match="holds files this tool did not write"):
        store.finalize(lambda path: Path(path).write_text("final"))
    assert sorted(p.name for p in store.directory.iterdir()) == ["my-notes.txt"]
