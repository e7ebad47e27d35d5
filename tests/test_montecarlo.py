"""Monte Carlo studies: exact nominal runs, seeds, workers, resumption, statistics, CLI.

The per-run variables are named as the ``simulate --json`` keys; a study without
dispersions must reproduce :func:`tetherdeploy.simulate` bit for bit.
"""

from __future__ import annotations

import io
import json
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
from tetherdeploy.hardware import ERROR_KEYS
from tetherdeploy.montecarlo import LIMIT_CHECKS, RUN_KEYS, MonteCarloResult, comparison_table
from tetherdeploy.plotting.montecarlo import save_figures

BASE = Scenario.default()
REFERENCE = BASE.with_overrides(REFERENCE_SET)


def _same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)  # NaN == NaN here


def _assert_each_run_is(run, ref, runs: int) -> None:
    """Every summary key the study shares with a single run is that run's, to the bit."""
    shared = [k for k in RUN_KEYS if k in ref]
    assert len(shared) >= 17
    for k in shared:
        for i in range(runs):
            got, want = float(run[k][i]), float(ref[k])
            assert got == want or (math.isnan(got) and math.isnan(want)), k


def test_zero_uncertainty_reproduces_the_nominal_run_exactly():
    with pytest.warns(UserWarning, match="same plant"):
        r = monte_carlo(BASE, 2, seed=0)
    ref = simulate(BASE).summary()
    run = r.loop("open")
    _assert_each_run_is(run, ref, runs=2)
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


# --- the verdict: runs_within_limits, --require, the counts, the limits drawn ----------
def _made_up_study(modes=("open",), limits=None, **columns) -> MonteCarloResult:
    """A study of 6 runs whose per-run numbers are set here (nothing is flown).

    Every run starts as one that follows the design exactly; ``columns`` sets a metric
    per run (a list of 6, or one value per loop) and ``limits`` the ``[limits]`` keys.
    """
    s = BASE.with_overrides({f"limits.{k}": v for k, v in (limits or {}).items()})
    runs, wF = 6, s.deployment.final_spin_rate
    good = {k: 0.0 for k in RUN_KEYS}
    good.update(spin_rate_mean=wF, final_spin_target=wF, max_tension=100.0,
                min_tension=10.0, keep_out_exit_time=5.0, min_clearance=2.0,
                max_reel_speed=0.5, final_length_mean=16.0)
    results = {k: np.full((len(modes), runs), v, dtype=float) for k, v in good.items()}
    results["loop_status"] = np.zeros((len(modes), runs), dtype=np.int32)
    errors = {k: np.zeros(runs) for k in ERROR_KEYS}
    for k, v in columns.items():
        target = errors if k.startswith("error_") else results
        key = k.removeprefix("error_")
        target[key][...] = np.asarray(v, dtype=target[key].dtype)
    return MonteCarloResult(
        scenario=s, runs=runs, seed=0, modes=tuple(modes), errors=errors,
        results=results, status=results["loop_status"].max(axis=0),
        reason=np.array([""] * runs), design_final_length=16.0,
        design_final_spin_rate=wF)


def test_each_check_counts_the_runs_that_break_it_and_the_fraction_follows():
    """One run breaks each thing; NaN breaks; not-flown runs count once, as not flown."""
    r = _made_up_study(
        limits={"max_tension": 1000.0, "min_tension": 5.0, "max_strain": 2e-3},
        # run 3: 500 N is a strain of 1.92e-3 of the nominal EF (2.6e5 N) but 2.14e-3 of
        # its own, 10 % softer: over limits.max_strain
        max_tension=[100.0, 1000.5, 100.0, 500.0, np.nan, 100.0],
        min_tension=[10.0, 10.0, 4.9, 10.0, 10.0, 10.0],
        error_stiffness=[0.0, 0.0, 0.0, -0.1, 0.0, 0.0],
        loop_status=[0, 0, 0, 0, 0, int(Status.INTEGRATION_FAILED)],
    )
    checks = r.limit_checks("open")
    assert list(checks) == list(LIMIT_CHECKS)
    f = r.statistics()["open"]["failures"]
    assert f["over_max_tension"] == 2  # run 1, and run 4 whose tension is NaN
    assert f["under_min_tension"] == 1
    assert f["over_max_strain"] == 3  # run 1 (3.8e-3), run 3 (its own EF), run 4 (NaN)
    assert f["not_flown"] == f["integration_failed"] == 1
    assert f["within_limits"] == 1 and r.within_limits("open").tolist() == [
        True, False, False, False, False, False]
    assert r.runs_within_limits() == pytest.approx(1 / 6)
    assert "snapped" not in f and "slack" not in f  # the old names are gone
    line = r.verdict_line("open")
    assert line.startswith("runs within limits: 1 of 6 (16.7 %); outside: ")
    assert "over limits.max_tension 2" in line and "integration failed 1" in line


