"""tetherdeploy: design and verify the deployment of a rotating two-body space tether.

The public API: everything a user or the command line needs is re-exported here, and
``__all__`` lists it. The implementation modules are named after what they hold
(``feedforward``, ``simulation``, ``sweeps``, ...), so no module is shadowed by a
function of the same name.
"""

# First: tetherdeploy.core sets NUMBA_CACHE_DIR (core/compile_cache.py) before Numba loads.
import tetherdeploy.core  # noqa: F401
from tetherdeploy.core.models.protocol import InitialConditions, Model
from tetherdeploy.errors import (
    ScenarioError,
    SingularLawError,
    SolveError,
    Status,
    TetherDeployError,
)
from tetherdeploy.executors import make_executor
from tetherdeploy.feedforward import SUMMARY_UNITS, Design, design, design_batch
from tetherdeploy.hardware import ERROR_KEYS
from tetherdeploy.inverse_design import SolveResult, solve_for
from tetherdeploy.montecarlo import (
    MonteCarloResult,
    comparison_table,
    load_montecarlo,
    monte_carlo,
)
from tetherdeploy.optimization import OptimizeResult, optimize, pareto
from tetherdeploy.permissible import RangeResult, permissible_ranges
from tetherdeploy.region import region_map
from tetherdeploy.report import write_report
from tetherdeploy.scenario import Scenario, valid_keys
from tetherdeploy.simulation import MODELS, SIMULATION_SUMMARY_UNITS, Trajectory, simulate
from tetherdeploy.sweeps import open_sweep, sweep
from tetherdeploy.uncertainty import REFERENCE_SET

__all__ = [
    "Design",
    "ERROR_KEYS",
    "InitialConditions",
    "MODELS",
    "Model",
    "MonteCarloResult",
    "OptimizeResult",
    "REFERENCE_SET",
    "RangeResult",
    "SIMULATION_SUMMARY_UNITS",
    "SUMMARY_UNITS",
    "Scenario",
    "ScenarioError",
    "SingularLawError",
    "SolveError",
    "SolveResult",
    "Status",
    "TetherDeployError",
    "Trajectory",
    "__version__",
    "comparison_table",
    "design",
    "design_batch",
    "load_montecarlo",
    "make_executor",
    "monte_carlo",
    "open_sweep",
    "optimize",
    "pareto",
    "permissible_ranges",
    "region_map",
    "simulate",
    "solve_for",
    "sweep",
    "valid_keys",
    "write_figures",
    "write_report",
]


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("tetherdeploy")
    except Exception:  # noqa: BLE001 - an uninstalled checkout still imports
        return "0+unknown"


__version__ = _version()


def __getattr__(name: str):
    # The paper's figures pull in Matplotlib: imported on first use only.
    if name == "write_figures":
        from tetherdeploy.paper_figures import write_figures

        return write_figures
    raise AttributeError(f"module 'tetherdeploy' has no attribute {name!r}")
