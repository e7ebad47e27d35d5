"""Streamed sweep files: written batch by batch, equal to the gathered dataset exactly."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import xarray as xr

from tetherdeploy import Scenario
from tetherdeploy import sweeps as sweeps_module
from tetherdeploy.executors import ProcessExecutor, SerialExecutor
from tetherdeploy.result_store import ResultStore, StoredResults, fingerprint, run_batched
from tetherdeploy.sweeps import _slabs, open_sweep, sweep, write_netcdf

BASE = Scenario.default()
# Three keys, a batch size that cuts rows: the batches are not boxes of the grid.
GRID = {"deployment.turns": "50:80:5", "deployment.duration": "40,60",
        "tether.end_mass": "9,10,11"}


def _h5_layout(path) -> dict:
    """Return every HDF5 dataset's dtype, shape, fill value and attributes (not refs)."""
    layout = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            attrs = {k: np.asarray(v).tolist() for k, v in obj.attrs.items()
                     if k not in ("DIMENSION_LIST", "REFERENCE_LIST")}
            fill = obj.fillvalue
            fill = "nan" if isinstance(fill, float) and np.isnan(fill) else fill
            layout[name] = (str(obj.dtype), obj.shape, fill, repr(attrs))

    with h5py.File(path, "r") as f:
        f.visititems(visit)
        layout["/"] = repr({k: np.asarray(v).tolist() for k, v in f.attrs.items()
                            if k != "_NCProperties"})
    return layout


def _gathered_file(tmp_path, name: str, **kwargs):
    """Return the in-memory sweep and the file the former, gathering path wrote of it."""
    ds = sweep(BASE, GRID, progress=False, **kwargs)
    path = tmp_path / name
    write_netcdf(ds, path)
    return ds, path


def _assert_same_file(streamed, gathered_ds, gathered_path):
    back = open_sweep(streamed)
    gathered = open_sweep(gathered_path)  # once: each opening reads every variable
    xr.testing.assert_identical(back, gathered_ds)
    xr.testing.assert_identical(back, gathered)
    for name in back.variables:
        assert back[name].dtype == gathered[name].dtype, name
    assert _h5_layout(streamed) == _h5_layout(gathered_path)


@pytest.mark.parametrize("programs", [False, True])
def test_streamed_file_equals_the_gathered_dataset_serial(tmp_path, programs):
    ref, ref_path = _gathered_file(tmp_path, "ref.nc", programs=programs, time_samples=5,
                                   executor=SerialExecutor())
    out = tmp_path / "s.nc"
    ds = sweep(BASE, GRID, programs=programs, time_samples=5, executor=SerialExecutor(),
               batch_size=7, out=out, progress=False)
    xr.testing.assert_identical(ds, ref)  # the returned dataset reads the file
    _assert_same_file(out, ref, ref_path)
    assert not (tmp_path / "s.nc.partial").exists()


@pytest.mark.slow
@pytest.mark.parametrize("programs", [False, True])
def test_streamed_file_equals_the_gathered_dataset_two_processes(tmp_path, programs):
    ref, ref_path = _gathered_file(tmp_path, "ref.nc", programs=programs, time_samples=5,
                                   executor=SerialExecutor())
    out = tmp_path / "p.nc"
    with ProcessExecutor(2) as ex:
        sweep(BASE, GRID, programs=programs, time_samples=5, executor=ex, batch_size=4,
              out=out, progress=False)
    _assert_same_file(out, ref, ref_path)


@pytest.mark.parametrize("programs", [False, True])
def test_streamed_file_after_a_resume_equals_the_gathered_dataset(tmp_path, monkeypatch,
                                                                 programs):
    ref, ref_path = _gathered_file(tmp_path, "ref.nc", programs=programs, time_samples=5)
    original = sweeps_module.evaluate_points
    calls = []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(sweeps_module, "evaluate_points", interrupted)
    out = tmp_path / "r.nc"
    with pytest.raises(KeyboardInterrupt):
        sweep(BASE, GRID, programs=programs, time_samples=5, executor=SerialExecutor(),
              batch_size=5, out=out, progress=False)
    assert len(list((tmp_path / "r.nc.partial").glob("items-*.npz"))) == 3
    monkeypatch.setattr(sweeps_module, "evaluate_points", original)
    sweep(BASE, GRID, programs=programs, time_samples=5, executor=SerialExecutor(),
          batch_size=8, out=out, progress=False)
    _assert_same_file(out, ref, ref_path)


def test_the_returned_dataset_can_be_written_over_its_own_file(tmp_path):
    out = tmp_path / "s.nc"
    ds = sweep(BASE, {"deployment.turns": [60, 70]}, programs=False, out=out, progress=False)
    ds.attrs["note"] = "rewritten"
    write_netcdf(ds, out)
    assert open_sweep(out).attrs["note"] == "rewritten"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.nc"]


@pytest.mark.parametrize("shape", [(7,), (3, 4), (2, 3, 4), (1, 5, 1, 3)])
def test_slabs_tile_any_flat_range(shape):
    n = int(np.prod(shape))
    flat = np.arange(n)
    for lo in range(n):
        for hi in range(lo + 1, n + 1):
            target = np.full(shape, -1)
            boxes = _slabs(lo, hi, shape)
            assert len(boxes) <= 2 * len(shape) - 1
            for a, b, index in boxes:
                box = tuple(s.stop - s.start for s in index)
                target[index] = flat[a:b].reshape(box)
            assert np.array_equal(target.ravel()[lo:hi], flat[lo:hi])
            assert (np.delete(target.ravel(), np.arange(lo, hi)) == -1).all()


def _strings(items):
    i = np.asarray(items)
    if 5 in items:
        raise ZeroDivisionError("batch of item 5")
    return {"x": i * 0.5, "reason": np.array(["é" * (k % 4) for k in i], dtype=str),
            "status": (i % 3).astype(np.int32)}


def test_stored_results_stream_what_gather_returns(tmp_path):
    store = ResultStore(tmp_path / "o.nc", fingerprint("stream", 1))
    results = run_batched(_strings, 20, store=store, batch_size=3, progress=False,
                          on_batch_error="fill", failed_status=5, gather=False)
    assert isinstance(results, StoredResults) and len(results) == 7
    parts = list(results)
    assert [items for items, _ in parts] == [range(i, min(i + 3, 20)) for i in range(0, 20, 3)]
    streamed = {k: np.concatenate([a[k] for _, a in parts]) for k in parts[0][1]}
    store.close()
    gathered = run_batched(_strings, 20, batch_size=3, progress=False,
                           on_batch_error="fill", failed_status=5)
    assert list(streamed) == list(gathered)
    for k in gathered:
        assert np.array_equal(streamed[k], gathered[k], equal_nan=k == "x"), k
    assert streamed["status"][3:6].tolist() == [5, 5, 5]
    assert "batch of item 5" in streamed["reason"][4]
    with pytest.raises(ValueError, match="needs a store"):
        run_batched(_strings, 3, gather=False, progress=False)
