"""compare_laws(scenario, ...) -> LawComparison: the paper's law against simpler programs.

Each law of ``laws`` (:data:`~tetherdeploy.scenario.LAW_KINDS`) is designed by
:func:`tetherdeploy.laws.design_law` and flown through the one flight path
(:func:`tetherdeploy.simulation.simulate`) on the same scenario and push-off; the
baselines end at the paper's ``L_F`` in the same ``T_F``. With no ``model`` every law
flies the elastic cable: the length programs in the ``elastic`` model, the laws whose
output is the tension in ``elastic_reel`` (its reel holds the cable at the law's
tension), :func:`default_model`. Per law (SI units):

- ``pitch_at_end``: the tether's angle from the local vertical at ``T_F``, rad, wrapped
  to ``(-pi, pi]`` (the paper's law ends on ``2 pi n``, so at 0);
- ``spin_error``: the spin rate at ``T_F`` minus ``deployment.final_spin_rate``, rad/s;
- ``final_length_error``: the length at ``T_F`` minus the paper's ``L_F``, m;
- ``length_oscillation``: half the peak-to-peak length in the free phase, m;
- ``max_tension`` N, ``max_reel_speed`` m/s (flown), ``slack_events``;
- ``feasible``: the law's design within ``[limits]`` **and** its flight taut (no slack
  event), integrated to the end and within the cable's and reel's limits (the flown
  tension against ``limits.max_tension`` and ``min_tension``, the strain against
  ``max_strain``, the reel speed against ``limits.max_reel_speed``, no reel
  saturation); ``reason`` says why not (``""`` when feasible);
- ``model``: the model that flew it.

With ``runs``, every law flies the same Monte Carlo samples (:func:`~tetherdeploy.
montecarlo.monte_carlo`, open loop, the same ``seed`` and ``[uncertainty]``) and gets
the 99th percentiles of its runs' misses (:data:`PERCENTILE_KEYS`), in the law's model
(a tension law keeps the gains of its nominal design on every sample: a passive brake
does not re-tune): ``|pitch|`` from
the vertical at ``T_F``, ``|spin_rate_mean - wF|`` and ``|final_length_mean - L_F|``
over each run's free phase, and its length oscillation.

A law the model cannot fly (:func:`cannot_fly`) is refused when named in ``laws``; the
default list skips it and says so (:attr:`LawComparison.skipped`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import LAW_KINDS, Scenario
from tetherdeploy.simulation import MODELS, Trajectory, simulate

__all__ = ["COLUMNS", "LAW_NUMBER_UNITS", "PERCENTILE_KEYS", "LawComparison", "cannot_fly",
           "compare_laws", "default_model", "flight_verdict", "wrap_angle"]

#: The numbers of each law, with units, in the order of the table.
LAW_NUMBER_UNITS = {
    "pitch_at_end": "rad",
    "spin_error": "rad/s",
    "final_length_error": "m",
    "length_oscillation": "m",
    "max_tension": "N",
    "max_reel_speed": "m/s",
    "slack_events": "1",
    "feasible": "",
    "model": "",
    "reason": "",
}

#: With ``runs``: the 99th percentile of each miss over the Monte Carlo runs, with units.
PERCENTILE_KEYS = {
    "pitch_at_end_p99": "rad",
    "spin_error_p99": "rad/s",
    "final_length_error_p99": "m",
    "length_oscillation_p99": "m",
}


#: How the table shows each number: (label, format); the unit is the
#: number's own (:data:`LAW_NUMBER_UNITS`, :data:`PERCENTILE_KEYS`), none for a count.
COLUMNS = {
    "pitch_at_end": ("from vertical", "+.3g"),
    "spin_error": ("spin error", "+.2e"),
    "final_length_error": ("length error", "+.2e"),
    "length_oscillation": ("oscillation", ".2e"),
    "max_tension": ("max tension", ".5g"),
    "max_reel_speed": ("max reel speed", ".4g"),
    "slack_events": ("slack", "d"),
    "feasible": ("feasible", ""),
    "model": ("model", "s"),
    "reason": ("reason", "s"),
    "pitch_at_end_p99": ("p99 |from vertical|", ".3g"),
    "spin_error_p99": ("p99 |spin error|", ".2e"),
    "final_length_error_p99": ("p99 |length error|", ".2e"),
    "length_oscillation_p99": ("p99 oscillation", ".2e"),
}


def _cell(value, fmt: str) -> str:
    if isinstance(value, bool) or not fmt:
        return "yes" if value else "NO"
    if isinstance(value, str):
        return value or "-"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan"
    return format(value, fmt)


#: The longest text cell of the table (a longer reason is cut; the JSON and CSV keep it).
MAX_CELL = 48


def _clipped(text: str) -> str:
    return text if len(text) <= MAX_CELL else text[:MAX_CELL - 3] + "..."


def wrap_angle(angle: float) -> float:
    """Return ``angle`` (rad) wrapped to ``(-pi, pi]``."""
    a = math.remainder(float(angle), 2.0 * math.pi)  # in [-pi, pi]
    return math.pi if a == -math.pi else a


def cannot_fly(kind: str, model: str, scenario: Scenario) -> str | None:
    """Return why ``model`` cannot fly law ``kind`` on ``scenario``, or None when it can.

    The length programs are designed for a massless cable (so not in the bead model,
    which flies a cable with mass) and in open loop (re-planning plans the paper's law);
    the laws whose output is the tension fly in a model whose length is a state
    (``capabilities.tension_law``, the ``payout`` model, which flies nothing else) or
    whose reel holds the cable at the law's tension (``capabilities.tension_reel``,
    ``elastic_reel``).
    """
    from tetherdeploy.laws import TENSION_LAWS

    caps = MODELS[model].capabilities
    tension_model = caps.tension_law
    if tension_model and kind not in TENSION_LAWS:
        return (f"the {model} model flies a law whose output is the tension, not a length "
                "program")
    if kind in TENSION_LAWS and not (tension_model or caps.tension_reel):
        names = [m.name for m in MODELS.values()
                 if m.capabilities.tension_reel or m.capabilities.tension_law]
        which = " or ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)
        return (f"its output is the tension (the cable pays out against it) and the {model} "
                f"model flies a length program (the {which} model flies it)")
    if kind == "paper":
        return None
    massive = model in MODELS and MODELS[model].capabilities.cable_mass
    if massive or scenario.tether.linear_density > 0.0:
        return ("its length program is designed for a massless cable and model = "
                f"{model!r} flies a cable with mass" if massive else
                "its length program is designed for a massless cable "
                f"(tether.linear_density = {scenario.tether.linear_density:g} kg/m)")
    if scenario.control.mode == "closed":
        return "closed-loop re-planning plans the paper's law (control.mode = 'closed')"
    return None


def default_model(kind: str) -> str:
    """Return the model that flies law ``kind`` when none is given: the elastic cable,
    ``elastic`` for a length program and ``elastic_reel`` (its reel holding the cable at
    the law's tension) for a law whose output is the tension."""
    from tetherdeploy.laws import TENSION_LAWS

    return "elastic_reel" if kind in TENSION_LAWS else "elastic"


def flight_verdict(tr: Trajectory) -> tuple[bool, str]:
    """Return whether a flown law is feasible and, if not, why (``""`` when it is).

    Feasible: the design within ``[limits]`` (its violations) and the flight integrated
    to the end, taut (no slack event), its tension within ``limits.min_tension`` and
    ``max_tension``, its strain within ``max_strain``, its reel speed within
    ``limits.max_reel_speed`` and the reel never saturated.
    """
    s = tr.scenario
    lim = s.limits
    su = tr.summary()
    why = [f"design: {v}" for v in tr.design.violations]
    if su["status"] != 0:
        why.append(f"the integration stopped: {su['message']}")
    if su["slack_events"]:
        n = int(su["slack_events"])
        why.append(f"{n} slack event{'s' if n != 1 else ''} (first at t = "
                   f"{su['first_slack_time']:.4g} s)")
    T = np.asarray(tr.variables["tension"], float)
    speed = np.abs(np.asarray(tr.reel_speed, float))
    t_max, t_min = float(np.nanmax(T)), float(np.nanmin(T))
    if t_max > lim.max_tension:
        why.append(f"the flown tension reaches {t_max:.4g} N, above limits.max_tension = "
                   f"{lim.max_tension:g} N")
    if lim.min_tension > 0.0 and t_min < lim.min_tension:
        why.append(f"the flown tension falls to {t_min:.4g} N, below limits.min_tension = "
                   f"{lim.min_tension:g} N")
    strain = t_max / s.tether.axial_stiffness
    if strain > lim.max_strain:
        why.append(f"the flown strain reaches {strain:.4g}, above limits.max_strain = "
                   f"{lim.max_strain:g}")
    v_max = float(np.nanmax(speed))
    if v_max > lim.max_reel_speed:
        why.append(f"the flown reel speed reaches {v_max:.4g} m/s, above "
                   f"limits.max_reel_speed = {lim.max_reel_speed:g} m/s")
    if su.get("reel_saturated"):
        why.append("the reel saturates (reel.max_speed or reel.max_accel)")
    return not why, "; ".join(why)


@dataclass(frozen=True)
class LawComparison:
    """The laws flown on one scenario and model, and their numbers.

    Attributes
    ----------
    scenario : Scenario
        As given (its ``law.kind`` is replaced per law).
    model : str or None
        The model asked for; None: each law's :func:`default_model` (the ``model`` of
        its numbers says which).
    laws : dict of str to dict
        Per law, the numbers of :data:`LAW_NUMBER_UNITS` (and with ``runs`` those of
        :data:`PERCENTILE_KEYS`).
    skipped : dict of str to str
        The laws of the default list that the model cannot fly, with the reason.
    trajectories : dict of str to Trajectory
        The nominal run of each law.
    runs, seed : int
        The Monte Carlo runs per law (0: none) and their seed.
    """

    scenario: Scenario
    model: str | None
    laws: dict
    skipped: dict = field(default_factory=dict)
    trajectories: dict = field(default_factory=dict)
    runs: int = 0
    seed: int = 0

    def to_dict(self) -> dict[str, Any]:
        """Return ``{"laws": {law: {number: value}}, ...}`` (the ``--json`` output)."""
        return {"laws": {k: dict(v) for k, v in self.laws.items()}, "model": self.model,
                "skipped": dict(self.skipped), "runs": self.runs, "seed": self.seed,
                "units": {**LAW_NUMBER_UNITS, **(PERCENTILE_KEYS if self.runs else {})}}

    def flown_by(self) -> str:
        """Return which model flew the laws, in words (for titles and headers)."""
        if self.model is not None:
            return f"{self.model} model"
        return ("elastic cable: the elastic model, friction and tension in elastic_reel "
                "(its reel holding the law's tension)")

    def columns(self) -> list[str]:
        """Return the number keys of the table, in order."""
        return [*LAW_NUMBER_UNITS, *(PERCENTILE_KEYS if self.runs else ())]

    def table(self) -> tuple[list[str], list[list[str]]]:
        """Return the table's header (labels with units) and one row of text per law."""
        cols = self.columns()
        units = {**LAW_NUMBER_UNITS, **PERCENTILE_KEYS}
        head = ["law"] + [f"{COLUMNS[k][0]} [{units[k]}]" if units[k] not in ("", "1")
                          else COLUMNS[k][0] for k in cols]
        rows = [[law] + [_clipped(_cell(n[k], COLUMNS[k][1])) for k in cols]
                for law, n in self.laws.items()]
        return head, rows

    def to_csv(self, path: str | Path) -> None:
        """Write the table as CSV: one row per law, units in the header."""
        from tetherdeploy.output_files import open_for_writing

        units = {**LAW_NUMBER_UNITS, **PERCENTILE_KEYS}
        cols = self.columns()
        with open_for_writing(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["law"] + [f"{c} [{units[c]}]" if units[c] else c for c in cols])
            for law, numbers in self.laws.items():
                w.writerow([law] + [repr(numbers[c]) if isinstance(numbers[c], float)
                                    else numbers[c] for c in cols])


def _laws_asked(laws: Sequence[str] | str | None, model: str | None, scenario: Scenario
                ) -> tuple[list[str], dict[str, str]]:
    """Return the laws to fly and the skipped ones of the default list (with reasons)."""
    def why_not(k: str) -> str | None:
        return cannot_fly(k, model or default_model(k), scenario)

    if laws is None:
        fly = [k for k in LAW_KINDS if why_not(k) is None]
        return fly, {k: why for k in LAW_KINDS if (why := why_not(k)) is not None}
    names = [k.strip() for k in laws.split(",")] if isinstance(laws, str) else list(laws)
    if not names or any(not isinstance(k, str) or not k for k in names):
        raise ScenarioError(f"laws = {laws!r} is not allowed: expected a comma-separated "
                            "list of " + ", ".join(LAW_KINDS))
    import difflib

    for k in names:
        if k not in LAW_KINDS:
            close = difflib.get_close_matches(k, LAW_KINDS, n=1, cutoff=0.6)
            hint = f" did you mean {close[0]!r}?" if close else ""
            raise ScenarioError(f"laws = {k!r} is not allowed:{hint} expected one of "
                                + ", ".join(LAW_KINDS))
        why = why_not(k)
        if why is not None:
            raise ScenarioError(f"laws = {k!r} is not allowed with model = "
                                f"{model or default_model(k)!r}: {why}")
    if len(set(names)) != len(names):
        raise ScenarioError(f"laws = {laws!r} is not allowed: a law is named twice")
    return names, {}


def _numbers(tr: Trajectory, final_length: float) -> dict[str, Any]:
    s = tr.scenario
    dep = s.deployment
    su = tr.summary()
    i = int(np.searchsorted(tr.time, dep.duration))
    theta = float(tr.pitch[i])
    feasible, reason = flight_verdict(tr)
    return {
        "pitch_at_end": wrap_angle(theta),
        "spin_error": float(tr.spin_rate[i]) - dep.final_spin_rate,
        "final_length_error": float(tr.length[i]) - final_length,
        "length_oscillation": float(su["final_length_amplitude"]),
        "max_tension": float(su["max_tension"]),
        "max_reel_speed": float(np.nanmax(np.abs(tr.reel_speed))),
        "slack_events": int(su["slack_events"]),
        "feasible": feasible,
        "reason": reason,
        "model": tr.model,
    }


def _percentiles(scenario: Scenario, model: str, final_length: float, runs: int, seed: int,
                 t_end, executor, progress) -> dict:
    from tetherdeploy.montecarlo import monte_carlo

    r = monte_carlo(scenario, runs, seed, closed_loop=False, t_end=t_end, executor=executor,
                    progress=progress, model=model)
    o = r.loop("open")
    dep = scenario.deployment
    theta = np.asarray(o["pitch_error_at_end"], float) + 2.0 * math.pi * dep.turns
    pitch = np.abs(np.remainder(theta + math.pi, 2.0 * math.pi) - math.pi)
    misses = {
        "pitch_at_end_p99": pitch,
        "spin_error_p99": np.abs(np.asarray(o["spin_rate_mean"], float)
                                 - dep.final_spin_rate),
        # the runs' errors are from the law's own design end: here from the paper's L_F
        "final_length_error_p99": np.abs(np.asarray(o["final_length_error"], float)
                                         + (r.design_final_length - final_length)),
        "length_oscillation_p99": np.asarray(o["final_length_amplitude"], float),
    }
    # a run that could not be flown has NaN numbers: the percentile says so (NaN)
    return {k: float(np.percentile(v, 99.0)) for k, v in misses.items()}


def compare_laws(
    scenario: Scenario,
    laws: Sequence[str] | str | None = None,
    model: str | None = None,
    runs: int = 0,
    seed: int | None = None,
    *,
    t_end: float | None = None,
    executor=None,
    progress=None,
) -> LawComparison:
    """Fly the paper's law and the simpler reel programs on ``scenario``; compare them.

    Parameters
    ----------
    scenario : Scenario
    laws : sequence of str or str, optional
        Kinds of :data:`~tetherdeploy.scenario.LAW_KINDS` (or one comma-separated
        text); default every law ``model`` can fly (the others are skipped and named).
        A named law the model cannot fly is refused.
    model : str, optional
        A model of :data:`~tetherdeploy.simulation.MODELS`; default each law's
        :func:`default_model` (the elastic cable: ``elastic``, ``elastic_reel`` for a
        law whose output is the tension).
    runs : int
        Monte Carlo runs per law on the same samples (0: none), in the law's model.
    seed : int, optional
        Root seed of the runs (required with ``runs``).
    t_end : float, optional
        End of each run, s (default twice ``T_F``).
    executor : optional
        Executor of the Monte Carlo runs (default serial).
    progress : callable or bool, optional
        Passed to each law's :func:`~tetherdeploy.simulation.simulate` and
        :func:`~tetherdeploy.montecarlo.monte_carlo` (one stage each).

    Returns
    -------
    LawComparison

    Raises
    ------
    ScenarioError
        An unknown law or model, a law the model cannot fly, ``runs`` without ``seed``
        or with a model of a cable with mass, or what the simulation refuses.
    """
    if model is not None and (not isinstance(model, str) or model not in MODELS):
        raise ScenarioError(f"model = {model!r} is not allowed: expected one of "
                            + ", ".join(MODELS))
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 0:
        raise ScenarioError(f"runs = {runs!r} is not allowed: expected an integer >= 0")
    if runs and seed is None:
        raise ScenarioError("runs is not allowed without seed: the laws fly the same "
                            "samples, drawn by seed (expected an integer >= 0)")
    if runs and model is not None and MODELS[model].capabilities.cable_mass:
        raise ScenarioError(f"model = {model!r} is not allowed with runs = {runs}: the "
                            "laws compared are massless-cable designs (expected a massless "
                            "model, or none)")
    names, skipped = _laws_asked(laws, model, scenario)
    if not names:
        what = (f"model = {model!r} is not allowed: it can fly" if model is not None else
                "this scenario is not allowed: its models can fly")
        raise ScenarioError(f"{what} none of the laws here ("
                            + "; ".join(f"{k}: {w}" for k, w in skipped.items()) + ")")
    base = scenario.with_overrides({"law.kind": "paper"})
    from tetherdeploy.laws import design_law

    final_length = float(design_law(base).scalars["final_length"])
    table: dict[str, dict] = {}
    flown: dict[str, Trajectory] = {}
    for kind in names:
        s = base.with_overrides({"law.kind": kind})
        flies = default_model(kind) if model is None else model
        tr = simulate(s, model=flies, t_end=t_end, progress=progress)
        flown[kind] = tr
        table[kind] = _numbers(tr, final_length)
        if runs:
            table[kind].update(_percentiles(s, flies, final_length, int(runs), int(seed),
                                            t_end, executor, progress))
    return LawComparison(scenario=scenario, model=model, laws=table, skipped=skipped,
                         trajectories=flown, runs=int(runs),
                         seed=int(seed) if seed is not None else 0)
