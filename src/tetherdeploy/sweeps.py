"""Parameter sweeps: the design (and optionally a simulation) at every point of a grid.

A grid is one or more scenario keys, each with its values; the sweep visits their
Cartesian product. Points are computed in batches by :func:`design_batch` (vectorised
over the points of a batch) on any executor of :mod:`tetherdeploy.executors`, and
with an output file every finished batch is kept on disk by
:mod:`tetherdeploy.result_store`: the same call after an interruption resumes and ends
with exactly the dataset of an uninterrupted run.

Every point is computed on its own with a sample count fixed for the whole grid, so
the dataset does not depend on the executor, the worker count or the batch size.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.core.deployment_law import PROGRAM_UNITS
from tetherdeploy.core.feasibility import CONSTRAINTS, SLACK_UNITS
from tetherdeploy.errors import ScenarioError, Status, TetherDeployError, sample_status
from tetherdeploy.feedforward import SUMMARY_UNITS, design_batch
from tetherdeploy.progress import ProgressCallback
from tetherdeploy.scenario import Scenario, is_numeric, key_unit, parse_number, valid_keys
from tetherdeploy.uncertainty import check_memory

#: Bytes of results per point without programs: the per-point arrays of
#: :func:`~tetherdeploy.feedforward.design_batch` (297 bytes measured: its scalars,
#: margins, status and binding), rounded up for the reason strings. A grid whose
#: results exceed half the physical memory is refused before any work.
RESULT_BYTES_PER_POINT = 400

#: Samples kept per stored program unless asked otherwise (every 10th of 2001).
DEFAULT_TIME_SAMPLES = 201

#: Per-point variables besides the ``design --json`` scalars, with their units.
EXTRA_UNITS = {
    "margin": "1",
    **{f"margin_{c}": "1" for c in CONSTRAINTS},
    **{f"slack_{c}": unit for c, unit in SLACK_UNITS.items()},
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf"


def _spec_error(key: str, spec: str, why: str) -> ScenarioError:
    return ScenarioError(
        f"grid of {key}: {spec!r} is not allowed: {why}; expected A:B:N (N values from A to "
        f"B), log:A:B:N (N values spaced by equal ratios), or a list a,b,c ({key_unit(key)})"
    )


def parse_values(key: str, spec: Any) -> np.ndarray:
    """Return the grid values of ``key`` given as a spec or a sequence.

    Parameters
    ----------
    key : str
        A scenario key, e.g. ``"deployment.turns"``.
    spec : str or sequence of float
        ``"A:B:N"`` (N values from A to B inclusive), ``"log:A:B:N"`` (N values from
        A to B with equal ratios; A, B > 0), ``"a,b,c"`` or a single number, or the
        values themselves. In the unit of ``key``.

    Returns
    -------
    ndarray of float, shape (N,)

    Raises
    ------
    ScenarioError
        When the spec is malformed, a value is not allowed for ``key`` (the message
        names it), or a value repeats.
    """
    key_unit(key)  # unknown keys fail here with the list of valid ones
    if not is_numeric(key):
        raise ScenarioError(
            f"grid of {key}: this key holds a word or a distribution, not a number, and "
            f"cannot be swept; sweepable keys are the numeric ones: "
            + ", ".join(k for k in valid_keys() if is_numeric(k)))
    if isinstance(spec, str):
        text = spec.strip()
        parts = text.split(":")
        if len(parts) in (3, 4) and (len(parts) == 3 or parts[0].strip().lower() == "log"):
            log = len(parts) == 4
            a_text, b_text, n_text = parts[-3:]
            if not re.fullmatch(r"\s*\d+\s*", n_text) or int(n_text) < 1:
                raise _spec_error(key, spec, f"N = {n_text.strip()!r} is not an integer >= 1")
            a = parse_number(f"grid of {key} (start)", a_text)
            b = parse_number(f"grid of {key} (stop)", b_text)
            n = int(n_text)
            check_memory(f"grid of {key}: N", n, RESULT_BYTES_PER_POINT, "sweep's results")
            if not (math.isfinite(a) and math.isfinite(b)):
                raise _spec_error(key, spec, "the bounds must be finite")
            if n == 1 and a != b:
                raise _spec_error(key, spec, "one value (N = 1) needs A = B")
            if log:
                if a <= 0 or b <= 0:
                    raise _spec_error(key, spec, "a log range needs A > 0 and B > 0")
                values = np.geomspace(a, b, n)
            else:
                values = np.linspace(a, b, n)
        elif len(parts) == 1:
            items = [p for p in text.split(",")]
            if not all(re.fullmatch(rf"\s*(?:{_NUMBER})\s*", p) for p in items):
                raise _spec_error(key, spec, "not a list of numbers")
            values = np.array([float(p) for p in items])
        else:
            raise _spec_error(key, spec, "malformed range")
    else:
        try:
            values = np.atleast_1d(np.asarray(spec, dtype=float))
        except (TypeError, ValueError):
            raise ScenarioError(
                f"grid of {key}: {spec!r} is not allowed: expected numbers ({key_unit(key)})"
            ) from None
        if values.ndim != 1:
            raise ScenarioError(f"grid of {key}: expected a 1-D list of values, got shape "
                                f"{values.shape}")
    if values.size == 0:
        raise ScenarioError(f"grid of {key}: no values")
    if np.unique(values).size != values.size:
        raise ScenarioError(f"grid of {key}: the values repeat ({_short(values)})")
    return values.astype(float)


def _short(values: np.ndarray) -> str:
    shown = ", ".join(f"{v:g}" for v in values[:6])
    return shown + (", ..." if values.size > 6 else "")


def parse_param(text: str) -> tuple[str, np.ndarray]:
    """Return ``(key, values)`` of a command-line ``--param KEY=SPEC``."""
    key, sep, spec = text.partition("=")
    if not sep or not spec.strip():
        raise ScenarioError(
            f"grid entry {text!r} is not allowed: expected SECTION.KEY=SPEC, e.g. "
            f"deployment.turns=45:90:46"
        )
    return key.strip(), parse_values(key.strip(), spec)


@dataclass(frozen=True)
class Grid:
    """The points of a sweep: the Cartesian product of per-key values.

    Attributes
    ----------
    keys : tuple of str
        The swept scenario keys, in dimension order.
    axes : tuple of ndarray
        Their values, in each key's unit.
    """

    keys: tuple
    axes: tuple

    @classmethod
    def build(cls, scenario: Scenario, grid: Mapping[str, Any]) -> Grid:
        """Parse and check ``{key: spec or values}`` against ``scenario``.

        Every value of every key must make a valid scenario on its own (otherwise the
        grid is refused with a ScenarioError naming it); combinations that are invalid
        together are stored as points with status ``INVALID``.
        """
        if not grid:
            raise ScenarioError("grid is empty: a sweep needs at least one key, {key: spec}")
        keys, axes = [], []
        for key, spec in grid.items():
            values = parse_values(key, spec)
            shape = [*(a.size for a in axes), values.size]
            check_memory("grid points (" + " x ".join(map(str, shape)) + ")",
                         math.prod(shape), RESULT_BYTES_PER_POINT, "sweep's results")
            for v in values:
                try:
                    scenario.with_overrides({key: float(v)})
                except ScenarioError as exc:
                    raise ScenarioError(f"grid of {key}: value {v:g}: {exc}") from None
            keys.append(key)
            axes.append(values)
        return cls(tuple(keys), tuple(axes))

    @property
    def shape(self) -> tuple:
        """Points along each key."""
        return tuple(a.size for a in self.axes)

    @property
    def size(self) -> int:
        """Total number of points."""
        return int(np.prod(self.shape, dtype=np.int64))

    def overrides(self, index: int) -> dict[str, float]:
        """Return ``{key: value}`` of the point with flat (C-order) ``index``."""
        idx = np.unravel_index(index, self.shape)
        return {k: float(a[i]) for k, a, i in zip(self.keys, self.axes, idx, strict=True)}

    def parameter(self, scenario: Scenario, key: str) -> np.ndarray:
        """Return the value of ``key`` at every point, flat (C order)."""
        if key not in self.keys:
            return np.full(self.size, scenario.get(key))
        i = self.keys.index(key)
        shape = [1] * len(self.keys)
        shape[i] = -1
        return np.broadcast_to(self.axes[i].reshape(shape), self.shape).ravel()


#: Points at a time of the whole-grid computations (:func:`grid_samples`).
_CHUNK_POINTS = 2**18


def grid_samples(scenario: Scenario, grid: Grid, time_samples: int | None) -> int:
    """Return one sample count for every point of ``grid``.

    It is the largest default sample count (:func:`default_samples`) of any point, so
    every point is resolved as :func:`design` would, rounded up so that the stored
    programs (``time_samples``) are exact samples of the computed ones.
    """
    from tetherdeploy.core.deployment_law import LawParameters, default_samples

    keys = ("initial_spin_rate", "final_spin_rate", "turns", "duration")
    one = np.ones(1)
    n = 0
    # In chunks of points: the whole grid's parameters would cost 32 B a point.
    for lo in range(0, grid.size, _CHUNK_POINTS):
        index = np.unravel_index(np.arange(lo, min(lo + _CHUNK_POINTS, grid.size)),
                                 grid.shape)
        p = {k: grid.axes[grid.keys.index(f"deployment.{k}")][index[
                 grid.keys.index(f"deployment.{k}")]]
             if f"deployment.{k}" in grid.keys else
             np.full(len(index[0]), scenario.get(f"deployment.{k}")) for k in keys}
        n = max(n, int(default_samples(LawParameters(
            omega=one, initial_length=one, reduced_mass=one, axial_stiffness=one, **p))))
    if time_samples and time_samples > 1:
        step = time_samples - 1
        n = math.ceil((n - 1) / step) * step + 1
    return int(n)


def _design_point_arrays(out: dict, stride: int, programs: bool) -> dict[str, np.ndarray]:
    """Return the per-point arrays of one :func:`design_batch` result."""
    res: dict[str, np.ndarray] = {k: out[k] for k in SUMMARY_UNITS}
    res["pitch_coefficients"] = out["coefficients"].T
    res["feasible"] = out["feasible"].astype(bool)
    res["violations"] = np.array(
        [r.replace("; ", "\n") if s == Status.INFEASIBLE else ""
         for r, s in zip(out["reason"], out["status"], strict=True)], dtype=str)
    for k in EXTRA_UNITS:
        res[k] = out[k]
    # A point without a design (refused, singular) has no binding limit of its own.
    res["binding"] = np.array(
        [CONSTRAINTS[i] if st in (Status.OK, Status.INFEASIBLE) else
         ("singular" if st == Status.SINGULAR else "")
         for i, st in zip(out["binding"], out["status"], strict=True)], dtype=str)
    if programs:
        res["time"] = out["t"][:, ::stride]
        for k in PROGRAM_UNITS:
            res[k] = out[k][:, ::stride]
    res["status"] = out["status"].astype(np.int32)
    res["reason"] = np.array(out["reason"], dtype=str)
    return res


def _failed_point_arrays(template: dict[str, np.ndarray], n: int, status: int,
                         reason: str) -> dict[str, np.ndarray]:
    """Return arrays for ``n`` points that could not be designed, shaped like a design."""
    res = {}
    for k, v in template.items():
        fill = {"f": np.nan, "b": False, "U": "", "i": 0}[v.dtype.kind]
        res[k] = np.full((n,) + v.shape[1:], fill, dtype=v.dtype if v.dtype.kind != "U" else str)
    res["status"] = np.full(n, int(status), np.int32)
    res["reason"] = np.full(n, reason, dtype=object).astype(str)
    res["binding"] = np.full(n, "", dtype=str)
    return res


def _merge(parts: list[tuple[np.ndarray, dict]], n: int) -> dict[str, np.ndarray]:
    """Scatter per-subset arrays (with their point positions) into arrays of ``n`` points."""
    names = list(parts[0][1])
    out = {}
    for name in names:
        pieces = [(pos, arrs[name]) for pos, arrs in parts if len(pos)]
        kinds = {a.dtype.kind for _, a in pieces}
        if kinds == {"U"}:
            width = max(a.dtype.itemsize for _, a in pieces) // 4
            dtype = np.dtype(f"<U{max(width, 1)}")
        else:
            dtype = np.result_type(*[a.dtype for _, a in pieces])
        ref = pieces[0][1]
        arr = np.empty((n,) + ref.shape[1:], dtype=dtype)
        for pos, a in pieces:
            arr[pos] = a
        out[name] = arr
    return out


def evaluate_points(
    scenario: Scenario,
    grid: Grid,
    samples: int,
    stride: int,
    programs: bool,
    model: str | None,
    items: range,
) -> dict[str, np.ndarray]:
    """Compute the points ``items`` of a sweep (the batch function of :func:`sweep`).

    Never raises for a bad point: each point carries a status and a reason.

    Parameters
    ----------
    scenario : Scenario
        The fixed parameters.
    grid : Grid
    samples : int
        Samples of each program over ``[0, T_F]``.
    stride : int
        Every ``stride``-th sample is returned.
    programs : bool
        Return the sampled programs (and ``time``).
    model : str or None
        Simulate every designable point with this dynamics model.
    items : range
        Flat point indices.

    Returns
    -------
    dict of str to ndarray
        Items along axis 0.
    """
    index = np.arange(items.start, items.stop)
    scenarios: list[Scenario] = []
    valid: list[int] = []
    invalid: list[tuple[int, str]] = []
    for j, i in enumerate(index):
        try:
            scenarios.append(scenario.with_overrides(grid.overrides(int(i))))
            valid.append(j)
        except TetherDeployError as exc:
            invalid.append((j, str(exc)))
    parts: list[tuple[np.ndarray, dict]] = []
    if scenarios:
        try:
            out = design_batch(scenarios, samples=samples, programs=programs)
            parts.append((np.array(valid), _design_point_arrays(out, stride, programs)))
        except Exception:  # noqa: BLE001 - one bad point must not sink its batch
            for j, s in zip(valid, scenarios, strict=True):
                parts.append((np.array([j]), _design_one(scenario, s, samples, stride,
                                                         programs)))
    for j, why in invalid:
        template = _template(scenario, samples, stride, programs)
        parts.append((np.array([j]), _failed_point_arrays(template, 1, Status.INVALID, why)))
    res = _merge(parts, len(index))
    if model is not None:
        res.update(_simulate_points(scenario, grid, index, res, model))
    return res


def _design_one(base: Scenario, s: Scenario, samples: int, stride: int,
                programs: bool) -> dict[str, np.ndarray]:
    try:
        return _design_point_arrays(design_batch([s], samples=samples, programs=programs),
                                    stride, programs)
    except Exception as exc:  # noqa: BLE001 - stored as the point's reason
        template = _template(base, samples, stride, programs)
        return _failed_point_arrays(template, 1, Status.ERROR, f"{type(exc).__name__}: {exc}")


@functools.lru_cache(maxsize=8)
def _template(scenario: Scenario, samples: int, stride: int, programs: bool) -> dict:
    """Return the arrays of one point, to shape the placeholders of failed points."""
    return _design_point_arrays(
        design_batch([scenario], samples=samples, programs=programs), stride, programs)


def simulation_keys(model: str) -> dict[str, str]:
    """Return the numeric ``simulate --json`` keys with their units, checking ``model``.

    Raises
    ------
    ScenarioError
        When ``model`` is not a dynamics model of :mod:`tetherdeploy.simulation`, or the
        simulation is not available.
    """
    import importlib

    try:
        # By its full name: the package re-exports the function simulate() as well.
        simulate_module = importlib.import_module("tetherdeploy.simulation")
    except ImportError as exc:
        raise ScenarioError(f"model {model!r}: the simulation is not available ({exc})") \
            from None
    models = getattr(simulate_module, "MODELS", {})
    if model not in models:
        raise ScenarioError(f"model {model!r} is not allowed: choose one of "
                            + ", ".join(models))
    # The model's own keys too (the chain's max_transverse_deflection, m).
    return {**simulate_module.SIMULATION_SUMMARY_UNITS, **dict(models[model].extra_output_units)}


def simulation_names(model: str) -> dict[str, str]:
    """Return ``{simulate --json key: dataset variable}``.

    A key that a design variable already holds (``min_tension``, ``max_tension``) is
    stored as ``sim_<key>``; every other key keeps its name.
    """
    taken = {*SUMMARY_UNITS, *EXTRA_UNITS, *PROGRAM_UNITS, "pitch_coefficients", "feasible",
             "violations", "binding", "status", "reason", "time"}
    keys = [*simulation_keys(model), "follows_design", "misses"]
    return {k: f"sim_{k}" if k in taken else k for k in keys}


def _simulate_points(scenario: Scenario, grid: Grid, index: np.ndarray, res: dict,
                     model: str) -> dict[str, np.ndarray]:
    """Simulate every designed point; failures set status and reason."""
    from tetherdeploy.simulation import simulate

    names = simulation_names(model)
    n = len(index)
    out: dict[str, Any] = {name: np.full(n, np.nan) for name in names.values()}
    out[names["follows_design"]] = np.zeros(n, dtype=bool)
    misses = [""] * n
    status, reason = res["status"].copy(), list(res["reason"])
    for j, i in enumerate(index):
        if status[j] not in (Status.OK, Status.INFEASIBLE):
            continue  # no law to fly
        try:
            summary = simulate(scenario.with_overrides(grid.overrides(int(i))),
                               model=model).summary()
        except Exception as exc:  # noqa: BLE001 - stored as the point's reason
            # a refusal is INVALID, as in a Monte Carlo study (errors.sample_status)
            status[j] = sample_status(exc, Status.INTEGRATION_FAILED)
            reason[j] = f"simulation ({model}) failed: {type(exc).__name__}: {exc}"
            continue
        for k, name in names.items():
            if k == "misses":
                misses[j] = "\n".join(summary.get("misses", []))
            elif k == "follows_design":
                out[name][j] = bool(summary.get(k, False))
            else:
                value = summary.get(k)
                out[name][j] = float(value) if value is not None else np.nan
        if summary.get("status", 0) not in (0, None) and status[j] == Status.OK:
            # The integrator stopped early: the point's results are not to be trusted.
            status[j] = Status.INTEGRATION_FAILED
            reason[j] = f"simulation ({model}): {summary.get('message', 'stopped early')}"
    out[names["misses"]] = np.array(misses, dtype=str)
    out["status"] = status.astype(np.int32)
    out["reason"] = np.array(reason, dtype=str)
    return out


def study_fingerprint(scenario: Scenario, grid: Grid, samples: int, stride: int,
                      programs: bool, model: str | None) -> str:
    """Return the fingerprint of a sweep's inputs (what decides its results)."""
    from importlib.metadata import PackageNotFoundError, version

    from tetherdeploy.result_store import fingerprint

    try:
        ver = version("tetherdeploy")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        ver = "unknown"
    return fingerprint("sweep", scenario.to_dict(), list(grid.keys),
                       [a for a in grid.axes], samples, stride, programs, model, ver)


