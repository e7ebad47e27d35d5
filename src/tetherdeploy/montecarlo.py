"""monte_carlo(scenario, runs, seed) -> MonteCarloResult: dispersions, open and closed loop.

Each run flies the nominal design with hardware drawn from ``[uncertainty]``
(:mod:`tetherdeploy.uncertainty`, :mod:`tetherdeploy.hardware`). The design, its reel
command and the output samples are made once (:func:`tetherdeploy.flight_plan.prepare_flight`)
and every run is flown by :func:`tetherdeploy.flight.fly`, the steps of
:func:`~tetherdeploy.simulation.simulate`:
none of the dispersed quantities changes the law, only the plant that flies it (the
stiffness and mass errors change the tension and the stretch the plant sees, not the
command the reel is given).

Runs go through the executors of :mod:`tetherdeploy.executors` in batches and, given an
output file, are kept on disk as they finish and resumed when a study is started again
(:mod:`tetherdeploy.result_store`). Results depend only on the seed: the errors are drawn
in the parent (all of them, also for Latin hypercube and Sobol sampling) and the
measurement noise of run ``i`` comes from its own stream (:func:`item_rngs` on
``(seed, NOISE_STREAM)``), so any worker count, executor or batch size gives the same
bits. Every loop asked for (``"open"``, ``"closed"``) flies the same samples.

The result holds, per loop and run, the summary of :data:`RUN_SUMMARY_UNITS` (the
``simulate --json`` keys plus what the reel and re-planning did), a status and a reason,
and the sampled errors beside them (``error_<key>``).

The verdict of a study is :meth:`MonteCarloResult.runs_within_limits`: the fraction of
runs that were flown to the end and pass every check of :data:`LIMIT_CHECKS` (every
``[limits]`` constraint a run can break, and the tolerances by which
:func:`~tetherdeploy.simulate` says a run misses the design). The runs fly the elastic
model (``model=``, default), whose cable is massless: a study of a cable with mass
(``tether.linear_density > 0``) flies the bead chain (``model="beads"``), or the
massless approximation with ``ignore_cable_mass=True``; it is refused otherwise.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.errors import ScenarioError, Status, TetherDeployError, sample_status
from tetherdeploy.executors import Executor, auto_batch_size, item_rngs
from tetherdeploy.hardware import ERROR_KEYS, build_plant
from tetherdeploy.netcdf_files import encode_netcdf
from tetherdeploy.output_files import write_bytes
from tetherdeploy.progress import ProgressCallback
from tetherdeploy.result_store import ResultStore, fingerprint, run_batched
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import (
    LENGTH_TOLERANCE,
    PITCH_TOLERANCE,
    REPLAN_STOP,
    RUN_SUMMARY_UNITS,
    SPIN_RATE_TOLERANCE,
    FlightPlan,
    flight_orbit_problem,
    fly,
    prepare_flight,
)
from tetherdeploy.uncertainty import (
    SAMPLE_BYTES_PER_RUN,
    check_runs_and_seed,
    distributions,
    sample,
)

__all__ = [
    "CABLE_MODEL",
    "cable_model",
    "COMPARED",
    "LIMIT_CHECKS",
    "identical_runs_warning",
    "NOISE_STREAM",
    "RUN_KEYS",
    "MonteCarloResult",
    "comparison_table",
    "load_montecarlo",
    "monte_carlo",
    "run_batch",
]

#: The per-run variables of a study: the flight summary less the integrator's status
#: (a failed integration is ``loop_status`` = Status.INTEGRATION_FAILED).
RUN_KEYS = tuple(k for k in RUN_SUMMARY_UNITS if k != "status")

#: Second entropy word of the measurement-noise streams (the errors use the seed alone).
NOISE_STREAM = 1

#: Estimated cost of one run on one core, s (open, closed loop): sizes the batches.
_RUN_SECONDS = {"open": 0.02, "closed": 0.2}

#: The metrics of the open/closed comparison: (key, tail, label). The tail is the
#: statistic that matters: "abs99" the 99th percentile of |x| (signed errors), "p99"
#: the 99th percentile, "p1" the 1st (where low values are the danger).
COMPARED = (
    ("final_length_error", "abs99", "final length error, L - L_F"),
    ("final_length_amplitude", "p99", "residual axial oscillation (amplitude)"),
    ("spin_rate_mean", "abs99_wF", "final spin error, w - wF"),
    ("pitch_error_at_end", "abs99", "final alignment error, theta(T_F) - 2 pi n"),
    ("max_length_deviation", "p99", "largest length error during deployment"),
    ("max_roll", "p99", "largest roll"),
    ("min_tension", "p1", "minimum tension"),
    ("max_tension", "p99", "maximum tension"),
    ("tension_ripple", "p99", "tension ripple after deployment"),
    ("slack_events", "p99", "slack events"),
    ("min_clearance", "p1", "closest approach after leaving the keep-out radius"),
    ("reel_tracking_error", "p99", "reel tracking error"),
    ("max_reel_speed", "p99", "reel speed"),
)


#: The checks of a run, by the name of the count of runs that fail it: what failing it
#: means. A run is *within limits* when it was flown to the end and fails none of them
#: (NaN fails). ``[limits].retrieval_tolerance`` is not among them: it bounds the law,
#: the same for every run (``design`` checks it).
LIMIT_CHECKS = {
    "over_max_tension": "the tension went above limits.max_tension",
    "under_min_tension": "the tension went below limits.min_tension",
    "over_max_strain": "the strain max_tension / EF (the run's EF) went above "
                       "limits.max_strain",
    "over_max_reel_speed": "the reel speed went above limits.max_reel_speed",
    "went_slack": "the cable went slack",
    "recontact": "the tether came back within spacecraft.keep_out_radius",
    "never_left_keep_out": "the tether never left spacecraft.keep_out_radius",
    "reel_speed_saturated": "the reel ran at its speed limit reel.max_speed",
    "reel_accel_saturated": "the reel ran at its acceleration limit reel.max_accel",
    "replans_rejected": "re-planning refused a plan (the reel speed limit)",
    "missed_final_length": f"the final length missed the design by more than "
                           f"{LENGTH_TOLERANCE * 1e3:g} mm",
    "oscillates_after_deployment": f"the length oscillates by more than "
                                   f"{LENGTH_TOLERANCE * 1e3:g} mm after deployment",
    "left_design_during_deployment": f"open loop: the length left the design by more "
                                     f"than {LENGTH_TOLERANCE * 1e3:g} mm during deployment",
    "missed_final_spin": f"the spin rate after deployment missed its target (wF open loop,"
                         f" the re-planned one closed loop) by more than "
                         f"{SPIN_RATE_TOLERANCE:g} rad/s",
    "missed_alignment": f"closed loop: the pitch at T_F missed 2 pi n by more than "
                        f"{PITCH_TOLERANCE:g} rad",
}

#: What the runs of a study of the elastic model fly: its massless cable.
CABLE_MODEL = ("massless cable (the elastic model, tether.linear_density = 0): the "
               "massless approximation is flown; a cable with mass flies --model beads")


def cable_model(model: str, scenario: Scenario) -> str:
    """Return the line that says which cable the runs of a study of ``model`` fly."""
    rho = scenario.tether.linear_density
    if model == "beads":
        return (f"cable with mass (the bead model, {int(scenario.tether.segments)} segments, "
                f"tether.linear_density = {rho:g} kg/m)")
    if rho > 0:
        return (f"massless cable (the {model} model): the cable's mass "
                f"(tether.linear_density = {rho:g} kg/m) is ignored (--ignore-cable-mass)")
    return CABLE_MODEL if model == "elastic" else f"massless cable (the {model} model)"

#: The counts of :meth:`MonteCarloResult.statistics` (``failures``) in words.
COUNT_LABELS = {
    "integration_failed": "integration failed",
    "invalid": "impossible hardware",
    "batch_failed": "batch failed",
    "over_max_tension": "over limits.max_tension",
    "under_min_tension": "under limits.min_tension",
    "over_max_strain": "over limits.max_strain",
    "over_max_reel_speed": "over limits.max_reel_speed",
    "went_slack": "went slack",
    "recontact": "recontact",
    "never_left_keep_out": "never left the keep-out radius",
    "reel_speed_saturated": "reel speed saturated",
    "reel_accel_saturated": "reel acceleration saturated",
    "replans_rejected": "plans refused",
    "missed_final_length": f"missed the final length (> {LENGTH_TOLERANCE * 1e3:g} mm)",
    "oscillates_after_deployment": f"oscillates after deployment "
                                   f"(> {LENGTH_TOLERANCE * 1e3:g} mm)",
    "left_design_during_deployment": f"left the design length during deployment "
                                     f"(> {LENGTH_TOLERANCE * 1e3:g} mm)",
    "missed_final_spin": f"missed the spin (> {SPIN_RATE_TOLERANCE:g} rad/s)",
    "missed_alignment": f"missed the alignment (> {PITCH_TOLERANCE:g} rad)",
}


def _check_dispersions_flown(scenario: Scenario, plan: FlightPlan) -> None:
    """Refuse, before any run, a dispersion of the orbit or of the cable's density that
    the flight of ``plan`` cannot honour (one line naming the ``[uncertainty]`` key)."""
    dists = distributions(scenario.uncertainty)
    u = scenario.uncertainty

    def dispersed(key: str) -> bool:
        d = dists[key]
        return d.random or d.a != 0.0

    if dispersed("linear_density"):
        rho = scenario.tether.linear_density
        if rho == 0.0:
            raise ScenarioError(
                f"uncertainty.linear_density = {u.linear_density!r} is not allowed with "
                f"tether.linear_density = 0: a massless cable has no density to disperse; "
                f"expected '0', or a cable with mass (model = 'beads')")
        if not plan.model.capabilities.cable_mass:
            raise ScenarioError(
                f"uncertainty.linear_density = {u.linear_density!r} is not allowed with "
                f"model = {plan.model.name!r}: it cannot honour it, its cable is massless; "
                f"expected '0', or a model with a cable with mass (model = 'beads')")
    if dispersed("eccentricity") and scenario.orbit.eccentricity == 0.0:
        o = scenario.orbit
        ellipse = dataclasses.replace(scenario, orbit=dataclasses.replace(
            o, eccentricity=0.5 * (1.0 - o.body_radius / o.radius)))
        problem = flight_orbit_problem(ellipse, plan.model, plan.mode)
        if problem is not None:
            raise ScenarioError(
                f"uncertainty.eccentricity = {u.eccentricity!r} is not allowed here: its "
                f"runs fly elliptic orbits, which this flight does not ({problem})")


def _modes(scenario: Scenario, closed_loop: bool | None, compare: bool) -> tuple[str, ...]:
    if compare:
        return ("open", "closed")
    if closed_loop is None:
        return (scenario.control.mode,)
    return ("closed",) if closed_loop else ("open",)


def identical_runs_warning(scenario: Scenario, errors: dict, modes: tuple,
                           runs: int) -> str:
    """Return why every run of a study would be the same flight ("" when they differ).

    Runs differ only through the sampled ``[uncertainty]`` and, in closed loop, the
    measurement noise of ``[control]``.
    """
    if runs < 2 or any(np.ptp(np.asarray(v, dtype=float)) > 0 for v in errors.values()):
        return ""
    c = scenario.control
    noisy = any((c.noise_pitch, c.noise_spin_rate, c.noise_length, c.noise_length_rate))
    if noisy and "closed" in modes:
        return ""
    return (f"all {runs} runs fly the same plant: [uncertainty] sets no dispersion "
            "(every key is a fixed value), so the study repeats one run; set some "
            "dispersions, or use the reference set (--reference, "
            "tetherdeploy.REFERENCE_SET)")


def run_batch(plans: tuple[FlightPlan, ...], errors: dict, seed: int, items: range) -> dict:
    """Fly the runs ``items`` in every loop of ``plans``: the batch function.

    Parameters
    ----------
    plans : tuple of FlightPlan
        One per loop flown (open, closed), shared by all runs.
    errors : dict of str to ndarray, shape (runs,)
        The sampled errors of every run (keys of :data:`ERROR_KEYS`).
    seed : int
        Root seed; run ``i``'s noise stream is ``item_rngs((seed, NOISE_STREAM), [i])``.
    items : range
        Run indices.

    Returns
    -------
    dict of str to ndarray
        Every key of :data:`RUN_KEYS`, shape ``(len(items), len(plans))``,
        ``status`` and ``reason`` (``(len(items),)``: the worst over the loops, and the
        reason of each failed loop).
    """
    n, m = len(items), len(plans)
    out = {k: np.full((n, m), np.nan) for k in RUN_KEYS}
    loop_status = np.zeros((n, m), dtype=np.int32)
    status = np.zeros(n, dtype=np.int32)
    reasons = []
    for row, i in enumerate(items):
        why = []
        run_errors = {k: float(errors[k][i]) for k in ERROR_KEYS}
        try:
            build_plant(plans[0].scenario, plans[0].design, run_errors, plans[0].direction)
        except TetherDeployError as exc:
            status[row] = Status.INVALID
            loop_status[row, :] = Status.INVALID
            reasons.append(str(exc))
            continue
        for col, plan in enumerate(plans):
            rng = item_rngs((seed, NOISE_STREAM), [i])[0]
            try:
                f = fly(plan, run_errors, noise_rng=rng)
            except TetherDeployError as exc:  # a plant the model cannot fly
                loop_status[row, col] = sample_status(exc)
                why.append(f"{plan.mode} loop: {exc}")
                continue
            numbers = f.numbers()
            for k in RUN_KEYS:
                out[k][row, col] = numbers[k]
            if f.status != 0:
                loop_status[row, col] = Status.INTEGRATION_FAILED
                why.append(f"{plan.mode} loop: {f.message}")
        status[row] = int(loop_status[row].max())
        reasons.append("; ".join(why))
    out["loop_status"] = loop_status
    out["status"] = status
    out["reason"] = np.array(reasons, dtype=str)
    return out


@dataclass(frozen=True)
class MonteCarloResult:
    """The runs of a Monte Carlo study and their statistics.

    Attributes
    ----------
    scenario : Scenario
        With its ``[uncertainty]``.
    runs, seed : int
    modes : tuple of str
        The loops flown (``"open"``, ``"closed"``), the same samples in each.
    errors : dict of str to ndarray, shape (runs,)
        The sampled errors (units in :data:`tetherdeploy.hardware.ERROR_KEYS`).
    results : dict of str to ndarray, shape (len(modes), runs)
        The per-run summary (:data:`RUN_KEYS`, units in :data:`RUN_SUMMARY_UNITS`)
        and ``loop_status`` (the :class:`~tetherdeploy.errors.Status` of each loop).
    status : ndarray of int, shape (runs,)
        Worst :class:`~tetherdeploy.errors.Status` over the loops.
    reason : ndarray of str, shape (runs,)
    elapsed : float
        Wall-clock time of the study, s.
    design_final_length, design_final_spin_rate : float
        m, rad/s.
    """

    scenario: Scenario
    runs: int
    seed: int
    modes: tuple
    errors: dict
    results: dict
    status: np.ndarray
    reason: np.ndarray
    elapsed: float = 0.0
    design_final_length: float = math.nan
    design_final_spin_rate: float = math.nan
    settings: dict = field(default_factory=dict)
    #: The model the runs flew (:data:`tetherdeploy.MODELS`).
    model: str = "elastic"

    def loop(self, mode: str) -> dict[str, np.ndarray]:
        """Return the per-run summary of one loop, each array of shape ``(runs,)``."""
        if mode not in self.modes:
            raise ScenarioError(f"loop {mode!r} was not flown: the study has "
                                + ", ".join(self.modes))
        j = self.modes.index(mode)
        return {k: v[j] for k, v in self.results.items()}

    def ok(self, mode: str) -> np.ndarray:
        """Mask of the runs of ``mode`` that were flown to the end."""
        return self.loop(mode)["loop_status"] == 0

    def statistics(self) -> dict[str, dict[str, dict[str, float]]]:
        """Return ``{loop: {metric: {mean, std, p1, p50, p99, n}}}`` over the good runs.

        Also ``{loop: {"failures": {...}}}``: ``runs``; ``within_limits``, the runs
        flown to the end that pass every check of :data:`LIMIT_CHECKS`;
        ``not_flown``, the runs that were not (``integration_failed``: the integrator
        stopped, ``invalid``: impossible hardware, ``batch_failed``: the batch raised);
        and, over the runs flown, the count failing each check of
        :data:`LIMIT_CHECKS` (``over_max_tension``, ``went_slack``,
        ``missed_final_length``, ...).
        """
        out: dict[str, Any] = {}
        for mode in self.modes:
            r = self.loop(mode)
            ok = self.ok(mode)
            stats = {}
            for k in RUN_KEYS:
                x = r[k][ok]
                x = x[np.isfinite(x)]
                if x.size:
                    p1, p50, p99 = np.percentile(x, [1, 50, 99])
                    stats[k] = {"mean": float(np.mean(x)), "std": float(np.std(x)),
                                "p1": float(p1), "p50": float(p50), "p99": float(p99),
                                "n": int(x.size)}
                else:
                    stats[k] = {"mean": math.nan, "std": math.nan, "p1": math.nan,
                                "p50": math.nan, "p99": math.nan, "n": 0}
            ls = r["loop_status"]
            checks = self.limit_checks(mode)
            stats["failures"] = {
                "runs": int(self.runs),
                "within_limits": int(np.count_nonzero(self.within_limits(mode))),
                "not_flown": int(np.count_nonzero(ls != 0)),
                "integration_failed": int(np.count_nonzero(ls == Status.INTEGRATION_FAILED)),
                "invalid": int(np.count_nonzero(ls == Status.INVALID)),
                "batch_failed": int(np.count_nonzero(ls == Status.ERROR)),
                **{k: int(np.count_nonzero(v & ok)) for k, v in checks.items()},
            }
            out[mode] = stats
        return out

    def limit_checks(self, mode: str) -> dict[str, np.ndarray]:
        """Return, per check of :data:`LIMIT_CHECKS`, the mask of runs of ``mode`` failing it.

        A value that is NaN fails (a run not flown fails every check: combine with
        :meth:`ok`). The strain is ``max_tension / EF`` with the run's own ``EF``
        (``tether.axial_stiffness`` times one plus the sampled stiffness error).
        """
        s = self.scenario
        r = self.loop(mode)
        lim = s.limits

        def above(x, bound):  # NaN fails
            return ~(np.asarray(x, dtype=float) <= bound)

        ef = s.tether.axial_stiffness * (1.0 + np.asarray(self.errors["stiffness"], float))
        with np.errstate(invalid="ignore", divide="ignore"):
            strain = r["max_tension"] / ef
        closed = mode == "closed"
        target = r["final_spin_target"] if closed else self.design_final_spin_rate
        checks = {
            "over_max_tension": above(r["max_tension"], lim.max_tension),
            "under_min_tension": above(-r["min_tension"], -lim.min_tension),
            "over_max_strain": above(strain, lim.max_strain),
            "over_max_reel_speed": above(r["max_reel_speed"], lim.max_reel_speed),
            "went_slack": above(r["slack_events"], 0),
            "recontact": above(r["recontact"], 0),
            "never_left_keep_out": ~np.isfinite(r["keep_out_exit_time"]),
            "reel_speed_saturated": above(r["reel_speed_saturated"], 0),
            "reel_accel_saturated": above(r["reel_accel_saturated"], 0),
            "replans_rejected": above(r["replans_rejected"], 0),
            "missed_final_length": above(np.abs(r["final_length_error"]), LENGTH_TOLERANCE),
            "oscillates_after_deployment": above(r["final_length_amplitude"],
                                                 LENGTH_TOLERANCE),
            "left_design_during_deployment": (
                np.zeros(self.runs, dtype=bool) if closed
                else above(r["max_length_deviation"], LENGTH_TOLERANCE)),
            "missed_final_spin": above(np.abs(r["spin_rate_mean"] - target),
                                       SPIN_RATE_TOLERANCE),
            "missed_alignment": (above(np.abs(r["pitch_error_at_end"]), PITCH_TOLERANCE)
                                 if closed else np.zeros(self.runs, dtype=bool)),
        }
        assert tuple(checks) == tuple(LIMIT_CHECKS)
        return checks

    def within_limits(self, mode: str) -> np.ndarray:
        """Mask of the runs of ``mode`` flown to the end that pass every check."""
        ok = self.ok(mode).copy()
        for failed in self.limit_checks(mode).values():
            ok &= ~failed
        return ok

    def runs_within_limits(self, mode: str | None = None) -> float:
        """Return the fraction of runs within limits (:meth:`within_limits`), 0 to 1.

        Parameters
        ----------
        mode : str, optional
            One loop; default the smallest fraction over the loops flown (with
            ``compare`` both loops must reach a required fraction).
        """
        if mode is not None:
            return float(np.count_nonzero(self.within_limits(mode))) / self.runs
        return min(self.runs_within_limits(m) for m in self.modes)

    def limit_lines(self) -> dict[str, list[tuple[float, str]]]:
        """Return the limit and tolerance of each histogram metric: ``{key: [(x, label)]}``.

        ``x`` in the metric's SI unit; the lines a histogram of it draws (only finite
        limits; the alignment tolerance only when the closed loop was flown).
        """
        s = self.scenario
        lim = s.limits
        tol_mm = f"{LENGTH_TOLERANCE * 1e3:g} mm"
        out: dict[str, list[tuple[float, str]]] = {
            "final_length_error": [(-LENGTH_TOLERANCE, f"-{tol_mm}"),
                                   (LENGTH_TOLERANCE, f"+{tol_mm}")],
            "final_length_amplitude": [(LENGTH_TOLERANCE, f"tolerance {tol_mm}")],
            "spin_rate_mean": [
                (self.design_final_spin_rate - SPIN_RATE_TOLERANCE,
                 f"wF - {SPIN_RATE_TOLERANCE:g}"),
                (self.design_final_spin_rate + SPIN_RATE_TOLERANCE,
                 f"wF + {SPIN_RATE_TOLERANCE:g}")],
            "min_tension": [(lim.min_tension, "limits.min_tension")],
            "min_clearance": [(s.spacecraft.keep_out_radius, "keep_out_radius")],
        }
        if "open" in self.modes:
            out["max_length_deviation"] = [(LENGTH_TOLERANCE, f"tolerance {tol_mm} (open)")]
        if "closed" in self.modes:
            out["pitch_error_at_end"] = [(-PITCH_TOLERANCE, "closed-loop tolerance"),
                                         (PITCH_TOLERANCE, "closed-loop tolerance")]
        if math.isfinite(lim.max_tension):
            out["max_tension"] = [(lim.max_tension, "limits.max_tension")]
        if math.isfinite(lim.max_reel_speed):
            out["max_reel_speed"] = [(lim.max_reel_speed, "limits.max_reel_speed")]
        return out

    def tail(self, mode: str, key: str, kind: str) -> float:
        """Return the tail statistic ``kind`` of ``key`` over the good runs of ``mode``."""
        x = self.loop(mode)[key][self.ok(mode)]
        if kind == "abs99_wF":
            x = np.abs(x - self.design_final_spin_rate)
            kind = "p99"
        elif kind == "abs99":
            x = np.abs(x)
            kind = "p99"
        x = x[np.isfinite(x)]
        if not x.size:
            return math.nan
        return float(np.percentile(x, 1 if kind == "p1" else 99))

    def to_xarray(self):
        """Return the study as an xarray Dataset (dimensions ``loop``, ``run``).

        Write it with ``.to_netcdf(path, engine="h5netcdf")``.
        """
        import xarray as xr

        data = {}
        for k in RUN_KEYS:
            data[k] = (("loop", "run"), self.results[k], {"units": RUN_SUMMARY_UNITS[k]})
        data["loop_status"] = (("loop", "run"), self.results["loop_status"].astype(np.int32))
        for k, unit in ERROR_KEYS.items():
            data["error_" + k] = ("run", self.errors[k], {
                "units": unit, "distribution": getattr(self.scenario.uncertainty, k)})
        data["status"] = ("run", self.status.astype(np.int32))
        data["reason"] = ("run", self.reason.astype(str))
        data["within_limits"] = (
            ("loop", "run"), np.array([self.within_limits(m) for m in self.modes], np.int8),
            {"units": "1", "long_name": "1 where the run was flown to the end and passes "
             "every limit and tolerance (tetherdeploy.montecarlo.LIMIT_CHECKS), else 0"})
        for key, lines in self.limit_lines().items():  # what the histograms draw
            data[key][2]["limit_values"] = np.array([x for x, _ in lines], dtype=float)
            data[key][2]["limit_labels"] = "|".join(label for _, label in lines)
        ds = xr.Dataset(data, coords={"loop": ("loop", list(self.modes)),
                                      "run": ("run", np.arange(self.runs))})
        ds.attrs.update({
            "runs": int(self.runs), "seed": int(self.seed),
            "sampling": self.scenario.uncertainty.sampling,
            "design_final_length": self.design_final_length,
            "design_final_spin_rate": self.design_final_spin_rate,
            "elapsed": float(self.elapsed),
            "scenario": self.scenario.to_toml(),
            "runs_within_limits": self.runs_within_limits(),
            "cable_model": cable_model(self.model, self.scenario),
            "model": self.model,
        })
        for k, v in self.settings.items():
            ds.attrs[k] = v
        return ds

    def verdict_line(self, mode: str) -> str:
        """Return one line: the runs of ``mode`` within limits and why the others are not."""
        f = self.statistics()[mode]["failures"]
        why = [f"{COUNT_LABELS[k]} {v}" for k, v in f.items() if k in COUNT_LABELS and v]
        return (f"runs within limits: {f['within_limits']} of {f['runs']} "
                f"({100.0 * f['within_limits'] / f['runs']:.1f} %)"
                + ("; outside: " + ", ".join(why) if why else ""))

    def summary_text(self) -> str:
        """Return the statistics and (with two loops) the comparison as text tables."""
        stats = self.statistics()
        lines = [f"Monte Carlo: {self.runs} runs, seed {self.seed}, sampling "
                 f"{self.scenario.uncertainty.sampling}, loops {', '.join(self.modes)}, "
                 f"{self.elapsed:.1f} s",
                 f"cable: {cable_model(self.model, self.scenario)}"]
        for mode in self.modes:
            lines.append(f"\n{mode} loop: mean, std, 1st, 50th, 99th percentile (SI units)")
            for k in RUN_KEYS:
                unit = RUN_SUMMARY_UNITS[k]
                st = stats[mode][k]
                lines.append(f"  {k:<26} {st['mean']:>12.5g} {st['std']:>11.4g} "
                             f"{st['p1']:>11.5g} {st['p50']:>11.5g} {st['p99']:>11.5g}  {unit}")
            lines.append("  " + self.verdict_line(mode))
        if len(self.modes) > 1:
            lines.append("")
            lines.append(comparison_table(self))
        return "\n".join(lines)


def comparison_table(result: MonteCarloResult, columns: Sequence[tuple[str, MonteCarloResult,
                     str]] | None = None, markdown: bool = False) -> str:
    """Return the tail of every compared metric side by side.

    Parameters
    ----------
    result : MonteCarloResult
        A study with the loops to compare (used when ``columns`` is None: one column
        per loop).
    columns : sequence of (title, result, loop), optional
        Columns from several studies on the same samples (for instance with and without
        tension feedback).
    markdown : bool
        A Markdown table instead of plain text.
    """
    if columns is None:
        columns = [(f"{m} loop", result, m) for m in result.modes]
    head = ["metric", "statistic", *[c[0] for c in columns], "unit"]
    rows = []
    for key, kind, label in COMPARED:
        stat = {"abs99": "99th pct of abs", "abs99_wF": "99th pct of abs",
                "p99": "99th pct", "p1": "1st pct"}[kind]
        values = [f"{r.tail(m, key, kind):.4g}" for _, r, m in columns]
        rows.append([label, stat, *values, RUN_SUMMARY_UNITS[key]])
    counts = [("runs within limits", "within_limits"),
              ("runs over limits.max_tension", "over_max_tension"),
              ("runs that went slack", "went_slack"),
              ("runs whose tether came back within the keep-out radius", "recontact"),
              ("runs that failed to fly", "not_flown")]
    for label, k in counts:
        rows.append([label, "count", *[str(r.statistics()[m]["failures"][k])
                                       for _, r, m in columns], ""])
    if markdown:
        out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        out += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(out)
    widths = [max(len(str(x[i])) for x in [head, *rows]) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" if i < 2 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return "\n".join(fmt.format(*r) for r in [head, *rows])


def monte_carlo(
    scenario: Scenario,
    runs: int,
    seed: int,
    *,
    closed_loop: bool | None = None,
    compare: bool = False,
    executor: Executor | None = None,
    output: str | Path | None = None,
    restart: bool = False,
    batch_size: int | None = None,
    progress: ProgressCallback | bool | None = None,
    t_end: float | None = None,
    samples: int | None = None,
    replan_stop: float = REPLAN_STOP,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    model: str = "elastic",
    ignore_cable_mass: bool = False,
) -> MonteCarloResult:
    """Fly ``runs`` deployments of ``scenario`` with hardware drawn from ``[uncertainty]``.

    Parameters
    ----------
    scenario : Scenario
    runs : int
        Number of runs, >= 1.
    seed : int
        Root seed: the same seed gives the same bits on any executor and worker count.
    closed_loop : bool, optional
        Fly closed-loop re-planning (True) or the feedforward law (False); default
        ``control.mode``.
    compare : bool
        Fly both loops on the same samples (for :func:`comparison_table`).
    executor : Executor, optional
        Default serial, in this process.
    output : path, optional
        The study's netCDF file: batches are kept in ``OUTPUT.partial/`` as they finish
        and a study started again resumes there; the file is written at the end.
    restart : bool
        Discard partial results of a previous, interrupted study.
    batch_size : int, optional
        Runs per batch (default: several batches per worker).
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` (stage
        ``"montecarlo"``, runs done) at the start and as each batch finishes; True: the
        command line's :class:`~tetherdeploy.progress.ProgressReporter`. Default none.
    t_end, samples, replan_stop, rtol, atol
        Passed to :func:`tetherdeploy.flight_plan.prepare_flight`.
    model : str
        The model every run flies (default ``"elastic"``, massless cable; ``"beads"``:
        the cable with mass), as for :func:`~tetherdeploy.simulate`.
    ignore_cable_mass : bool
        Fly a cable with mass in a massless ``model`` anyway (the massless
        approximation); a cable with mass is refused in one without it.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    ScenarioError
        For a bad ``runs`` or ``seed`` or a bad option of
        :func:`~tetherdeploy.flight_plan.prepare_flight`.
    """
    start = time.perf_counter()
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ScenarioError(f"runs = {runs!r} is not allowed: expected an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed = {seed!r} is not allowed: expected an integer >= 0")
    runs, seed = int(runs), int(seed)
    rho = scenario.tether.linear_density
    name = model if isinstance(model, str) else getattr(model, "name", str(model))
    if rho > 0 and name != "beads" and not ignore_cable_mass:
        raise ScenarioError(
            f"tether.linear_density = {rho:g} is not allowed in a Monte Carlo study of "
            f"the {name} model, whose cable is massless; expected 0, or fly the cable "
            "with mass with --model beads (its massless approximation: "
            "--ignore-cable-mass)")
    flight = {"model": model, "ignore_cable_mass": bool(ignore_cable_mass)}
    # Up front: the draws, two loops' per-run results and their gathered copy.
    check_runs_and_seed(runs, seed, SAMPLE_BYTES_PER_RUN
                        + 2 * (8 * (2 * len(RUN_KEYS) + len(ERROR_KEYS)) + 4 * 3 + 8))
    modes = _modes(scenario, closed_loop, compare)
    # The scenario's own loop is checked like simulate() checks it; a comparison or an
    # explicit loop flies the closed-loop keys of [control] in the closed loop only.
    given = compare or closed_loop is not None
    first = prepare_flight(scenario, mode=modes[0] if given else None, t_end=t_end,
                           samples=samples, rtol=rtol, atol=atol, replan_stop=replan_stop,
                           **flight)
    plans = (first, *(prepare_flight(scenario, mode=m, t_end=t_end, samples=samples,
                                     rtol=rtol, atol=atol, replan_stop=replan_stop,
                                     design=first.design, **flight) for m in modes[1:]))
    name = first.model.name
    for plan in plans:
        _check_dispersions_flown(scenario, plan)
    errors = sample(scenario.uncertainty, runs, seed)
    warning = identical_runs_warning(scenario, errors, modes, runs)
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=2)
    fn = functools.partial(run_batch, plans, errors, seed)
    store = None
    if output is not None:
        store = ResultStore(output, fingerprint(
            "montecarlo", scenario, runs, seed, list(modes), first.t_eval, replan_stop,
            float(rtol), float(atol), _version(),
            *(() if name == "elastic" and not ignore_cable_mass
              else (name, bool(ignore_cable_mass)))), restart=restart)
    workers = getattr(executor, "workers", 1) or 1
    # a bead run costs about 200 elastic runs (docs/simulation.md)
    item_seconds = max(_RUN_SECONDS[m] for m in modes) * len(modes) * (
        200.0 if name == "beads" else 1.0)
    size = batch_size or auto_batch_size(runs, workers, item_seconds=item_seconds)
    arrays = run_batched(fn, runs, executor=executor, store=store, batch_size=size,
                         progress=progress, desc="montecarlo", unit="run",
                         on_batch_error="fill", failed_status=int(Status.ERROR))
    results = {}
    for k in [*RUN_KEYS, "loop_status"]:
        a = np.asarray(arrays[k])
        if a.ndim == 1:  # a failed batch filled without the loop axis
            a = np.repeat(a[:, None], len(modes), axis=1)
        results[k] = a.T.copy()
    failed = arrays["status"] == Status.ERROR
    results["loop_status"][:, failed] = Status.ERROR

    d = first.design
    result = MonteCarloResult(
        scenario=scenario, runs=runs, seed=seed, modes=modes, errors=errors,
        results=results, status=np.asarray(arrays["status"]),
        reason=np.asarray(arrays["reason"]).astype(str),
        elapsed=time.perf_counter() - start,
        design_final_length=float(d.scalars["final_length"]),
        design_final_spin_rate=float(scenario.deployment.final_spin_rate),
        settings={"replan_stop": float(replan_stop), "rtol": float(rtol),
                  "atol": float(atol), "t_end": float(first.t_eval[-1]),
                  **({"warning": warning} if warning else {})},
        model=name,
    )
    if store is not None:
        data = encode_netcdf(result.to_xarray())  # in memory: a full disk cannot crash HDF5
        store.finalize(lambda path: write_bytes(path, data))
    return result


def load_montecarlo(path: str | Path) -> MonteCarloResult:
    """Read a study written by :func:`monte_carlo` (``output=``) back into a result."""
    import sys

    import xarray as xr

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        scenario = Scenario.from_dict(tomllib.loads(ds.attrs["scenario"]))
        modes = tuple(str(m) for m in ds["loop"].values)
        results = {k: ds[k].values.copy() for k in [*RUN_KEYS, "loop_status"]}
        n = int(ds.sizes["run"])  # a file from before the orbit's and density's errors
        errors = {k: ds["error_" + k].values.copy() if "error_" + k in ds else np.zeros(n)
                  for k in ERROR_KEYS}
        settings = {k: float(ds.attrs[k]) for k in ("replan_stop", "rtol", "atol", "t_end")
                    if k in ds.attrs}
        return MonteCarloResult(
            scenario=scenario, runs=int(ds.attrs["runs"]), seed=int(ds.attrs["seed"]),
            modes=modes, errors=errors, results=results, status=ds["status"].values.copy(),
            reason=ds["reason"].values.astype(str), elapsed=float(ds.attrs["elapsed"]),
            design_final_length=float(ds.attrs["design_final_length"]),
            design_final_spin_rate=float(ds.attrs["design_final_spin_rate"]),
            settings=settings, model=str(ds.attrs.get("model", "elastic")))


def _version() -> str:
    """Return the installed package version (part of a study's fingerprint)."""
    try:
        from importlib.metadata import version

        return version("tetherdeploy")
    except Exception:  # noqa: BLE001 - an uninstalled checkout still runs
        return "unknown"
