"""simulate(scenario, model=...) -> Trajectory: fly the designed reel program.

The public tier of the dynamics: it validates the inputs, designs the law (or takes
a given design), tabulates the reel command for the compiled model, integrates the
deployment and the free phase after it with the compiled DOP853 loop of
:mod:`tetherdeploy.core.integrate`, and returns a frozen :class:`Trajectory` whose
:meth:`~Trajectory.summary` says whether the simulated deployment reached the design.

Slack, snap or wrap are physics: they are reported in the summary, never raised.
Bad inputs raise :class:`~tetherdeploy.errors.ScenarioError` with a one-line message.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.fft

from tetherdeploy.core.integrate import STATUS_MESSAGES, integrate
from tetherdeploy.core.models import cartesian, elastic, rigid
from tetherdeploy.core.models.centre_of_mass import body_positions, cw_position, segment_distance
from tetherdeploy.core.models.protocol import (
    SPHERICAL_UNITS,
    InitialConditions,
    Model,
    model_parameters,
    reduced_mass,
)
from tetherdeploy.core.models.reel_table import build_table, programs_at
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import Design
from tetherdeploy.feedforward import design as _design
from tetherdeploy.run_metrics import LENGTH_TOLERANCE, run_numbers, slack_sentence
from tetherdeploy.scenario import Scenario

__all__ = [
    "LENGTH_TOLERANCE",
    "MODELS",
    "SIMULATION_SUMMARY_UNITS",
    "SPIN_RATE_TOLERANCE",
    "Trajectory",
    "check_t_end",
    "integrate_legs",
    "sample_times",
    "simulate",
]

#: The dynamics models by name (one file each under ``core/models``).
MODELS: dict[str, Model] = {m.name: m for m in (rigid.MODEL, elastic.MODEL, cartesian.MODEL)}

#: How far the mean spin rate after deployment may be from ``wF``, rad/s.
SPIN_RATE_TOLERANCE = 1e-3

#: Roll beyond which a spherical model is reported as near its singularity, rad.
ROLL_WARNING = math.radians(80.0)

#: Numeric keys of :meth:`Trajectory.summary` (and ``simulate --json``), with units.
SIMULATION_SUMMARY_UNITS = {
    "final_length_mean": "m",
    "final_length_amplitude": "m",
    "design_final_length": "m",
    "final_length_error": "m",
    "spin_rate_mean": "rad/s",
    "spin_rate_ripple": "rad/s",
    "spin_ripple_frequency": "rad/s",
    "design_final_spin_rate": "rad/s",
    "tension_mean": "N",
    "tension_ripple": "N",
    "pitch_error_at_end": "rad",
    "max_length_deviation": "m",
    "max_length_deviation_time": "s",
    "max_roll": "rad",
    "min_tension": "N",
    "max_tension": "N",
    "slack_events": "1",
    "first_slack_time": "s",
    "min_clearance": "m",
    "min_clearance_time": "s",
}

#: Variables of a trajectory beyond the spherical view, with units.
_VARIABLE_UNITS = {
    **SPHERICAL_UNITS,
    "tension": "N",
    "reel_length": "m",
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
    "clearance": "m",
}

#: Design programs kept for comparison (NaN after the deployment).
_DESIGN_COMPARED = ("length", "length_rate", "pitch", "spin_rate", "tension", "reel_length")

_MAX_DEFAULT_SAMPLES = 400_001


def dominant_frequency(t: np.ndarray, signal: np.ndarray) -> float:
    """Return the angular frequency of the strongest line of ``signal``, rad/s.

    The signal (uniformly sampled at ``t``, s) is detrended, Hann-windowed and zero-padded;
    the peak of its spectrum is refined by a parabola through the log magnitudes. NaN
    when fewer than 16 samples or no variation.
    """
    n = signal.size
    if n < 16 or not np.all(np.isfinite(signal)):
        return math.nan
    dt = (t[-1] - t[0]) / (n - 1)
    x = signal - np.polyval(np.polyfit(t - t[0], signal, 1), t - t[0])
    if not np.any(x):
        return math.nan
    pad = scipy.fft.next_fast_len(8 * n, real=True)  # an awkward length costs 30x
    spectrum = np.abs(scipy.fft.rfft(x * np.hanning(n), pad))
    k = 1 + int(np.argmax(spectrum[1:]))
    shift = 0.0
    if 1 <= k < spectrum.size - 1 and np.all(spectrum[k - 1:k + 2] > 0):
        a, b, c = np.log(spectrum[k - 1:k + 2])
        denom = a - 2.0 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    return float(2.0 * np.pi * (k + shift) / (pad * dt))


@dataclass(frozen=True)
class Trajectory:
    """A simulated deployment and free phase, with the design it flew.

    Variables are also attributes: ``traj.length``, ``traj.tension``, ...

    Attributes
    ----------
    scenario : Scenario
        What was simulated (including ``[initial_errors]``).
    design : Design
        The law whose reel program was flown.
    model : str
        Name of the dynamics model (a key of :data:`MODELS`).
    compensated : bool or None
        Whether the reel paid out the compensated unstretched length
        ``l = L / (1 + T / EF)`` (True) or ``l = L`` (False); None for the rigid model.
    damping : float
        Viscous damping coefficient of the cable stretch rate, N s/m.
    time : ndarray, shape (m,)
        Sample times, s; the deployment ends at a sample (``T_F``).
    states : dict of str to ndarray
        The model's own integrated state by name (units in ``state_units``).
    state_units : dict of str to str
        Unit of each state.
    variables : dict of str to ndarray
        The common view: ``length`` m, ``length_rate`` m/s, ``pitch`` rad,
        ``spin_rate`` rad/s, ``roll`` rad, ``roll_rate`` rad/s, ``tension`` N,
        ``reel_length`` (the model's command) m, the relative vector ``x, y, z`` m in
        the orbital frame, the centre of mass ``centre_*``, the upper (``upper_*``, up
        at push-off) and lower body (``lower_*``) relative to the spacecraft, m, and the
        ``clearance`` from the spacecraft to the tether, m.
    design_programs : dict of str to ndarray
        The design's ``length``, ``length_rate``, ``pitch``, ``spin_rate``, ``tension``
        and ``reel_length`` at ``time`` (NaN after the deployment).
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
        Unit vector of the separation velocity of the centre of mass (orbital frame).
    elapsed : float
        Wall-clock time of the integration, s.
    notes : list of str
        What the run could not honour (ignored inputs, the uncompensated reel).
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
    design_programs: dict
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

    def __getattr__(self, name: str) -> np.ndarray:
        variables = self.__dict__.get("variables", {})
        if name in variables:
            return variables[name]
        raise AttributeError(name)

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

    def angular_momentum(self) -> np.ndarray:
        """Return ``K = m* L^2 cos^2(phi) (omega + theta')`` at the samples, kg m^2/s.

        The relative angular momentum about the orbit normal (SPEC.md item 6, in 3-D);
        conserved without gravity (``mu = 0``).
        """
        v = self.variables
        m_star = self._reduced_mass
        cp = np.cos(v["roll"])
        return m_star * v["length"] ** 2 * cp**2 * (self.scenario.orbit.rate + v["spin_rate"])

    def jacobi_integral(self) -> np.ndarray:
        """Return the Jacobi-like energy of the relative motion at the samples, J.

        ``m* [|v|^2 / 2 - 3 omega^2 x^2 / 2 + omega^2 z^2 / 2] + EF (L - l)^2 / (2 l)`` with
        ``v`` the velocity in the orbital frame and the spring term only while taut; it
        is conserved while the unstretched length is constant and the cable undamped
        (the free phase).
        """
        v = self.variables
        om = self.scenario.orbit.rate
        L, Ld, phi_d = v["length"], v["length_rate"], v["roll_rate"]
        cp = np.cos(v["roll"])
        speed2 = Ld**2 + L**2 * (phi_d**2 + cp**2 * v["spin_rate"] ** 2)
        potential = -1.5 * om**2 * v["x"] ** 2 + 0.5 * om**2 * v["z"] ** 2
        energy = self._reduced_mass * (0.5 * speed2 + potential)
        if self.model != "rigid":
            l = v["reel_length"]
            stretch = np.maximum(L - l, 0.0)
            energy = energy + self.scenario.tether.axial_stiffness * stretch**2 / (2.0 * l)
        return energy

    @property
    def _reduced_mass(self) -> float:
        m = self.scenario.tether.end_mass
        return reduced_mass(m, m)

    def summary(self) -> dict[str, Any]:
        """Return the ``simulate --json`` dictionary (SI units, see the keys' units in
        :data:`SIMULATION_SUMMARY_UNITS`).

        Amplitudes and ripples are half the peak-to-peak range over the free phase;
        ``max_length_deviation`` is the largest ``|L - L_design|`` during deployment;
        ``misses`` lists, one sentence each, how the run misses the design (empty when
        it follows it: ``follows_design``), ``notes`` what else is worth knowing.
        """
        s = self.scenario
        t = self.time
        v = self.variables
        L, spin, T = v["length"], v["spin_rate"], v["tension"]
        design_LF = float(self.design.scalars["final_length"])
        ok = np.isfinite(L)
        numbers, recedes = run_numbers(
            t, v, self.design_programs["length"], duration=s.deployment.duration,
            turns=s.deployment.turns, final_length=design_LF,
            slack_events=self.slack_events, first_slack_time=self.first_slack_time)
        sel = self.free_phase & ok
        numbers["spin_ripple_frequency"] = (dominant_frequency(t[sel], spin[sel])
                                            if np.count_nonzero(sel) else math.nan)
        numbers["design_final_length"] = design_LF
        numbers["design_final_spin_rate"] = s.deployment.final_spin_rate

        out: dict[str, Any] = {
            "model": self.model,
            "compensated": self.compensated,
            "damping": self.damping,
            "t_end": float(t[-1]),
            **{k: numbers[k] for k in SIMULATION_SUMMARY_UNITS},  # in the documented order
            "status": int(self.status),
            "message": self.message,
            "nsteps": int(self.nsteps),
            "nfev": int(self.nfev),
        }
        misses = self._misses(out)
        notes = list(self.notes)
        if recedes and np.isfinite(out["min_clearance"]):
            notes.append(
                "the clearance grows throughout the run: the tether never turns back "
                "towards the spacecraft (min_clearance is the clearance at the end)"
            )
        roll_max = out["max_roll"]
        if self.model != "cartesian" and roll_max > ROLL_WARNING:
            notes.append(
                f"the roll reaches {math.degrees(roll_max):.1f} deg: the spherical "
                "coordinates are singular at 90 deg; the cartesian model has no such point"
            )
        if out["max_tension"] > s.limits.max_tension:
            k = int(np.nanargmax(T))
            notes.append(
                f"the tension reaches {out['max_tension']:.6g} N at t = {t[k]:.3f} s, above "
                f"limits.max_tension = {s.limits.max_tension:g} N: the cable would snap"
            )
        if ok.any() and np.nanmin(L) < 0.5 * s.deployment.initial_length:
            k = int(np.nanargmin(L))
            notes.append(
                f"the bodies come within {L[k]:.4g} m of each other at t = {t[k]:.3f} s "
                "(the tether collapses or wraps)"
            )
        out["follows_design"] = not misses
        out["misses"] = misses
        out["notes"] = notes
        return out

    def _misses(self, out: dict) -> list[str]:
        """Return one sentence per way the run misses the design."""
        tol = LENGTH_TOLERANCE
        misses = []
        if out["status"] != 0:
            done = self.time[np.isfinite(self.variables["length"])]
            reached = float(done[-1]) if done.size else 0.0
            misses.append(f"the integration stopped after t = {reached:.4g} s: {out['message']}")
        if out["slack_events"]:
            misses.append(slack_sentence(out))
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
        if out["max_length_deviation"] > tol:
            misses.append(
                f"during deployment the length leaves the design by up to "
                f"{out['max_length_deviation'] * 1e3:.3f} mm at t = "
                f"{out['max_length_deviation_time']:.3f} s (tolerance {tol * 1e3:g} mm)"
            )
        spin_error = out["spin_rate_mean"] - out["design_final_spin_rate"]
        if abs(spin_error) > SPIN_RATE_TOLERANCE:
            misses.append(
                f"the spin rate after deployment is {out['spin_rate_mean']:.6g} rad/s, "
                f"{spin_error:+.3g} rad/s from the designed {out['design_final_spin_rate']:g}"
                f" rad/s (tolerance {SPIN_RATE_TOLERANCE:g} rad/s)"
            )
        if out["status"] == 0 and not all(
            np.isfinite(out[k]) for k in ("final_length_mean", "spin_rate_mean")
        ):
            misses.append("the run produced non-finite results")
        return misses

    def to_xarray(self):
        """Return the trajectory as an xarray Dataset (time in s, units in attributes).

        Write it with ``.to_netcdf(path, engine="h5netcdf")``.
        """
        import xarray as xr

        data = {}
        for name, values in self.states.items():
            data["state_" + name] = ("time", values, {"units": self.state_units[name]})
        for name, values in self.variables.items():
            data[name] = ("time", values, {"units": _VARIABLE_UNITS[name]})
        for name, values in self.design_programs.items():
            data["design_" + name] = ("time", values, {"units": _VARIABLE_UNITS[name]})
        ds = xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"})})
        for key, value in self.summary().items():
            if isinstance(value, bool) or value is None:
                value = "none" if value is None else int(value)
            elif isinstance(value, list):
                value = "\n".join(value)
            ds.attrs[key] = value
            if key in SIMULATION_SUMMARY_UNITS:
                ds.attrs[key + "_units"] = SIMULATION_SUMMARY_UNITS[key]
        ds.attrs["rtol"] = self.rtol
        ds.attrs["atol"] = self.atol
        ds.attrs["separation_direction"] = np.asarray(self.separation_direction)
        ds.attrs["scenario"] = self.scenario.to_toml()
        return ds


def check_t_end(value: Any, scenario: Scenario, name: str = "t_end") -> float:
    """Return the end time of a run, s, checked against the deployment.

    ``None`` gives the default ``2 T_F``; anything else must be a finite number of
    seconds (a number or a numeric string) not below ``deployment.duration``.

    Raises
    ------
    ScenarioError
        Naming ``name``, the value and what is allowed.
    """
    T_F = scenario.deployment.duration
    if value is None:
        return 2.0 * T_F
    allowed = (f"expected a finite number of seconds >= deployment.duration = {T_F:g} s"
               f" (default {2 * T_F:g} s)")
    number = math.nan
    if not isinstance(value, bool):
        try:
            number = float(str(value).strip()) if isinstance(value, str) else float(value)
        except (TypeError, ValueError):
            number = math.nan
    if not math.isfinite(number) or number < T_F:
        raise ScenarioError(f"{name} = {value!r} is not allowed: {allowed}")
    return number


def _positive_finite(name: str, value: Any, unit: str, *, zero: bool = False) -> float:
    """Return ``value`` as a float if finite and > 0 (>= 0 with ``zero``)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not math.isfinite(number) or number < 0 or (
        number == 0 and not zero
    ):
        allowed = "a finite number >= 0" if zero else "a finite number > 0"
        raise ScenarioError(f"{name} = {value!r} is not allowed: expected {allowed} ({unit})")
    return number


def _model(model: Any) -> Model:
    if isinstance(model, Model):
        return model
    if model not in MODELS:
        raise ScenarioError(
            f"model = {model!r} is not allowed: expected one of {', '.join(MODELS)}"
        )
    return MODELS[model]


def _direction(value: Sequence[float]) -> np.ndarray:
    try:
        d = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        d = np.full(3, np.nan)
    norm = float(np.linalg.norm(d)) if np.all(np.isfinite(d)) else math.nan
    if not norm > 0:
        raise ScenarioError(
            f"separation_direction = {value!r} is not allowed: expected three finite "
            "numbers, not all zero (x local vertical, y along the velocity, z orbit normal)"
        )
    return d / norm


def sample_times(scenario: Scenario, d: Design, t_end: float, samples: int | None, *,
                 elastic: bool = True) -> np.ndarray:
    """Return output times over ``[0, t_end]`` with ``T_F`` among them, s.

    ``samples`` None gives 32 per turn of the fastest spin and, for an ``elastic`` cable,
    16 per period of its axial oscillation at the shortest reel length (at most
    400001); a given count must be an integer of at least 8 per turn.
    """
    T_F = scenario.deployment.duration
    omega = scenario.orbit.rate
    spin = float(np.max(np.abs(d.programs["spin_rate"]))) + abs(
        scenario.initial_errors.spin_rate) + omega
    # The pitch of the cartesian model is unwrapped from the samples: keep 8 per turn.
    least = int(math.ceil(t_end * 8.0 * spin / (2.0 * np.pi))) + 2
    if samples is None:
        dt = 2.0 * np.pi / (32.0 * spin)
        if elastic:
            m = scenario.tether.end_mass
            shortest = float(np.min(d.programs["reel_length"]))
            axial = math.sqrt(scenario.tether.axial_stiffness / (reduced_mass(m, m) * shortest))
            dt = min(dt, 2.0 * np.pi / (16.0 * axial))
        samples = min(max(int(math.ceil(t_end / dt)) + 1, least), _MAX_DEFAULT_SAMPLES)
    else:
        if isinstance(samples, bool) or int(samples) != samples or samples < least:
            raise ScenarioError(
                f"samples = {samples!r} is not allowed: expected an integer >= {least}"
                " (8 samples per turn of the fastest spin)"
            )
        samples = int(samples)
    if t_end == T_F:
        return np.linspace(0.0, T_F, samples)
    n_dep = max(2, int(round(samples * T_F / t_end)))
    n_free = max(1, samples - n_dep)
    return np.concatenate([
        np.linspace(0.0, T_F, n_dep),
        np.linspace(T_F, t_end, n_free + 1)[1:],
    ])


def _design_programs_at(d: Design, t: np.ndarray, dep: np.ndarray, m_star: float) -> dict:
    """Return the design's programs of :data:`_DESIGN_COMPARED` at ``t`` (NaN after T_F).

    Interpolated (quintic Hermite) from the design's samples and their closed-form
    derivatives rather than re-evaluated in closed form: within 1e-12 m on the length,
    1e-10 rad/s on the spin rate and 1e-7 N on the tension, at a tenth of the cost.
    """
    P = d.programs
    table, grid = build_table(d.t, [
        (P["length"], P["length_rate"], P["length_accel"]),
        (P["pitch"], P["spin_rate"], P["spin_accel"]),
        (P["reel_length"], P["reel_speed"], P["reel_accel"]),
    ])
    inside = t[dep]
    L, Ld, Ldd = programs_at(table, grid, 0, inside)
    th, thd, _ = programs_at(table, grid, 6, inside)
    reel = programs_at(table, grid, 12, inside)[0]
    omega = d.scenario.orbit.rate
    # SPEC.md, the feedforward law, item 3 (the paper's (20) in the plane).
    T = m_star * (-Ldd + L * ((omega + thd) ** 2 + 3 * omega**2 * np.cos(th) ** 2 - omega**2))
    out = {}
    for k, values in zip(_DESIGN_COMPARED, (L, Ld, th, thd, T, reel), strict=True):
        a = np.full(t.size, np.nan)
        a[dep] = values
        out[k] = a
    return out


def integrate_legs(spec: Model, y0, t_eval, T_F, params, table, rtol, atol, max_steps):
    """Integrate the deployment and the free phase as two legs, restarting at ``T_F``.

    The reel stops at ``T_F``: the command's rate and acceleration jump there, and a
    step straddling the jump would lose its order and smear the jump over the dense
    output. Restarting the integrator on the jump keeps both legs smooth.
    """
    dep = t_eval <= T_F
    Y, nsteps, nfev, status, n_events, t_first = integrate(
        spec.rhs, spec.monitor, 0.0, y0, t_eval[dep], params, table, rtol, atol,
        max_steps=max_steps,
    )
    if dep.all() or status != 0:
        if not dep.all():
            Y = np.vstack([Y, np.full((np.count_nonzero(~dep), Y.shape[1]), np.nan)])
        return Y, nsteps, nfev, status, n_events, t_first
    Y2, nsteps2, nfev2, status, n2, t2 = integrate(
        spec.rhs, spec.monitor, T_F, Y[-1], t_eval[~dep], params, table, rtol, atol,
        max_steps=max(0, max_steps - nsteps),
    )
    if n_events == 0:
        t_first = t2
    return (np.vstack([Y, Y2]), nsteps + nsteps2, nfev + nfev2, status, n_events + n2,
            t_first)


def simulate(
    scenario: Scenario,
    model: str = "elastic",
    t_end: float | None = None,
    compensate: bool = True,
    *,
    damping: float = 0.0,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    samples: int | None = None,
    design: Design | None = None,
    separation_direction: Sequence[float] = (0.0, 0.0, 1.0),
    max_steps: int = 10_000_000,
) -> Trajectory:
    """Simulate the deployment of ``scenario`` under its designed reel program.

    The run starts at push-off from the nominal state plus ``scenario.initial_errors``,
    flies the design for ``T_F`` seconds and continues with the reel stopped until
    ``t_end``.

    Parameters
    ----------
    scenario : Scenario
    model : {"elastic", "rigid", "cartesian"}
        ``rigid``: the paper's model, length prescribed by the design, tension the
        constraint force; ``elastic``: the length is a state and the cable a
        unilateral spring paid out by the reel; ``cartesian``: the elastic physics in
        the Hill-frame relative vector, free of the roll singularity.
    t_end : float, optional
        End of the run, s, at least ``deployment.duration`` (default twice it).
    compensate : bool
        Pay out the compensated unstretched length ``l = L / (1 + T / EF)`` (default)
        or ``l = L``, to show what skipping the compensation does. The rigid model has
        no stretch and ignores it.
    damping : float
        Viscous material damping ``c`` of the cable, N s/m: the tension gains
        ``c (L' - l')`` while the cable is taut (the total is clipped at zero).
    rtol, atol : float
        Tolerances of the integrator (as in ``scipy.integrate.solve_ivp``).
    samples : int, optional
        Output samples over ``[0, t_end]`` (default: 32 per turn of the spin and 16
        per period of the axial oscillation of the elastic cable, at most 400001).
    design : Design, optional
        A design of this scenario to reuse (Monte Carlo over initial errors);
        designed here by default.
    separation_direction : sequence of 3 floats
        Direction of the separation velocity ``v0`` of the centre of mass in the
        orbital frame (default the orbit normal, the spin axis).
    max_steps : int
        Integrator step budget; reaching it is reported, not raised.

    Returns
    -------
    Trajectory

    Raises
    ------
    ScenarioError
        For an unknown model, a bad ``t_end``, tolerance, damping, sample count or
        direction, non-finite initial errors, or a design of another scenario.
    SingularLawError
        When the law of the scenario is singular (no design exists).

    References
    ----------
    .. [1] SPEC.md; the paper's simulation of Fig. 12 and Fig. 13.
    """
    spec = _model(model)
    T_F = scenario.deployment.duration
    t_end = check_t_end(t_end, scenario)
    damping = _positive_finite("damping", damping, "N s/m", zero=True)
    rtol = _positive_finite("rtol", rtol, "1")
    atol = _positive_finite("atol", atol, "1")
    direction = _direction(separation_direction)
    errors = scenario.initial_errors
    for key, value in scenario.flat().items():
        if key.startswith("initial_errors.") and not math.isfinite(value):
            raise ScenarioError(f"{key} = {value!r} is not allowed: expected a finite number")
    if design is None:
        d = _design(scenario)
    else:
        d = design
        if any(getattr(d.scenario, sec) != getattr(scenario, sec)
               for sec in ("tether", "orbit", "deployment")):
            raise ScenarioError(
                "design is not allowed: it was made for another scenario (its tether, "
                "orbit or deployment differ); pass design=None to design this one"
            )

    P = d.programs
    rigid_model = spec.command == "length"
    if rigid_model or not compensate:
        command = ("length", "length_rate", "length_accel")
    else:
        command = ("reel_length", "reel_speed", "reel_accel")
    table, grid = build_table(d.t, [tuple(P[k] for k in command)])
    m = scenario.tether.end_mass
    m_star = reduced_mass(m, m)
    omega = scenario.orbit.rate
    params = model_parameters(omega, m_star, scenario.tether.axial_stiffness, damping, grid)
    ic = InitialConditions(
        length=float(P["length"][0]),
        length_rate=float(P["length_rate"][0]) + errors.length_rate,
        pitch=float(P["pitch"][0]) + errors.pitch,
        spin_rate=float(P["spin_rate"][0]) + errors.spin_rate,
        roll=errors.roll,
        roll_rate=errors.roll_rate,
    )
    notes = []
    if rigid_model and errors.length_rate != 0.0:
        notes.append("the rigid model prescribes the length: initial_errors.length_rate "
                     "is ignored")
    reel = getattr(scenario, "reel", None)
    if reel is not None and not reel.ideal:
        notes.append("simulate flies an ideal reel: the [reel] lag, limits and dead band "
                     "are not modelled here")
    if not rigid_model and not compensate:
        notes.append("the reel paid out l = L (uncompensated): the cable stretch of the "
                     "design's tension was not paid out in advance")
    y0 = spec.initial_state(ic)
    t_eval = sample_times(scenario, d, t_end, samples,
                          elastic=spec.command == "unstretched_length")

    start = _time.perf_counter()
    Y, nsteps, nfev, status, n_events, t_first = integrate_legs(
        spec, y0, t_eval, T_F, params, table, rtol, atol, max_steps)
    elapsed = _time.perf_counter() - start

    with np.errstate(all="ignore"):
        variables = spec.spherical(t_eval, Y, params, table, pitch0=ic.pitch)
        variables["tension"] = spec.tension(t_eval, Y, params, table)
        variables["reel_length"] = programs_at(table, grid, 0, t_eval)[0]
        L, th, ph = variables["length"], variables["pitch"], variables["roll"]
        rel = np.stack([L * np.cos(ph) * np.cos(th), L * np.cos(ph) * np.sin(th),
                        L * np.sin(ph)])
        centre = cw_position(t_eval, np.zeros(3), scenario.deployment.separation_speed
                             * direction, omega)
        lower, upper = body_positions(centre, rel, m, m)
        for i, axis in enumerate("xyz"):
            variables[axis] = rel[i]
            variables["centre_" + axis] = centre[i]
            variables["upper_" + axis] = upper[i]
            variables["lower_" + axis] = lower[i]
        variables["clearance"] = segment_distance(np.zeros(3), lower, upper)

    dep = t_eval <= T_F
    design_programs = _design_programs_at(d, t_eval, dep, m_star)

    return Trajectory(
        scenario=scenario,
        design=d,
        model=spec.name,
        compensated=None if rigid_model else bool(compensate),
        damping=damping,
        time=t_eval,
        states={n: Y[:, i].copy() for i, n in enumerate(spec.state_names)},
        state_units=dict(zip(spec.state_names, spec.state_units, strict=True)),
        variables=variables,
        design_programs=design_programs,
        nsteps=int(nsteps),
        nfev=int(nfev),
        status=int(status),
        slack_events=int(n_events),
        first_slack_time=float(t_first),
        rtol=rtol,
        atol=atol,
        separation_direction=tuple(float(x) for x in direction),
        elapsed=elapsed,
        notes=notes,
    )
