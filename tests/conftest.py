"""Suite-wide markers.

``numeric``: the tests of the numerical kernels (the law, the integrator, the compiled
loops, the executors' bit-identity). ``.ci/run`` runs them a second time on other CPU
kernels (another ``OPENBLAS_CORETYPE``, one BLAS thread, NumPy without its AVX-512
loops), so that a tolerance that sits at one machine's rounding fails in CI.
"""

from __future__ import annotations

import pytest

NUMERIC_MODULES = frozenset({
    "test_cable_mass", "test_closed_loop_compiled", "test_design", "test_dop853_vs_scipy",
    "test_executors", "test_integrate", "test_integrate_speed", "test_law_kernel",
    "test_length_program", "test_orbit_law", "test_orbit_motion", "test_pitch_program",
    "test_ranges_and_solve", "test_replan", "test_run_speedups", "test_segment_law",
    "test_uncertainty",
})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.module is not None and item.module.__name__.rsplit(".", 1)[-1] in NUMERIC_MODULES:
            item.add_marker(pytest.mark.numeric)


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
        montecarlo_command,
        optimize_command,
        simulate_command,
    )

    def work(*args, **kwargs):
        raise AssertionError("the work started before the arguments were checked")

    for module, name in [
        (design_commands, "design"), (design_commands, "permissible_ranges"),
        (design_commands, "solve_for"), (simulate_command, "simulate"),
        (montecarlo_command, "monte_carlo"), (optimize_command, "pareto"),
        (tetherdeploy.sweeps, "sweep"), (tetherdeploy.paper_figures, "write_figures"),
        (tetherdeploy.report, "write_report"), (tetherdeploy.feedforward, "design"),
        (tetherdeploy.simulation, "simulate"), (tetherdeploy.montecarlo, "monte_carlo"),
        (tetherdeploy.optimization, "pareto"),
        (tetherdeploy.permissible, "permissible_ranges"),
    ]:
        monkeypatch.setattr(module, name, work)