@pytest.mark.parametrize("column, values, check", [
    ("slack_events", [0, 3, 0, 0, 0, 0], "went_slack"),
    ("recontact", [0, 1, 0, 0, 0, 0], "recontact"),
    ("keep_out_exit_time", [5.0, np.nan, 5.0, 5.0, 5.0, 5.0], "never_left_keep_out"),
    ("max_reel_speed", [0.5, 2.5, 0.5, 0.5, 0.5, 0.5], "over_max_reel_speed"),
    ("reel_speed_saturated", [0, 1, 0, 0, 0, 0], "reel_speed_saturated"),
    ("replans_rejected", [0, 2, 0, 0, 0, 0], "replans_rejected"),
    ("final_length_error", [0, 1.1e-3, -1.1e-3, 0.9e-3, 0, 0], "missed_final_length"),
    ("final_length_amplitude", [0, 1.1e-3, 1.2e-3, 0, 0, 0], "oscillates_after_deployment"),
    ("max_length_deviation", [0, 2e-3, 0, 0, 0, 0], "left_design_during_deployment"),
    ("spin_rate_mean", [1.0, 1.0011, 0.9989, 1.0009, 1.0, 1.0], "missed_final_spin"),
])
def test_every_limit_and_tolerance_is_a_check(column, values, check):
    r = _made_up_study(limits={"max_reel_speed": 2.0}, **{column: values})
    failed = r.limit_checks("open")[check]
    expected = [i for i, v in enumerate(values) if v != values[0]
                and not (column.startswith(("final_length_error", "spin")) and i == 3)]
    assert np.flatnonzero(failed).tolist() == expected
    others = [k for k, v in r.limit_checks("open").items() if k != check and v.any()]
    assert others == []
    assert r.runs_within_limits() == pytest.approx(1 - len(expected) / 6)


def test_closed_loop_is_judged_on_its_own_target_and_the_alignment():
    """Closed loop: the spin against the re-planned target, the pitch at T_F within 0.01."""
    r = _made_up_study(modes=("open", "closed"),
                       spin_rate_mean=[1.01] * 6, final_spin_target=[1.01] * 6,
                       pitch_error_at_end=[0.0, 0.02, 0.0, 0.0, 0.0, 0.0],
                       max_length_deviation=[5e-3] * 6)
    opened, closed = r.limit_checks("open"), r.limit_checks("closed")
    assert opened["missed_final_spin"].all() and not closed["missed_final_spin"].any()
    assert not opened["missed_alignment"].any()
    assert np.flatnonzero(closed["missed_alignment"]).tolist() == [1]
    assert opened["left_design_during_deployment"].all()
    assert not closed["left_design_during_deployment"].any()  # re-planning leaves it
    assert r.runs_within_limits("open") == 0.0
    assert r.runs_within_limits("closed") == pytest.approx(5 / 6)
    assert r.runs_within_limits() == 0.0  # the worse loop


def test_the_dataset_holds_the_verdict_and_the_limits(tmp_path):
    from tetherdeploy.netcdf_files import write_netcdf

    r = _made_up_study(limits={"max_tension": 1000.0},
                       max_tension=[100.0, 2000.0, 100.0, 100.0, 100.0, 100.0])
    write_netcdf(r.to_xarray(), tmp_path / "v.nc")
    with xr.open_dataset(tmp_path / "v.nc", engine="h5netcdf") as ds:
        assert ds.attrs["runs_within_limits"] == pytest.approx(5 / 6)
        assert "massless" in ds.attrs["cable_model"]
        assert ds["within_limits"].dims == ("loop", "run")
        assert ds["within_limits"].values.tolist() == [[1, 0, 1, 1, 1, 1]]
        np.testing.assert_array_equal(ds["max_tension"].attrs["limit_values"], [1000.0])
        assert ds["max_tension"].attrs["limit_labels"] == "limits.max_tension"
        np.testing.assert_array_equal(ds["final_length_error"].attrs["limit_values"],
                                      [-1e-3, 1e-3])


