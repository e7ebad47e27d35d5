"""tetherdeploy: design and verify the deployment of a rotating two-body space tether.

The public API: everything a user or the command line needs is re-exported here, and
``__all__`` lists it. The implementation modules are named after what they hold
(``feedforward``, ``simulation``, ``sweeps``, ...), so no module is shadowed by a
function of the same name.

The names are imported on first use (PEP 562): ``import tetherdeploy`` costs a few
milliseconds instead of the second that NumPy, SciPy, Numba, xarray and Dask take, so a
command line that is interrupted or refused early never waits for them.
"""

from __future__ import annotations

import importlib
import sys
from typing import TYPE_CHECKING


class _ConfigureCacheFirst:
    """Point Numba's cache at the per-user, per-version directory (compile_cache.py)
    just before ``tetherdeploy.core`` is first imported.

    Only modules under tetherdeploy.core import Numba, and importing any of them imports
    that package first: this finder sees it, configures the cache, removes itself and
    lets the ordinary finders import the package. The core itself imports nothing above
    it, so it cannot configure the cache on its own.
    """

    @classmethod
    def find_spec(cls, fullname, path=None, target=None):
        if fullname == "tetherdeploy.core":
            if cls in sys.meta_path:
                sys.meta_path.remove(cls)
            from tetherdeploy.compile_cache import configure

            configure()
        return None


if "tetherdeploy.core" not in sys.modules and _ConfigureCacheFirst not in sys.meta_path:
    sys.meta_path.insert(0, _ConfigureCacheFirst)

#: Public name -> the module that defines it.
_EXPORTS = {
    "Capabilities": "tetherdeploy.core.models.protocol",
    "InitialConditions": "tetherdeploy.core.models.protocol",
    "Model": "tetherdeploy.core.models.protocol",
    "CableModelError": "tetherdeploy.errors",
    "ExecutorError": "tetherdeploy.errors",
    "InfrastructureError": "tetherdeploy.errors",
    "ScenarioError": "tetherdeploy.errors",
    "SingularLawError": "tetherdeploy.errors",
    "SolveError": "tetherdeploy.errors",
    "Status": "tetherdeploy.errors",
    "StoreError": "tetherdeploy.errors",
    "TargetOutOfReachError": "tetherdeploy.errors",
    "TetherDeployError": "tetherdeploy.errors",
    "compare_laws": "tetherdeploy.comparison",
    "make_executor": "tetherdeploy.executors",
    "SUMMARY_UNITS": "tetherdeploy.feedforward",
    "Design": "tetherdeploy.feedforward",
    "design": "tetherdeploy.feedforward",
    "design_batch": "tetherdeploy.feedforward",
    "ReelTable": "tetherdeploy.flight_products",
    "read_reel_table": "tetherdeploy.flight_products",
    "reel_table": "tetherdeploy.flight_products",
    "write_oem": "tetherdeploy.flight_products",
    "write_reel_table": "tetherdeploy.flight_products",
    "ERROR_KEYS": "tetherdeploy.hardware",
    "design_law": "tetherdeploy.laws",
    "SolveResult": "tetherdeploy.inverse_design",
    "solve_for": "tetherdeploy.inverse_design",
    "MonteCarloResult": "tetherdeploy.montecarlo",
    "comparison_table": "tetherdeploy.montecarlo",
    "load_montecarlo": "tetherdeploy.montecarlo",
    "monte_carlo": "tetherdeploy.montecarlo",
    "OptimizeResult": "tetherdeploy.optimization",
    "optimize": "tetherdeploy.optimization",
    "pareto": "tetherdeploy.optimization",
    "write_figures": "tetherdeploy.paper_figures",
    "RangeResult": "tetherdeploy.permissible",
    "permissible_ranges": "tetherdeploy.permissible",
    "region_map": "tetherdeploy.region",
    "write_report": "tetherdeploy.report",
    "Scenario": "tetherdeploy.scenario",
    "valid_keys": "tetherdeploy.scenario",
    "FlightOptions": "tetherdeploy.simulation",
    "MODELS": "tetherdeploy.simulation",
    "SIMULATION_SUMMARY_UNITS": "tetherdeploy.simulation",
    "Trajectory": "tetherdeploy.simulation",
    "simulate": "tetherdeploy.simulation",
    "open_sweep": "tetherdeploy.sweeps",
    "sweep": "tetherdeploy.sweeps",
    "REFERENCE_SET": "tetherdeploy.uncertainty",
}

__all__ = [
    "CableModelError",
    "Capabilities",
    "Design",
    "ERROR_KEYS",
    "ExecutorError",
    "FlightOptions",
    "InfrastructureError",
    "InitialConditions",
    "MODELS",
    "Model",
    "MonteCarloResult",
    "OptimizeResult",
    "REFERENCE_SET",
    "RangeResult",
    "ReelTable",
    "SIMULATION_SUMMARY_UNITS",
    "SUMMARY_UNITS",
    "Scenario",
    "ScenarioError",
    "SingularLawError",
    "SolveError",
    "SolveResult",
    "Status",
    "StoreError",
    "TargetOutOfReachError",
    "TetherDeployError",
    "Trajectory",
    "__version__",
    "compare_laws",
    "comparison_table",
    "design",
    "design_batch",
    "design_law",
    "load_montecarlo",
    "make_executor",
    "monte_carlo",
    "open_sweep",
    "optimize",
    "pareto",
    "permissible_ranges",
    "read_reel_table",
    "reel_table",
    "region_map",
    "simulate",
    "solve_for",
    "sweep",
    "valid_keys",
    "write_figures",
    "write_oem",
    "write_reel_table",
    "write_report",
]

if TYPE_CHECKING:  # what static tools see; at run time the names load on first use
    from tetherdeploy.comparison import compare_laws
    from tetherdeploy.core.models.protocol import Capabilities, InitialConditions, Model
    from tetherdeploy.errors import (
        CableModelError,
        ExecutorError,
        InfrastructureError,
        ScenarioError,
        SingularLawError,
        SolveError,
        Status,
        StoreError,
        TargetOutOfReachError,
        TetherDeployError,
    )
    from tetherdeploy.executors import make_executor
    from tetherdeploy.feedforward import SUMMARY_UNITS, Design, design, design_batch
    from tetherdeploy.flight_products import (
        ReelTable,
        read_reel_table,
        reel_table,
        write_oem,
        write_reel_table,
    )
    from tetherdeploy.hardware import ERROR_KEYS
    from tetherdeploy.inverse_design import SolveResult, solve_for
    from tetherdeploy.laws import design_law
    from tetherdeploy.montecarlo import (
        MonteCarloResult,
        comparison_table,
        load_montecarlo,
        monte_carlo,
    )
    from tetherdeploy.optimization import OptimizeResult, optimize, pareto
    from tetherdeploy.paper_figures import write_figures
    from tetherdeploy.permissible import RangeResult, permissible_ranges
    from tetherdeploy.region import region_map
    from tetherdeploy.report import write_report
    from tetherdeploy.scenario import Scenario, valid_keys
    from tetherdeploy.simulation import (
        MODELS,
        SIMULATION_SUMMARY_UNITS,
        FlightOptions,
        Trajectory,
        simulate,
    )
    from tetherdeploy.sweeps import open_sweep, sweep
    from tetherdeploy.uncertainty import REFERENCE_SET


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("tetherdeploy")
    except Exception:  # noqa: BLE001 - an uninstalled checkout still imports
        return "0+unknown"


__version__ = _version()


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'tetherdeploy' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
