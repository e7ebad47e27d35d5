"""One contract for every command: every argument is checked before any work, and every
refusal is one line on stderr (exit 2, no traceback); I/O faults exit 3; Ctrl-C exits 130
with the command that resumes; the model flag, --version, strict JSON.

Every test here ends in seconds: the bad inputs are refused before any computation,
and the library's work functions are replaced by ones that fail the test if called.
"""

import argparse
import errno
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import tetherdeploy
from tetherdeploy import MODELS
from tetherdeploy.cli import (
    build_parser,
    main,
    simulate_command,
)
from tetherdeploy.cli.common import flag_message, strict_json
from tetherdeploy.errors import EXIT_INFRASTRUCTURE

COMMANDS = ["scenario", "design", "range", "solve", "run", "sweep", "figures", "report",
            "simulate", "montecarlo"]


def run(capsys, *argv):
    """Run the command line in-process; return (exit code, stdout, stderr, seconds)."""
    start = time.perf_counter()
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err, time.perf_counter() - start


def assert_refused(code, err, seconds, needle=None, exit_code=2):
    assert code == exit_code, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    assert seconds < 5.0, f"took {seconds:.1f} s: not refused before the work"
    if needle is not None:
        assert needle in err, err


# --- 1 and 10: every command refuses bad input at once, in one line ---------------------
BAD_INPUTS = [
    (["scenario", "--set", "deployment.nope=1"], "valid keys are"),
    (["design", "--set", "deployment.turns=abc"], "is not a number"),
    (["range", "deployment.turns", "--from", "45", "--to", "90", "--grid", "1"], "--grid"),
    (["range", "control.mode", "--from", "1", "--to", "2"], "not a number"),
    (["solve", "--target", "final_length=16", "--for", "control.mode"], "--for"),
    (["solve", "--target", "nope=16", "--for", "deployment.initial_length"], "--target"),
    (["run", "--set", "tether.end_mass=-1"], "tether.end_mass"),
    (["sweep", "--param", "deployment.turns=45:90", "--out", "x.nc"], "malformed range"),
    (["sweep", "--param", "deployment.turns=60,70", "--out", "x.nc", "--time-samples", "-3"],
     "--time-samples"),
    (["figures", "--model", "foo"], "invalid choice: 'foo'"),
    (["figures", "--format", "gif"], "--format"),
    (["figures", "--workers", "0"], "--workers 0"),
    (["report", "--model", "foo"], "invalid choice: 'foo'"),
    (["simulate", "--t-end", "10"], "--t-end"),
    (["simulate", "--model", "foo"], "invalid choice: 'foo'"),
    (["simulate", "--seed", "-1"], "--seed"),
    (["montecarlo", "--runs", "0", "--seed", "1", "--out", "x.nc"], "--runs"),
    (["montecarlo", "--runs", "2", "--seed", str(2**64), "--out", "x.nc"], "--seed"),
    (["montecarlo", "--runs", "2", "--seed", "1", "--out", "x.nc", "--t-end", "10",
      "--serial"], "--t-end"),
    # Commands added since (skipped where they are not registered yet).
    (["optimize", "--vary", "deployment.turns=45:90"], "--minimize"),
    (["pareto", "--vary", "deployment.turns=45:90", "--objectives", "a,b"], "--out"),
    (["compare", "--laws", "paper,nope"], "--laws"),
    (["compare", "--runs", "2"], "--seed"),
    (["export", "--reel-table", "x.csv", "--rate", "-1"], "--rate"),
    (["export", "--oem", "o", "--set", "orbit.epoch=noon"], "orbit.epoch"),
]


def _registered() -> set:
    return set(build_parser()._subparsers._group_actions[0].choices)


def test_the_bad_inputs_cover_every_command():
    assert set(COMMANDS) <= _registered()
    assert _registered() <= {argv[0] for argv, _ in BAD_INPUTS}, "a command without a test"


