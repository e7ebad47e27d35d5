"""tetherdeploy: design and verify the deployment of a rotating two-body space tether.

The public API; everything a user or the command line needs is re-exported here.
"""

from tetherdeploy.errors import (
    ScenarioError,
    SingularLawError,
    SolveError,
    Status,
    TetherDeployError,
)
from tetherdeploy.feedforward import SUMMARY_UNITS, Design, design, design_batch
from tetherdeploy.flight import FLIGHT_SUMMARY_UNITS, Flight, Plant, deploy, fly, plant, prepare
from tetherdeploy.inverse_design import SolveResult, solve_for
from tetherdeploy.montecarlo import (
    MonteCarloResult,
    comparison_table,
    load_montecarlo,
    monte_carlo,
)
from tetherdeploy.permissible import RangeResult, permissible_ranges
from tetherdeploy.region import region_map
from tetherdeploy.report import write_report
from tetherdeploy.scenario import Scenario, valid_keys
from tetherdeploy.simulation import (
    LENGTH_TOLERANCE,
    MODELS,
    SIMULATION_SUMMARY_UNITS,
    SPIN_RATE_TOLERANCE,
    Trajectory,
    check_t_end,
    simulate,
)
from tetherdeploy.sweeps import open_sweep, sweep
from tetherdeploy.uncertainty import REFERENCE_SET

__all__ = [
    "LENGTH_TOLERANCE",
    "MODELS",
    "SIMULATION_SUMMARY_UNITS",
    "SPIN_RATE_TOLERANCE",
    "Trajectory",
    "check_t_end",
    "simulate",
    "SUMMARY_UNITS",
    "RangeResult",
    "SolveResult",
    "Design",
    "Scenario",
    "ScenarioError",
    "SingularLawError",
    "SolveError",
    "Status",
    "TetherDeployError",
    "design",
    "design_batch",
    "permissible_ranges",
    "open_sweep",
    "region_map",
    "sweep",
    "write_report",
    "solve_for",
    "valid_keys",
    "FLIGHT_SUMMARY_UNITS",
    "REFERENCE_SET",
    "Flight",
    "MonteCarloResult",
    "Plant",
    "comparison_table",
    "deploy",
    "fly",
    "load_montecarlo",
    "monte_carlo",
    "plant",
    "prepare",
]
