"""Domain exceptions and per-sample status codes.

Single calls raise a :class:`TetherDeployError` (a ``ValueError``) whose message names
the parameter, its value and what is allowed; batch work stores a :class:`Status` code
and a reason string per sample instead, and keeps going.
"""

from __future__ import annotations

import enum


class TetherDeployError(ValueError):
    """Base class of every error the library raises on purpose."""


class ScenarioError(TetherDeployError):
    """A scenario key is unknown, or its value is not allowed."""


class SingularLawError(TetherDeployError):
    """The length law is singular: the absolute spin ``omega + theta'`` reaches zero."""


class SolveError(TetherDeployError):
    """An inverse-design or root-finding problem has no solution in the given bounds."""


class Status(enum.IntEnum):
    """Outcome of one sample of a batch (sweep point, Monte Carlo run)."""

    OK = 0
    INFEASIBLE = 1
    SINGULAR = 2
    INVALID = 3
    INTEGRATION_FAILED = 4
    ERROR = 5