def test_a_cable_with_mass_is_refused_with_the_key_and_the_way_to_fly_it():
    with pytest.raises(ScenarioError, match=r"tether.linear_density = 0.001 is not allowed "
                       r"in a Monte Carlo study of the elastic model.*--model beads") as info:
        monte_carlo(BASE.with_overrides({"tether.linear_density": 0.001}), 2, seed=1)
    assert "\n" not in str(info.value) and "ignore_cable_mass" not in str(info.value)


@pytest.fixture
def made_up_montecarlo(monkeypatch):
    """The montecarlo command, with the study replaced by :func:`_made_up_study`."""
    from tetherdeploy.cli import montecarlo_command

    study = {}

    def fake(scenario, runs, seed, **kwargs):
        return study["result"]

    monkeypatch.setattr(montecarlo_command, "monte_carlo", fake)
    return study


@pytest.mark.parametrize("require, code", [(None, 0), ("0", 0), ("0.5", 0), ("0.6667", 1),
                                           ("1", 1)])
def test_require_exits_1_below_the_fraction_and_says_both(require, code, tmp_path, capsys,
                                                          made_up_montecarlo):
    made_up_montecarlo["result"] = _made_up_study(
        limits={"max_tension": 1000.0},
        max_tension=[100.0, 2000.0, 3000.0, 100.0, 100.0, 100.0])  # 4 of 6 within
    argv = ["montecarlo", "--runs", "6", "--seed", "0", "--serial", "--quiet", "--json",
            "--out", str(tmp_path / "x.nc")]
    code_got = main(argv + ([] if require is None else ["--require", require]))
    out, err = capsys.readouterr()
    assert code_got == code
    doc = json.loads(out)
    assert doc["runs_within_limits"] == pytest.approx(4 / 6)
    assert doc["runs_within_limits_by_loop"] == {"open": pytest.approx(4 / 6)}
    assert doc["statistics"]["open"]["failures"]["over_max_tension"] == 2
    assert "massless" in doc["cable_model"]
    if code:
        assert err == (f"tetherdeploy montecarlo: runs_within_limits 0.6667 is below "
                       f"--require {float(require):g}\n")
    else:
        assert "below" not in err


def test_the_table_names_the_counts_and_the_cable(tmp_path, capsys, made_up_montecarlo):
    made_up_montecarlo["result"] = _made_up_study(
        limits={"max_tension": 1000.0}, slack_events=[0, 0, 4, 0, 0, 0],
        max_tension=[100.0, 2000.0, 100.0, 100.0, 100.0, 100.0])
    code = main(["montecarlo", "--runs", "6", "--seed", "0", "--serial", "--quiet",
                 "--out", str(tmp_path / "x.nc")])
    out = capsys.readouterr().out
    assert code == 0  # every run flown, no --require: the exit stays as it was
    assert ("runs within limits: 4 of 6 (66.7 %); outside: over limits.max_tension 1, "
            "went slack 1") in out
    assert "snapped" not in out
    cable = [line for line in out.splitlines() if line.startswith("cable: ")]
    assert len(cable) == 1 and "massless approximation" in cable[0]


