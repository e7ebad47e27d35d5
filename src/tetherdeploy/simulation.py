"""simulate(scenario, ...) -> Trajectory: fly what the scenario says, from one place.

The one entry of the dynamics. :func:`simulate` validates the inputs, designs the law
(or takes a given design), tabulates the reel command, builds the plant of the run
(:mod:`tetherdeploy.hardware`: the push-off with ``[initial_errors]`` and any dispersed
``errors``), flies the deployment and the free phase after it with the compiled DOP853
loop of :mod:`tetherdeploy.core.integrate`, and returns a frozen :class:`Trajectory`
whose :meth:`~Trajectory.summary` says whether the run reached the design.

What is flown follows the scenario:

* ``[reel]`` (lag, speed and acceleration limits, dead band) and
  ``control.tension_feedback``: the reel model
  (:mod:`tetherdeploy.core.models.elastic_reel`) stands between the command and the
  cable. It is part of the flight, chosen here for the ``elastic`` model; an ideal reel
  (the defaults) flies the plain ``elastic`` model. The ``beads`` model carries the
  same servo's two states on its deployer segment (``beads.model_for(..., reel=True)``).
* ``control.mode = "closed"``: closed-loop re-planning at ``control.replan_rate`` from
  the measured state (:mod:`tetherdeploy.core.closed_loop`), with ``control.hold`` and
  the measurement noise of ``[control]``. The ``beads`` model (a cable with mass)
  re-plans with the massive law, in Python between its legs
  (:mod:`tetherdeploy.core.closed_loop_beads`).

``law = "massless"`` flies, on a cable with mass in the ``beads`` model, the law designed
as if the cable had none; the run is still judged against the scenario's own law.

A setting the chosen model cannot honour (a reel or a closed loop on ``rigid`` or
``cartesian``, a closed-loop setting in an open-loop run, ...) is refused with a
:class:`~tetherdeploy.errors.ScenarioError` naming the key, never ignored.

A Monte Carlo study flies every run through the same two steps (:func:`prepare_flight`
once, :func:`fly` per run), so a run of a study and :func:`simulate` with the same
errors give the same bits.

Slack, snap or wrap are physics: they are reported in the summary, never raised.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from tetherdeploy.errors import ScenarioError
from tetherdeploy.flight import (  # noqa: F401 - re-exported
    fly,
    integrate_legs,
)
from tetherdeploy.flight_checks import (  # noqa: F401 - re-exported
    LAWS,
    MODELS,
    PITCH_TOLERANCE,
    REPLAN_STOP,
    SPIN_RATE_TOLERANCE,
    check_t_end,
    flight_orbit_problem,
)
from tetherdeploy.flight_plan import (  # noqa: F401 - re-exported
    FlightOptions,
    FlightPlan,
    prepare_flight,
    sample_times,
)
from tetherdeploy.progress import ProgressCallback
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.scenario import Scenario
from tetherdeploy.trajectory import (  # noqa: F401 - re-exported
    REEL_SUMMARY_UNITS,
    RUN_SUMMARY_UNITS,
    SIMULATION_SUMMARY_UNITS,
    Trajectory,
    centre_drift,
)

__all__ = [
    "LAWS",
    "LENGTH_TOLERANCE",
    "MODELS",
    "REEL_SUMMARY_UNITS",
    "REPLAN_STOP",
    "RUN_SUMMARY_UNITS",
    "SIMULATION_SUMMARY_UNITS",
    "SPIN_RATE_TOLERANCE",
    "FlightOptions",
    "FlightPlan",
    "Trajectory",
    "check_t_end",
    "fly",
    "integrate_legs",
    "prepare_flight",
    "sample_times",
    "simulate",
]


def simulate(
    scenario: Scenario,
    options: FlightOptions | None = None,
    *,
    errors: Mapping[str, float] | None = None,
    seed: int | np.random.Generator = 0,
    progress: ProgressCallback | bool | None = None,
    **settings: Any,
) -> Trajectory:
    """Simulate the deployment of ``scenario`` under its designed reel program.

    The run starts at push-off from the nominal state plus ``scenario.initial_errors``
    (and ``errors``), flies the deployment for ``T_F`` seconds as the scenario says
    (``[reel]``, ``[control]``) and continues with the reel stopped until ``t_end``.

    The settings (``model`` to ``law``, "Other Parameters") are the fields of
    :class:`FlightOptions`: one object ``options``, or keywords (that replace its
    fields).

    Parameters
    ----------
    scenario : Scenario
    options : FlightOptions, optional
        The settings of the flight as one object (default: the keywords below).
    errors : mapping, optional
        Dispersed hardware errors, as a Monte Carlo run samples them: keys and units of
        :data:`tetherdeploy.hardware.ERROR_KEYS` (``spin_rate`` relative, ``stiffness``
        relative, ``mass_mismatch``, ``reel_lag`` s, ...).
    seed : int or numpy.random.Generator
        Source of the closed loop's measurement noise (``[control] noise_*``).
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` of the simulated
        time, s, over ``[0, t_end]`` (stage ``"simulate (MODEL model)"``): at the start
        (while the model is compiled on its first use), after each leg of the ``beads``
        model (between node insertions; the free phase is one leg) and at the end;
        True: the command line's :class:`~tetherdeploy.progress.ProgressReporter`.
        Default none.
    **settings
        The fields of :class:`FlightOptions` as keywords (below, "Other Parameters").

    Other Parameters
    ----------------
    model : str
        A name of :data:`MODELS` (``rigid``, ``elastic``, ``cartesian``,
        ``elastic_reel``, ``beads``).
        ``rigid``: the paper's model, length prescribed by the design, tension the
        constraint force; ``elastic``: the length is a state and the cable a
        unilateral spring paid out by the reel (through the reel model of ``[reel]``
        when that is not ideal); ``cartesian``: the elastic physics in the Hill-frame
        relative vector, free of the roll singularity; ``elastic_reel``: ``elastic``
        with the reel model always on.
    t_end : float, optional
        End of the run, s, at least ``deployment.duration`` (default twice it).
    compensate : bool
        Pay out the compensated unstretched length ``l = L / (1 + T / EF)`` (default)
        or ``l = L``, to show what skipping the compensation does (refused for the rigid
        model, which has no stretch, and in closed loop).
    damping : float
        Viscous material damping ``c`` of the cable, N s/m: the tension gains
        ``c (L' - l')`` while the cable is taut (the total is clipped at zero).
    rtol, atol : float
        Tolerances of the integrator (as in ``scipy.integrate.solve_ivp``).
    samples : int or {"summary", "fine"}, optional
        Output samples over ``[0, t_end]``. The default (``"summary"``) is what the
        summary needs: 32 per turn of the spin and 8 per period of the axial
        oscillation of the elastic cable; ``"fine"`` doubles the axial resolution for
        plots and files (at most 400001 either way).
    design : Design, optional
        A design of this scenario to reuse; designed here by default.
    separation_direction : sequence of 3 floats
        Direction of the separation velocity ``v0`` of the centre of mass in the
        orbital frame (default the orbit normal, the spin axis).
    max_steps : int
        Integrator step budget; reaching it is reported, not raised.
    replan_stop : float
        Closed loop: no re-planning in the last ``replan_stop`` seconds of the
        deployment, s (:data:`REPLAN_STOP`).
    length_rate : {"plan", "measured"}
        Closed loop: initial length rate of a re-plan (see
        :mod:`tetherdeploy.core.closed_loop`).
    length_source : {"reel", "measured"}
        Closed loop: initial length of a re-plan.
    ignore_cable_mass : bool
        Fly a massive cable (``tether.linear_density > 0``) in a massless model anyway,
        to measure what the massless approximation costs (a note says so); refused by
        default. The ``beads`` model carries the cable's mass.
    law : {"cable", "massless"}
        The law whose reel program (and push-off) is flown: ``"cable"`` (default) the
        law of the scenario's own cable; ``"massless"`` the law designed as if the cable
        had no mass (the scenario with ``tether.linear_density = 0``), flown on the real
        cable in the ``beads`` model, to measure what the massless law costs. The run
        is judged against the scenario's own law (``design_final_length``, the misses)
        and ``deployment.final_spin_rate``; a note says which law was flown. Refused
        on a massless cable and in the massless models (it would change nothing). A
        given ``design`` must then be one of the massless scenario.

    Returns
    -------
    Trajectory

    Raises
    ------
    ScenarioError
        For an unknown model, a bad ``t_end``, tolerance, damping, sample count,
        direction or error, non-finite initial errors, a design of another scenario,
        a ``law`` that changes nothing, or a setting the model cannot honour (a reel
        or a closed loop on ``rigid`` or ``cartesian``, closed-loop keys in an open-loop
        run).
    SingularLawError
        When the law of the scenario is singular (no design exists).

    References
    ----------
    .. [1] docs/method.md; the paper's simulation of Fig. 12 and Fig. 13.
    """
    plan = prepare_flight(scenario, options, **settings)
    rng = seed if isinstance(seed, np.random.Generator) else None
    if rng is None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ScenarioError(f"seed = {seed!r} is not allowed: expected an integer >= 0")
        rng = np.random.default_rng(int(seed))
    return fly(plan, errors, noise_rng=rng, progress=progress)
