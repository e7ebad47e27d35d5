"""The flown run: a frozen :class:`Trajectory`, its variables, summary and invariants.

Part of the flight path behind :func:`tetherdeploy.simulation.simulate`.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tetherdeploy.core.closed_loop import ClosedLoopReport
from tetherdeploy.core.integrate import STATUS_MESSAGES
from tetherdeploy.core.models.centre_of_mass import body_positions, cw_position, kepler_drift
from tetherdeploy.core.models.protocol import (
    SPHERICAL_UNITS,
    reduced_mass,
    spherical_angular_momentum,
    spherical_jacobi_integral,
)
from tetherdeploy.core.models.reel_table import build_table, programs_at
from tetherdeploy.core.run_reductions import reel_reductions
from tetherdeploy.core.sampled import gradient
from tetherdeploy.feedforward import Design
from tetherdeploy.flight_checks import (
    MODELS,
    PITCH_TOLERANCE,
    ROLL_WARNING,
    SPIN_RATE_TOLERANCE,
    flown_orbit,
)
from tetherdeploy.hardware import Plant
from tetherdeploy.run_metrics import (
    LENGTH_TOLERANCE,
    RUN_NUMBER_UNITS,
    run_numbers,
    slack_sentence,
)
from tetherdeploy.scenario import Scenario
from tetherdeploy.spin_spectrum import dominant_frequency

__all__ = [
    "REEL_SUMMARY_UNITS",
    "RUN_SUMMARY_UNITS",
    "SIMULATION_SUMMARY_UNITS",
    "Trajectory",
    "centre_drift",
]


#: What the summary adds to the numbers of :data:`RUN_NUMBER_UNITS`, and after which key.
_DESIGN_KEYS = {"final_length_amplitude": ("design_final_length", "m"),
                "spin_rate_ripple": ("spin_ripple_frequency", "rad/s"),
                "spin_ripple_frequency": ("design_final_spin_rate", "rad/s")}


def _summary_units() -> dict[str, str]:
    out: dict[str, str] = {}
    for key, unit in RUN_NUMBER_UNITS.items():
        out[key] = unit
        while key in _DESIGN_KEYS:  # the design's value beside the simulated one
            key, unit = _DESIGN_KEYS[key]
            out[key] = unit
    return out


#: Numeric keys of :meth:`Trajectory.summary` (and ``simulate --json``), with units:
#: the run's numbers (:data:`RUN_NUMBER_UNITS`) with the designed values beside them.
SIMULATION_SUMMARY_UNITS = _summary_units()


#: Keys the summary gains when a reel model or the closed loop is flown, with units:
#: the largest tracking error (command minus paid out) and its time, the largest reel
#: speed, whether the reel saturated (speed or acceleration limit), the plans flown and
#: refused, the first refusal, and the final spin the last plan aimed at.
REEL_SUMMARY_UNITS = {
    "reel_tracking_error": "m",
    "reel_tracking_error_time": "s",
    "max_reel_speed": "m/s",
    "reel_saturated": "1",
    "reel_speed_saturated": "1",
    "reel_accel_saturated": "1",
    "replans": "1",
    "replans_rejected": "1",
    "first_rejected_time": "s",
    "final_spin_target": "rad/s",
}


#: The numbers of one run that a Monte Carlo study keeps (:meth:`Trajectory.numbers`):
#: the ``simulate --json`` numbers and what the reel and the re-planning did.
RUN_SUMMARY_UNITS = {
    **RUN_NUMBER_UNITS,
    "reel_tracking_error": "m",
    "reel_tracking_error_time": "s",
    "max_reel_speed": "m/s",
    "reel_speed_saturated": "1",
    "reel_accel_saturated": "1",
    "replans": "1",
    "replans_rejected": "1",
    "first_rejected_time": "s",
    "final_spin_target": "rad/s",
    "nsteps": "1",
    "status": "1",
}


#: Variables of a trajectory, with units.
_VARIABLE_UNITS = {
    **SPHERICAL_UNITS,
    "tension": "N",
    "reel_length": "m",
    "reel_command": "m",
    "tracking_error": "m",
    "reel_speed": "m/s",
    "speed_saturated": "1",
    "accel_saturated": "1",
    "clearance": "m",
    "transverse_deflection": "m",
    "active_nodes": "1",
    "x": "m",
    "y": "m",
    "z": "m",
    "centre_x": "m",
    "centre_y": "m",
    "centre_z": "m",
    "upper_x": "m",
    "upper_y": "m",
    "upper_z": "m",
    "lower_x": "m",
    "lower_y": "m",
    "lower_z": "m",
}


#: Variables computed on first access (positions in the orbital frame): the summary
#: needs none of them.
_POSITION_VARIABLES = tuple(k for k in _VARIABLE_UNITS if k[0] in "xyz"
                            or k.startswith(("centre_", "upper_", "lower_")))


#: Design programs kept for comparison (NaN after the deployment).
_DESIGN_COMPARED = ("length", "length_rate", "pitch", "spin_rate", "tension", "reel_length")


def centre_drift(t, velocity, orbit) -> np.ndarray:
    """Return the drift of the centre of mass from the spacecraft, shape (3, m), m.

    It leaves the spacecraft at push-off with ``velocity`` (m/s, orbital frame). On a
    circle the Clohessy-Wiltshire solution at ``orbit.rate``; in an ellipse the
    difference of the two Kepler orbits
    (:func:`~tetherdeploy.core.models.centre_of_mass.kepler_drift`), in the
    spacecraft's orbital frame (the one the models fly).
    """
    if orbit.eccentricity == 0.0:
        return cw_position(t, np.zeros(3), np.asarray(velocity, dtype=float), orbit.rate)
    return kepler_drift(t, velocity, semi_major_axis=orbit.radius,
                        eccentricity=orbit.eccentricity, mu=orbit.mu,
                        true_anomaly=orbit.true_anomaly)


class _Variables(dict):
    """The variables of a run; the positions in the orbital frame come on first access."""

    def __init__(self, values: dict, t: np.ndarray, plant: Plant, orbit) -> None:
        super().__init__(values)
        self._t, self._plant, self._orbit = t, plant, orbit

    def __missing__(self, key: str) -> np.ndarray:
        if key not in _POSITION_VARIABLES:
            raise KeyError(key)
        self.fill()
        return dict.__getitem__(self, key)

    def fill(self) -> None:
        """Compute the relative vector, the centre of mass and both bodies, m."""
        if "x" in self.keys():
            return
        L, th, ph = self["length"], self["pitch"], self["roll"]
        p = self._plant
        with np.errstate(all="ignore"):
            rel = np.stack([L * np.cos(ph) * np.cos(th), L * np.cos(ph) * np.sin(th),
                            L * np.sin(ph)])
            centre = centre_drift(self._t, p.separation_velocity, self._orbit)
            lower, upper = body_positions(centre, rel, p.mass_lower, p.mass_upper)
        for i, axis in enumerate("xyz"):
            self[axis] = rel[i]
            self["centre_" + axis] = centre[i]
            self["upper_" + axis] = upper[i]
            self["lower_" + axis] = lower[i]

    def __contains__(self, key: object) -> bool:
        return dict.__contains__(self, key) or key in _POSITION_VARIABLES


@dataclass(frozen=True)
class Trajectory:
    """A simulated deployment and free phase, with the design it flew.

    Variables are also attributes: ``traj.length``, ``traj.tension``, ...

    Attributes
    ----------
    scenario : Scenario
        What was simulated (including ``[initial_errors]``, ``[reel]``, ``[control]``).
    design : Design
        The law whose reel program was flown (its programs are
        :attr:`design_programs`).
    model : str
        Name of the dynamics model asked for (a key of :data:`MODELS`).
    compensated : bool or None
        Whether the reel paid out the compensated unstretched length
        ``l = L / (1 + T / EF)`` (True) or ``l = L`` (False); None for the rigid model.
    damping : float
        Viscous damping coefficient of the cable stretch rate, N s/m.
    time : ndarray, shape (m,)
        Sample times, s; the deployment ends at a sample (``T_F``).
    states : dict of str to ndarray
        The flown model's own integrated state by name (units in ``state_units``).
    state_units : dict of str to str
        Unit of each state.
    variables : dict of str to ndarray
        The common view: ``length`` m, ``length_rate`` m/s, ``pitch`` rad,
        ``spin_rate`` rad/s, ``roll`` rad, ``roll_rate`` rad/s, ``tension`` N,
        ``reel_length`` (paid out; the rigid model's prescribed length) m,
        ``reel_command`` m, ``tracking_error`` (command minus paid out) m,
        ``reel_speed`` m/s, ``speed_saturated`` and ``accel_saturated`` (bool),
        ``clearance`` from the spacecraft to the tether m; on first access also the
        relative vector ``x, y, z`` m in the orbital frame, the centre of mass
        ``centre_*``, the upper (``upper_*``, up at push-off) and lower body
        (``lower_*``) relative to the spacecraft, m.
    nsteps, nfev : int
        Accepted steps and right-hand-side evaluations of the integrator.
    status : int
        0 success; else see ``message``.
    slack_events : int
        Times the model's monitor went from > 0 to <= 0 (the cable went slack).
    first_slack_time : float
        Time of the first, s (NaN when none).
    rtol, atol : float
        Tolerances of the integration.
    separation_direction : tuple of float
        Unit vector of the nominal separation velocity (orbital frame).
    elapsed : float
        Wall-clock time of the integration (with the re-planning in closed loop), s.
    notes : list of str
        What is worth knowing about how the run was flown.
    mode : str
        ``"open"`` or ``"closed"`` (re-planning).
    flown_model : str
        The model integrated: ``model``, or ``elastic_reel`` when the reel is modelled.
    reel_model : bool
        Whether the reel servo was modelled.
    plant : Plant or None
        The hardware and push-off flown (:mod:`tetherdeploy.hardware`).
    report : ClosedLoopReport or None
        What re-planning did (closed loop only).
    design_length : ndarray or None
        The designed length at ``time`` that the run is judged against, m (NaN after
        the deployment): that of :attr:`target_design` when there is one.
    law : str
        The law flown, one of :data:`LAWS`.
    target_design : Design or None
        The law of the scenario's own cable when another was flown (``law =
        "massless"``): the summary's ``design_final_length`` and the misses are its.
    flight : tuple or None
        ``(model, params, table)`` flown: the model integrated, its parameters at
        push-off and the design's command table (the invariants are the model's).
    """

    scenario: Scenario
    design: Design
    model: str
    compensated: bool | None
    damping: float
    time: np.ndarray
    states: dict
    state_units: dict
    variables: dict
    nsteps: int
    nfev: int
    status: int
    slack_events: int
    first_slack_time: float
    rtol: float
    atol: float
    separation_direction: tuple = (0.0, 0.0, 1.0)
    elapsed: float = 0.0
    notes: list = field(default_factory=list)
    mode: str = "open"
    flown_model: str = ""
    reel_model: bool = False
    plant: Plant | None = None
    report: ClosedLoopReport | None = None
    design_length: np.ndarray | None = None
    law: str = "cable"
    target_design: Design | None = None
    flight: tuple | None = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.plant is not None and not isinstance(self.variables, _Variables):
            object.__setattr__(self, "variables", _Variables(
                self.variables, self.time, self.plant, flown_orbit(self.scenario, self.plant)))

    def __getattr__(self, name: str) -> np.ndarray:
        variables = self.__dict__.get("variables", {})
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return variables[name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def message(self) -> str:
        """The integrator's sentence for ``status``."""
        return STATUS_MESSAGES.get(self.status, f"unknown status {self.status}")

    @property
    def deployment(self) -> np.ndarray:
        """Mask of the samples of the deployment, ``t <= T_F``."""
        return self.time <= self.scenario.deployment.duration

    @property
    def free_phase(self) -> np.ndarray:
        """Mask of the samples after the deployment, ``t > T_F`` (reel stopped)."""
        return self.time > self.scenario.deployment.duration

    @property
    def design_programs(self) -> dict[str, np.ndarray]:
        """The design's ``length``, ``length_rate``, ``pitch``, ``spin_rate``,
        ``tension`` and ``reel_length`` at ``time`` (NaN after the deployment).

        Interpolated (quintic Hermite) from the design's samples and their closed-form
        derivatives: within 1e-12 m on the length, 1e-10 rad/s on the spin rate and
        1e-7 N on the tension of the closed form.
        """
        if "design_programs" not in self._cache:
            self._cache["design_programs"] = _design_programs_at(
                self.design, self.time, self.deployment)
        return self._cache["design_programs"]

    def _flown(self) -> tuple:
        """Return ``(model, Y, params, table)`` of the flight (Y rebuilt from states)."""
        spec, params, table = self.flight
        Y = np.column_stack([self.states[n] for n in spec.state_names])
        return spec, Y, params, table

    def angular_momentum(self) -> np.ndarray:
        """Return the angular momentum about the orbit normal at the samples, kg m^2/s.

        The model's (:meth:`~tetherdeploy.core.models.protocol.Model.angular_momentum_at`):
        the inertial angular momentum of the whole system about its centre of mass,
        ``K = m* L^2 cos^2(phi) (omega + theta')`` for the two bodies of a massless
        cable (docs/method.md, in 3-D), the sum over the nodes of the chain; conserved
        without gravity (``mu = 0``).
        """
        if self.flight is None:  # a trajectory built by hand: the two-body formula
            return spherical_angular_momentum(self.variables, self.scenario.orbit.rate,
                                              self._reduced_mass)
        spec, Y, params, table = self._flown()
        return spec.angular_momentum_at(self.time, Y, params, table, self.variables)

    def jacobi_integral(self) -> np.ndarray:
        """Return the Jacobi-like energy of the relative motion at the samples, J.

        The model's (:meth:`~tetherdeploy.core.models.protocol.Model.jacobi_integral_at`):
        for two bodies ``m* [|v|^2 / 2 - 3 omega^2 x^2 / 2 + omega^2 z^2 / 2] + EF (L -
        l)^2 / (2 l)`` with ``v`` the velocity in the orbital frame and the spring term
        only while taut (none for the rigid model); for the chain the sum over its nodes
        and segments. Conserved while the unstretched length is constant and the cable
        undamped (the free phase).
        """
        if self.flight is None:  # a trajectory built by hand: the two-body formula
            EF = self.plant.axial_stiffness if self.plant else \
                self.scenario.tether.axial_stiffness
            return spherical_jacobi_integral(self.variables, self.scenario.orbit.rate,
                                             self._reduced_mass, EF)
        spec, Y, params, table = self._flown()
        return spec.jacobi_integral_at(self.time, Y, params, table, self.variables)

    @property
    def _reduced_mass(self) -> float:
        if self.plant is not None:
            return self.plant.reduced_mass
        m = self.scenario.tether.end_mass
        return reduced_mass(m, m)

    def _design_length(self) -> np.ndarray:
        if self.design_length is not None:
            return self.design_length
        if self.target_design is not None:
            return _design_programs_at(self.target_design, self.time,
                                       self.deployment)["length"]
        return self.design_programs["length"]

    @property
    def _target_final_length(self) -> float:
        """The final length the run is judged against, m (the scenario's own law)."""
        return float((self.target_design or self.design).scalars["final_length"])

    def numbers(self) -> dict[str, float]:
        """Return the numbers of the run that a Monte Carlo study keeps.

        The keys and units of :data:`RUN_SUMMARY_UNITS`: those of ``simulate --json``
        (same definitions, same samples) and what the reel and the re-planning did.
        """
        if "numbers" in self._cache:
            return dict(self._cache["numbers"])
        s = self.scenario
        t = self.time
        v = self.variables
        out, recedes = run_numbers(
            t, v, self._design_length(), duration=s.deployment.duration,
            turns=s.deployment.turns, final_length=self._target_final_length,
            slack_events=self.slack_events, first_slack_time=self.first_slack_time,
            keep_out_radius=s.spacecraft.keep_out_radius)
        # One compiled pass (a constant given as a scalar counts at every sample).
        reel = [np.broadcast_to(np.asarray(v[k]), t.shape)
                for k in ("tracking_error", "reel_speed", "speed_saturated", "accel_saturated")]
        (out["reel_tracking_error"], out["reel_tracking_error_time"], out["max_reel_speed"],
         out["reel_speed_saturated"], out["reel_accel_saturated"]) = reel_reductions(
            t, reel[0], reel[1], v["length"], reel[2], reel[3])
        rep = self.report
        out["replans"] = rep.replans if rep else 0
        out["replans_rejected"] = rep.rejected if rep else 0
        out["first_rejected_time"] = rep.first_rejected_time if rep else math.nan
        out["final_spin_target"] = (rep.final_spin_target if rep
                                    else float(s.deployment.final_spin_rate))
        out["nsteps"] = self.nsteps
        out["status"] = self.status
        self._cache["numbers"] = out
        self._cache["recedes"] = recedes
        return dict(out)

    def summary(self) -> dict[str, Any]:
        """Return the ``simulate --json`` dictionary (SI units, see the keys' units in
        :data:`SIMULATION_SUMMARY_UNITS` and :data:`REEL_SUMMARY_UNITS`).

        Amplitudes and ripples are half the peak-to-peak range over the free phase;
        ``max_length_deviation`` is the largest ``|L - L_design|`` during deployment;
        ``misses`` lists, one sentence each, how the run misses the design (empty when
        it follows it: ``follows_design``), ``notes`` what else is worth knowing. The
        reel keys (``reel_tracking_error``, ``reel_saturated``, ``replans``) are there
        when the reel model or the closed loop is flown.
        """
        s = self.scenario
        t = self.time
        v = self.variables
        numbers = self.numbers()
        recedes = self._cache["recedes"]
        ok = np.isfinite(v["length"])
        if ok.all():  # the free phase is the tail of the samples: a view, not a copy
            sel = slice(int(np.searchsorted(t, s.deployment.duration, side="right")), None)
        else:
            sel = self.free_phase & ok
        numbers["spin_ripple_frequency"] = (dominant_frequency(t[sel], v["spin_rate"][sel])
                                            if t[sel].size else math.nan)
        numbers["design_final_length"] = self._target_final_length
        numbers["design_final_spin_rate"] = s.deployment.final_spin_rate
        numbers["reel_saturated"] = bool(numbers["reel_speed_saturated"]
                                         or numbers["reel_accel_saturated"])
        numbers["recontact"] = bool(numbers["recontact"])
        out: dict[str, Any] = {
            "model": self.model,
            "mode": self.mode,
            "flown_model": self.flown_model or self.model,
            "law": self.law,
            "compensated": self.compensated,
            "damping": self.damping,
            "t_end": float(t[-1]),
            **{k: numbers[k] for k in SIMULATION_SUMMARY_UNITS},  # in the documented order
        }
        if self.reel_model or self.mode == "closed":
            out.update({k: numbers[k] for k in REEL_SUMMARY_UNITS})
        if self.flight is not None:  # the model's own keys (the chain's deflection, m)
            out.update(self.flight[0].extra_summary(v))
        elif "transverse_deflection" in v:
            out["max_transverse_deflection"] = float(np.nanmax(v["transverse_deflection"]))
        out.update({"status": int(self.status), "message": self.message,
                    "nsteps": int(self.nsteps), "nfev": int(self.nfev)})
        misses, notes = self._sentences(out, numbers, recedes)
        out["follows_design"] = not misses
        out["misses"] = misses
        out["notes"] = notes
        return out

    def _sentences(self, out: dict, numbers: dict, recedes: bool) -> tuple[list, list]:
        """Return one sentence per way the run misses the design, and the notes."""
        s = self.scenario
        t, v = self.time, self.variables
        tol = LENGTH_TOLERANCE
        misses = []
        if out["status"] != 0:
            done = t[np.isfinite(v["length"])]
            reached = float(done[-1]) if done.size else 0.0
            misses.append(f"the integration stopped after t = {reached:.4g} s: {out['message']}")
        if out["slack_events"]:
            misses.append(slack_sentence(out))
        radius = s.spacecraft.keep_out_radius
        if out["recontact"]:
            misses.append(
                f"recontact: the tether comes back within {out['min_clearance']:.4g} m of "
                f"the spacecraft at t = {out['min_clearance_time']:.3f} s, inside "
                f"spacecraft.keep_out_radius = {radius:g} m (it left it at t = "
                f"{out['keep_out_exit_time']:.3f} s)")
        elif out["status"] == 0 and not np.isfinite(out["keep_out_exit_time"]):
            misses.append(
                f"the tether never leaves spacecraft.keep_out_radius = {radius:g} m "
                f"(the clearance reaches {np.nanmax(v['clearance']):.4g} m by "
                f"t = {t[-1]:.4g} s)")
        if abs(out["final_length_error"]) > tol:
            misses.append(
                f"the final length {out['final_length_mean']:.6f} m misses the designed "
                f"{out['design_final_length']:.6f} m by {out['final_length_error'] * 1e3:+.3f} mm"
                f" (tolerance {tol * 1e3:g} mm)"
            )
        if out["final_length_amplitude"] > tol:
            misses.append(
                f"after deployment the length oscillates by +-"
                f"{out['final_length_amplitude'] * 1e3:.3f} mm (tolerance {tol * 1e3:g} mm)"
            )
        closed = self.mode == "closed"
        notes = list(self.notes)
        deviation = (f"the length leaves the design by up to "
                     f"{out['max_length_deviation'] * 1e3:.3f} mm at t = "
                     f"{out['max_length_deviation_time']:.3f} s")
        if out["max_length_deviation"] > tol:
            if closed:  # re-planning leaves the nominal program on purpose
                notes.append(f"re-planning from the measured state: {deviation}")
            else:
                misses.append(f"during deployment {deviation} (tolerance {tol * 1e3:g} mm)")
        # The closed loop aims at the spin its plans allow (hold = "length": the spin
        # that the measured angular momentum gives at L_F); the open loop at wF.
        target = numbers["final_spin_target"] if closed else out["design_final_spin_rate"]
        spin_error = out["spin_rate_mean"] - target
        what = "re-planned target" if closed else "designed"
        if abs(spin_error) > SPIN_RATE_TOLERANCE:
            misses.append(
                f"the spin rate after deployment is {out['spin_rate_mean']:.6g} rad/s, "
                f"{spin_error:+.3g} rad/s from the {what} {target:.6g}"
                f" rad/s (tolerance {SPIN_RATE_TOLERANCE:g} rad/s)"
            )
        if closed and abs(target - out["design_final_spin_rate"]) > SPIN_RATE_TOLERANCE:
            notes.append(
                f"the final spin is {target:.6g} rad/s, not the designed "
                f"{out['design_final_spin_rate']:g} rad/s: with control.hold = "
                f"{s.control.hold!r} angular momentum sets it (the reel cannot change it), "
                "so the push-off errors moved it")
        if closed and abs(out["pitch_error_at_end"]) > PITCH_TOLERANCE:
            misses.append(
                f"the pitch at T_F is {out['pitch_error_at_end']:+.3g} rad from 2 pi n "
                f"(tolerance {PITCH_TOLERANCE:g} rad with re-planning)")
        if out["status"] == 0 and not all(
            np.isfinite(out[k]) for k in ("final_length_mean", "spin_rate_mean")
        ):
            misses.append("the run produced non-finite results")
        if numbers["reel_speed_saturated"]:
            misses.append(
                f"the reel cannot follow: its speed limit reel.max_speed = "
                f"{s.reel.max_speed:g} m/s saturates from t = "
                f"{_first_time(t, v['speed_saturated']):.3f} s")
        if numbers["reel_accel_saturated"]:
            misses.append(
                f"the reel cannot follow: its acceleration limit reel.max_accel = "
                f"{s.reel.max_accel:g} m/s^2 saturates from t = "
                f"{_first_time(t, v['accel_saturated']):.3f} s")
        rep = self.report
        if numbers["replans_rejected"]:
            misses.append(
                f"re-planning could not respect the reel speed limit "
                f"{min(s.reel.max_speed, s.limits.max_reel_speed):g} m/s: "
                f"{numbers['replans_rejected']} plan(s) refused, first at t = "
                f"{numbers['first_rejected_time']:.3f} s (largest demand "
                f"{rep.max_rejected_speed:.4g} m/s); the plan in force was flown instead")

        if self.reel_model and numbers["reel_tracking_error"] > tol:
            lag = self.plant.reel_lag if self.plant else s.reel.lag
            notes.append(
                f"the reel lags the command by up to "
                f"{numbers['reel_tracking_error'] * 1e3:.3f} mm at t = "
                f"{numbers['reel_tracking_error_time']:.3f} s (lag {lag:g} s, dead band "
                f"{s.reel.dead_band:g} m)")
        if rep is not None:
            cfg_stop = s.deployment.duration - (rep.last_replan_time if rep.replans else 0.0)
            notes.append(
                f"re-planned {numbers['replans']} times at {s.control.replan_rate:g} Hz, the "
                f"last at t = {rep.last_replan_time:.2f} s ({cfg_stop:.2f} s before the end"
                f" of the deployment); final spin target {numbers['final_spin_target']:.6g} "
                f"rad/s (hold = {s.control.hold})")
        if recedes and np.isfinite(out["min_clearance"]):
            notes.append(
                "the clearance grows throughout the run: the tether never turns back "
                f"towards the spacecraft (min_clearance is where it left "
                f"spacecraft.keep_out_radius = {radius:g} m, at t = "
                f"{out['keep_out_exit_time']:.3f} s)"
            )
        roll_max = out["max_roll"]
        singular = (MODELS[self.model].capabilities.spherical_singularity
                    if self.model in MODELS else True)
        if singular and roll_max > ROLL_WARNING:
            notes.append(
                f"the roll reaches {math.degrees(roll_max):.1f} deg: the spherical "
                "coordinates are singular at 90 deg; the cartesian model has no such point"
            )
        if out["max_tension"] > s.limits.max_tension:
            k = int(np.nanargmax(v["tension"]))
            notes.append(
                f"the tension reaches {out['max_tension']:.6g} N at t = {t[k]:.3f} s, above "
                f"limits.max_tension = {s.limits.max_tension:g} N: the cable would snap"
            )
        L = v["length"]
        if np.isfinite(L).any() and np.nanmin(L) < 0.5 * s.deployment.initial_length:
            k = int(np.nanargmin(L))
            notes.append(
                f"the bodies come within {L[k]:.4g} m of each other at t = {t[k]:.3f} s "
                "(the tether collapses or wraps)"
            )
        return misses, notes

    def to_xarray(self):
        """Return the trajectory as an xarray Dataset (time in s, units in attributes).

        Write it with ``.to_netcdf(path, engine="h5netcdf")``.
        """
        import xarray as xr

        data = {}
        for name, values in self.states.items():
            data["state_" + name] = ("time", values, {"units": self.state_units[name]})
        if isinstance(self.variables, _Variables):
            self.variables.fill()
        for name, values in self.variables.items():
            if np.asarray(values).dtype == bool:
                values = np.asarray(values, dtype=np.int8)
            data[name] = ("time", values, {"units": _VARIABLE_UNITS.get(name, "1")})
        for name, values in self.design_programs.items():
            data["design_" + name] = ("time", values, {"units": _VARIABLE_UNITS[name]})
        ds = xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"})})
        for key, value in self.summary().items():
            if isinstance(value, bool) or value is None:
                value = "none" if value is None else int(value)
            elif isinstance(value, list):
                value = "\n".join(value)
            ds.attrs[key] = value
            units = {**SIMULATION_SUMMARY_UNITS, **REEL_SUMMARY_UNITS}
            if key in units:
                ds.attrs[key + "_units"] = units[key]
        ds.attrs["rtol"] = self.rtol
        ds.attrs["atol"] = self.atol
        ds.attrs["separation_direction"] = np.asarray(self.separation_direction)
        ds.attrs["scenario"] = self.scenario.to_toml()
        return ds


