"""Command line: JSON fields, exit codes, one-line errors, the main job's files."""

import json
import subprocess
import sys

import pytest
import xarray as xr

from tetherdeploy import Scenario
from tetherdeploy.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_design_json_contract(capsys):
    code, out, _ = run(capsys, "design", "--json")
    d = json.loads(out)
    assert code == 0 and d["feasible"] is True and d["violations"] == []
    for k in ("final_length", "initial_tension", "final_tension", "min_tension", "max_tension",
              "max_elongation", "max_reel_speed", "retrieval_length", "overshoot", "reel_work"):
        assert isinstance(d[k], float)
    assert len(d["pitch_coefficients"]) == 8 and d["pitch_coefficients"][1] == 15.0


def test_infeasible_exit_code_1(capsys):
    code, out, _ = run(capsys, "design", "--json", "--set", "deployment.turns=45")
    assert code == 1 and json.loads(out)["feasible"] is False
    code, out, _ = run(capsys, "design", "--set", "deployment.turns=45")
    assert code == 1 and "INFEASIBLE" in out and "retrieve" in out


@pytest.mark.parametrize("argv,needle", [
    (["design", "--set", "deployment.nope=1"], "valid keys are"),
    (["design", "--set", "deployment.turns=abc"], "is not a number"),
    (["design", "--set", "tether.end_mass=-1"], "tether.end_mass = -1.0"),
    (["design", "--set", "deployment.initial_length=-4"], "deployment.initial_length"),
    (["design", "--set", "tether.axial_stiffness=-5"], "tether.axial_stiffness"),
    (["design", "--set", "deployment.duration=0"], "deployment.duration"),
    (["design", "--set", "deployment.turns=10"], "singular"),
    (["design", "--set", "deployment.initial_spin_rate=-0.1"], "singular"),
    (["design", "--set", "turns"], "SECTION.KEY=VALUE"),
    (["design", "--config", "/nonexistent.toml"], "no such file"),
    (["range", "deployment.turns", "--from", "x", "--to", "90"], "is not a number"),
    (["solve", "--target", "final_length", "--for", "deployment.initial_length"], "NAME=VALUE"),
])
def test_bad_input_is_one_line_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


@pytest.mark.parametrize("argv,needle", [
    (["frobnicate"], "invalid choice"),
    (["range", "deployment.turns", "--to", "90"], "--from"),
])
def test_usage_errors_are_one_line_exit_2(capsys, argv, needle):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert needle in err and len(err.strip().splitlines()) == 1


def test_console_entry_point_no_traceback():
    p = subprocess.run([sys.executable, "-m", "tetherdeploy", "design", "--set",
                        "tether.end_mass=-1"], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.count("\n") == 1


def test_scenario_command_prints_loadable_toml(capsys, tmp_path):
    code, out, _ = run(capsys, "scenario", "--set", "deployment.turns=66")
    path = tmp_path / "s.toml"
    path.write_text(out)
    assert code == 0 and Scenario.from_toml(path).deployment.turns == 66.0
    code, out, _ = run(capsys, "design", "--json", "--config", str(path))
    assert code == 0


def test_range_and_solve_json(capsys):
    code, out, _ = run(capsys, "range", "deployment.turns", "--from", "45", "--to", "90",
                       "--json")
    r = json.loads(out)
    assert code == 0 and r["parameter"] == "deployment.turns" and len(r["intervals"]) == 1
    code, out, _ = run(capsys, "solve", "--target", "final_length=16", "--for",
                       "deployment.initial_length", "--json")
    s = json.loads(out)
    assert code == 0 and s["parameter"] == "deployment.initial_length"
    assert abs(s["final_length"] - 16) < 1e-9 and abs(s["value"] - 4.1333) < 1e-3


def test_run_writes_csv_netcdf_and_figure(capsys, tmp_path):
    out_dir = tmp_path / "out"
    code, out, _ = run(capsys, "run", "--out", str(out_dir))
    assert code == 0 and "FEASIBLE" in out and "final length" in out
    assert "FOLLOWS THE DESIGN" in out
    for name in ("law.csv", "law.nc", "law.png", "scenario.toml", "simulation.nc",
                 "fig12_spin_ripple.png", "fig13_trajectory_3d.png", "report.html",
                 "report.md"):
        assert (out_dir / name).stat().st_size > 0
    ds = xr.open_dataset(out_dir / "law.nc", engine="h5netcdf")
    assert ds["length"].attrs["units"] == "m" and ds.sizes["time"] >= 2001
    assert abs(float(ds["length"][-1]) - ds.attrs["final_length"]) < 1e-12
    header = (out_dir / "law.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],pitch [rad]")


# --- messages name command-line options, never Python syntax ------------------------
MASSIVE = ["--set", "tether.linear_density=0.001"]


def test_a_massive_cable_in_a_massless_model_advises_the_option(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", *MASSIVE)
    assert code == 2 and err.count("\n") == 1
    assert "(--ignore-cable-mass)" in err and "ignore_cable_mass" not in err
    # Monte Carlo of the massless elastic model: its refusal names the options that fly
    # the cable with mass, never Python syntax.
    code, _, err = run(capsys, "montecarlo", "--runs", "2", "--seed", "1", "--out",
                       str(tmp_path / "mc.nc"), *MASSIVE)
    assert code == 2 and err.count("\n") == 1
    assert "--model beads" in err and "--ignore-cable-mass" in err
    assert "ignore_cable_mass" not in err


def test_simulate_ignore_cable_mass_flies_the_massless_approximation(capsys):
    code, out, _ = run(capsys, "simulate", "--ignore-cable-mass", "--json", *MASSIVE)
    notes = json.loads(out)["notes"]
    assert code in (0, 1)
    assert any("is ignored" in n and "(--ignore-cable-mass)" in n for n in notes)
    assert not any("ignore_cable_mass" in n for n in notes)


class _Stop(Exception):
    pass


def _capture_simulate(monkeypatch, where):
    seen = {}

    def fake(scenario, **kwargs):
        seen.update(kwargs)
        raise _Stop

    monkeypatch.setattr(where, "simulate", fake)
    return seen


def test_report_and_run_pass_ignore_cable_mass_to_the_simulation(monkeypatch, tmp_path,
                                                                   capsys):
    import tetherdeploy
    import tetherdeploy.simulation

    seen = _capture_simulate(monkeypatch, tetherdeploy.simulation)
    with pytest.raises(_Stop):
        main(["report", "--model", "elastic", "--ignore-cable-mass", "--out",
              str(tmp_path / "r"), *MASSIVE])
    assert seen["ignore_cable_mass"] is True and seen["model"] == "elastic"
    code, _, err = run(capsys, "report", "--ignore-cable-mass", "--out", str(tmp_path / "r"))
    assert code == 2 and "--ignore-cable-mass alone is not allowed" in err
    seen = _capture_simulate(monkeypatch, tetherdeploy)
    with pytest.raises(_Stop):
        main(["run", "--ignore-cable-mass", "--out", str(tmp_path / "o"), *MASSIVE])
    assert seen["ignore_cable_mass"] is True and seen["model"] == "elastic"
    seen.clear()
    with pytest.raises(_Stop):
        main(["run", "--out", str(tmp_path / "o2"), *MASSIVE])
    assert seen["ignore_cable_mass"] is False and seen["model"] == "beads"
