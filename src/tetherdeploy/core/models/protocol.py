"""The small protocol every dynamics model implements, and what the models share.

A model is a :class:`Model`: its state names and units, a compiled right-hand side and
monitor in the form :mod:`tetherdeploy.core.integrate` integrates, the initial state
built from the common :class:`InitialConditions`, the cable tension along a solution,
and the conversion of its states to the common spherical view (length, pitch, roll and
their rates) so that every model can be compared with every other and with the design.

Every model reads the same ``params`` vector (layout below) and a ``table`` holding
one tabulated *command* program (its value, rate and acceleration), in columns 0 to 5 (see
:mod:`tetherdeploy.core.models.reel_table`): the prescribed distance ``L(t)`` for the
rigid model, the unstretched cable length ``l(t)`` paid out by the reel for the
elastic ones.

The indices are frozen into the compiled, disk-cached model functions; renumbering
them (an edit of this file) rebuilds those, whose source stamps carry every file of
the core (:mod:`tetherdeploy.compile_cache`, "Source stamps").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "N_PARAMS",
    "P_DAMPING",
    "P_ECCENTRICITY",
    "P_EF",
    "P_H",
    "P_MEAN_ANOMALY",
    "P_NODES",
    "P_OMEGA",
    "P_REDUCED_MASS",
    "P_T_FIRST",
    "SPHERICAL_NAMES",
    "SPHERICAL_UNITS",
    "Capabilities",
    "FlightSetup",
    "InitialConditions",
    "common_parameters",
    "Model",
    "model_parameters",
    "reduced_mass",
    "spherical_angular_momentum",
    "spherical_jacobi_integral",
]

P_OMEGA = 0  #: orbital rate omega, rad/s
P_REDUCED_MASS = 1  #: reduced mass m* of the two end bodies, kg
P_EF = 2  #: axial stiffness EF of the cable, N
P_DAMPING = 3  #: viscous damping of the cable stretch rate, N s/m
P_T_FIRST = 4  #: first node of the command table, s
P_H = 5  #: node spacing of the command table, s
P_NODES = 6  #: number of nodes of the command table (as a float)
P_ECCENTRICITY = 7  #: eccentricity e of the orbit of the centre of mass (0: a circle)
P_MEAN_ANOMALY = 8  #: its mean anomaly M0 at t = 0, rad (P_OMEGA is the mean motion n)
N_PARAMS = 9

#: The common spherical view of a state, with units (docs/method.md's L, theta, phi).
SPHERICAL_UNITS = {
    "length": "m",
    "length_rate": "m/s",
    "pitch": "rad",
    "spin_rate": "rad/s",
    "roll": "rad",
    "roll_rate": "rad/s",
}
SPHERICAL_NAMES = tuple(SPHERICAL_UNITS)


def reduced_mass(m1: float, m2: float) -> float:
    """Return the reduced mass ``m1 m2 / (m1 + m2)`` of the two end bodies, kg.

    For the paper's equal masses ``m`` it is ``m / 2``.
    """
    return m1 * m2 / (m1 + m2)


def common_parameters(base: np.ndarray) -> np.ndarray:
    """Return ``base``: the parameters of a model that reads only the common vector."""
    return base


def model_parameters(
    omega: float, reduced_mass: float, axial_stiffness: float, damping: float, grid,
    *, eccentricity: float = 0.0, mean_anomaly: float = 0.0,
) -> np.ndarray:
    """Return the ``params`` vector every model reads.

    Parameters
    ----------
    omega : float
        Orbital rate, rad/s: the mean motion ``n = sqrt(mu / a^3)`` of an elliptic orbit.
    reduced_mass : float
        ``m*``, kg.
    axial_stiffness : float
        ``EF``, N (the rigid model ignores it).
    damping : float
        Viscous damping coefficient of the stretch rate ``L' - l'``, N s/m.
    grid : array_like, shape (3,)
        ``t_first`` (s), ``h`` (s) and node count of the command table, from
        :func:`tetherdeploy.core.models.reel_table.build_table`.
    eccentricity : float
        Of the orbit, in ``[0, 1)``; the models' orbital frame turns at ``nu'(t)`` and
        their gravity gradient is ``mu / r(t)^3``
        (:func:`tetherdeploy.core.orbit_motion.kepler_frame`).
    mean_anomaly : float
        ``M0`` at ``t = 0``, rad (:func:`tetherdeploy.core.orbit_motion.mean_anomaly_at`
        of the true anomaly at push-off).
    """
    p = np.empty(N_PARAMS)
    p[P_ECCENTRICITY] = eccentricity
    p[P_MEAN_ANOMALY] = mean_anomaly
    p[P_OMEGA] = omega
    p[P_REDUCED_MASS] = reduced_mass
    p[P_EF] = axial_stiffness
    p[P_DAMPING] = damping
    p[P_T_FIRST], p[P_H], p[P_NODES] = (float(g) for g in grid)
    return p


@dataclass(frozen=True)
class InitialConditions:
    """The initial state in the common spherical view (SI units).

    Attributes
    ----------
    length : float
        Distance between the bodies, m.
    length_rate : float
        Its rate, m/s.
    pitch : float
        In-plane angle from the local vertical, rad.
    spin_rate : float
        Pitch rate relative to the orbital frame, rad/s.
    roll : float
        Out-of-plane angle, rad.
    roll_rate : float
        Roll rate, rad/s.
    """

    length: float
    length_rate: float
    pitch: float
    spin_rate: float
    roll: float
    roll_rate: float


@dataclass(frozen=True)
class Capabilities:
    """What a model can fly: the flight path asks these, never the model's name.

    Attributes
    ----------
    reel_model : bool
        It flies the reel servo of ``[reel]`` (lag, limits, dead band) and the tension
        feedback of ``[control]``; without it the model flies an ideal reel.
    closed_loop : bool
        It flies closed-loop re-planning (``control.mode = "closed"``).
    cable_mass : bool
        It carries a cable with mass, and needs one (``tether.linear_density > 0``);
        the others fly a massless cable (a massive one only with ``ignore_cable_mass``).
    stretch : bool
        The length is a state: its initial rate may be perturbed, the reel may pay out
        the uncompensated length, the cable may be damped. Without it the model
        prescribes the length (the rigid model).
    axial_modes : bool
        It resolves the cable's axial oscillation (the output samples follow it).
    spherical_singularity : bool
        Its coordinates are singular at 90 deg of roll (a note warns near it).
    measured_length_source : bool
        Its closed loop may re-base the plans on the measured end-body distance.
    compiled_ahead : bool
        Its integrator kernel has a fixed state size, so the compile cache may build it
        ahead of a run (:mod:`tetherdeploy.compile_cache`).
    refused_errors : tuple of (str, str)
        Dispersed errors (keys of :data:`tetherdeploy.hardware.ERROR_KEYS`) it cannot
        fly away from 0, each with the words that say why (after "the NAME model").
    reel_always : bool
        The reel servo is always among its states (``elastic_reel``), ideal or not.
    tension_law : bool
        The length is a state paid out under the tension of a law (``law.kind`` of
        :data:`tetherdeploy.core.tension_law.TENSION_KINDS`): it flies those laws and
        no length program; the others fly length programs only.
    tension_reel : bool
        It also flies those laws (besides the length programs): its reel holds the
        elastic cable at the law's tension (``elastic_reel``'s law mode; ``elastic``
        flies ``elastic_reel`` for them).
    """

    reel_model: bool = True
    closed_loop: bool = True
    cable_mass: bool = False
    stretch: bool = True
    axial_modes: bool = True
    spherical_singularity: bool = False
    measured_length_source: bool = True
    compiled_ahead: bool = True
    refused_errors: tuple[tuple[str, str], ...] = ()
    reel_always: bool = False
    tension_law: bool = False
    tension_reel: bool = False

    def table(self) -> dict[str, Any]:
        """Return the capabilities by name (the docs' capability table)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class FlightSetup:
    """What the flight path gives a model to set up one run (plain data, SI units).

    Attributes
    ----------
    base : ndarray
        The common ``params`` vector (:func:`model_parameters`) of the run's plant.
    table : ndarray
        The tabulated command (program 0) and planned tension (program 1).
    initial : InitialConditions
        The push-off, with the run's errors.
    reel : dict or None
        The reel servo's settings when it is modelled (``lag`` s, ``max_speed`` m/s,
        ``max_accel`` m/s^2, ``dead_band`` m, ``tension_gain`` (m/s)/N); None for an
        ideal reel.
    command_start : tuple of 2 floats
        The reel command and its rate at push-off, m and m/s.
    linear_density : float
        The cable's mass per length, kg/m.
    segments : int
        ``tether.segments`` (the chain's segments of the final length).
    deployer_mass, far_mass : float
        The lower (deployer) and upper end bodies, kg.
    closed_loop : bool
        Whether the run re-plans (each re-planned interval has its own table).
    law : tuple of float
        The constants of a law whose output is the tension (``TensionDesign.
        law_constants``: ``T0`` N, ``k1`` N/m, ``k2`` N s/m, ``L_F`` m, feed-forward
        1 or 0, ``T_F`` s); empty for a length program.
    """

    base: np.ndarray
    table: np.ndarray
    initial: InitialConditions
    reel: dict | None
    command_start: tuple[float, float]
    linear_density: float
    segments: int
    deployer_mass: float
    far_mass: float
    closed_loop: bool = False
    law: tuple = ()


def command_outputs(model: Model, t, Y, params, table) -> dict:
    """Return the outputs of a model whose reel pays out the command exactly: the
    tension (N), the command as paid-out length (m) and its rate (m/s), no tracking
    error, no limit in force."""
    from tetherdeploy.core.models.reel_table import programs_at

    grid = params[[P_T_FIRST, P_H, P_NODES]]
    command = programs_at(table, grid, 0, t)
    return {"tension": model.tension(t, Y, params, table), "reel_length": command[0],
            "reel_command": command[0], "tracking_error": np.zeros(t.size),
            "reel_speed": command[1], "speed_saturated": np.zeros(t.size, bool),
            "accel_saturated": np.zeros(t.size, bool)}


def spherical_angular_momentum(variables: dict, omega, mass: float) -> np.ndarray:
    """Return ``K = m* L^2 cos^2(phi) (omega + theta')``, kg m^2/s, of two bodies.

    The inertial angular momentum about the orbit normal of the two end bodies about
    their centre of mass (``mass`` the reduced mass ``m*``, kg; ``omega`` the orbital
    frame's rate, rad/s: ``nu'`` at the samples in an elliptic orbit).
    """
    cp = np.cos(variables["roll"])
    return mass * variables["length"] ** 2 * cp**2 * (omega + variables["spin_rate"])


def frame_rate(t, params) -> np.ndarray | float:
    """Return the orbital frame's rate ``nu'`` at the times ``t`` (rad/s) of a run's
    ``params``: the orbital rate on a circle, :func:`kepler_frame`'s on an ellipse."""
    if params[P_ECCENTRICITY] == 0.0:
        return params[P_OMEGA]
    from tetherdeploy.core.orbit_motion import kepler_frame

    e, n, M0 = (float(params[i]) for i in (P_ECCENTRICITY, P_OMEGA, P_MEAN_ANOMALY))
    return np.array([kepler_frame(float(x), e, n, M0)[1] for x in np.ravel(t)])


def spherical_jacobi_integral(variables: dict, omega: float, mass: float,
                              stiffness: float | None) -> np.ndarray:
    """Return the Jacobi-like energy of two bodies joined by a massless cable, J.

    ``m* [|v|^2 / 2 - 3 omega^2 x^2 / 2 + omega^2 z^2 / 2] + EF (L - l)^2 / (2 l)``,
    ``v`` the relative velocity in the orbital frame, the spring term while taut
    (``l`` = ``variables["reel_length"]``; none when ``stiffness`` is None: a rigid
    cable). Conserved while ``l`` is constant and the cable undamped.
    """
    L, Ld, phi_d = variables["length"], variables["length_rate"], variables["roll_rate"]
    th, ph = variables["pitch"], variables["roll"]
    cp = np.cos(ph)
    speed2 = Ld**2 + L**2 * (phi_d**2 + cp**2 * variables["spin_rate"] ** 2)
    x, z = L * cp * np.cos(th), L * np.sin(ph)
    energy = mass * (0.5 * speed2 - 1.5 * omega**2 * x**2 + 0.5 * omega**2 * z**2)
    if stiffness is not None:
        l = variables["reel_length"]
        stretch = np.maximum(L - l, 0.0)
        energy = energy + stiffness * stretch**2 / (2.0 * l)
    return energy


@dataclass(frozen=True)
class Model:
    """One dynamics model behind the common interface.

    Attributes
    ----------
    name : str
        What ``simulate(model=...)`` calls it.
    description : str
        One line.
    state_names, state_units : tuple of str
        The integrated state, in order, and the unit of each entry.
    command : str
        What the tabulated program is: ``"length"`` (the prescribed distance between
        the bodies) or ``"unstretched_length"`` (what the reel pays out).
    monitor_meaning : str
        What a change of the monitor from > 0 to <= 0 means (an event).
    rhs : numba dispatcher
        ``rhs(t, y, params, table, dydt) -> None``.
    monitor : numba dispatcher
        ``monitor(t, y, params, table) -> float``.
    initial_state : callable
        ``initial_state(InitialConditions, params=None, table=None) -> ndarray`` of
        shape ``(n,)``. ``params`` and ``table`` are those the run integrates with: a
        model with states beyond the spherical view (the reel's) starts them on the
        command at the first node.
    tension : callable
        ``tension(t, Y, params, table) -> ndarray``: the cable tension at the sample
        times ``t`` (s) of the states ``Y`` (shape ``(m, n)``), N.
    spherical : callable
        ``spherical(t, Y, params, table, pitch0) -> dict`` of the arrays named in
        :data:`SPHERICAL_UNITS`; ``pitch0`` (rad) fixes the whole turns of a pitch
        recovered from an angle.
    parameters : callable
        ``parameters(base) -> ndarray``: the model's full ``params`` from the common
        vector of :func:`model_parameters`, with the model's own entries at their
        defaults (the reel model's: an ideal reel).
    capabilities : Capabilities
        What it can fly (the flight path's refusals come from these).
    setup : callable, optional
        ``setup(FlightSetup) -> (model, params, y0)``: the model flown (a variant with
        the reel's states, the chain of ``tether.segments``), its parameters from the
        plant and its initial state. Default: :attr:`parameters` and
        :attr:`initial_state`.
    outputs : callable, optional
        ``outputs(t, Y, params, table) -> dict``: see :meth:`outputs_at`.
    fly : callable, optional
        ``fly(y0, t_eval, T_F, params, table, rtol, atol, max_steps, on_time) ->
        (Y, outputs, nsteps, nfev, status, n_events, t_first)``: its own open-loop
        flight (the chain's legs between node insertions). Default: the compiled
        integrator, deployment and free phase as two legs.
    fly_closed : callable, optional
        ``fly_closed(y0, t_eval, params, table, replan, noise, *, reel, rtol, atol,
        max_steps, on_time)``, as :func:`tetherdeploy.core.closed_loop.fly_closed_loop`
        returns: its own closed loop. Default: the compiled closed loop.
    angular_momentum, jacobi_integral : callable, optional
        ``f(t, Y, params, table, variables) -> ndarray``: its invariants (see
        :meth:`angular_momentum_at`, :meth:`jacobi_integral_at`).
    extra_outputs : callable, optional
        ``f(variables) -> dict``: summary keys of its own (the chain's
        ``max_transverse_deflection``, m).
    extra_output_units : tuple of (str, str), optional
        The keys ``extra_outputs`` returns, with their units (what a sweep stores per
        point): ``(("max_transverse_deflection", "m"),)``; default none.
    output_row, output_rows, outputs_from_rows : optional
        The outputs in compiled form, for the compiled closed loop (which evaluates them
        in its kernel, segment by segment, instead of calling :meth:`outputs_at` per
        segment in Python): ``output_row(t, y, params, table, out)`` (jitted) writes
        ``output_rows`` floats of one sample into ``out``, and
        ``outputs_from_rows(R, Y) -> dict`` is :meth:`outputs_at`'s dict from the rows
        ``R`` (``output_rows``, m) and the states ``Y``. Default: none.
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    command: str
    monitor_meaning: str
    rhs: Any
    monitor: Any
    initial_state: Callable[[InitialConditions], np.ndarray]
    tension: Callable[..., np.ndarray]
    spherical: Callable[..., dict]
    parameters: Callable[[np.ndarray], np.ndarray] = common_parameters
    capabilities: Capabilities = field(default_factory=Capabilities)
    setup: Callable[[FlightSetup], tuple[Model, np.ndarray, np.ndarray]] | None = None
    outputs: Callable[..., dict] | None = None
    fly: Callable[..., tuple] | None = None
    fly_closed: Callable[..., tuple] | None = None
    angular_momentum: Callable[..., np.ndarray] | None = None
    jacobi_integral: Callable[..., np.ndarray] | None = None
    extra_outputs: Callable[[dict], dict] | None = None
    extra_output_units: tuple[tuple[str, str], ...] = ()
    output_row: Any = None
    output_rows: int = 0
    outputs_from_rows: Callable[..., dict] | None = None

    # The hooks' defaults: what a two-body model with a massless cable does.
    def prepare(self, setup: FlightSetup) -> tuple[Model, np.ndarray, np.ndarray]:
        """Return ``(model flown, params, y0)`` of one run (``setup`` hook; default
        :attr:`parameters` of the common vector and :attr:`initial_state`)."""
        if self.setup is not None:
            return self.setup(setup)
        params = self.parameters(setup.base)
        return self, params, self.initial_state(setup.initial, params, setup.table)

    def outputs_at(self, t, Y, params, table) -> dict:
        """Return the run's outputs at the samples (``outputs`` hook; default
        :func:`command_outputs`): ``tension`` N, ``reel_length`` and ``reel_command`` m,
        ``tracking_error`` m, ``reel_speed`` m/s, ``speed_saturated`` and
        ``accel_saturated`` (bool)."""
        if self.outputs is not None:
            return self.outputs(t, Y, params, table)
        return command_outputs(self, t, Y, params, table)

    def angular_momentum_at(self, t, Y, params, table, variables: dict) -> np.ndarray:
        """Return the inertial angular momentum about the orbit normal of the whole
        system about its centre of mass at the samples, kg m^2/s (``angular_momentum``
        hook; default :func:`spherical_angular_momentum`). Conserved without gravity."""
        if self.angular_momentum is not None:
            return self.angular_momentum(t, Y, params, table, variables)
        return spherical_angular_momentum(variables, frame_rate(t, params),
                                          params[P_REDUCED_MASS])

    def jacobi_integral_at(self, t, Y, params, table, variables: dict) -> np.ndarray:
        """Return the Jacobi-like energy at the samples, J (``jacobi_integral`` hook;
        default :func:`spherical_jacobi_integral`, the spring term with
        ``capabilities.stretch``). Conserved at a constant unstretched length without
        damping, in a circular orbit (it takes the orbital rate ``P_OMEGA``: an elliptic
        orbit, whose frame rate and gradient change with time, has no such invariant)."""
        if self.jacobi_integral is not None:
            return self.jacobi_integral(t, Y, params, table, variables)
        stiffness = params[P_EF] if self.capabilities.stretch else None
        return spherical_jacobi_integral(variables, params[P_OMEGA], params[P_REDUCED_MASS],
                                         stiffness)

    def extra_summary(self, variables: dict) -> dict:
        """Return the summary keys the model adds (``extra_outputs`` hook; default
        none)."""
        return {} if self.extra_outputs is None else self.extra_outputs(variables)

    @property
    def size(self) -> int:
        """Number of state entries."""
        return len(self.state_names)
