"""The bead chain's table and parameters from a scenario's design, for the bead tests."""

from __future__ import annotations

import numpy as np

from tetherdeploy import Scenario, design
from tetherdeploy.core.models.protocol import model_parameters
from tetherdeploy.core.models.reel_table import build_table

#: The reduced mass the bead tests' parameters carry, kg (the chain's own masses rule).
REDUCED_MASS = 5.0


def design_table(s: Scenario):
    """Return ``(design, table, base)``: the reel and tension programs of ``s``'s design
    as a table and the model parameters on its grid (no damping)."""
    d = design(s)
    P = d.programs
    table, grid = build_table(d.t, [(P["reel_length"], P["reel_speed"], P["reel_accel"]),
                                    (P["tension"], P["tension_rate"],
                                     np.gradient(P["tension_rate"], d.t))])
    base = model_parameters(s.orbit.rate, REDUCED_MASS, s.tether.axial_stiffness, 0.0, grid)
    return d, table, base
