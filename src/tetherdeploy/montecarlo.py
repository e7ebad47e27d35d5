"""monte_carlo(scenario, runs, seed) -> MonteCarloResult: dispersions, open and closed loop.

Each run flies the nominal design with hardware drawn from ``[uncertainty]``
(:mod:`tetherdeploy.uncertainty`, :mod:`tetherdeploy.hardware`). The design, its reel
command and the output samples are made once (:func:`tetherdeploy.simulation.prepare_flight`)
and every run is flown by :func:`tetherdeploy.simulation.fly`, the steps of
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
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.errors import ScenarioError, Status, TetherDeployError
from tetherdeploy.executors import Executor, auto_batch_size, item_rngs
from tetherdeploy.hardware import ERROR_KEYS, build_plant
from tetherdeploy.netcdf_files import encode_netcdf, write_bytes_atomically
from tetherdeploy.progress import ProgressCallback
from tetherdeploy.result_store import ResultStore, fingerprint, run_batched
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import (
    LENGTH_TOLERANCE,
    REPLAN_STOP,
    RUN_SUMMARY_UNITS,
    FlightPlan,
    fly,
    prepare_flight,
)
from tetherdeploy.uncertainty import SAMPLE_BYTES_PER_RUN, check_runs_and_seed, sample

__all__ = [
    "COMPARED",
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
                loop_status[row, col] = Status.INVALID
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

        Also ``{loop: {"failures": {...}}}``: counts of runs that failed to fly
        (``integration_failed``, ``invalid``), went slack, came back within the keep-out
        radius (``recontact``), saturated the reel, had a plan
        refused, snapped the cable (above ``limits.max_tension``), or missed the final
        length or left an oscillation beyond 1 mm.
        """
        s = self.scenario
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
            with np.errstate(invalid="ignore"):
                stats["failures"] = {
                    "runs": int(self.runs),
                    "integration_failed": int(np.count_nonzero(ls == Status.INTEGRATION_FAILED)),
                    "invalid": int(np.count_nonzero(ls == Status.INVALID)),
                    "slack": int(np.count_nonzero(r["slack_events"] > 0)),
                    "recontact": int(np.count_nonzero(r["recontact"] > 0)),
                    "reel_speed_saturated": int(np.count_nonzero(r["reel_speed_saturated"] > 0)),
                    "reel_accel_saturated": int(np.count_nonzero(r["reel_accel_saturated"] > 0)),
                    "replans_rejected": int(np.count_nonzero(r["replans_rejected"] > 0)),
                    "snapped": int(np.count_nonzero(r["max_tension"] > s.limits.max_tension)),
                    "final_length_miss": int(np.count_nonzero(
                        np.abs(r["final_length_error"]) > LENGTH_TOLERANCE)),
                    "oscillation_above_1mm": int(np.count_nonzero(
                        r["final_length_amplitude"] > LENGTH_TOLERANCE)),
                }
            out[mode] = stats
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
        ds = xr.Dataset(data, coords={"loop": ("loop", list(self.modes)),
                                      "run": ("run", np.arange(self.runs))})
        ds.attrs.update({
            "runs": int(self.runs), "seed": int(self.seed),
            "sampling": self.scenario.uncertainty.sampling,
            "design_final_length": self.design_final_length,
            "design_final_spin_rate": self.design_final_spin_rate,
            "elapsed": float(self.elapsed),
            "scenario": self.scenario.to_toml(),
        })
        for k, v in self.settings.items():
            ds.attrs[k] = v
        return ds

    def summary_text(self) -> str:
        """Return the statistics and (with two loops) the comparison as text tables."""
        stats = self.statistics()
        lines = [f"Monte Carlo: {self.runs} runs, seed {self.seed}, sampling "
                 f"{self.scenario.uncertainty.sampling}, loops {', '.join(self.modes)}, "
                 f"{self.elapsed:.1f} s"]
        for mode in self.modes:
            lines.append(f"\n{mode} loop: mean, std, 1st, 50th, 99th percentile (SI units)")
            for k in RUN_KEYS:
                unit = RUN_SUMMARY_UNITS[k]
                st = stats[mode][k]
                lines.append(f"  {k:<26} {st['mean']:>12.5g} {st['std']:>11.4g} "
                             f"{st['p1']:>11.5g} {st['p50']:>11.5g} {st['p99']:>11.5g}  {unit}")
            lines.append("  failures: " + ", ".join(
                f"{k} {v}" for k, v in stats[mode]["failures"].items()))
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
    counts = [("runs that went slack", "slack"),
              ("runs whose tether came back within the keep-out radius", "recontact"),
              ("runs that failed to fly", "integration_failed")]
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
        Passed to :func:`tetherdeploy.simulation.prepare_flight`.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    ScenarioError
        For a bad ``runs`` or ``seed`` or a bad option of
        :func:`~tetherdeploy.simulation.prepare_flight`.
    """
    start = time.perf_counter()
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ScenarioError(f"runs = {runs!r} is not allowed: expected an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed = {seed!r} is not allowed: expected an integer >= 0")
    runs, seed = int(runs), int(seed)
    # Up front: the draws, two loops' per-run results and their gathered copy.
    check_runs_and_seed(runs, seed, SAMPLE_BYTES_PER_RUN
                        + 2 * (8 * (2 * len(RUN_KEYS) + len(ERROR_KEYS)) + 4 * 3 + 8))
    modes = _modes(scenario, closed_loop, compare)
    # The scenario's own loop is checked like simulate() checks it; a comparison or an
    # explicit loop flies the closed-loop keys of [control] in the closed loop only.
    given = compare or closed_loop is not None
    first = prepare_flight(scenario, mode=modes[0] if given else None, t_end=t_end,
                           samples=samples, rtol=rtol, atol=atol, replan_stop=replan_stop)
    plans = (first, *(prepare_flight(scenario, mode=m, t_end=t_end, samples=samples,
                                     rtol=rtol, atol=atol, replan_stop=replan_stop,
                                     design=first.design) for m in modes[1:]))
    errors = sample(scenario.uncertainty, runs, seed)
    warning = identical_runs_warning(scenario, errors, modes, runs)
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=2)
    fn = functools.partial(run_batch, plans, errors, seed)
    store = None
    if output is not None:
        store = ResultStore(output, fingerprint(
            "montecarlo", scenario, runs, seed, list(modes), first.t_eval, replan_stop,
            float(rtol), float(atol), _version()), restart=restart)
    workers = getattr(executor, "workers", 1) or 1
    item_seconds = max(_RUN_SECONDS[m] for m in modes) * len(modes)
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
    )
    if store is not None:
        data = encode_netcdf(result.to_xarray())  # in memory: a full disk cannot crash HDF5
        store.finalize(lambda path: write_bytes_atomically(data, path))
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
        errors = {k: ds["error_" + k].values.copy() for k in ERROR_KEYS}
        settings = {k: float(ds.attrs[k]) for k in ("replan_stop", "rtol", "atol", "t_end")
                    if k in ds.attrs}
        return MonteCarloResult(
            scenario=scenario, runs=int(ds.attrs["runs"]), seed=int(ds.attrs["seed"]),
            modes=modes, errors=errors, results=results, status=ds["status"].values.copy(),
            reason=ds["reason"].values.astype(str), elapsed=float(ds.attrs["elapsed"]),
            design_final_length=float(ds.attrs["design_final_length"]),
            design_final_spin_rate=float(ds.attrs["design_final_spin_rate"]),
            settings=settings)


def _version() -> str:
    """Return the installed package version (part of a study's fingerprint)."""
    try:
        from importlib.metadata import version

        return version("tetherdeploy")
    except Exception:  # noqa: BLE001 - an uninstalled checkout still runs
        return "unknown"
