"""Sweeps: grids, equality with point-by-point design, executors, resumption, failures."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from tetherdeploy import SUMMARY_UNITS, Scenario, ScenarioError, Status, design
from tetherdeploy import sweeps as sweeps_module
from tetherdeploy.core.deployment_law import PROGRAM_UNITS
from tetherdeploy.executors import DaskExecutor, ProcessExecutor, SerialExecutor
from tetherdeploy.sweeps import open_sweep, parse_param, parse_values, sweep

BASE = Scenario.default()
SRC = str(Path(__file__).resolve().parents[1] / "src")


# --- grids -------------------------------------------------------------------------
@pytest.mark.parametrize("spec,expected", [
    ("45:90:46", np.linspace(45, 90, 46)),
    ("log:1:100:3", [1.0, 10.0, 100.0]),
    ("60, 70,80", [60.0, 70.0, 80.0]),
    ("70", [70.0]),
    ("70:70:1", [70.0]),
    ([50, 60], [50.0, 60.0]),
])
def test_grid_specs(spec, expected):
    assert np.allclose(parse_values("deployment.turns", spec), expected, rtol=1e-15)


@pytest.mark.parametrize("text,needle", [
    ("deployment.turns=45:90", "malformed range"),
    ("deployment.turns=45:90:x", "N = 'x'"),
    ("deployment.turns=45:90:0", "N = '0'"),
    ("deployment.turns=45:90:1", "needs A = B"),
    ("deployment.turns=log:0:5:3", "A > 0 and B > 0"),
    ("deployment.turns=a,b", "not a list of numbers"),
    ("deployment.turns=1,1", "repeat"),
    ("deployment.duration=0:80:11", "deployment.duration = 0.0 is not allowed"),
    ("deployment.nope=1:2:3", "valid keys are"),
    ("control.mode=1,2", "cannot be swept"),
    ("deployment.turns", "SECTION.KEY=SPEC"),
])
def test_bad_grids_are_scenario_errors(text, needle):
    with pytest.raises(ScenarioError, match=None) as info:
        key, values = parse_param(text)
        sweep(BASE, {key: values}, progress=False)
    assert needle in str(info.value) and "\n" not in str(info.value)
    assert "--" not in str(info.value)  # the library names parameters, the CLI its flags


# --- equality with design() ----------------------------------------------------------
def test_sweep_equals_point_by_point_design():
    grid = {"deployment.turns": [55.0, 62.5, 70.0, 80.0], "deployment.duration": [45.0, 50.0]}
    ds = sweep(BASE, grid, progress=False, batch_size=3)
    assert ds["final_length"].dims == ("deployment.turns", "deployment.duration")
    assert ds["length"].dims == ("deployment.turns", "deployment.duration", "tau")
    stride = (ds.attrs["samples"] - 1) // (ds.sizes["tau"] - 1)
    for n in grid["deployment.turns"]:
        for T in grid["deployment.duration"]:
            point = {"deployment.turns": n, "deployment.duration": T}
            d = design(BASE.with_overrides(point), samples=ds.attrs["samples"])
            p = ds.sel(point)
            # design() takes the NumPy route, a sweep the compiled kernel: the same
            # numbers to their rounding, a few 1e-15 of each scale (test_law_kernel.py)
            for k in SUMMARY_UNITS:
                assert float(p[k]) == pytest.approx(d.scalars[k], rel=1e-13, abs=1e-12), k
            assert np.array_equal(p["pitch_coefficients"].values, d.coefficients)
            assert bool(p["feasible"]) == d.feasible
            assert str(p["violations"].values).splitlines() == d.violations
            for k in PROGRAM_UNITS:
                ref = d.programs[k]
                np.testing.assert_allclose(p[k].values, ref[::stride], rtol=0,
                                           atol=1e-12 * np.max(np.abs(ref)), err_msg=k)
            assert np.array_equal(p["time"].values, d.t[::stride])
            assert int(p["status"]) == (Status.OK if d.feasible else Status.INFEASIBLE)


def test_one_duration_uses_time_in_seconds_and_all_samples():
    ds = sweep(BASE, {"deployment.turns": [60, 70]}, time_samples=None, progress=False)
    assert ds["length"].dims == ("deployment.turns", "time")
    assert ds["time"].attrs["units"] == "s" and ds.sizes["time"] == 2001
    assert ds["time"].values[-1] == BASE.deployment.duration
    d = design(BASE.with_overrides({"deployment.turns": 60}))
    np.testing.assert_allclose(ds["tension"].sel({"deployment.turns": 60}).values, d.tension,
                               rtol=0, atol=1e-13 * np.max(d.tension))  # kernel vs NumPy
    assert ds["final_length"].attrs["units"] == "m"
    assert ds["deployment.turns"].attrs["units"] == "1"


# --- failures ------------------------------------------------------------------------
def test_failing_points_carry_status_and_reason():
    ds = sweep(BASE, {"deployment.turns": [10.0, 70.0]}, progress=False)
    bad, good = ds.sel({"deployment.turns": 10.0}), ds.sel({"deployment.turns": 70.0})
    assert int(bad["status"]) == Status.SINGULAR and "singular" in str(bad["reason"].values)
    assert "deployment.turns = 10" in str(bad["reason"].values)
    assert np.isnan(float(bad["final_length"])) and not bool(bad["feasible"])
    assert str(bad["binding"].values) == "singular"
    assert int(good["status"]) == Status.OK and str(good["reason"].values) == ""
    # values valid alone but not together: limits.max_tension below limits.min_tension
    ds = sweep(BASE, {"limits.min_tension": [0.0, 100.0], "limits.max_tension": [50.0, 1e4]},
               progress=False, programs=False)
    p = ds.sel({"limits.min_tension": 100.0, "limits.max_tension": 50.0})
    assert int(p["status"]) == Status.INVALID and "limits.max_tension" in str(p["reason"].values)
    assert int(ds["status"].sel({"limits.min_tension": 0.0, "limits.max_tension": 1e4})) == 0
    flags = ds["status"].attrs["flag_meanings"].split()
    assert flags[Status.INVALID] == "invalid"


def test_infeasible_points_name_the_violation():
    ds = sweep(BASE, {"deployment.turns": [45.0]}, programs=False, progress=False)
    p = ds.isel({"deployment.turns": 0})
    assert int(p["status"]) == Status.INFEASIBLE and str(p["binding"].values) == "retrieval"
    assert "retrieve" in str(p["reason"].values) and float(p["margin"]) < 0


# --- executors -----------------------------------------------------------------------
GRID = {"deployment.turns": "50:80:7", "deployment.duration": "40:60:3"}


def test_netcdf_round_trip(tmp_path):
    ds = sweep(BASE, GRID, out=tmp_path / "s.nc", progress=False)
    back = open_sweep(tmp_path / "s.nc")
    xr.testing.assert_identical(back, ds)
    assert back["feasible"].dtype == bool and not (tmp_path / "s.nc.partial").exists()


@pytest.mark.slow
def test_serial_processes_and_dask_give_identical_datasets(tmp_path):
    ref = sweep(BASE, GRID, executor=SerialExecutor(), progress=False)
    with ProcessExecutor(2) as ex:
        procs = sweep(BASE, GRID, executor=ex, batch_size=2, progress=False)
    with DaskExecutor(workers=2) as ex:
        dask = sweep(BASE, GRID, executor=ex, batch_size=5, out=tmp_path / "d.nc",
                     progress=False)
    xr.testing.assert_identical(procs, ref)
    xr.testing.assert_identical(dask, ref)
    xr.testing.assert_identical(open_sweep(tmp_path / "d.nc"), ref)


# --- resumption ----------------------------------------------------------------------
KILLABLE = textwrap.dedent("""
    import sys
    sys.path.insert(0, {src!r})
    from tetherdeploy import Scenario
    from tetherdeploy.executors import SerialExecutor
    from tetherdeploy.sweeps import sweep
    sweep(Scenario.default(), {grid!r}, out={out!r}, executor=SerialExecutor(),
          batch_size=2, progress=False)
