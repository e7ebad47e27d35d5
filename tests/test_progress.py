"""Progress: the one reporter (a line every 10 % when piped), the callbacks of the studies."""

import io
import re

import numpy as np
import pytest

from tetherdeploy import Scenario
from tetherdeploy.cli import main
from tetherdeploy.progress import ProgressReporter, ProgressStage, ProgressUpdate
from tetherdeploy.result_store import run_batched


class Clock:
    """A clock the test moves by hand, s."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def piped(**kwargs):
    stream = io.StringIO()
    clock = Clock()
    return ProgressReporter(stream, interactive=False, clock=clock, **kwargs), stream, clock


def percentages(text: str, stage: str) -> list[int]:
    return [int(m) for m in re.findall(rf"^{re.escape(stage)}: .*?\((\d+) %\)", text, re.M)]


# --- the reporter --------------------------------------------------------------------
def test_piped_one_line_per_tenth():
    reporter, stream, _ = piped()
    stage = ProgressStage(reporter, "sweep", 250, "point")
    for _ in range(250):
        stage.advance()
    reporter.close()
    text = stream.getvalue()
    assert "\r" not in text  # no bar: plain lines
    assert percentages(text, "sweep") == [0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
    assert len(text.splitlines()) == 11


def test_piped_jumps_give_one_line_each_and_the_end_once():
    reporter, stream, _ = piped()
    stage = ProgressStage(reporter, "simulate (beads model)", 100.0, "s")
    for t in (3.0, 27.9, 33.8, 50.0, 100.0, 100.0):  # the last reported twice
        stage.report(t)
    reporter.close()
    lines = stream.getvalue().splitlines()
    assert percentages(stream.getvalue(), "simulate (beads model)") == [0, 28, 34, 50, 100]
    assert lines[-1].startswith("simulate (beads model): 100.0/100.0 s (100 %)")
    assert len(set(lines)) == len(lines)


def test_time_left_from_the_mean_rate_of_the_stage():
    reporter, stream, clock = piped()
    stage = ProgressStage(reporter, "montecarlo", 100, "run", initial=20)  # resumed at 20
    clock.now = 10.0
    stage.report(45)  # 25 runs in 10 s: 55 left take 22 s
    assert stream.getvalue().splitlines()[-1] == (
        "montecarlo: 45/100 runs (45 %), 0:10 elapsed, about 0:22 left")


def test_unknown_total_count_elapsed_and_budget():
    reporter, stream, clock = piped(refresh=0.1)  # a line at most every 10 s
    stage = ProgressStage(reporter, "count", None, "design")
    for k in range(1, 31):
        clock.now = float(k)
        stage.report(k)
    reporter.close()
    lines = stream.getvalue().splitlines()
    assert lines[0] == "count: 0 designs, 0:00 elapsed"
    assert [line.split(",")[0] for line in lines] == [
        "count: 0 designs", "count: 10 designs", "count: 20 designs", "count: 30 designs"]
    reporter, stream, clock = piped()
    stage = ProgressStage(reporter, "refine", None, "design", budget=200)
    clock.now = 5.0
    stage.report(50)  # a quarter of the budget in 5 s: at most 15 s more
    assert stream.getvalue().splitlines()[-1] == (
        "refine: 50 designs, 0:05 elapsed, at most 0:15 left")


def test_disabled_prints_nothing():
    reporter, stream, _ = piped(enabled=False)
    stage = ProgressStage(reporter, "sweep", 10, "point")
    stage.advance(10)
    reporter.close()
    assert stream.getvalue() == ""


def test_terminal_bar_is_cleared_when_complete():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    with ProgressReporter(stream, refresh=0.01) as reporter:
        stage = ProgressStage(reporter, "sweep", 4, "point")
        stage.advance(2)
        assert "2/4 points" in stream.getvalue().rsplit("\r", 1)[-1]
        stage.advance(2)
        cleared = stream.getvalue()
    assert "\n" not in cleared  # one bar redrawn in place, never a second line
    assert stream.getvalue().rsplit("\r", 1)[-1].strip() == ""  # and cleared at the end


def test_progress_update_fraction():
    assert ProgressUpdate("a", 5, 20).fraction == 0.25
    assert ProgressUpdate("a", 5, None).fraction is None
    assert ProgressUpdate("a", 5, None, budget=10).fraction == 0.5
    assert ProgressUpdate("a", 0, 0).fraction == 1.0


# --- the library's callbacks ---------------------------------------------------------
def _items(items):
    return {"x": np.asarray(items, dtype=float)}


def test_run_batched_reports_zero_before_the_first_batch():
    seen: list[ProgressUpdate] = []

    def fn(items):
        assert seen and seen[0].done == 0  # the display starts before any work ends
        return _items(items)

    run_batched(fn, 10, batch_size=3, progress=seen.append, desc="study", unit="point")
    assert [u.done for u in seen] == [0, 3, 6, 9, 10]
    assert {(u.stage, u.total, u.unit) for u in seen} == {("study", 10, "point")}


def test_sweep_and_optimize_report_their_stages():
    from tetherdeploy.optimization import optimize
    from tetherdeploy.sweeps import sweep

    seen: list[ProgressUpdate] = []
    sweep(Scenario.default(), {"deployment.turns": [60, 65, 70]}, programs=False,
          batch_size=1, progress=seen.append)
    assert [u.done for u in seen] == [0, 1, 2, 3] and seen[0].unit == "point"
    seen.clear()
    r = optimize(Scenario.default(), "max_reel_speed", {"deployment.turns": (60, 80)},
                 grid=21, progress=seen.append)
    stages = list(dict.fromkeys(u.stage for u in seen))
    assert stages == ["optimize: grid", "optimize: refine"]
    grid = [u for u in seen if u.stage == "optimize: grid"]
    assert (grid[0].done, grid[-1].done, grid[0].total) == (0, 21, 21)
    refine = [u for u in seen if u.stage == "optimize: refine"]
    assert refine[0].done == 0 and refine[-1].done == refine[-1].total >= 1
    assert refine[-1].note == f"{r.evaluations} designs evaluated"


def test_pareto_reports_the_front():
    from tetherdeploy.optimization import pareto

    seen: list[ProgressUpdate] = []
    pareto(Scenario.default(), ["deployment.duration", "max_reel_speed"],
           {"deployment.duration": (40, 60)}, points=5, grid=21, progress=seen.append)
    front = [u for u in seen if u.stage == "pareto: front"]
    assert front[0].done == 0 and front[-1].done == front[-1].total == 5
    assert np.all(np.diff([u.done for u in front]) >= 0)


def test_simulate_reports_simulated_time():
    from tetherdeploy.simulation import simulate

    seen: list[ProgressUpdate] = []
    traj = simulate(Scenario.default(), progress=seen.append)
    assert seen[0].done == 0 and seen[0].total == traj.time[-1] and seen[0].unit == "s"
    assert seen[-1].done == traj.time[-1]


#: A cable with mass (4 kg ends, 1 g/m): flown in the bead model.
BEADS = {"tether.linear_density": 0.001, "tether.end_mass": 4.0}


@pytest.mark.slow
def test_bead_simulation_reports_each_leg_and_the_same_bits():
    from tetherdeploy.simulation import simulate

    scenario = Scenario.default().with_overrides(BEADS)
    seen: list[ProgressUpdate] = []
    traj = simulate(scenario, model="beads", progress=seen.append)
    plain = simulate(scenario, model="beads")
    done = [u.done for u in seen]
    assert done[0] == 0 and done[-1] == traj.time[-1]
    assert np.all(np.diff(done) >= 0)
    inside = [t for t in done if 0 < t < scenario.deployment.duration]
    assert len(inside) >= 3  # the legs between node insertions
    assert traj.states.keys() == plain.states.keys()
    for name, values in traj.states.items():  # a report, not a change of the run
        assert np.array_equal(values, plain.states[name], equal_nan=True), name


# --- the command line ----------------------------------------------------------------
def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_optimize_piped_and_quiet(capsys):
    argv = ["optimize", "--minimize", "max_reel_speed", "--vary", "deployment.turns=60:80"]
    code, _, err = run(capsys, *argv)
    assert code == 0
    assert "\r" not in err
    grid = percentages(err, "optimize: grid")
    assert grid[0] == 0 and grid[-1] == 100 and len(grid) <= 11
    assert percentages(err, "optimize: refine")[-1] == 100
    lines = err.splitlines()
    assert len(lines) == len(set(lines))  # no line twice (the bar's end, once)
    code, _, err = run(capsys, *argv, "--quiet")
    assert code == 0 and err == ""


def test_cli_sweep_about_one_line_per_tenth(capsys, tmp_path):
    argv = ["sweep", "--param", "deployment.turns=60:70:20", "--no-programs", "--serial",
            "--out", str(tmp_path / "s.nc")]
    code, _, err = run(capsys, *argv, "--batch-size", "1")
    assert code == 0
    assert percentages(err, "sweep") == [0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
    assert len(err.splitlines()) == 11
    code, _, err = run(capsys, *argv, "--restart", "--quiet")
    assert code == 0 and err == ""


def test_cli_montecarlo_piped_and_quiet(capsys, tmp_path):
    argv = ["montecarlo", "--runs", "10", "--seed", "1", "--serial", "--batch-size", "1",
            "--set", "uncertainty.spin_rate=normal(0, 0.01)"]
    code, _, err = run(capsys, *argv, "--out", str(tmp_path / "a.nc"))
    assert code == 0, err
    assert percentages(err, "montecarlo") == [0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
    code, _, err = run(capsys, *argv, "--out", str(tmp_path / "b.nc"), "--quiet")
    assert code == 0 and err == ""


@pytest.mark.slow
def test_cli_report_piped_once_and_quiet(capsys, tmp_path):
    code, _, err = run(capsys, "report", "--out", str(tmp_path / "r"))
    assert code == 0
    assert "\r" not in err
    steps = percentages(err, "report")
    assert steps[0] == 0 and steps[-1] == 100 and len(steps) <= 11
    assert len({p // 10 for p in steps}) == len(steps)  # a line per tenth, at most
    assert err.count("report: 8/8 steps (100 %)") == 1  # the end once, not twice
    code, _, err = run(capsys, "report", "--out", str(tmp_path / "q"), "--quiet")
    assert code == 0 and err == ""


@pytest.mark.slow
def test_cli_run_bead_model_piped_and_quiet(capsys, tmp_path):
    # three segments: the same stages and lines as ten, in a fraction of the time
    sets = [a for k, v in {**BEADS, "tether.segments": 3}.items() for a in ("--set", f"{k}={v}")]
    code, out, err = run(capsys, "run", "--out", str(tmp_path / "a"), *sets)
    assert "bead-chain" in out
    assert "\r" not in err
    sim = percentages(err, "simulate (beads model)")
    assert sim[0] == 0 and sim[-1] == 100 and len(sim) == len(set(sim))
    assert err.splitlines()[0].startswith("run: the design and its files: 0/5 steps")
    assert err.count("report: 8/8 steps (100 %)") == 1  # the end once, not twice
    # --quiet: nothing on stderr (the massless run: the same reporter, without the
    # cable-with-mass report's 40 s of designs)
    code2, _, err = run(capsys, "run", "--out", str(tmp_path / "b"), "--quiet")
    assert code2 == 0 and err == ""


def test_time_left_counts_from_the_work_not_the_compilation():
    reporter, stream, clock = piped()
    stage = ProgressStage(reporter, "simulate (beads model)", 100.0, "s", note="compiling")
    clock.now = 300.0
    stage.report(0.0, note="")  # compiled: the integration starts
    clock.now = 310.0
    stage.report(25.0)  # 25 s simulated in 10 s: 75 s more take 30 s
    assert stream.getvalue().splitlines()[-1] == (
        "simulate (beads model): 25.0/100.0 s (25 %), 5:10 elapsed, about 0:30 left")


def test_part_moves_the_outer_stage_by_the_inner_fraction():
    seen: list[ProgressUpdate] = []
    outer = ProgressStage(seen.append, "report", 4, "step", initial=1)
    with outer.part(2) as inner:
        ProgressStage(inner, "region", 10, "point").advance(5)  # half of the inner
    assert [u.done for u in seen] == [1, 1, 2, 3]
    assert {u.stage for u in seen} == {"report"}  # one bar: the inner has none of its own