@pytest.mark.parametrize("argv,needle", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_every_command_refuses_bad_input_in_one_line(argv, needle, capsys, tmp_path,
                                                     monkeypatch):
    if argv[0] not in _registered():
        pytest.skip(f"no command {argv[0]} here")
    monkeypatch.chdir(tmp_path)
    code, _, err, seconds = run(capsys, *argv)
    assert_refused(code, err, seconds, needle)
    assert not list(tmp_path.iterdir()), "a refused command wrote files"


def test_figures_with_an_unknown_model_writes_nothing(capsys, tmp_path, no_work):
    out = tmp_path / "figs"
    code, _, err, seconds = run(capsys, "figures", "--model", "foo", "--out", str(out))
    assert_refused(code, err, seconds, "--model")
    assert not out.exists()


# --- 2: one model flag ----------------------------------------------------------------
def _option(command: str, flag: str) -> argparse.Action:
    sub = build_parser()._subparsers._group_actions[0].choices[command]
    return next(a for a in sub._actions if flag in a.option_strings)


@pytest.mark.parametrize("command", ["simulate", "figures", "sweep", "report"])
def test_model_flag_is_spelled_model_with_the_models_as_choices(command):
    action = _option(command, "--model")
    assert action.dest == "model" and list(action.choices) == list(MODELS)


@pytest.mark.parametrize("command", ["sweep", "report"])
def test_simulate_is_an_alias_of_model(command, capsys, no_work):
    action = _option(command, "--simulate")
    assert action.option_strings == ["--model", "--simulate"] and action.dest == "model"
    assert "older spelling" in action.help
    code, _, err, seconds = run(capsys, command, "--simulate", "foo", "--out", "x.nc")
    assert_refused(code, err, seconds, "invalid choice: 'foo'")
    extra = ["--param", "deployment.turns=60,70", "--out", "x.nc"] if command == "sweep" else []
    args = build_parser().parse_args([command, "--simulate", "rigid", *extra])
    assert args.model == "rigid"


# --- 3: --version and the bare command ------------------------------------------------
def test_version(capsys):
    code, out, _, _ = run(capsys, "--version")
    assert code == 0 and out.strip() == f"tetherdeploy {tetherdeploy.__version__}"


def test_bare_command_prints_the_command_list(capsys):
    code, out, err, _ = run(capsys)
    assert code == 2 and out == ""
    assert "Traceback" not in err and "usage: tetherdeploy" in err
    for command in COMMANDS:
        assert command in err


# --- 4: an interrupted Monte Carlo says how to resume -----------------------------------
def test_interrupted_montecarlo_prints_the_command_that_resumes(capsys, tmp_path,
                                                               monkeypatch):
    import tetherdeploy.montecarlo as mc

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "run_batch", interrupted)
    out = tmp_path / "mc.nc"
    argv = ["montecarlo", "--runs", "3", "--seed", "1", "--serial", "--quiet", "--out",
            str(out)]
    code, _, err, _ = run(capsys, *argv)
    assert code == 130 and "Traceback" not in err
    # A first run on this machine may say first that it compiles (before the interrupt).
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    assert len(lines) == 1, err
    assert "Run the same command again to resume: tetherdeploy " + " ".join(argv) in err


# --- 5: strict JSON -------------------------------------------------------------------
def _strict_loads(text: str):
    def refuse(constant):
        raise AssertionError(f"non-strict JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def test_printed_json_is_strict():
    obj = {"a": math.inf, "b": [-math.inf, math.nan], "c": np.float32("inf"),
           "d": np.array([1.0, np.inf]), "e": np.float64(2.5), "f": (1, np.int64(2))}
    back = _strict_loads(strict_json(obj))
    assert back == {"a": "inf", "b": ["-inf", "nan"], "c": "inf", "d": [1.0, "inf"],
                    "e": 2.5, "f": [1, 2]}


def test_comparison_json_is_strict(tmp_path, monkeypatch):
    import tetherdeploy.paper_figures as pf

    fake = SimpleNamespace(comparison={"band": {"paper": [60, 80], "ours": [55.0, math.inf]},
                                       "nan": math.nan}, runs=[])
    monkeypatch.setattr(pf, "figure_data", lambda *a, **k: fake)
    monkeypatch.setattr(pf, "draw_figures", lambda *a, **k: [])
    monkeypatch.setattr(pf, "comparison_markdown", lambda c: "| quantity |\n")
    pf.write_figures(tmp_path, progress=False)
    back = _strict_loads((tmp_path / "comparison.json").read_text())
    assert back == {"band": {"paper": [60, 80], "ours": [55.0, "inf"]}, "nan": "nan"}


def test_design_json_is_strict(capsys):
    code, out, _, _ = run(capsys, "design", "--json")
    assert code == 0 and _strict_loads(out)["feasible"] is True


# --- 6: paths are checked before any work ---------------------------------------------
@pytest.fixture
def config_files(tmp_path):
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"[tether]\n# \xe9\xff\nend_mass = 10.0\n")
    huge = tmp_path / "huge.toml"
    huge.write_text("[deployment]\nturns = " + "9" * 400 + "\n")
    return {"folder": (folder, "is a folder"), "utf8": (latin, "not UTF-8"),
            "huge": (huge, "deployment.turns = an integer of 400 digits")}


