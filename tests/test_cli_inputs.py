"""Bad input through the command line: "did you mean", typed values, bounded sizes and
magnitudes, capped echoes, TOML files that are not scenarios, a --scheduler that is
not Dask, one-line warnings; and Ctrl-C / SIGTERM at any moment (one line, 130 / 143).

The refusals come before any work (the library's work functions fail the test if
called); the signal tests run the real entry point in a subprocess.
"""

import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import pytest

from tetherdeploy.cli import build_parser, design_commands, main
from tetherdeploy.cli import common as cli_common
from tetherdeploy.cli.common import SIZE_LIMITS, probe_scheduler
from tetherdeploy.errors import ExecutorError, ScenarioError
from tetherdeploy.scenario import ECHO_LIMIT, MAX_TOML_BYTES


def run(capsys, *argv):
    """Run the command line in-process; return (exit code, stdout, stderr)."""
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def refused(code, err, *needles, exit_code=2):
    """Assert one line on stderr, no traceback, the exit code and every needle."""
    assert code == exit_code, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err


# --- did you mean, and values of the right type -------------------------------------
@pytest.mark.parametrize("text,needle", [
    ("[tether]\nend_mas = 4.0\n", "did you mean 'tether.end_mass'?"),
    ("[tethr]\nend_mass = 4.0\n", "did you mean 'tether'?"),
    ("[deployment]\nend_mass = 4.0\n", "did you mean 'tether.end_mass'?"),
    ("end_mass = 4.0\n", "did you mean 'tether.end_mass'?"),
    ('[tether]\nend_mass = "4"\n', "tether.end_mass = '4' is text, not a number"),
    ("[tether]\nend_mass = true\n", "tether.end_mass = True is not a number"),
    ("[tether]\nend_mass = [4.0]\n", "tether.end_mass is an array"),
    ("[tether]\nsegments = 2.5\n", "tether.segments = 2.5 is not allowed: expected an "
     "integer from 1 to 400"),
    ("[uncertainty]\nreel_lag = -1\n", "uncertainty.reel_lag = '-1' is not allowed"),
    ('[uncertainty]\nreel_lag = "uniform(-0.1, 0.1)"\n', "uncertainty.reel_lag"),
    ('[uncertainty]\nreel_lag = "normal(-0.1, 0.01)"\n', "uncertainty.reel_lag"),
])
@pytest.mark.parametrize("command", ["scenario", "design"])
def test_a_bad_scenario_file_is_refused_naming_the_key(command, text, needle, capsys,
                                                       tmp_path, no_work):
    path = tmp_path / "s.toml"
    path.write_text(text)
    code, out, err = run(capsys, command, "--config", str(path))
    refused(code, err, needle, "--config")
    assert out == ""


@pytest.mark.parametrize("setting,needle", [
    ("tether.end_mas=4", "did you mean 'tether.end_mass'?"),
    ("deployment.end_mass=4", "did you mean 'tether.end_mass'?"),
    ("turns=80", "did you mean 'deployment.turns'?"),
    ("tether.end_mass=true", "tether.end_mass = 'true' is not a number"),
    ("tether.segments=2.5", "tether.segments = 2.5 is not allowed"),
    ("uncertainty.reel_lag=-1", "uncertainty.reel_lag = '-1' is not allowed"),
])
def test_a_bad_set_is_refused_naming_the_key(setting, needle, capsys, no_work):
    code, _, err = run(capsys, "design", "--set", setting)
    refused(code, err, needle)


def test_set_values_are_read_as_numbers(capsys):
    code, out, err = run(capsys, "scenario", "--set", "tether.end_mass=4",
                         "--set", "tether.segments=12", "--set", "uncertainty.reel_lag=0.5")
    assert code == 0, err
    assert "end_mass = 4.0" in out and "segments = 12 " in out
    assert 'reel_lag = "0.5"' in out