""")
BIG = {"deployment.turns": "50:80:40", "deployment.duration": "45:55:6"}


def _wait_for_batches(partial: Path, proc, least: int, timeout: float = 60.0) -> int:
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        done = len(list(partial.glob("items-*.npz"))) if partial.exists() else 0
        if done >= least or proc.poll() is not None:
            return done
        time.sleep(0.005)
    raise AssertionError("the sweep wrote no batch in time")


def test_killed_sweep_resumes_to_the_identical_dataset(tmp_path, monkeypatch):
    out = tmp_path / "big.nc"
    partial = tmp_path / "big.nc.partial"
    proc = subprocess.Popen([sys.executable, "-c", KILLABLE.format(src=SRC, grid=BIG,
                                                                   out=str(out))])
    try:
        _wait_for_batches(partial, proc, least=5)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert not out.exists(), "the sweep ended before it could be killed"
    done = {p.name for p in partial.glob("items-*.npz")}
    n_done = sum(int(n.split("-")[2][:9]) - int(n.split("-")[1]) for n in done)
    assert 0 < n_done < 240
    computed: list[int] = []
    original = sweeps_module.evaluate_points

    def counting(*args):
        computed.extend(args[-1])
        return original(*args)

    monkeypatch.setattr(sweeps_module, "evaluate_points", counting)
    resumed = sweep(BASE, BIG, out=out, executor=SerialExecutor(), batch_size=7,
                    progress=False)
    # A kill between a batch file's write and its journal line leaves that one batch
    # (2 items, the killed run's batch size) unrecorded: it is computed again, never more.
    assert 240 - n_done <= len(computed) <= 240 - n_done + 2
    assert len(set(computed)) == len(computed)
    monkeypatch.setattr(sweeps_module, "evaluate_points", original)
    straight = sweep(BASE, BIG, progress=False)
    xr.testing.assert_identical(resumed, straight)
    xr.testing.assert_identical(open_sweep(out), straight)


def test_ctrl_c_keeps_finished_batches_and_says_how_to_resume(tmp_path, monkeypatch, capsys):
    from tetherdeploy.cli import main

    original = sweeps_module.evaluate_points
    calls = []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(sweeps_module, "evaluate_points", interrupted)
    out = tmp_path / "s.nc"
    argv = ["sweep", "--param", "deployment.turns=50:80:7", "--out", str(out), "--serial",
            "--batch-size", "2", "--quiet"]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert "Run the same command again to resume" in err and len(err.strip().splitlines()) == 1
    assert len(list((tmp_path / "s.nc.partial").glob("items-*.npz"))) == 2
    monkeypatch.setattr(sweeps_module, "evaluate_points", original)
    assert main(argv) == 0
    xr.testing.assert_identical(open_sweep(out), sweep(BASE, {"deployment.turns": "50:80:7"},
                                                       progress=False))


def test_other_study_in_the_way_is_refused_then_restarted(tmp_path, capsys):
    from tetherdeploy.cli import main

    out = tmp_path / "s.nc"
    partial = tmp_path / "s.nc.partial"
    partial.mkdir()
    (partial / "manifest.json").write_text('{"format": "tetherdeploy-partial", "version": 1,'
                                           ' "fingerprint": "other", "n_items": 3}')
    argv = ["sweep", "--param", "deployment.turns=60,70", "--out", str(out), "--serial"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    # The library says restart=True; the CLI is to map it back to its flag --restart.
    assert "restart" in err and len(err.strip().splitlines()) == 1
    assert main(argv + ["--restart"]) == 0 and out.exists()


# --- command line --------------------------------------------------------------------
def test_cli_sweep_writes_netcdf_and_reports(tmp_path, capsys):
    from tetherdeploy.cli import main

    out = tmp_path / "t.nc"
    code = main(["sweep", "--param", "deployment.turns=45:90:10", "--param",
                 "deployment.duration=40,50", "--out", str(out), "--serial", "--quiet"])
    text = capsys.readouterr().out
    assert code == 0 and out.exists() and "20 points" in text and "feasible" in text
    ds = open_sweep(out)
    assert set(ds.dims) >= {"deployment.turns", "deployment.duration", "tau"}


@pytest.mark.parametrize("argv,needle", [
    (["--param", "deployment.turns=45:90"], "malformed range"),
    (["--param", "deployment.turns=1:2:3", "--param", "deployment.turns=4:5:2"], "twice"),
    (["--param", "deployment.turns=60,70", "--workers", "0"], "--workers 0"),
])
def test_cli_sweep_bad_input_exit_2(tmp_path, capsys, argv, needle):
    from tetherdeploy.cli import main

    code = main(["sweep", *argv, "--out", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_cli_all_infeasible_exit_1(tmp_path, capsys):
    from tetherdeploy.cli import main

    code = main(["sweep", "--param", "deployment.turns=45,90", "--out",
                 str(tmp_path / "x.nc"), "--serial", "--quiet"])
    assert code == 1


def test_no_stray_partial_files_after_success(tmp_path):
    sweep(BASE, {"deployment.turns": [60, 70]}, out=tmp_path / "a.nc", progress=False)
    assert sorted(os.listdir(tmp_path)) == ["a.nc"]


# --- simulation ----------------------------------------------------------------------
def test_sweep_with_simulation_stores_the_simulate_json_keys():
    from tetherdeploy import SIMULATION_SUMMARY_UNITS
    from tetherdeploy.sweeps import simulation_names

    ds = sweep(BASE, {"deployment.turns": [10.0, 70.0]}, simulate="rigid", programs=False,
               progress=False)
    names = simulation_names("rigid")
    for key, unit in SIMULATION_SUMMARY_UNITS.items():
        assert ds[names[key]].attrs["units"] == unit
    assert names["min_tension"] == "sim_min_tension" and names["tension_ripple"] == "tension_ripple"
    good = ds.sel({"deployment.turns": 70.0})
    assert bool(good["follows_design"]) and int(good["status"]) == Status.OK
    assert abs(float(good["final_length_mean"]) - float(good["final_length"])) < 1e-6  # m
    bad = ds.sel({"deployment.turns": 10.0})
    assert np.isnan(float(bad["spin_rate_ripple"])) and int(bad["status"]) == Status.SINGULAR


def test_failed_simulation_is_a_point_status(monkeypatch):
    import importlib

    simulate_module = importlib.import_module("tetherdeploy.simulation")

    def broken(*args, **kwargs):
        raise RuntimeError("step size underflow")

    monkeypatch.setattr(simulate_module, "simulate", broken)
    ds = sweep(BASE, {"deployment.turns": [70.0]}, simulate="rigid", programs=False,
               progress=False, executor=SerialExecutor())
    p = ds.isel({"deployment.turns": 0})
    assert int(p["status"]) == Status.INTEGRATION_FAILED
    assert "step size underflow" in str(p["reason"].values)
    assert float(p["final_length"]) > 15  # the design itself is kept


def test_unknown_model_is_refused():
    with pytest.raises(ScenarioError, match="model 'nope'.*rigid, elastic, cartesian"):
        sweep(BASE, {"deployment.turns": [70.0]}, simulate="nope", progress=False)
    with pytest.raises(ScenarioError, match="grid is empty"):
        sweep(BASE, {}, progress=False)


def test_sweep_flies_a_cable_with_mass_in_the_bead_chain():
    """Each point of a cable with mass: its own law, flown in the bead chain (3 segments:
    the chain's lumping keeps the miss within the tolerance of the summary)."""
    from tetherdeploy import simulate

    heavy = BASE.with_overrides({"tether.linear_density": 0.05, "tether.segments": 3})
    ds = sweep(heavy, {"deployment.turns": [68.0, 70.0]}, simulate="beads", programs=False,
               progress=False, executor=SerialExecutor())
    assert np.all(ds["status"].values == Status.OK)
    point = ds.sel({"deployment.turns": 70.0})
    ref = simulate(heavy, model="beads").summary()  # the same point, alone
    for key in ("final_length_error", "spin_rate_mean", "final_length_mean",
                "max_transverse_deflection"):  # the model's own key, stored with its unit
        assert float(point[key]) == ref[key], key
    assert point["max_transverse_deflection"].attrs["units"] == "m"
    assert 0 < ref["max_transverse_deflection"] < 1.0
    assert abs(float(point["final_length_error"])) < 1e-3  # LENGTH_TOLERANCE (4.4e-5)
