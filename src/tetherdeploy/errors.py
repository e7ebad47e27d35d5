"""Domain exceptions, per-sample status codes, and the exit code of each failure.

Single calls raise a :class:`TetherDeployError` (a ``ValueError``) whose message names
the parameter, its value and what is allowed; batch work stores a :class:`Status` code
and a reason string per sample instead, and keeps going.

Two families of errors, told apart by :attr:`TetherDeployError.exit_code`:

* **out of reach** (exit code :data:`EXIT_OUT_OF_REACH`, 1):
  :class:`TargetOutOfReachError`, a target that no design of the searched box reaches
  (the inputs are fine, the ask is impossible: the answer is the physics);
* **bad input** (exit code :data:`EXIT_BAD_INPUT`, 2): :class:`ScenarioError`,
  :class:`SingularLawError`, :class:`SolveError`, and a partial store that belongs to
  another study (``FingerprintMismatchError``: run with ``restart=True``);
* **I/O and infrastructure** (exit code :data:`EXIT_INFRASTRUCTURE`, 3):
  :class:`InfrastructureError` and its subclasses :class:`StoreError` (the partial
  store or the output file cannot be read or written, is locked by another run, or
  whole batches failed) and :class:`ExecutorError` (the workers cannot be reached or
  died). Re-running the same study after fixing the cause resumes it.

A command line maps an error to its exit code with ``exit_code_of(exc)``.
"""

from __future__ import annotations

import enum

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INFRASTRUCTURE",
    "EXIT_OUT_OF_REACH",
    "CableModelError",
    "ExecutorError",
    "InfrastructureError",
    "ScenarioError",
    "SingularLawError",
    "SolveError",
    "Status",
    "StoreError",
    "TargetOutOfReachError",
    "TetherDeployError",
    "exit_code_of",
    "integration_status",
    "sample_status",
]

#: Exit code of bad input: a key, a value, a path or a combination the tool refuses.
EXIT_BAD_INPUT = 2
#: Exit code of a target out of reach: the ask is impossible, as an infeasible design.
EXIT_OUT_OF_REACH = 1
#: Exit code of an I/O or infrastructure failure: disk full, permissions, a locked or
#: unreadable store, workers that died or cannot be reached. The inputs were fine;
#: re-running after fixing the cause resumes from the partial store.
EXIT_INFRASTRUCTURE = 3


class TetherDeployError(ValueError):
    """Base class of every error the library raises on purpose.

    Attributes
    ----------
    exit_code : int
        The command line's exit code for this error (class attribute).
    """

    exit_code = EXIT_BAD_INPUT


class ScenarioError(TetherDeployError):
    """A scenario key is unknown, or its value is not allowed."""


class CableModelError(ScenarioError):
    """A design whose tension leaves the linear-elastic cable model (``|T| >= EF``).

    Attributes
    ----------
    scalars : dict
        The design's diagnostics as computed (what the refused design would be), so
        that a search over designs (:func:`~tetherdeploy.inverse_design.solve_for`)
        can go on through it and refuse only its answer.
    """

    def __init__(self, message: str, scalars: dict):
        super().__init__(message)
        self.scalars = scalars


class SingularLawError(TetherDeployError):
    """The length law is singular: the absolute spin ``omega + theta'`` reaches zero."""


class SolveError(TetherDeployError):
    """An inverse-design or root-finding problem has no solution in the given bounds."""


class TargetOutOfReachError(SolveError):
    """No design of the searched box reaches a target (exit code 1, as infeasible).

    Attributes
    ----------
    reach : object
        The :class:`~tetherdeploy.inverse_design.TargetReach` found (the interval the
        target reaches and why each end ends), or None.
    """

    exit_code = EXIT_OUT_OF_REACH

    def __init__(self, message: str, reach: object = None):
        super().__init__(message)
        self.reach = reach


class InfrastructureError(TetherDeployError, RuntimeError):
    """An I/O or infrastructure failure: not the inputs' fault (exit code 3).

    Also a ``RuntimeError``, so that code catching the errors of the store and the
    executors as such keeps working.
    """

    exit_code = EXIT_INFRASTRUCTURE


class StoreError(InfrastructureError):
    """The partial store or the final output cannot be used (disk full, permissions,
    locked by another run, whole batches failed)."""


class ExecutorError(InfrastructureError):
    """The executor cannot run the batches: no scheduler at the address, a cluster with
    no workers, or worker processes that keep dying."""


