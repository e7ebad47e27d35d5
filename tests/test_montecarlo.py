"""Monte Carlo studies: exact nominal runs, seeds, workers, resumption, statistics, CLI.

The per-run variables are named as the ``simulate --json`` keys; a study without
dispersions must reproduce :func:`tetherdeploy.simulate` bit for bit.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from tetherdeploy import (
    REFERENCE_SET,
    Scenario,
    Status,
    load_montecarlo,
    monte_carlo,
    simulate,
)
from tetherdeploy.cli import main
from tetherdeploy.errors import ScenarioError
from tetherdeploy.executors import make_executor
from tetherdeploy.montecarlo import RUN_KEYS, comparison_table
from tetherdeploy.plotting.montecarlo import save_figures

BASE = Scenario.default()
REFERENCE = BASE.with_overrides(REFERENCE_SET)


def _same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)  # NaN == NaN here


def test_zero_uncertainty_reproduces_the_nominal_run_exactly():
    with pytest.warns(UserWarning, match="same plant"):
        r = monte_carlo(BASE, 2, seed=0)
    ref = simulate(BASE).summary()
    run = r.loop("open")
    shared = [k for k in RUN_KEYS if k in ref]
    assert len(shared) >= 17
    for k in shared:
        for i in range(2):
            got, want = float(run[k][i]), float(ref[k])
            assert got == want or (math.isnan(got) and math.isnan(want)), k
    assert np.all(r.status == 0)
    assert all(np.all(v == 0) for v in r.errors.values())


def test_same_seed_same_bits_with_one_and_two_workers():
    serial = monte_carlo(REFERENCE, 4, seed=11, compare=True, batch_size=1)
    with make_executor("processes", workers=2) as ex:
        pooled = monte_carlo(REFERENCE, 4, seed=11, compare=True, executor=ex, batch_size=1)
    _same(serial.results, pooled.results)
    _same(serial.errors, pooled.errors)
    other = monte_carlo(REFERENCE, 4, seed=12)
    assert not np.array_equal(other.errors["stiffness"], serial.errors["stiffness"])


@pytest.mark.parametrize("sampling", ["lhs", "sobol"])
def test_quasi_random_sampling_is_deterministic(sampling):
    s = REFERENCE.with_overrides({"uncertainty.sampling": sampling})
    a = monte_carlo(s, 4, seed=3, batch_size=1)
    b = monte_carlo(s, 4, seed=3, batch_size=3)
    _same(a.results, b.results)


def test_an_interrupted_study_resumes(tmp_path):
    out = tmp_path / "mc.nc"
    partial = tmp_path / "mc.nc.partial"
    args = ["--runs", "10", "--seed", "5", "--closed-loop", "--reference", "--serial",
            "--batch-size", "1", "--out", str(out), "--quiet"]
    cmd = [sys.executable, "-m", "tetherdeploy", "montecarlo", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            if partial.exists() and len(list(partial.glob("items-*.npz"))) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the study finished before it could be interrupted"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert not out.exists()
    done = len(list(partial.glob("items-*.npz")))
    assert 2 <= done < 10
    assert main(["montecarlo", *args]) == 0
    assert out.exists() and not partial.exists()
    ds = xr.open_dataset(out, engine="h5netcdf")
    ref = monte_carlo(REFERENCE, 10, seed=5, closed_loop=True)
    for k in RUN_KEYS:
        np.testing.assert_array_equal(ds[k].values, ref.results[k], err_msg=k)
    ds.close()


def test_results_statistics_and_netcdf(tmp_path):
    r = monte_carlo(REFERENCE, 5, seed=2, compare=True, output=tmp_path / "s.nc")
    ds = xr.open_dataset(tmp_path / "s.nc", engine="h5netcdf")
    assert ds.sizes == {"loop": 2, "run": 5}
    assert list(ds["loop"].values) == ["open", "closed"]
    assert ds["final_length_mean"].dims == ("loop", "run")
    assert ds["final_length_mean"].attrs["units"] == "m"
    assert ds["error_stiffness"].dims == ("run",)
    assert ds["error_pitch"].attrs["distribution"] == REFERENCE_SET["uncertainty.pitch"]
    np.testing.assert_array_equal(ds["error_roll"].values, r.errors["roll"])
    ds.close()
    back = load_montecarlo(tmp_path / "s.nc")
    _same(back.results, r.results)
    _same(back.errors, r.errors)
    assert back.scenario == r.scenario and back.modes == r.modes
    stats = r.statistics()
    for mode in ("open", "closed"):
        st = stats[mode]["pitch_error_at_end"]
        x = r.loop(mode)["pitch_error_at_end"]
        assert st["mean"] == pytest.approx(np.mean(x))
        assert st["p1"] <= st["p50"] <= st["p99"]
        assert stats[mode]["failures"]["runs"] == 5
    # Closed loop aligns the tether with 2 pi n; the open loop misses by radians.
    assert r.tail("closed", "pitch_error_at_end", "abs99") < 0.05
    assert r.tail("open", "pitch_error_at_end", "abs99") > 0.5
    table = comparison_table(r, markdown=True)
    assert table.startswith("| metric | statistic | open loop | closed loop | unit |")
    assert "final alignment error" in table
    assert "Monte Carlo: 5 runs" in r.summary_text()


def test_impossible_hardware_is_a_failed_run_not_an_exception():
    s = BASE.with_overrides({"uncertainty.mass_mismatch": "uniform(2.5, 3)"})
    r = monte_carlo(s, 2, seed=0)
    assert np.all(r.status == Status.INVALID)
    assert "mass_mismatch" in r.reason[0]
    assert r.statistics()["open"]["failures"]["invalid"] == 2


def test_figures_are_written(tmp_path):
    r = monte_carlo(REFERENCE, 3, seed=4)
    paths = save_figures(r, tmp_path)
    assert [p.name for p in paths] == ["montecarlo_histograms.png", "montecarlo_scatter.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_bad_inputs_raise_one_line_errors():
    with pytest.raises(ScenarioError, match="runs = 0"):
        monte_carlo(BASE, 0, seed=1)
    with pytest.raises(ScenarioError, match="seed = -1"):
        monte_carlo(BASE, 3, seed=-1)
    with pytest.raises(ScenarioError, match="loop 'closed' was not flown"):
        monte_carlo(BASE, 1, seed=1).loop("closed")


@pytest.mark.parametrize("argv, message", [
    (["--runs", "0", "--seed", "1"], "--runs '0' is not allowed"),
    (["--runs", "2.5", "--seed", "1"], "--runs '2.5' is not allowed"),
    (["--runs", "2", "--seed", "-3"], "--seed '-3' is not allowed"),
    (["--runs", "2", "--seed", "1", "--set", "uncertainty.roll=wide"], "uncertainty.roll"),
    (["--runs", "2", "--seed", "1", "--set", "uncertainty.sampling=grid"], "sampling"),
    (["--runs", "2", "--seed", "1", "--workers", "0"], "--workers 0"),
    (["--runs", "2", "--seed", "1", "--replan-stop", "80"], "replan_stop"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, message, tmp_path, capsys):
    code = main(["montecarlo", *argv, "--out", str(tmp_path / "x.nc"), "--serial"]
                if "--workers" not in argv else
                ["montecarlo", *argv, "--out", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1


def test_cli_writes_the_study_and_a_table(tmp_path, capsys):
    out = tmp_path / "mc.nc"
    code = main(["montecarlo", "--runs", "3", "--seed", "1", "--compare", "--reference",
                 "--serial", "--out", str(out), "--quiet", "--figures", str(tmp_path)])
    text = capsys.readouterr().out
    assert code == 0 and out.exists()
    assert "final alignment error" in text and "closed loop" in text
    assert (tmp_path / "montecarlo_scatter.png").exists()
    code = main(["montecarlo", "--runs", "2", "--seed", "1", "--serial", "--json",
                 "--out", str(tmp_path / "j.nc"), "--set",
                 "uncertainty.mass_mismatch=uniform(2.5, 3)"])
    assert code == 1  # runs that could not be flown
    assert '"invalid": 2' in capsys.readouterr().out
    assert Path(tmp_path / "j.nc").exists()


def test_a_study_without_dispersions_warns_that_its_runs_are_identical(tmp_path, capsys):
    with pytest.warns(UserWarning, match="all 2 runs fly the same plant.*--reference"):
        r = monte_carlo(BASE, 2, seed=0)
    assert "same plant" in r.to_xarray().attrs["warning"]
    ref = monte_carlo(REFERENCE, 2, seed=0)  # dispersed: no warning
    assert "warning" not in ref.to_xarray().attrs
    code = main(["montecarlo", "--runs", "2", "--seed", "0", "--serial", "--quiet",
                 "--out", str(tmp_path / "same.nc")])
    err = capsys.readouterr().err
    assert code == 0
    assert "tetherdeploy montecarlo: warning: all 2 runs fly the same plant" in err


def test_a_short_open_loop_study_is_not_refused_for_the_closed_loop_stop():
    """v0.1 refused any duration <= 1 s (the closed loop's replan_stop) even open loop."""
    s = BASE.with_overrides({"deployment.duration": 0.8, "deployment.turns": 1.2,
                             "uncertainty.roll": "normal(0.01)"})
    r = monte_carlo(s, 3, seed=1)
    assert np.all(r.status == Status.OK)
    with pytest.raises(ScenarioError, match="replan_stop = 1.0 is not allowed: expected a "
                       "time below deployment.duration = 0.8 s"):
        monte_carlo(s.with_overrides({"control.mode": "closed"}), 3, seed=1)