def test_a_byte_order_mark_is_accepted(capsys, tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf[tether]\nend_mass = 4.0\n")
    code, out, err = run(capsys, "scenario", "--config", str(path))
    assert code == 0, err
    assert "end_mass = 4.0" in out


# --- files that are not scenario files ------------------------------------------------
def _deep(depth: int) -> str:
    return "[tether]\nend_mass = " + "[" * depth + "]" * depth + "\n"


@pytest.mark.parametrize("kind", ["digits", "deep5000", "deep100000", "big", "dev_zero",
                                  "fifo"])
def test_a_file_that_is_no_scenario_is_refused_at_once(kind, capsys, tmp_path, no_work):
    path = tmp_path / f"{kind}.toml"
    if kind == "digits":
        path.write_text("[tether]\nsegments = " + "7" * 5001 + "\n")
        needle = "an integer of more than 4300 digits (line 2)"
    elif kind.startswith("deep"):
        path.write_text(_deep(int(kind[4:])))
        needle = "nested too deep"
    elif kind == "big":
        path.write_text("# padding\n" * (MAX_TOML_BYTES // 10 + 1))
        needle = "expected a scenario TOML file of at most 1048576 bytes"
    elif kind == "dev_zero":
        if not Path("/dev/zero").exists():
            pytest.skip("no /dev/zero here")
        path = Path("/dev/zero")
        needle = "is not a regular file"
    else:
        if not hasattr(os, "mkfifo"):
            pytest.skip("no named pipes here")
        os.mkfifo(path)  # opening it would wait for a writer forever
        needle = "is not a regular file"
    start = time.perf_counter()
    code, _, err = run(capsys, "design", "--config", str(path))
    refused(code, err, needle, "--config")
    assert time.perf_counter() - start < 10.0


def test_the_scenario_api_reads_files_as_the_command_line_does(tmp_path):
    from tetherdeploy import Scenario

    path = tmp_path / "s.toml"
    path.write_bytes(b"\xef\xbb\xbf[tether]\nend_mass = 4.0\n")
    assert Scenario.from_toml(path).tether.end_mass == 4.0
    path.write_text(_deep(5000))
    with pytest.raises(ScenarioError, match="nested too deep"):
        Scenario.from_toml(path)
    with pytest.raises(ScenarioError, match="is text, not a number"):
        Scenario.from_dict({"tether": {"end_mass": "4"}})
    assert Scenario.default().with_overrides({"tether.end_mass": "4"}).tether.end_mass == 4.0


# --- sizes and magnitudes, before any work -------------------------------------------
SIZES = [
    (["range", "deployment.turns", "--from", "45", "--to", "90", "--grid"], "--grid"),
    (["pareto", "--vary", "deployment.turns=45:90", "--objectives",
      "deployment.duration,max_reel_speed", "--out", "p.nc", "--points"], "--points"),
    (["sweep", "--param", "deployment.turns=60,70", "--out", "s.nc", "--serial",
      "--time-samples"], "--time-samples"),
    (["sweep", "--param", "deployment.turns=60,70", "--out", "s.nc", "--workers"],
     "--workers"),
    (["montecarlo", "--runs", "2", "--seed", "1", "--out", "m.nc", "--dask-workers"],
     "--dask-workers"),
    (["montecarlo", "--runs", "2", "--seed", "1", "--out", "m.nc", "--serial",
      "--batch-size"], "--batch-size"),
]


@pytest.mark.parametrize("argv,flag", SIZES, ids=[f for _, f in SIZES])
def test_every_size_option_has_a_cap_checked_before_any_work(argv, flag, capsys, tmp_path,
                                                            monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    cap = next(c for f, c in SIZE_LIMITS.values() if f == flag)
    code, _, err = run(capsys, *argv, "1000000000000")
    refused(code, err, f"{flag} 1000000000000 is not allowed: expected at most {cap}")
    assert not list(tmp_path.iterdir())
    parser = build_parser()._subparsers._group_actions[0].choices[argv[0]]
    action = next(a for a in parser._actions if flag in a.option_strings)
    assert f"(at most {cap})" in action.help  # the cap is documented in --help


def _montecarlo(tmp_path):
    return ["--runs", "2", "--seed", "1", "--serial", "--out", str(tmp_path / "m.nc")]


@pytest.mark.parametrize("setting,needle", [
    ("deployment.initial_length=1e-320", "deployment.initial_length = 1e-320 is not allowed"
     " (a subnormal number"),
    ("tether.end_mass=1e-320", "tether.end_mass = 1e-320 is not allowed (a subnormal"),
    ("tether.end_mass=1e-12", "expected a number >= 1e-09 (kg)"),
    ("deployment.initial_length=1e-9", "expected a number >= 1e-06 (m)"),
])
@pytest.mark.parametrize("command", ["design", "simulate", "run", "report", "montecarlo"])
def test_subnormal_and_unphysical_magnitudes_are_refused(command, setting, needle, capsys,
                                                         tmp_path, monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    extra = _montecarlo(tmp_path) if command == "montecarlo" else []
    code, _, err = run(capsys, command, *extra, "--set", setting)
    refused(code, err, needle)


def test_length_noise_in_closed_loop_is_bounded(capsys, no_work):
    code, _, err = run(capsys, "simulate", "--set", "control.mode=closed",
                       "--set", "control.noise_length=1e308")
    refused(code, err, "control.noise_length = 1e+308 is not allowed", "0.4 m")
    code, _, err = run(capsys, "scenario", "--set", "control.mode=closed",
                       "--set", "control.noise_length=0.4")
    assert code == 0, err


@pytest.mark.parametrize("argv", [
    ["design", "--set", "tether.end_mass=" + "x" * 100_000],
    ["design", "--set", "x" * 100_000],
    ["design", "--set", "tether.end_mass" + "x" * 100_000 + "=1"],
    ["range", "deployment.turns", "--from", "1", "--to", "2", "--grid", "9" * 100_000],
])
def test_a_long_value_is_echoed_capped(argv, capsys, no_work):
    code, _, err = run(capsys, *argv)
    refused(code, err)
    assert len(err) < 12 * ECHO_LIMIT + 400, f"{len(err)} characters echoed"
    assert "..." in err


def test_a_long_value_in_a_file_is_echoed_capped(capsys, tmp_path, no_work):
    path = tmp_path / "s.toml"
    path.write_text('[tether]\nend_mass = "' + "9" * 500_000 + '"\n')
    code, _, err = run(capsys, "design", "--config", str(path))
    refused(code, err, "tether.end_mass", "(500002 characters)")
    assert len(err) < 600


# --- warnings ---------------------------------------------------------------------------
def test_a_warning_is_one_line(capsys, monkeypatch):
    real = design_commands.design

    def design(scenario):
        warnings.warn("discarding batch file b-0.nc: its checksum does not match\n the "
                      "manifest's; it is computed again", UserWarning, stacklevel=2)
        return real(scenario)

    monkeypatch.setattr(design_commands, "design", design)
    shown = warnings.showwarning
    code, _, err = run(capsys, "design")
    assert code == 0, err
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    assert lines == ["tetherdeploy design: warning: discarding batch file b-0.nc: its "
                     "checksum does not match the manifest's; it is computed again"]
    assert warnings.showwarning is shown  # put back


# --- a --scheduler that is not a Dask scheduler ---------------------------------------
def _server(reply: bytes | None) -> str:
    """Start a TCP server on 127.0.0.1 that sends `reply` (None: nothing) to one client."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()

    def serve():
        with srv:
            conn, _ = srv.accept()
            with conn:
                if reply is not None:
                    conn.sendall(reply)
                time.sleep(2.0)

    threading.Thread(target=serve, daemon=True).start()
    return f"tcp://127.0.0.1:{srv.getsockname()[1]}"


@pytest.mark.parametrize("reply", [b"HTTP/1.1 400 Bad Request\r\n\r\n",
                                   random.Random(0).randbytes(64),  # the same in every run
                                   b"\x00\x01", b"\x00" * 8])
@pytest.mark.parametrize("command", ["sweep", "montecarlo"])
def test_a_host_that_is_not_dask_is_refused_naming_the_scheduler(command, reply, capsys,
                                                                  tmp_path, monkeypatch,
                                                                  no_work):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli_common, "SCHEDULER_PROBE_TIMEOUT", 0.5)
    extra = {"sweep": ["--param", "deployment.turns=60,70", "--out", "x.nc"],
             "montecarlo": ["--runs", "2", "--seed", "1", "--out", "x.nc"]}[command]
    address = _server(reply)
    code, _, err = run(capsys, command, *extra, "--scheduler", address)
    if reply == b"\x00\x01":  # two bytes, then silence: no handshake in time
        refused(code, err, f"--scheduler {address}", "no Dask handshake", exit_code=3)
    else:
        refused(code, err, f"--scheduler {address}", "not a Dask scheduler")
    assert "EiB" not in err


def test_a_silent_host_is_an_infrastructure_fault():
    with pytest.raises(ExecutorError, match="sent no Dask handshake within 0.3 s"):
        probe_scheduler(_server(None), timeout=0.3)


def test_a_real_scheduler_passes_the_probe():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  dashboard_address=None) as cluster:
        probe_scheduler(cluster.scheduler_address, timeout=5.0)


# --- SIGTERM in-process: a KeyboardInterrupt, exit 143 ----------------------------------
def test_sigterm_during_a_command_is_one_line_and_143(capsys, monkeypatch):
    def design(scenario):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5.0)  # the handler raises here
        raise AssertionError("SIGTERM did not stop the command")

    monkeypatch.setattr(design_commands, "design", design)
    previous = signal.getsignal(signal.SIGTERM)
    code, _, err = run(capsys, "design")
    refused(code, err, "tetherdeploy design: terminated (SIGTERM)", exit_code=143)
    assert signal.getsignal(signal.SIGTERM) is previous  # main() put its handler back


def test_sigterm_in_a_command_that_says_what_is_kept_is_143(capsys, tmp_path, monkeypatch):
    import tetherdeploy.montecarlo as mc

    def batch(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5.0)
        raise AssertionError("SIGTERM did not stop the command")

    monkeypatch.setattr(mc, "run_batch", batch)
    code, _, err = run(capsys, "montecarlo", "--quiet", *_montecarlo(tmp_path))
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    assert code == 143 and len(lines) == 1, err
    assert "Run the same command again to resume" in lines[0]


# --- signals through the entry point (subprocesses) -------------------------------------
SLOW_EXIT = "import atexit, time\natexit.register(time.sleep, 3.0)\n"
ENTRY = ("import sys\nsys.argv = ['tetherdeploy', *{argv!r}]\n"
         "from tetherdeploy.__main__ import entry\nentry()\n")


def _handles_sigterm(pid: int) -> bool:
    """True once the process catches SIGTERM (/proc/PID/status, SigCgt)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return False


def _start(argv, prelude=""):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(Path(__file__).parents[1] / "src"), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-c", prelude + ENTRY.format(argv=argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)


def _wait_for_line(p, start: str) -> None:
    for line in p.stdout:
        if line.startswith(start):
            return
    raise AssertionError(f"no line starting {start!r}: {p.stderr.read()}")


SIGNALS = {"SIGINT": (signal.SIGINT, 130, "interrupted"),
           "SIGTERM": (signal.SIGTERM, 143, "terminated (SIGTERM)")}


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
@pytest.mark.parametrize("name", sorted(SIGNALS))
def test_a_signal_as_soon_as_the_entry_point_runs(name):
    signum, exit_code, word = SIGNALS[name]
    p = _start(["design"])
    deadline = time.monotonic() + 120
    while not _handles_sigterm(p.pid):
        assert p.poll() is None and time.monotonic() < deadline, "no handler installed"
        time.sleep(0.002)
    p.send_signal(signum)
    _, err = p.communicate(timeout=120)
    assert p.returncode == exit_code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert word in err


@pytest.mark.parametrize("name", sorted(SIGNALS))
def test_a_signal_after_the_last_line_while_exiting(name):
    """The exit takes a while (3 s of exit functions here): the signal is one line."""
    signum, exit_code, word = SIGNALS[name]
    p = _start(["design"], prelude=SLOW_EXIT)
    _wait_for_line(p, "FEASIBLE")
    time.sleep(0.3)
    p.send_signal(signum)
    _, err = p.communicate(timeout=120)
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    assert p.returncode == exit_code, err
    assert lines == [f"tetherdeploy design: {word} as it exited; it had finished, its "
                     "output is complete"]


@pytest.mark.parametrize("name", sorted(SIGNALS))
@pytest.mark.parametrize("delay", [0.0, 0.2])
def test_a_signal_right_after_the_last_line_never_kills_silently(name, delay):
    signum, exit_code, word = SIGNALS[name]
    p = _start(["design"])
    _wait_for_line(p, "FEASIBLE")
    time.sleep(delay)
    p.send_signal(signum)
    _, err = p.communicate(timeout=120)
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    # Either it had exited (0, nothing to say) or it says so: never killed by the signal.
    assert (p.returncode, lines) == (0, []) or (p.returncode == exit_code and len(lines) == 1
                                                and word in lines[0]), (p.returncode, err)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SIGNALS))
def test_a_signal_in_a_sweep_on_worker_processes_leaks_nothing(name, tmp_path):
    signum, exit_code, _ = SIGNALS[name]
    out = tmp_path / "s.nc"
    p = _start(["sweep", "--param", "deployment.turns=60:80:4000", "--batch-size", "20",
                "--workers", "2", "--quiet", "--out", str(out)])
    partial = out.with_name(out.name + ".partial")
    deadline = time.monotonic() + 600
    while not (partial.is_dir() and any(partial.glob("items-*.npz"))):  # a batch is done
        assert p.poll() is None and time.monotonic() < deadline, p.stderr.read()
        time.sleep(0.02)
    p.send_signal(signum)
    _, err = p.communicate(timeout=240)
    assert p.returncode == exit_code, err
    assert "leaked" not in err and "Traceback" not in err, err
    assert "the finished points are kept in" in err.strip().splitlines()[-1]