def _first_time(t: np.ndarray, flags: np.ndarray) -> float:
    k = np.flatnonzero(flags)
    return float(t[k[0]]) if k.size else math.nan


def _design_programs_at(d: Design, t: np.ndarray, dep: np.ndarray) -> dict:
    """Return the design's programs of :data:`_DESIGN_COMPARED` at ``t`` (NaN after T_F).

    Interpolated (quintic Hermite) from the design's samples and their closed-form
    derivatives rather than re-evaluated in closed form: within 1e-12 m on the length,
    1e-10 rad/s on the spin rate and 1e-7 N on the tension, at a tenth of the cost.
    The tension is the design's own: the paper's (20) for a massless cable, the tension
    program of the law with cable mass (at the deployer) for a cable with mass.
    """
    P = d.programs
    massive = d.scenario.tether.linear_density > 0.0
    programs = [
        (P["length"], P["length_rate"], P["length_accel"]),
        (P["pitch"], P["spin_rate"], P["spin_accel"]),
        (P["reel_length"], P["reel_speed"], P["reel_accel"]),
    ]
    if massive or d.scenario.orbit.eccentricity > 0.0:  # the law's own tension: (20)
        # holds for a massless cable in a circular orbit only
        programs.append((P["tension"], P["tension_rate"], gradient(P["tension_rate"], d.t)))
    table, grid = build_table(d.t, programs)
    inside = t[dep]
    L, Ld, Ldd = programs_at(table, grid, 0, inside)
    th, thd, _ = programs_at(table, grid, 6, inside)
    reel = programs_at(table, grid, 12, inside)[0]
    if massive:
        T = programs_at(table, grid, 18, inside)[0]
    else:
        omega = d.scenario.orbit.rate
        m = d.scenario.tether.end_mass
        # docs/method.md, "Feedforward law, as implemented": the paper's (20) in the plane.
        T = reduced_mass(m, m) * (
            -Ldd + L * ((omega + thd) ** 2 + 3 * omega**2 * np.cos(th) ** 2 - omega**2))
    out = {}
    for k, values in zip(_DESIGN_COMPARED, (L, Ld, th, thd, T, reel), strict=True):
        a = np.full(t.size, np.nan)
        a[dep] = values
        out[k] = a
    return out