def exit_code_of(exc: BaseException) -> int:
    """Return the command-line exit code for `exc` (2 unless it says otherwise)."""
    return int(getattr(exc, "exit_code", EXIT_BAD_INPUT))


_ADVICE = {
    "OK": "",
    "INFEASIBLE": "a limit is violated (see the reason); relax [limits] or change the "
    "design parameters, e.g. within the permissible ranges of `tetherdeploy range`",
    "SINGULAR": "the absolute spin omega + theta' reaches zero; use fewer turns, a "
    "longer duration or spins of the same sign",
    "INVALID": "the parameters do not make a valid scenario together (see the reason)",
    "INTEGRATION_FAILED": "loosen rtol/atol or raise max_steps if the integrator ran "
    "out of steps; a step underflow or a non-finite state means the model left its "
    "domain: check the parameters and the initial errors",
    "ERROR": "an unexpected error escaped the computation of this sample (see the "
    "reason); please report it",
}


class Status(enum.IntEnum):
    """Outcome of one sample of a batch (sweep point, Monte Carlo run) or one run.

    The integer values are stored in datasets and never change. Each member has an
    :attr:`advice`: what to do about it. :func:`integration_status` maps the
    integrator's own codes onto these members.
    """

    OK = 0
    INFEASIBLE = 1
    SINGULAR = 2
    INVALID = 3
    INTEGRATION_FAILED = 4
    ERROR = 5

    @property
    def advice(self) -> str:
        """Return what to do about this outcome (empty for :attr:`OK`)."""
        return _ADVICE[self.name]

    @property
    def label(self) -> str:
        """Return the lower-case name used in datasets' ``flag_meanings``."""
        return self.name.lower()


#: The integrator's status codes (``tetherdeploy.core.integrate``) by name; the values
#: are those of its ``STATUS_SUCCESS``, ``STATUS_MAX_STEPS``, ``STATUS_STEP_UNDERFLOW``
#: and ``STATUS_NONFINITE`` (``tests/test_errors.py`` checks they agree).
INTEGRATOR_CODES = {"success": 0, "max_steps": 1, "step_underflow": 2, "nonfinite": 3}


def integration_status(code: int) -> tuple[Status, str]:
    """Map an integrator status code onto :class:`Status`, with its message.

    Parameters
    ----------
    code : int
        The ``status`` returned by ``tetherdeploy.core.integrate.integrate``: 0 success,
        1 max steps, 2 step underflow, 3 non-finite state.

    Returns
    -------
    (Status, str)
        :attr:`Status.OK` and the integrator's sentence for 0;
        :attr:`Status.INTEGRATION_FAILED` and the integrator's sentence for the other
        codes (an unknown code gives ``"unknown integrator status N"``).
    """
    # Imported here: core never imports this module, and this module stays cheap to
    # import (the integrator pulls in Numba).
    from tetherdeploy.core.integrate import STATUS_MESSAGES

    code = int(code)
    message = STATUS_MESSAGES.get(code, f"unknown integrator status {code}")
    return (Status.OK if code == INTEGRATOR_CODES["success"] else Status.INTEGRATION_FAILED,
            message)


def sample_status(exc: BaseException, default: Status = Status.ERROR) -> Status:
    """Return the status of a sample (sweep point, Monte Carlo run) that raised ``exc``.

    The one mapping every batch uses, so that a refusal gets the same status in a sweep
    and in a Monte Carlo study: a :class:`SingularLawError` is :attr:`Status.SINGULAR`,
    a :class:`SolveError` (a target out of reach) :attr:`Status.INFEASIBLE`, any other
    :class:`TetherDeployError` (a setting refused, a plant the model cannot fly)
    :attr:`Status.INVALID`; an exception of the computation itself gives ``default``
    (:attr:`Status.ERROR`; a sweep's simulation passes
    :attr:`Status.INTEGRATION_FAILED`).

    Parameters
    ----------
    exc : BaseException
        What the sample raised (an :class:`InfrastructureError` is not a sample's
        outcome: it is :attr:`Status.ERROR`, and a batch should let it through).
    default : Status
        The status of an exception that is not a :class:`TetherDeployError`.
    """
    if isinstance(exc, InfrastructureError):
        return Status.ERROR
    if isinstance(exc, SingularLawError):
        return Status.SINGULAR
    if isinstance(exc, SolveError):
        return Status.INFEASIBLE
    if isinstance(exc, TetherDeployError):
        return Status.INVALID
    return default
