"""Compile the kernels the test suite needs into Numba's disk cache, one group per process.

``python tests/warm_kernels.py N`` compiles (or loads, when cached) group ``N``.
``tests/conftest.py`` runs the groups side by side before pytest-xdist starts its
workers, so that each kernel compiles once, on its own core, instead of once in every
worker that needs it (two workers compiling the law and the same model kernels at the
same moment was about half of a cold run's compile time).
"""

from __future__ import annotations

import sys


def _law() -> None:
    from dataclasses import replace

    import tetherdeploy

    scenario = tetherdeploy.Scenario.default()
    tetherdeploy.design(scenario)  # the massless law kernel
    heavy = replace(scenario, tether=replace(scenario.tether, linear_density=0.001))
    tetherdeploy.design(heavy)  # the law with cable mass


def _models(*names: str) -> None:
    from tetherdeploy.compile_cache import _compile_model

    for name in names:  # the bead chain: its one kernel for any number of segments
        _compile_model(name)


def _closed_loop(name: str) -> None:
    from tetherdeploy.core import closed_loop
    from tetherdeploy.core.models import get_model

    spec = get_model(name)
    closed_loop.compile_kernel(spec.rhs, spec.monitor, n_states=spec.size,
                               output_row=spec.output_row, output_rows=spec.output_rows,
                               wait=False)


def _shared_integrator() -> None:
    from tetherdeploy.core import integrate

    integrate.dop853  # noqa: B018 (compiled on first access: the tests' own right-hand sides)


def _summary() -> None:
    from tetherdeploy import compile_cache

    compile_cache.warm_summary()


#: Two groups of about equal cold compile time, measured on a loaded 2-core machine (a
#: closed loop costs about four model kernels, the law about one).
GROUPS = (
    (_law, lambda: _models("rigid", "cartesian", "payout"), lambda: _closed_loop("elastic")),
    (lambda: _models("elastic", "elastic_reel", "beads"), lambda: _closed_loop("elastic_reel"),
     _summary, _shared_integrator),
)


def main(group: int) -> None:
    for step in GROUPS[group]:
        step()


if __name__ == "__main__":
    main(int(sys.argv[1]))
