"""One status enumeration with advice; the exit code of each family of errors."""

from __future__ import annotations

import pytest

from tetherdeploy.core import integrate
from tetherdeploy.errors import (
    EXIT_BAD_INPUT,
    EXIT_INFRASTRUCTURE,
    INTEGRATOR_CODES,
    CableModelError,
    ExecutorError,
    InfrastructureError,
    ScenarioError,
    SingularLawError,
    Status,
    StoreError,
    TargetOutOfReachError,
    TetherDeployError,
    exit_code_of,
    integration_status,
    sample_status,
)
from tetherdeploy.result_store import BatchFailedError, FingerprintMismatchError, StoreLockedError


def test_status_values_are_stable_and_have_advice():
    assert [int(s) for s in Status] == [0, 1, 2, 3, 4, 5]
    assert Status.OK.advice == ""
    assert Status.INTEGRATION_FAILED.advice.startswith("loosen rtol/atol or raise max_steps")
    assert all(s.advice for s in Status if s is not Status.OK)
    assert Status.SINGULAR.label == "singular"


def test_integrator_codes_map_onto_status():
    assert INTEGRATOR_CODES == {
        "success": integrate.STATUS_SUCCESS,
        "max_steps": integrate.STATUS_MAX_STEPS,
        "step_underflow": integrate.STATUS_STEP_UNDERFLOW,
        "nonfinite": integrate.STATUS_NONFINITE,
    }
    assert set(integrate.STATUS_MESSAGES) == set(INTEGRATOR_CODES.values())
    status, message = integration_status(0)
    assert status is Status.OK and message == integrate.STATUS_MESSAGES[0]
    for code in (1, 2, 3):
        status, message = integration_status(code)
        assert status is Status.INTEGRATION_FAILED
        assert message == integrate.STATUS_MESSAGES[code]
    assert integration_status(1)[1].startswith("The integration took max_steps")
    assert integration_status(99) == (Status.INTEGRATION_FAILED, "unknown integrator status 99")


@pytest.mark.parametrize(
    ("cls", "code"),
    [
        (ScenarioError, EXIT_BAD_INPUT),
        (FingerprintMismatchError, EXIT_BAD_INPUT),
        (StoreLockedError, EXIT_INFRASTRUCTURE),
        (StoreError, EXIT_INFRASTRUCTURE),
        (ExecutorError, EXIT_INFRASTRUCTURE),
    ],
)
def test_exit_codes(cls, code):
    exc = cls("boom")
    assert isinstance(exc, TetherDeployError)
    assert exit_code_of(exc) == code
    assert exit_code_of(OSError("x")) == EXIT_BAD_INPUT


def test_store_and_executor_errors_keep_their_old_bases():
    assert issubclass(FingerprintMismatchError, ValueError)
    assert issubclass(StoreLockedError, RuntimeError)
    assert issubclass(BatchFailedError, RuntimeError)
    assert issubclass(BatchFailedError, ExecutorError)
    assert issubclass(StoreError, InfrastructureError)
    assert EXIT_INFRASTRUCTURE == 3 and exit_code_of(BatchFailedError([], "x")) == 3


@pytest.mark.parametrize(("exc", "status"), [
    (ScenarioError("tether.segments = 2.5 is not allowed"), Status.INVALID),
    (CableModelError("|T| >= EF", {}), Status.INVALID),
    (SingularLawError("singular"), Status.SINGULAR),
    (TargetOutOfReachError("out of reach"), Status.INFEASIBLE),
    (StoreError("locked"), Status.ERROR),
    (RuntimeError("step size underflow"), Status.INTEGRATION_FAILED),
])
def test_one_mapping_from_an_exception_to_a_sample_status(exc, status):
    # the default of a non-domain exception is the caller's: a sweep's simulation here
    assert sample_status(exc, Status.INTEGRATION_FAILED) is status


def test_a_refusal_has_the_same_status_in_sweeps_and_monte_carlo():
    refusal = ScenarioError("errors.reel_lag = 0.02 is not allowed")
    assert sample_status(refusal) is sample_status(refusal, Status.INTEGRATION_FAILED) \
        is Status.INVALID
    assert sample_status(ZeroDivisionError()) is Status.ERROR
