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
    "test_length_program", "test_pitch_program", "test_ranges_and_solve", "test_replan",
    "test_run_speedups", "test_segment_law", "test_uncertainty",
})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.module is not None and item.module.__name__.rsplit(".", 1)[-1] in NUMERIC_MODULES:
            item.add_marker(pytest.mark.numeric)