def sweep(
    scenario: Scenario,
    grid: Mapping[str, Any],
    *,
    simulate: str | None = None,
    executor=None,
    out: str | Path | None = None,
    restart: bool = False,
    batch_size: int | None = None,
    time_samples: int | None = DEFAULT_TIME_SAMPLES,
    programs: bool = True,
    samples: int | None = None,
    progress: ProgressCallback | bool | None = None,
    desc: str = "sweep",
):
    """Design (and optionally simulate) every point of a parameter grid.

    Parameters
    ----------
    scenario : Scenario
        The parameters that are not swept.
    grid : mapping of str to spec or sequence
        ``{"deployment.turns": "45:90:46", "deployment.duration": [40, 50, 60]}``: any
        numeric scenario keys, each with ``"A:B:N"``, ``"log:A:B:N"``, ``"a,b,c"`` or
        its values (see :func:`parse_values`), in the key's unit. The dataset's
        dimensions follow this order.
    simulate : str, optional
        Also simulate every designable point with this dynamics model
        (:func:`tetherdeploy.simulation.simulate`) and store its summary.
    executor : Executor, optional
        Where the batches run (:func:`tetherdeploy.executors.make_executor`); default
        serial. It is not closed here.
    out : str or path, optional
        netCDF file to write. Finished batches are kept in ``OUT.partial/`` as they
        come; the same call after an interruption resumes from them.
    restart : bool
        Discard partial results of another study at ``out`` instead of refusing.
    batch_size : int, optional
        Points per batch (default: several batches per worker). Does not change
        the results.
    time_samples : int or None
        Samples kept of each program (default 201; None keeps all that were
        computed). The diagnostics always use the full resolution.
    programs : bool
        Store the sampled programs (False: only the per-point diagnostics).
    samples : int, optional
        Samples of every program over ``[0, T_F]`` (default: the largest number
        :func:`design` would use at any point of the grid). With stored programs,
        ``samples - 1`` must be a multiple of ``time_samples - 1``.
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` (stage `desc`,
        points done) at the start and as each batch finishes; True: the command
        line's :class:`~tetherdeploy.progress.ProgressReporter` on stderr. Default none.
    desc : str
        Name of the stage reported to `progress`.

    Returns
    -------
    xarray.Dataset
        Dimensions named by the keys (coordinates in their units) and, with
        programs, ``time`` (s) when every point has the same duration or else ``tau``
        (``t / T_F`` in [0, 1]) with the actual time as the variable ``time``.
        Variables: the ``design --json`` keys (``final_length`` m, ...,
        ``pitch_coefficients`` over ``power``, ``feasible``, ``violations`` one per
        line), ``margin`` and ``margin_<constraint>`` (dimensionless, >= 0 holds),
        ``binding`` (name of the constraint with the smallest margin), the programs of
        :data:`PROGRAM_UNITS`, the ``simulate --json`` keys when simulating, and
        ``status`` (:class:`~tetherdeploy.errors.Status`) with ``reason``.

    Raises
    ------
    ScenarioError
        A malformed grid, an unknown key, or a value not allowed for its key.
    FingerprintMismatchError
        ``out`` has the partial results of another study and ``restart`` is false.
    StoreError
        ``out`` cannot be written (a directory, no such folder, disk full,
        permissions); the finished points stay in ``OUT.partial/``.
    BatchFailedError
        Workers died or were lost running some points (an ExecutorError): the finished
        points are saved, and the same call again completes the sweep.
    """
    from tetherdeploy.feedforward import refuse_baseline

    refuse_baseline(scenario)  # a study of the paper's law: law.kind = "paper"
    from tetherdeploy.executors import auto_batch_size
    from tetherdeploy.result_store import ResultStore, run_batched

    g = Grid.build(scenario, grid)
    if time_samples is not None and int(time_samples) < 2:
        raise ScenarioError(f"time_samples = {time_samples!r} is not allowed: expected an "
                            "integer >= 2, or None for every computed sample")
    if simulate is not None:
        simulation_keys(simulate)
    if samples is None:
        samples = grid_samples(scenario, g, time_samples if programs else None)
    elif int(samples) < 3 or int(samples) % 2 == 0 or (
            programs and time_samples and (int(samples) - 1) % (time_samples - 1)):
        raise ScenarioError(
            f"samples = {samples!r} is not allowed: expected an odd integer >= 3"
            + (f" with samples - 1 a multiple of time_samples - 1 = {time_samples - 1}"
               if programs and time_samples else ""))
    samples = int(samples)
    stride = (samples - 1) // (time_samples - 1) if (programs and time_samples) else 1
    fn = functools.partial(evaluate_points, scenario, g, samples, stride, programs, simulate)
    store = None
    if out is not None:
        out = Path(out)
        store = ResultStore(out, study_fingerprint(scenario, g, samples, stride, programs,
                                                   simulate), restart=restart)
    if batch_size is None:
        workers = getattr(executor, "workers", 1) or 1
        batch_size = auto_batch_size(g.size, workers, max_size=max_batch_points(
            samples, (samples - 1) // stride + 1 if programs else None))
    common = dict(executor=executor, batch_size=batch_size, progress=progress, desc=desc,
                  unit="point", on_batch_error="fill", failed_status=int(Status.ERROR))
    if store is None:
        arrays = run_batched(fn, g.size, **common)
        return to_dataset(scenario, g, arrays, samples=samples, programs=programs,
                          model=simulate)
    # Streamed: each batch goes to the store as it finishes, and the final file is
    # written from the store one batch at a time; nothing of the whole grid is gathered.
    results = run_batched(fn, g.size, store=store, gather=False, **common)
    store.finalize(lambda path: write_streamed(scenario, g, results, path, samples=samples,
                                               programs=programs, model=simulate),
                   expected_bytes=results.nbytes())
    return _open_lazily(out)


#: Largest result of one batch, in bytes (the main process holds about one at a time).
MAX_BATCH_BYTES = 64 * 2**20


def max_batch_points(samples: int, kept_samples: int | None) -> int:
    """Return the most points of a batch, so that its memory stays bounded.

    A point costs about 4 kB of diagnostics and reasons while it is designed and
    stored (the ``<U`` reasons take 4 B a character); with programs (`kept_samples`
    kept of each), 17 arrays of ``kept_samples`` and, in the worker while it is
    designed, of the full ``samples``. Batches hold at most :data:`MAX_BATCH_BYTES`.
    """
    per_point = 4096 + (17 * 8 * (kept_samples + samples) if kept_samples else 0)
    return max(1, MAX_BATCH_BYTES // per_point)


def _open_lazily(path: Path):
    """Open a sweep's file without loading it: variables are read when first used.

    xarray decodes variable-length strings eagerly, to fixed width (4 B a character of
    the longest: 0.8 kB a point for a 196-character reason); those variables are read
    lazily here instead, as object arrays of str.
    """
    import h5netcdf
    import h5py
    import xarray as xr
    from xarray.core import indexing

    with h5netcdf.File(path, "r") as f:
        strings = {name: (v.dimensions, v.shape, dict(v.attrs))
                   for name, v in f.variables.items()
                   if h5py.check_string_dtype(v.dtype) is not None or v.dtype is str}
    ds = xr.open_dataset(path, engine="h5netcdf", drop_variables=list(strings))
    for name, (dims, shape, attrs) in strings.items():
        data = indexing.LazilyIndexedArray(_lazy_strings_class()(str(path), name, tuple(shape)))
        ds[name] = xr.Variable(dims, data, attrs)
    return ds


@functools.lru_cache(maxsize=1)
def _lazy_strings_class():
    """Return the class of :func:`_open_lazily`'s string arrays (xarray imported late)."""
    from xarray.backends import BackendArray
    from xarray.core import indexing

    class LazyStrings(BackendArray):
        """A variable-length string variable of a netCDF file, read on indexing."""

        def __init__(self, path: str, name: str, shape: tuple) -> None:
            self.path, self.name, self.shape = path, name, shape
            self.dtype = np.dtype(object)

        def __getitem__(self, key):
            return indexing.explicit_indexing_adapter(
                key, self.shape, indexing.IndexingSupport.BASIC, self._read)

        def _read(self, key: tuple) -> np.ndarray:
            import h5py

            with h5py.File(self.path, "r") as f:
                return np.asarray(f[self.name].asstr()[key], dtype=object)

    return LazyStrings


def _status_attrs() -> dict:
    return {
        "flag_values": np.array([int(s) for s in Status], dtype=np.int32),
        "flag_meanings": " ".join(s.name.lower() for s in Status),
        "long_name": "outcome of the point (tetherdeploy.Status)",
    }


def _layout(scenario: Scenario, grid: Grid, extra: Mapping[str, tuple], *,
            samples: int, programs: bool, model: str | None):
    """Return the dataset's layout from each variable's per-point shape ``extra``.

    Returns ``(variables, coords, attrs)``: ``variables`` maps each stored variable to
    ``(dims, attrs)`` (``time`` is left out where it is the time coordinate), ``coords``
    and ``attrs`` are those of :func:`to_dataset`'s Dataset.
    """
    dims = list(grid.keys)
    coords: dict[str, Any] = {
        k: (k, a, {"units": key_unit(k)}) for k, a in zip(grid.keys, grid.axes, strict=True)
    }
    same_duration = "deployment.duration" not in grid.keys
    tdim = "time" if same_duration else "tau"
    sim_units = ({simulation_names(model)[k]: u for k, u in simulation_keys(model).items()}
                 if model else {})
    units = {**SUMMARY_UNITS, **EXTRA_UNITS, **PROGRAM_UNITS, "time": "s",
             "pitch_coefficients": "rad/s^power"}
    variables: dict[str, tuple[list, dict]] = {}
    for name, shape in extra.items():
        if name == "pitch_coefficients":
            vdims = dims + ["power"]
        elif name == "time" and same_duration:
            continue  # the same at every point: it is the time coordinate
        elif shape:
            vdims = dims + [tdim]
        else:
            vdims = dims
        attrs = {}
        if name in sim_units:
            attrs["units"] = sim_units[name]
        elif name in units:
            attrs["units"] = units[name]
        if name == "status":
            attrs.update(_status_attrs())
        variables[name] = (vdims, attrs)
    if programs and "time" in extra:
        n_t = extra["time"][0]
        tau = np.linspace(0.0, 1.0, n_t)
        if same_duration:
            T = scenario.deployment.duration
            coords["time"] = ("time", T * tau, {"units": "s", "long_name": "time t"})
        else:
            coords["tau"] = ("tau", tau, {"units": "1", "long_name": "normalised time t/T_F"})
    coords["power"] = ("power", np.arange(8), {"long_name": "power of t in the pitch law"})
    attrs = {
        "title": "tetherdeploy sweep",
        "swept": " ".join(grid.keys),
        "samples": int(samples),
        "simulation_model": model or "",
        "scenario": scenario.to_toml(),
        "constraints": " ".join(CONSTRAINTS),
    }
    return variables, coords, attrs


def to_dataset(scenario: Scenario, grid: Grid, arrays: Mapping[str, np.ndarray], *,
               samples: int, programs: bool = True, model: str | None = None):
    """Return the xarray Dataset of a sweep from its flat per-point arrays."""
    import xarray as xr

    arrays = {name: np.asarray(arr) for name, arr in arrays.items()}
    variables, coords, attrs = _layout(
        scenario, grid, {name: arr.shape[1:] for name, arr in arrays.items()},
        samples=samples, programs=programs, model=model)
    data = {name: (vdims, arrays[name].reshape(grid.shape + arrays[name].shape[1:]), vattrs)
            for name, (vdims, vattrs) in variables.items()}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(attrs)
    return ds


def _slabs(lo: int, hi: int, shape: tuple) -> list[tuple[int, int, tuple]]:
    """Split the flat (C-order) points ``lo .. hi - 1`` of an array of `shape` into boxes.

    Returns ``(start, stop, index)`` for each box: its flat points and the tuple of
    slices that selects it (at most ``2 * len(shape) - 1`` boxes).
    """
    if lo >= hi:
        return []
    if len(shape) == 1:
        return [(lo, hi, (slice(lo, hi),))]
    inner = int(np.prod(shape[1:], dtype=np.int64))
    full = tuple(slice(0, n) for n in shape[1:])
    a, ra = divmod(lo, inner)
    b, rb = divmod(hi, inner)

    def within(row: int, start: int, stop: int) -> list:
        return [(row * inner + s, row * inner + e, (slice(row, row + 1), *idx))
                for s, e, idx in _slabs(start, stop, shape[1:])]

    if a == b:
        return within(a, ra, rb)
    out = []
    if ra:
        out += within(a, ra, inner)
        a += 1
    if b > a:
        out.append((a * inner, b * inner, (slice(a, b), *full)))
    if rb:
        out += within(b, 0, rb)
    return out


def write_streamed(scenario: Scenario, grid: Grid, results, path: str | Path, *,
                   samples: int, programs: bool = True, model: str | None = None) -> None:
    """Write a sweep's netCDF file batch by batch from its stored results.

    The file holds exactly what :func:`write_netcdf` writes of the gathered dataset
    (:func:`to_dataset`): the variables are created with their full shape up front and
    filled one batch at a time, so memory holds one batch, whatever the grid's size.

    Parameters
    ----------
    results : tetherdeploy.result_store.StoredResults
        The batches, in item order (``run_batched(..., gather=False)``).
    path : str or path
        The file to write (the caller renames it into place).
    """
    import h5netcdf
    import h5py
    import xarray as xr

    _, first = results.first()
    variables, coords, attrs = _layout(
        scenario, grid, {name: arr.shape[1:] for name, arr in first.items()},
        samples=samples, programs=programs, model=model)
    # Coordinates and attributes as xarray writes them; the variables are added below
    # with xarray's encoding (floats: _FillValue NaN; bools: int8 with dtype "bool";
    # strings: variable-length UTF-8).
    # The dimensions in the order a gathered Dataset meets them (in its variables).
    order = list(dict.fromkeys(d for vdims, _ in variables.values() for d in vdims))
    order += [name for name in coords if name not in order]
    skeleton = xr.Dataset(coords={name: coords[name] for name in order})
    skeleton.attrs.update(attrs)
    skeleton.to_netcdf(path, engine="h5netcdf")
    with h5netcdf.File(path, "a") as f:
        targets = {}
        for name, (vdims, vattrs) in variables.items():
            kind = first[name].dtype.kind
            if kind == "f":
                var = f.create_variable(name, tuple(vdims), first[name].dtype,
                                        fillvalue=np.nan)
            elif kind == "b":
                var = f.create_variable(name, tuple(vdims), np.int8)
                vattrs = {**vattrs, "dtype": "bool"}
            elif kind == "U":
                var = f.create_variable(name, tuple(vdims), h5py.string_dtype("utf-8"))
            else:
                var = f.create_variable(name, tuple(vdims), first[name].dtype)
            for key, value in vattrs.items():
                var.attrs[key] = value
            targets[name] = (var, kind)
        for items, arrays in results:
            boxes = _slabs(items.start, items.stop, grid.shape)
            for name, (var, kind) in targets.items():
                arr = arrays[name]
                if kind == "b":
                    arr = arr.astype(np.int8)
                elif kind == "U":
                    arr = arr.astype(object)
                for lo, hi, index in boxes:
                    box = tuple(sl.stop - sl.start for sl in index)
                    piece = arr[lo - items.start:hi - items.start]
                    var[index] = piece.reshape(box + arr.shape[1:])


def write_netcdf(ds, path: str | Path) -> None:
    """Write a sweep dataset to netCDF (h5netcdf engine), atomically.

    The file is written beside `path` and renamed over it, so a kill leaves the old file
    or the new one, and `ds` may be read from `path` itself (a dataset that
    :func:`sweep` returned from its file, its attributes changed). A link at `path` is
    replaced, not written through (:mod:`tetherdeploy.output_files`).
    """
    from tetherdeploy.output_files import write_with

    write_with(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))


def open_sweep(path: str | Path):
    """Read a sweep dataset written by :func:`sweep` (loaded into memory)."""
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def feasible_fraction(ds) -> float:
    """Return the fraction of the points of a sweep that are feasible."""
    return float(np.mean(ds["feasible"].values))


__all__ = [
    "DEFAULT_TIME_SAMPLES",
    "Grid",
    "evaluate_points",
    "open_sweep",
    "parse_param",
    "parse_values",
    "sweep",
    "to_dataset",
]