COMMAND_ARGS = {
    "scenario": [], "design": [], "run": [],
    "range": ["deployment.turns", "--from", "45", "--to", "90"],
    "solve": ["--target", "final_length=16", "--for", "deployment.initial_length"],
    "sweep": ["--param", "deployment.turns=60,70", "--out", "x.nc", "--serial"],
    "figures": [], "report": [], "simulate": [],
    "montecarlo": ["--runs", "2", "--seed", "1", "--out", "x.nc", "--serial"],
}


@pytest.mark.parametrize("kind", ["folder", "utf8", "huge"])
@pytest.mark.parametrize("command", COMMANDS)
def test_bad_config_files_are_refused(command, kind, config_files, capsys, tmp_path,
                                      monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    path, needle = config_files[kind]
    code, _, err, seconds = run(capsys, command, *COMMAND_ARGS[command], "--config", str(path))
    assert_refused(code, err, seconds, needle)
    assert "--config" in err


def _refusing_folder() -> Path | None:
    """A folder of a file system that refuses writes (a pseudo file system), if any."""
    for candidate in ("/proc", "/sys"):
        p = Path(candidate)
        if p.is_dir():
            try:
                (p / ".tetherdeploy-test").touch()
            except OSError:
                return p
            (p / ".tetherdeploy-test").unlink()
    return None


#: Per command: its output options, and whether each names a file or a folder.
OUTPUTS = [
    ("run", [], "--out", "dir"),
    ("compare", [], "--out", "dir"),
    ("figures", [], "--out", "dir"),
    ("report", [], "--out", "dir"),
    ("simulate", [], "--out", "file"),
    ("sweep", ["--param", "deployment.turns=60,70", "--serial"], "--out", "file"),
    ("montecarlo", ["--runs", "2", "--seed", "1", "--serial"], "--out", "file"),
    ("montecarlo", ["--runs", "2", "--seed", "1", "--serial", "--out", "ok.nc"], "--figures",
     "dir"),
]


@pytest.mark.parametrize("command,extra,flag,kind", OUTPUTS,
                         ids=[f"{c} {f}" for c, _, f, _ in OUTPUTS])
@pytest.mark.parametrize("case", ["wrong_kind", "missing_parent", "parent_is_file",
                                  "read_only", "refusing_fs"])
def test_outputs_are_checked_before_any_work(command, extra, flag, kind, case, capsys,
                                             tmp_path, monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    name = "out.nc" if kind == "file" else "out"
    (tmp_path / "a_file.nc").write_text("x")
    (tmp_path / "a_folder.nc").mkdir()
    if case == "wrong_kind":  # a folder where a file is wanted, or a file for a folder
        target, needle = ("a_folder.nc", "is a folder") if kind == "file" else \
            ("a_file.nc", "is a file")
    elif case == "missing_parent":
        target, needle = str(Path("no_such_folder") / name), "does not exist"
    elif case == "parent_is_file":
        target, needle = str(Path("a_file.nc") / name), "is a file, not a folder"
    elif case == "read_only":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only folders")
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        target, needle = str(locked / name), "cannot write"
    else:
        folder = _refusing_folder()
        if folder is None:
            pytest.skip("no file system here refuses writes")
        target, needle = str(folder / name), "cannot write"
    code, _, err, seconds = run(capsys, command, *extra, flag, target)
    assert_refused(code, err, seconds, needle)
    assert flag in err


def test_a_missing_parent_folder_is_never_created(capsys, tmp_path, no_work):
    for argv in (["run", "--out"], ["report", "--out"], ["figures", "--out"],
                 ["simulate", "--out"]):
        target = tmp_path / "a" / "b"
        code, _, err, seconds = run(capsys, *argv, str(target / "x.nc"))
        assert_refused(code, err, seconds, "does not exist")
        assert not (tmp_path / "a").exists()


# --- 6: faults after the work: one line, exit 3 -----------------------------------------
def test_disk_full_after_the_work_is_an_io_error(capsys, tmp_path, monkeypatch):
    def write(ds, path):  # the whole file is written after the work (netcdf_files)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    traj = SimpleNamespace(summary=lambda: {"follows_design": True},
                           to_xarray=lambda: None)
    monkeypatch.setattr(simulate_command, "simulate", lambda *a, **k: traj)
    monkeypatch.setattr(simulate_command, "write_netcdf", write)
    out = tmp_path / "t.nc"
    code, _, err, seconds = run(capsys, "simulate", "--json", "--out", str(out))
    assert_refused(code, err, seconds, "No space left on device", exit_code=3)
    assert str(out) in err and EXIT_INFRASTRUCTURE == 3


@pytest.mark.parametrize("error", ["locked", "batches"])
def test_store_and_executor_errors_exit_3(error, capsys, tmp_path, monkeypatch):
    import tetherdeploy.sweeps
    from tetherdeploy.result_store import BatchFailedError, StoreLockedError

    exc = StoreLockedError("s.nc.partial is locked by\n pid 1") if error == "locked" else \
        BatchFailedError([], "1 of 2 batches failed")

    def fail(*args, **kwargs):
        raise exc

    monkeypatch.setattr(tetherdeploy.sweeps, "sweep", fail)
    code, _, err, seconds = run(capsys, "sweep", "--param", "deployment.turns=60,70",
                                "--serial", "--out", str(tmp_path / "s.nc"))
    assert_refused(code, err, seconds, exit_code=3)


# --- 7: Dask scheduler addresses ------------------------------------------------------
@pytest.mark.parametrize("address", ["foo", "udp://127.0.0.1:8786", "tcp://", "tcp://host",
                                     "tcp://host:port", "tcp://host:0"])
@pytest.mark.parametrize("command", ["sweep", "montecarlo", "figures"])
def test_bad_scheduler_addresses_are_refused_at_once(command, address, capsys, tmp_path,
                                                     monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    extra = {"sweep": ["--param", "deployment.turns=60,70", "--out", "x.nc"],
             "montecarlo": ["--runs", "2", "--seed", "1", "--out", "x.nc"],
             "figures": []}[command]
    code, _, err, seconds = run(capsys, command, *extra, "--scheduler", address)
    assert_refused(code, err, seconds, "--scheduler")
    assert seconds < 1.0


# --- 8: Ctrl-C while starting --------------------------------------------------------
STARTUP_INTERRUPT = """
import runpy, sys
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "tetherdeploy.cli.design_commands":
            raise KeyboardInterrupt
sys.meta_path.insert(0, Interrupt())
sys.argv = ["tetherdeploy", "design"]
"""
#: ``python -m tetherdeploy``, and the console script's ``tetherdeploy.cli:main``.
ENTRIES = {"module": 'runpy.run_module("tetherdeploy", run_name="__main__", alter_sys=True)',
           "console": "from tetherdeploy.cli import main\nsys.exit(main())"}


@pytest.mark.parametrize("entry", sorted(ENTRIES))
def test_ctrl_c_while_importing_the_command_line_exits_130(entry):
    p = subprocess.run([sys.executable, "-c", STARTUP_INTERRUPT + ENTRIES[entry]],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 130, p.stderr
    assert "Traceback" not in p.stderr and p.stderr.count("\n") == 1
    assert "interrupted" in p.stderr


# --- 9: messages name the flags the user typed ------------------------------------------
@pytest.mark.parametrize("command,message,expected", [
    ("simulate", "t_end = 10.0 is not allowed: expected >= 50 s",
     "--t-end = 10.0 is not allowed: expected >= 50 s"),
    ("montecarlo", "t_end = 10.0 is not allowed", "--t-end = 10.0 is not allowed"),
    ("sweep", "model 'foo' is not allowed: choose one of rigid",
     "--model 'foo' is not allowed: choose one of rigid"),
    ("report", "model = 'foo' is not allowed", "--model = 'foo' is not allowed"),
    ("sweep", "the partial store belongs to another study:\n run with restart=True",
     "the partial store belongs to another study: run with --restart"),
    ("simulate", "--no-compensate is not allowed: the rigid model has no cable",
     "--no-compensate is not allowed: the rigid model has no cable"),
    ("simulate", "deployment.turns = 10 is singular", "deployment.turns = 10 is singular"),
    ("range", "grid = 1 is not allowed", "--grid = 1 is not allowed"),
    ("sweep", "scheduler tcp://127.0.0.1:1: no Dask scheduler answered within 5 s",
     "--scheduler tcp://127.0.0.1:1: no Dask scheduler answered within 5 s"),
    ("montecarlo", "the scheduler went away", "the scheduler went away"),
])
def test_parameter_names_become_flags(command, message, expected):
    assert flag_message(ValueError(message), command) == expected


def test_simulate_and_montecarlo_name_t_end_by_its_flag(capsys, tmp_path):
    for argv in (["simulate", "--t-end", "10"],
                 ["montecarlo", "--runs", "2", "--seed", "1", "--serial", "--t-end", "10",
                  "--out", str(tmp_path / "x.nc")]):
        code, _, err, seconds = run(capsys, *argv)
        assert_refused(code, err, seconds, "--t-end")
        assert "t_end" not in err
