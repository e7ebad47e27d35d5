"""Suite-wide markers.

``numeric``: the tests of the numerical kernels (the law, the integrator, the compiled
loops, the executors' bit-identity). ``.ci/run`` runs them a second time on other CPU
kernels (another ``OPENBLAS_CORETYPE``, one BLAS thread, NumPy without its AVX-512
loops), so that a tolerance that sits at one machine's rounding fails in CI.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

NUMERIC_MODULES = frozenset({
    "test_cable_mass", "test_closed_loop_compiled", "test_design", "test_dop853_vs_scipy",
    "test_executors", "test_integrate", "test_integrate_speed", "test_law_kernel",
    "test_length_program", "test_orbit_law", "test_orbit_motion", "test_pitch_program",
    "test_ranges_and_solve", "test_replan", "test_run_speedups", "test_segment_law",
    "test_uncertainty",
})


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile the suite's kernels once, side by side, before the xdist workers start.

    Each worker would otherwise compile every kernel it needs, both the same ones at the
    same moment (tests/warm_kernels.py says which). Only in the controlling process of
    a run on several workers; ``TETHERDEPLOY_NO_WARMUP=1`` skips it. A warm cache costs
    the two processes' imports and cache loads (a few seconds).
    """
    config = session.config
    if hasattr(config, "workerinput") or os.environ.get("TETHERDEPLOY_NO_WARMUP") == "1":
        return
    if not getattr(config.option, "numprocesses", None):
        return
    script = Path(__file__).with_name("warm_kernels.py")
    start = time.perf_counter()
    children = [subprocess.Popen([sys.executable, str(script), str(group)],
                                 stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
                for group in range(2)]
    errors = [child.communicate()[1].strip() for child in children]
    failed = [err for child, err in zip(children, errors, strict=True) if child.returncode]
    took = time.perf_counter() - start
    # A failed warm-up is not a test failure: the tests then compile what they need.
    note = f"; failed: {(failed[0].splitlines() or ['no message'])[-1]}" if failed else ""
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"kernels compiled or loaded in {took:.0f} s before the workers"
                            f"{note}")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.module is not None and item.module.__name__.rsplit(".", 1)[-1] in NUMERIC_MODULES:
            item.add_marker(pytest.mark.numeric)


@pytest.fixture(autouse=True)
def same_signal_handlers_for_every_test(request):
    """Put back SIGINT's and SIGTERM's dispositions if a test changed them, and say so.

    A disposition left behind is inherited by the processes later tests start: a
    ``SIG_IGN`` left for SIGINT would make a study started by a later test deaf to Ctrl-C.
    """
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for signum, handler in before.items():
        if signal.getsignal(signum) is not handler and handler is not None:
            signal.signal(signum, handler)
            warnings.warn(f"{request.node.nodeid} left {signal.Signals(signum).name}'s "
                          "handler changed; put back", stacklevel=1)


@pytest.fixture
def no_work(monkeypatch):
    """Replace every function that computes by one that fails the test when called.

    For the tests that a command refuses bad input before any work starts.
    """
    import tetherdeploy.feedforward
    import tetherdeploy.montecarlo
    import tetherdeploy.optimization
    import tetherdeploy.paper_figures
    import tetherdeploy.permissible
    import tetherdeploy.report
    import tetherdeploy.simulation
    import tetherdeploy.sweeps
    from tetherdeploy.cli import (
        design_commands,
        export_command,
        montecarlo_command,
        optimize_command,
        simulate_command,
    )

    def work(*args, **kwargs):
        raise AssertionError("the work started before the arguments were checked")

    targets = [
        (design_commands, "design"), (design_commands, "permissible_ranges"),
        (design_commands, "solve_for"), (simulate_command, "simulate"),
        (montecarlo_command, "monte_carlo"), (optimize_command, "pareto"),
        (tetherdeploy.sweeps, "sweep"), (tetherdeploy.paper_figures, "write_figures"),
        (tetherdeploy.report, "write_report"), (tetherdeploy.feedforward, "design"),
        (tetherdeploy.simulation, "simulate"), (tetherdeploy.montecarlo, "monte_carlo"),
        (tetherdeploy.optimization, "pareto"),
        (tetherdeploy.permissible, "permissible_ranges"),
        (export_command, "design"), (export_command, "simulate"),
    ]
    # The package resolves its exports lazily and keeps what it found: patch those first
    # (monkeypatch resolves and records the real function), so that a patched function
    # found through ``tetherdeploy.NAME`` is not kept after the test.
    for name in {name for _, name in targets} & set(tetherdeploy.__all__):
        monkeypatch.setattr(tetherdeploy, name, work, raising=False)
    for module, name in targets:
        monkeypatch.setattr(module, name, work)