@pytest.mark.parametrize("value", ["1.5", "-0.1", "abc", "nan", "inf", "", "9" * 5000])
def test_a_bad_require_exits_2_with_one_line(value, tmp_path, capsys, made_up_montecarlo):
    code = main(["montecarlo", "--runs", "2", "--seed", "1", "--serial", "--require", value,
                 "--out", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "--require" in err and "from 0 to 1" in err
    assert len(err) < 300


def _overlaps(ax) -> list[tuple[str, str]]:
    """The pairs of neighbouring x tick labels of ``ax`` whose boxes overlap."""
    renderer = ax.figure.canvas.get_renderer()
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in ax.get_xticklabels()
             if t.get_visible() and t.get_text()]
    boxes.sort(key=lambda b: b[1].x0)
    return [(a, b) for (a, ba), (b, bb) in zip(boxes, boxes[1:], strict=False)
            if ba.x1 > bb.x0]


def test_histograms_draw_the_limits_and_their_ticks_never_collide():
    """The spin rate of the 8-run reference study, 0.9875 to 1.005, wrote "0.98750.9900"."""
    from tetherdeploy.plotting import plt
    from tetherdeploy.plotting.montecarlo import histograms

    r = _made_up_study(
        limits={"max_tension": 4900.0},
        spin_rate_mean=[0.98759, 0.99253, 0.99412, 0.99953, 1.00218, 1.00512],
        min_clearance=[1.00075, 1.0010, 1.00101, 1.0012, 1.00121, 1.00122],
        max_tension=[4510.0, 4605.0, 4640.0, 4790.0, 4890.0, 4955.0],
        final_length_error=[-1.6e-3, -1.1e-3, -0.9e-3, -0.1e-3, 0.05e-3, 0.1e-3])
    fig = histograms(r)
    fig.canvas.draw()
    axes = {ax.get_xlabel(): ax for ax in fig.axes if ax.get_visible()}
    for label, ax in axes.items():
        assert not _overlaps(ax), label
        assert len([t for t in ax.get_xticklabels() if t.get_text()]) <= 6, label
        # the names of a tolerance band's two lines stand apart, outside the band
        boxes = [t.get_window_extent() for t in ax.texts]
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:]), label

    def vlines(ax):
        return sorted(float(line.get_xdata()[0]) for line in ax.lines
                      if line.get_linestyle() == "--")

    def texts(ax):
        return [t.get_text() for t in ax.texts]

    assert vlines(axes["maximum tension [N]"]) == [4900.0]
    assert texts(axes["maximum tension [N]"]) == ["limits.max_tension"]
    assert vlines(axes["final length error [mm]"]) == pytest.approx([-1.0, 1.0])
    assert vlines(axes["final spin rate [rad/s]"]) == pytest.approx([0.999, 1.001])
    assert vlines(axes["closest approach [m]"]) == [BASE.spacecraft.keep_out_radius]
    assert vlines(axes["final alignment error [rad]"]) == []  # open loop: no tolerance
    plt.close(fig)
    # the same lines from a study file (its attributes), not from the result
    from tetherdeploy.netcdf_files import encode_netcdf

    with xr.open_dataset(io.BytesIO(encode_netcdf(r.to_xarray())), engine="h5netcdf") as ds:
        fig = histograms(ds)
        axes = {ax.get_xlabel(): ax for ax in fig.axes if ax.get_visible()}
        assert vlines(axes["maximum tension [N]"]) == [4900.0]
        assert texts(axes["final length error [mm]"]) == ["-1 mm", "+1 mm"]
        plt.close(fig)
    # a band narrow against the spread (wF +- 1e-3 rad/s among spins 0.9 to 1.1): its
    # two names stand outside it, apart
    wide = _made_up_study(spin_rate_mean=[0.90, 0.95, 0.99, 1.0, 1.05, 1.10])
    fig = histograms(wide)
    fig.canvas.draw()
    ax = next(a for a in fig.axes if a.get_xlabel() == "final spin rate [rad/s]")
    first, second = (t.get_window_extent() for t in ax.texts)
    assert not first.overlaps(second)
    plt.close(fig)


def test_a_cable_with_mass_flies_the_bead_chain():
    """The bead chain flies the dispersed runs of a cable with mass; without a model
    that has its mass, the study is refused, naming the options that fly it."""
    heavy = BASE.with_overrides({"tether.linear_density": 0.05, "tether.segments": 3})
    with pytest.raises(ScenarioError, match=r"tether.linear_density = 0.05 is not allowed"
                                            r".*--model beads.*--ignore-cable-mass"):
        monte_carlo(heavy, 1, seed=0, t_end=50.0)
    # No dispersion: each run is the nominal bead run, to the bit.
    with pytest.warns(UserWarning, match="same plant"):
        r = monte_carlo(heavy, 2, seed=0, t_end=50.0, model="beads")
    ref = simulate(heavy, model="beads", t_end=50.0).summary()
    assert r.model == "beads" and np.all(r.status == 0)
    assert "cable with mass (the bead model, 3 segments" in r.summary_text()
    run = r.loop("open")
    _assert_each_run_is(run, ref, runs=2)
    # The massless approximation, said so.
    r2 = monte_carlo(heavy, 1, seed=0, t_end=50.0, ignore_cable_mass=True)
    assert r2.model == "elastic" and "is ignored (--ignore-cable-mass)" in r2.summary_text()
