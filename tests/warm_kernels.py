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
    from tetherdeploy.core import compile_cache, integrate

    for name in names:
        spec = compile_cache._model(name)
        integrate.compile_kernel(spec.rhs, spec.monitor, n_states=spec.size, wait=False)


def _closed_loop_and_summary() -> None:
    from tetherdeploy.core import closed_loop, compile_cache

    spec = compile_cache._model("elastic")
    closed_loop.compile_kernel(spec.rhs, spec.monitor, wait=False)
    compile_cache.warm_summary()


#: Groups of about equal cold compile time (compile_cache.COMPILE_SECONDS).
GROUPS = (
    (_law, lambda: _models("rigid", "cartesian", "payout")),
    (lambda: _models("elastic", "elastic_reel"), _closed_loop_and_summary),
)


def main(group: int) -> None:
    for step in GROUPS[group]:
        step()


if __name__ == "__main__":
    main(int(sys.argv[1]))
