"""A design report: one self-contained HTML page and the same in Markdown.

The page opens with what a reader wants first: the verdict and the key numbers (final
length and spin, peak tension, peak reel speed, largest strain, the nearest
permissible edges in parameter space). The figures follow (embedded as base64 PNG,
so the page is one file that opens anywhere), then the scenario (only the sections in
force: those the report uses and those changed from the defaults), then the details:
every design number, each limit with its slack in its own unit, the permissible
ranges and, with a simulation, its numbers with labels and units. The Markdown links
the same figures, written beside it. Every page carries the version that wrote it.

Two stages: :func:`report_data` computes everything the report says into a frozen
:class:`ReportData` (the design summary, the feasibility, the limits and their
slacks, the permissible ranges and their nearest edges, the region map and margin
scans, the simulation summary, labelled); :func:`render_figures`, :func:`render_html`
and :func:`render_markdown` turn it into figures and pages and compute nothing.
:func:`write_report` does both.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as _dt
import html
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.feedforward import SUMMARY_LABELS, SUMMARY_UNITS, Design
from tetherdeploy.feedforward import design as _design
from tetherdeploy.progress import ProgressCallback, ProgressStage, progress_callback
from tetherdeploy.scenario import SECTIONS as SCENARIO_SECTIONS
from tetherdeploy.scenario import Scenario, key_unit

#: Section titles, in page order (the tests check that every one is present); a
#: report with a simulation adds "Simulation" after them.
SECTIONS = ("Verdict", "Figures", "Scenario", "Design numbers", "Limits and margins",
            "Permissible ranges", "Best designs within these limits")

#: Readable names of the summary keys.
LABELS = SUMMARY_LABELS

#: Parameters whose permissible range the report gives, with the scan window as
#: factors of the design's value.
RANGE_KEYS = {"deployment.turns": (0.5, 1.5), "deployment.duration": (0.5, 1.5)}

#: Steps of the report's data in its progress: a range and a margin scan of each key of
#: :data:`RANGE_KEYS`, the region map, the simulation summary with the best designs.
DATA_STEPS = 2 * len(RANGE_KEYS) + 2

#: Scenario sections every design report uses; a simulation uses :data:`FLIGHT_SECTIONS`
#: too. Any other section is shown only when it differs from the defaults.
DESIGN_SECTIONS = ("tether", "orbit", "deployment", "limits")
FLIGHT_SECTIONS = ("spacecraft", "initial_errors", "reel", "control")

#: Simulation summary keys, with a readable label (the unit comes from the simulation's
#: own tables), in the order the report lists them. Keys not here are not numbers a
#: reader needs (integrator counters and messages).
SIMULATION_LABELS = {
    "final_length_mean": "final length (mean after deployment)",
    "design_final_length": "designed final length",
    "final_length_error": "final length error (simulated - designed)",
    "final_length_amplitude": "length oscillation after deployment (amplitude)",
    "max_length_deviation": "largest length error during deployment",
    "max_length_deviation_time": "largest length error at",
    "spin_rate_mean": "spin rate (mean after deployment)",
    "design_final_spin_rate": "designed final spin rate",
    "spin_rate_ripple": "spin-rate ripple after deployment",
    "spin_ripple_frequency": "spin-ripple frequency",
    "pitch_error_at_end": "pitch error at T_F (against 2 pi n)",
    "max_roll": "largest roll",
    "max_transverse_deflection": "largest transverse deflection of the cable (bead chain)",
    "tension_mean": "tension (mean after deployment)",
    "tension_ripple": "tension ripple after deployment",
    "min_tension": "minimum tension",
    "max_tension": "maximum tension",
    "slack_events": "slack events",
    "first_slack_time": "first slack at",
    "keep_out_exit_time": "tether leaves the keep-out radius at",
    "min_clearance": "closest approach to the spacecraft afterwards",
    "min_clearance_time": "closest approach at",
    "recontact": "comes back inside the keep-out radius",
    "reel_tracking_error": "largest reel tracking error",
    "reel_tracking_error_time": "largest reel tracking error at",
    "max_reel_speed": "largest reel speed",
    "reel_saturated": "reel saturated",
    "replans": "re-plans flown",
    "replans_rejected": "re-plans refused",
    "first_rejected_time": "first refused re-plan at",
    "final_spin_target": "final spin the last plan aimed at",
}

#: Units of the simulation keys that the simulation's unit tables do not list.
_EXTRA_UNITS = {"max_transverse_deflection": "m"}

#: What a NaN means for a simulation key (an event that did not happen).
_NEVER = {"first_slack_time": "never", "first_rejected_time": "never",
          "keep_out_exit_time": "never"}

#: The ``[limits]`` key of each constraint.
LIMIT_KEYS = {
    "retrieval": "limits.retrieval_tolerance",
    "min_tension": "limits.min_tension",
    "max_tension": "limits.max_tension",
    "reel_speed": "limits.max_reel_speed",
    "max_strain": "limits.max_strain",
    "spool": "reel.capacity",
}

#: Readable constraint names.
CONSTRAINT_LABELS = {
    "retrieval": "cable reeled back in",
    "min_tension": "minimum tension",
    "max_tension": "maximum tension",
    "reel_speed": "reel speed",
    "max_strain": "cable strain T/EF",
    "spool": "cable paid out off the spool",
}


@dataclass(frozen=True)
class ReportFigureData:
    """The data the report's figures draw.

    Attributes
    ----------
    design : Design
        The law (its programs against time).
    margins : dict of str to xarray.Dataset
        Each key of :data:`RANGE_KEYS` -> the constraint margins along its scan.
    region : xarray.Dataset
        The region map over the first two keys of :data:`RANGE_KEYS`.
    mark : (float, float)
        The design's values of the region's keys.
    trajectory : Trajectory or None
        The simulation, when the report has one.
    """

    design: Design
    margins: dict
    region: Any
    mark: tuple
    trajectory: Any = None


@dataclass(frozen=True)
class Quantity:
    """A labelled number: ``label``, ``value`` (SI) shown as ``value * scale`` in ``unit``
    with ``fmt``; ``note`` (for example the time of a peak) follows it in words;
    ``limit`` is the :class:`LimitRow` of the constraint on it, if any."""

    label: str
    value: float
    unit: str
    fmt: str = ".6g"
    note: str = ""
    scale: float = 1.0
    limit: LimitRow | None = None

    def text(self) -> str:
        """Return the value with its unit (``"inf"`` as "no limit", NaN as "none")."""
        return _number_text(self.value, self.unit, self.fmt, self.scale)


def _number_text(v, unit: str, fmt: str = ".6g", scale: float = 1.0) -> str:
    """Return ``v * scale`` with ``unit`` (``inf`` as "no limit", NaN as "none")."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if isinstance(v, float) and math.isnan(v):
        return "none"
    if isinstance(v, float) and math.isinf(v):
        return "no limit" if v > 0 else "-inf"
    u = "" if unit in ("", "1") else f" {unit}"
    return f"{format(v * scale if scale != 1.0 else v, fmt)}{u}"


@dataclass(frozen=True)
class Edge:
    """The permissible edge of one parameter nearest to the design.

    ``value`` is the design's value of ``key``; ``edge`` the edge, ``constraint`` the
    constraint that binds there, ``distance = |edge - value|`` (all in ``unit``);
    ``edge`` is None when the scan ``[lo, hi]`` holds no edge.
    """

    key: str
    value: float
    unit: str
    lo: float
    hi: float
    edge: float | None = None
    constraint: str = ""
    distance: float = math.nan

    def text(self) -> str:
        """Return e.g. ``deployment.turns = 73.62 (retrieval), 3.62 turns away``."""
        if self.edge is None:
            return f"{self.key}: {self.short()}"
        return f"{self.key} = {self.short()}"

    def short(self) -> str:
        """Return :meth:`text` without the key: ``73.62 (retrieval), 3.62 turns away``."""
        u = _unit_words(self.key, self.unit)
        sp = f" {u}" if u and u != "turns" else ""
        if self.edge is None:
            return f"no permissible edge in the scanned [{self.lo:.4g}, {self.hi:.4g}]{sp}"
        away = f"{self.distance:.3g} {u} away" if u else f"{self.distance:.3g} away"
        return f"{self.edge:.4g}{sp} ({self.constraint.replace('_', ' ')}), {away}"


#: How a constraint's numbers are shown, where not in their SI unit: (unit, scale, fmt).
#: The strain is shown in per cent everywhere in the report (value, limit and slack).
SHOWN_UNITS = {"max_strain": ("%", 100.0, ".4g")}


def relative_slack(value: float, limit: float, slack: float) -> float:
    """Return the slack as a fraction of the larger of ``|value|`` and ``|limit|``.

    Dimensionless, in ``[-1, 1]``, and comparable between constraints: it is the
    relative difference between the design's value and its limit (0.019 for 490.6 N
    against 500 N; 1 for a lower limit of 0, which the value would have to lose all of
    itself to reach). ``inf`` where the limit is ``inf`` (none), 0 where both are 0,
    NaN where the slack is NaN.
    """
    if math.isnan(slack):
        return math.nan
    if math.isinf(limit):
        return math.inf
    scale = max(abs(value), abs(limit))
    return 0.0 if scale == 0.0 else slack / scale


@dataclass(frozen=True)
class LimitRow:
    """One constraint against its limit: the design's value, the limit, the slack
    (limit minus value, in ``unit``), the relative slack (:func:`relative_slack`,
    dimensionless, what "tightest" compares), the normalised margin (dimensionless,
    the root finding's) and whether it holds."""

    constraint: str
    label: str
    value: float
    limit: float
    slack: float
    unit: str
    margin: float
    holds: bool
    normalisation: str
    relative: float = math.nan

    def _shown(self) -> tuple[str, float, str]:
        return SHOWN_UNITS.get(self.constraint, (self.unit, 1.0, ".6g"))

    def value_text(self) -> str:
        """Return the design's value with its unit (the strain in per cent)."""
        return _number_text(self.value, *self._swap())

    def limit_text(self) -> str:
        """Return the limit with its unit, or "no limit"."""
        return _number_text(self.limit, *self._swap())

    def slack_text(self) -> str:
        """Return the slack (limit minus value) with its unit, to 4 digits; empty
        without a limit."""
        if math.isinf(self.limit):
            return ""
        unit, _, scale = self._swap()
        return _number_text(self.slack, unit, ".4g", scale)

    def relative_text(self) -> str:
        """Return the relative slack in per cent; empty without a limit."""
        if math.isinf(self.limit) or math.isnan(self.relative):
            return ""
        return f"{100.0 * self.relative:.3g} %"

    def _swap(self) -> tuple[str, str, float]:
        unit, scale, fmt = self._shown()
        return unit, fmt, scale


def tightest_limit(rows) -> LimitRow | None:
    """Return the :class:`LimitRow` with the smallest relative slack (the tightest
    limit, or the most violated), among the constraints that have a limit; None if none.

    Relative slacks (:func:`relative_slack`) compare across constraints; the normalised
    margins do not (their scales differ: the minimum tension's is ``|T(0)|``).
    """
    finite = [r for r in rows if math.isfinite(r.limit) and not math.isnan(r.relative)]
    return min(finite, key=lambda r: r.relative) if finite else None


def tightest_words(row: LimitRow | None) -> str:
    """Return the tightest limit in words, e.g. ``maximum tension: 490.6 N against the
    limit 500 N, slack 9.4 N (1.88 %)``."""
    if row is None:
        return "no limit is set"
    held = "slack" if row.holds else "over the limit by"
    unit, _, scale = row._swap()
    amount = row.slack_text() if row.holds else _number_text(-row.slack, unit, ".4g", scale)
    rel = f"{100.0 * abs(row.relative):.3g} %"
    return (f"{row.label}: {row.value_text()} against the limit {row.limit_text()}, "
            f"{held} {amount} (relative slack {'' if row.holds else '-'}{rel})")


@dataclass(frozen=True)
class ScenarioSection:
    """A scenario section in force: its rows ``(key, value, unit, meaning, changed)``
    and why it is shown; ``compact`` when every value is the default (a one-line
    listing is enough)."""

    name: str
    why: str
    rows: tuple
    compact: bool = False

    def line(self) -> str:
        """Return ``key = value unit, ...`` of the section on one line."""
        return ", ".join(f"{k.split('.', 1)[1]} = {v}" + (f" {u}" if u else "")
                         for k, v, u, _, _ in self.rows)


@dataclass(frozen=True)
class ReportData:
    """Everything a report says, computed (:func:`report_data`); rendering only formats it.

    Attributes
    ----------
    scenario : Scenario
    title : str
    date : str
        ISO date of the computation.
    version : str
        ``tetherdeploy.__version__`` of the computation.
    summary : dict of str to float
        The design's ``design --json`` scalars, keys and units of
        :data:`~tetherdeploy.feedforward.SUMMARY_UNITS`.
    feasible : bool
    violations : tuple of str
        One sentence per violated limit.
    margin : float
        The overall normalised margin (>= 0 feasible, dimensionless; not comparable
        between constraints, so the report names the nearest edges instead).
    binding : str
        The constraint with the smallest normalised margin (the root finding's; not
        what the report calls the tightest limit).
    feasibility : str
        The verdict in words, with the nearest permissible edges.
    key_numbers : tuple of Quantity
        What the report opens with.
    nearest_edges : tuple of Edge
        Per key of :data:`RANGE_KEYS`, the permissible edge nearest to the design.
    limits : tuple of LimitRow
        Each constraint with its slack in its own unit and its relative slack.
    ranges : dict of str to RangeResult
        The permissible range of each key of :data:`RANGE_KEYS` around the design.
    scenario_sections : tuple of ScenarioSection
        The sections in force; ``omitted_sections`` names the others.
    omitted_sections : tuple of str
    simulation : dict or None
        The simulation's summary (``simulate --json``), when the report has one.
    simulation_rows : tuple of Quantity
        Its numbers, labelled, with units.
    simulation_words : str
        What was flown and whether it follows the design, in words.
    figures : ReportFigureData
    best_designs : tuple of BestDesign
        The best designs within the scenario's limits
        (:func:`tetherdeploy.optimization.best_designs`).
    tightest : str
        The constraint of the tightest limit: the smallest relative slack among the
        constraints with a limit (:func:`tightest_limit`); empty when none has one.
    comparison : LawComparison or None
        The paper's law against the simpler reel programs
        (:func:`tetherdeploy.comparison.compare_laws`), with ``compare=True``.
    """

    scenario: Scenario
    title: str
    date: str
    version: str
    summary: dict
    feasible: bool
    violations: tuple
    margin: float
    binding: str
    feasibility: str
    key_numbers: tuple
    nearest_edges: tuple
    limits: tuple
    ranges: dict
    scenario_sections: tuple
    omitted_sections: tuple
    simulation: dict | None
    simulation_rows: tuple
    simulation_words: str
    figures: ReportFigureData
    best_designs: tuple = ()
    tightest: str = ""
    comparison: Any = None


@dataclass(frozen=True)
class BestDesign:
    """One optimum of :func:`tetherdeploy.optimization.best_designs`, for the report.

    ``value`` in ``unit``; ``parameters`` the optimum's varied keys and values (in
    ``units``); ``binding`` the constraint(s) it sits on, in words.
    """

    title: str
    value: float
    unit: str
    parameters: tuple
    binding: str
    feasible: bool
    reason: str = ""

    def text(self) -> str:
        """Return the optimum in one sentence."""
        if not self.feasible:
            return f"{self.title}: none ({self.reason})"
        unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
        at = ", ".join(f"{k} = {v:.6g}{' ' + u if u and u != '1' else ''}"
                       for k, v, u in self.parameters)
        return f"{self.title}: {self.value:.6g}{unit}, at {at}; {self.binding}"


def _best_designs(s: Scenario) -> tuple:
    from tetherdeploy.optimization import best_designs

    rows = []
    for b in best_designs(s):
        params = tuple((k, float(v), b.get("units", {}).get(k, ""))
                       for k, v in b.get("parameters", {}).items())
        rows.append(BestDesign(title=b["title"], value=float(b.get("value", math.nan)),
                               unit=b.get("unit", ""), parameters=params,
                               binding=b.get("binding_text", ""),
                               feasible=bool(b.get("feasible", False)),
                               reason=b.get("reason", "")))
    return tuple(rows)


@dataclass(frozen=True)
class ReportFigure:
    """A rendered figure: file stem, caption and PNG bytes."""

    name: str
    caption: str
    png: bytes


def _unit_words(key: str, unit: str) -> str:
    if unit in ("", "1"):
        return "turns" if key.endswith(".turns") else ""
    return unit


def _ranges(scenario: Scenario, done=None) -> dict:
    """Return the permissible interval(s) of each key of :data:`RANGE_KEYS` around it
    (``done()``, if given, called after each)."""
    from tetherdeploy.permissible import permissible_ranges

    out = {}
    for key, (lo, hi) in RANGE_KEYS.items():
        v = scenario.get(key)
        out[key] = permissible_ranges(scenario, key, lo * v, hi * v, grid=101)
        if done is not None:
            done()
    return out


def nearest_edges(ranges: dict, scenario: Scenario) -> tuple:
    """Return the :class:`Edge` nearest to the design of each permissible range."""
    out = []
    for key, r in ranges.items():
        v = float(scenario.get(key))
        near = r.nearest_edge(v)
        base = dict(key=key, value=v, unit=key_unit(key), lo=float(r.values[0]),
                    hi=float(r.values[-1]))
        if near is None:
            out.append(Edge(**base))
        else:
            edge, constraint, distance = near
            out.append(Edge(**base, edge=edge, constraint=constraint, distance=distance))
    return tuple(out)


def feasibility_words(d: Design, edges: tuple = (), tightest: LimitRow | None = None) -> str:
    """Return the feasibility of ``d`` as sentences, naming the tightest limit and the
    nearest permissible edges.

    ``tightest`` is the :class:`LimitRow` of :func:`tightest_limit` (the smallest
    relative slack: the limit the design is closest to, in the limits' own terms);
    ``edges`` are :class:`Edge` objects (:func:`nearest_edges`), the nearest edge in
    parameter space of each key of :data:`RANGE_KEYS` (which constraint ends the
    permissible range there, and how far the parameter may move).
    """
    found = [e for e in edges if e.edge is not None]
    tight = ""
    if tightest is not None:
        tight = f" The tightest limit is the {tightest_words(tightest)}."
    if d.feasible:
        text = ("Feasible: the reel only pays out cable, the cable stays taut and within "
                "its limits over the whole deployment." + tight)
        if found:
            word = "edge is" if len(found) == 1 else "edges are"
            text += f" The nearest permissible {word} " + "; ".join(e.text() for e in found) + "."
        return text
    text = "Infeasible: " + " ".join(v[0].upper() + v[1:] + "." for v in d.violations)
    if found:
        word = "edge is" if len(found) == 1 else "edges are"
        text += (f" The nearest permissible {word} " + "; ".join(e.text() for e in found)
                 + ".")
    return text


def _limit_rows(d: Design, batch: dict) -> tuple:
    from tetherdeploy.core.feasibility import NORMALISATION, SLACK_UNITS

    lim = d.scenario.limits
    values = {"retrieval": d.scalars["retrieval_length"],
              "min_tension": d.scalars["min_tension"],
              "max_tension": d.scalars["max_tension"],
              "reel_speed": d.scalars["max_reel_speed"],
              "max_strain": d.scalars["max_strain"],
              "spool": d.scalars["payout"]}
    limits = {"retrieval": lim.retrieval_tolerance, "min_tension": lim.min_tension,
              "max_tension": lim.max_tension, "reel_speed": lim.max_reel_speed,
              "max_strain": lim.max_strain, "spool": d.scenario.reel.capacity}
    rows = []
    for c, unit in SLACK_UNITS.items():
        slack = float(batch[f"slack_{c}"][0])
        value, limit = float(values[c]), float(limits[c])
        rows.append(LimitRow(c, CONSTRAINT_LABELS.get(c, c.replace("_", " ")),
                             value, limit, slack, unit,
                             float(batch[f"margin_{c}"][0]), bool(slack >= 0),
                             NORMALISATION[c], relative_slack(value, limit, slack)))
    return tuple(rows)


def limit_rows(d: Design) -> tuple:
    """Return each constraint of ``d`` against its limit (:class:`LimitRow`), in the
    order of :data:`~tetherdeploy.core.feasibility.SLACK_UNITS`; the tightest is
    :func:`tightest_limit` of them."""
    from tetherdeploy.feedforward import design_batch

    return _limit_rows(d, design_batch([d.scenario], samples=len(d.t), programs=False))


def _key_numbers(d: Design, simulation: dict | None, limits: tuple = ()) -> tuple:
    """The key numbers: each limited one with its :class:`LimitRow` (limit, slack in its
    own unit, relative slack), then the tightest limit in words."""
    sc = d.scalars
    s = d.scenario
    row = {r.constraint: r for r in limits}
    q = [Quantity("final length L_F (designed)", float(sc["final_length"]), "m")]
    if simulation is not None:
        q.append(Quantity("final length (simulated, mean after deployment)",
                          float(simulation["final_length_mean"]), "m"))
    q.append(Quantity("final spin rate wF (designed)", float(s.deployment.final_spin_rate),
                      "rad/s"))
    if simulation is not None:
        q.append(Quantity("final spin rate (simulated, mean after deployment)",
                          float(simulation["spin_rate_mean"]), "rad/s"))
    def when(c: str, at: str = "") -> str:
        return f"{at} ({LIMIT_KEYS[c]})" if at else f"({LIMIT_KEYS[c]})"

    q.append(Quantity("peak tension", float(sc["max_tension"]), "N",
                      note=when("max_tension", f"at t = {sc['max_tension_time']:.2f} s"),
                      limit=row.get("max_tension")))
    q.append(Quantity("minimum tension", float(sc["min_tension"]), "N",
                      note=when("min_tension", f"at t = {sc['min_tension_time']:.2f} s"),
                      limit=row.get("min_tension")))
    q.append(Quantity("peak reel speed", float(sc["max_reel_speed"]), "m/s",
                      note=when("reel_speed", f"at t = {sc['max_reel_speed_time']:.2f} s"),
                      limit=row.get("reel_speed")))
    unit, scale, fmt = SHOWN_UNITS["max_strain"]
    q.append(Quantity("largest strain T/EF", float(sc["max_strain"]), unit, fmt,
                      note=when("max_strain", f"at t = {sc['max_tension_time']:.2f} s"),
                      scale=scale, limit=row.get("max_strain")))
    q.append(Quantity("cable the reel must retrieve", float(sc["retrieval_length"]), "m",
                      note=when("retrieval"), limit=row.get("retrieval")))
    q.append(Quantity("cable paid out off the spool", float(sc["payout"]), "m",
                      note=when("spool"), limit=row.get("spool")))
    q.append(Quantity("largest elongation", float(sc["max_elongation"]), "m",
                      note=f"at t = {sc['max_elongation_time']:.2f} s"))
    if limits:
        tight = tightest_limit(limits)
        q.append(Quantity("tightest limit (smallest relative slack)",
                          tightest_words(tight), ""))
    return tuple(q)


def _scenario_sections(s: Scenario, flown: bool) -> tuple[tuple, tuple]:
    default = Scenario.default()
    shown, omitted = [], []
    for name, cls in SCENARIO_SECTIONS.items():
        rows = []
        changed_any = False
        for f in dataclasses.fields(cls):
            key = f"{name}.{f.name}"
            v, v0 = s.get(key), default.get(key)
            changed = v != v0
            changed_any |= changed
            unit = f.metadata.get("unit", "")
            rows.append((key, f"{v:g}" if isinstance(v, float) else str(v),
                         "" if unit == "1" else unit, f.metadata.get("doc", ""), changed))
        if name in DESIGN_SECTIONS:
            why, compact = "used by the design", False
        elif flown and name in FLIGHT_SECTIONS:
            why, compact = "used by the simulation", not changed_any
        elif changed_any:
            why, compact = "changed from the defaults", False
        else:
            omitted.append(name)
            continue
        shown.append(ScenarioSection(name, why, tuple(rows), compact))
    return tuple(shown), tuple(omitted)


def _simulation_rows(simulation: dict | None, scenario: Scenario | None = None) -> tuple:
    """The simulation's numbers, labelled, with units; with the scenario (its turns),
    the alignment error at ``T_F`` too (:func:`~tetherdeploy.run_metrics.alignment_error`),
    and for the bead chain its largest transverse deflection."""
    if not simulation:
        return ()
    from tetherdeploy.run_metrics import alignment_error
    from tetherdeploy.simulation import REEL_SUMMARY_UNITS, SIMULATION_SUMMARY_UNITS

    units = {**SIMULATION_SUMMARY_UNITS, **REEL_SUMMARY_UNITS, **_EXTRA_UNITS}
    loop = "closed loop" if simulation.get("mode") == "closed" else "open loop"
    rows = []
    for k, label in SIMULATION_LABELS.items():
        if k not in simulation:
            continue
        v = simulation[k]
        if isinstance(v, float) and math.isnan(v) and k in _NEVER:
            v = _NEVER[k]
        fmt = "d" if isinstance(v, int) and not isinstance(v, bool) else ".6g"
        rows.append(Quantity(label, v, units.get(k, ""), fmt))
        if k == "pitch_error_at_end" and scenario is not None:
            rows.append(Quantity(
                f"alignment error at T_F ({loop}): angle of the tether from the local "
                "vertical", alignment_error(float(v), scenario.deployment.turns), "rad",
                ".3g"))
    return tuple(rows)


def _simulation_words(simulation: dict | None, trajectory) -> str:
    if not simulation:
        return ""
    comp = {True: "compensated reel", False: "uncompensated reel (l = L)",
            None: "rigid cable"}.get(simulation.get("compensated"), "")
    loop = "closed loop (re-planning)" if simulation.get("mode") == "closed" else "open loop"
    model = simulation.get("flown_model") or simulation.get("model", "")
    t_end = simulation.get("t_end")
    T = trajectory.scenario.deployment.duration if trajectory is not None else None
    span = (f", {T:g} s of deployment and {t_end - T:g} s free"
            if t_end is not None and T is not None else "")
    head = f"Simulated with the {model} model, {comp}, {loop}{span}."
    if simulation.get("follows_design"):
        verdict = " The flight follows the design."
    else:
        misses = simulation.get("misses") or []
        verdict = " The flight misses the design: " + " ".join(
            m[0].upper() + m[1:] + "." for m in misses)
    notes = simulation.get("notes") or []
    extra = "".join(" Note: " + n[0].upper() + n[1:] + "." for n in notes)
    return head + verdict + extra


def _ranges_words(ranges: dict, scenario: Scenario) -> list[str]:
    lines = []
    for key, r in ranges.items():
        unit = key_unit(key)
        u = f" {unit}" if unit != "1" else ""
        v = scenario.get(key)
        lo, hi = r.values[0], r.values[-1]
        if not r.intervals:
            lines.append(f"{key} (now {v:g}{u}): no feasible value in [{lo:g}, {hi:g}]{u}.")
            continue
        spans = ", ".join(f"{a:.4g} to {b:.4g}{u}" for a, b in r.intervals)
        edges = "; ".join(f"{e:.4g}{u} bound by {c.replace('_', ' ')}" for e, c in r.edges)
        lines.append(f"{key} (now {v:g}{u}), scanned over [{lo:g}, {hi:g}]{u}: feasible "
                     f"from {spans}" + (f" (edges: {edges})" if edges else "") + ".")
    return lines


def report_data(
    scenario: Scenario,
    design: Design | None = None,
    trajectory=None,
    *,
    executor=None,
    title: str | None = None,
    progress: ProgressCallback | bool | None = None,
    _steps: int | None = None,
) -> ReportData:
    """Compute everything the report of one design says.

    Parameters are those of :func:`write_report` (without ``out_dir``); `progress`
    gets the steps of stage ``"report"``: each range and margin scan of
    :data:`RANGE_KEYS`, the region map (by its points), the simulation's summary with
    the best designs (of ``_steps`` in all, where the writer's own two follow).

    Returns
    -------
    ReportData

    Raises
    ------
    SingularLawError
        When the law of ``scenario`` is singular.
    ScenarioError
        A scenario that does not design.
    """
    import tetherdeploy
    from tetherdeploy.core.feasibility import CONSTRAINTS
    from tetherdeploy.feedforward import design_batch
    from tetherdeploy.region import margins, region_map

    d = design if design is not None else _design(scenario)
    s = d.scenario
    bar = ProgressStage(progress, "report", _steps or DATA_STEPS, "step")
    batch = design_batch([s], samples=len(d.t), programs=False)
    margin, binding = float(batch["margin"][0]), CONSTRAINTS[batch["binding"][0]]
    ranges = _ranges(s, bar.advance)
    scans = {}
    for key, r in ranges.items():
        scans[key] = margins(s, {key: r.values}, executor=executor)
        bar.advance()
    (kx, (ax0, ax1)), (ky, (ay0, ay1)) = list(RANGE_KEYS.items())[:2]
    vx, vy = s.get(kx), s.get(ky)
    with bar.part() as inner:
        region = region_map(s, (kx, np.linspace(ax0 * vx, ax1 * vx, 31)),
                            (ky, np.linspace(ay0 * vy, ay1 * vy, 21)), executor=executor,
                            progress=inner)
    simulation = trajectory.summary() if trajectory is not None else None
    best = _best_designs(s)
    bar.advance()
    dep = s.deployment
    title = title or (f"Deployment report: {dep.turns:g} turns in {dep.duration:g} s, "
                      f"L0 = {dep.initial_length:g} m")
    edges = nearest_edges(ranges, s)
    rows = _limit_rows(d, batch)
    tight = tightest_limit(rows)
    sections, omitted = _scenario_sections(s, simulation is not None)
    return ReportData(
        scenario=s, title=title, date=_dt.date.today().isoformat(),
        version=str(tetherdeploy.__version__),
        summary={k: float(d.scalars[k]) for k in SUMMARY_UNITS},
        feasible=bool(d.feasible), violations=tuple(d.violations), margin=margin,
        binding=binding, feasibility=feasibility_words(d, edges, tight),
        key_numbers=_key_numbers(d, simulation, rows), nearest_edges=edges,
        limits=rows, ranges=ranges, scenario_sections=sections,
        omitted_sections=omitted, simulation=simulation,
        simulation_rows=_simulation_rows(simulation, s),
        simulation_words=_simulation_words(simulation, trajectory),
        figures=ReportFigureData(design=d, margins=scans, region=region, mark=(vx, vy),
                                 trajectory=trajectory),
        best_designs=best, tightest=tight.constraint if tight is not None else "")


def render_figures(data: ReportData) -> list[ReportFigure]:
    """Draw the report's figures from ``data`` (nothing is computed); return them as PNG."""
    from tetherdeploy.plotting import caption, plot_law
    from tetherdeploy.plotting._style import png_bytes
    from tetherdeploy.plotting.dynamics import plot_spin_ripple, plot_trajectory_3d
    from tetherdeploy.plotting.region import plot_margins_1d, plot_region

    f = data.figures
    s = data.scenario
    cap = caption(s)
    figs = [ReportFigure(
        "law", "The feedforward law: length, length rate, spin rate and tension against "
        "time (dashed: the unstretched length the reel pays out).", png_bytes(plot_law(f.design)))]
    for key, ds in f.margins.items():
        figs.append(ReportFigure(
            f"margins_{key.split('.')[-1]}",
            f"Normalised margin of every constraint along {key} (dimensionless, >= 0 holds; "
            "shaded green: feasible; hatched: singular law, no margin); dashed: this design.",
            png_bytes(plot_margins_1d(ds, key, mark=s.get(key), caption=cap))))
    kx, ky = f.region.attrs["x"], f.region.attrs["y"]
    figs.append(ReportFigure(
        "region", f"Permissible region over {kx} and {ky}: binding constraint and overall "
        "normalised margin (hatched: singular law, no margin); the star is this design.",
        png_bytes(plot_region(f.region, mark=f.mark, caption=cap))))
    if f.trajectory is not None:
        figs.append(ReportFigure(
            "spin_ripple", "Simulated spin rate after deployment (the gravity-gradient "
            "ripple at twice the spin).",
            png_bytes(plot_spin_ripple(f.trajectory, summary=data.simulation))))
        figs.append(ReportFigure("trajectory_3d", "Simulated path of the upper end body.",
                                 png_bytes(plot_trajectory_3d(f.trajectory))))
    if data.comparison is not None:
        from tetherdeploy.plotting.comparison import plot_law_comparison

        figs.append(ReportFigure(
            "laws", "The paper's law against simpler reel programs (each from L0 to the "
            "paper's L_F in T_F): length, spin rate and tension.",
            png_bytes(plot_law_comparison(data.comparison))))
    return figs


#: The heading of the report's comparison of laws (``compare=True``).
COMPARISON_HEADING = "Against simpler reel programs"


def _comparison_words(c) -> str:
    skipped = "".join(f" Skipped {k}: {w}." for k, w in c.skipped.items())
    return (f"Each law flown in the {c.flown_by()}, from the scenario's push-off (at its "
            "program's initial length rate); the baselines go from L0 to the paper's "
            "final length in the same T_F and hold it. 'from vertical' is the tether's "
            "angle from the local vertical at T_F (rad, in (-pi, pi]); spin and length "
            "errors are at T_F; the oscillation is half the peak-to-peak length after it. "
            "'feasible': the design within [limits] and the flight taut (no slack event) "
            "and within them; 'reason' says why not." + skipped)


def _design_rows(data: ReportData) -> list[tuple[str, str, str]]:
    def shown(k):
        if k in SHOWN_UNITS:
            unit, scale, fmt = SHOWN_UNITS[k]
            return Quantity(LABELS[k], data.summary[k], unit, fmt, scale=scale).text()
        return Quantity(LABELS[k], data.summary[k], SUMMARY_UNITS[k]).text()

    return [(LABELS[k], shown(k), k) for k in SUMMARY_UNITS]


def _key_cells(q: Quantity) -> tuple[str, str, str, str, str, str]:
    """The key-number row: label, value, limit, slack, relative slack, note."""
    r = q.limit
    if r is None:
        return (q.label, q.text(), "", "", "", q.note)
    if math.isinf(r.limit):
        return (q.label, q.text(), "no limit", "", "", q.note)
    return (q.label, q.text(), r.limit_text(), r.slack_text(), r.relative_text(), q.note)


def _limit_cells(r: LimitRow, tightest: str = "") -> tuple[str, ...]:
    """The limits-table row: constraint, design, limit, slack, relative slack, normalised
    margin, holds (the tightest marked)."""
    label = r.label + (" (tightest)" if r.constraint == tightest else "")
    if math.isinf(r.limit):
        return (label, r.value_text(), "no limit", "no limit", "", "no limit", "yes")
    return (label, r.value_text(), r.limit_text(), r.slack_text(), r.relative_text(),
            f"{r.margin:.3g}", "yes" if r.holds else "NO")


#: What the limits table's columns mean, under it.
_LIMITS_NOTE = (
    "The slack is the limit minus the design's value, in the constraint's own unit (the "
    "strain in per cent). The relative slack is the slack as a fraction of the larger of "
    "the value and the limit: it compares across constraints, and the smallest is the "
    "tightest limit. A lower limit of 0 (the minimum tension) or a design that reels "
    "nothing back has a relative slack of 100 %: the value would have to change by all "
    "of itself; how far the design's parameters may move is the nearest permissible edge, "
    "in the verdict. The normalised margins are the root finding's, dimensionless and not "
    "comparable between constraints")

_CSS = """
body{font-family:system-ui,sans-serif;max-width:980px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.5em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:1.6em}h3{font-size:1.05em;margin:1.2em 0 .3em}
.stamp{color:#666;font-size:.9em;margin-top:0}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em;
vertical-align:top}th{background:#f3f3f3;text-align:left}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
.verdict{padding:.6em 1em;border-radius:6px;margin:.8em 0}
.verdict.ok{background:#e9f6ec;border:1px solid #1a7f37}
.verdict.bad{background:#fdecea;border:1px solid #b42318}
.verdict strong{font-size:1.1em}.ok strong{color:#1a7f37}.bad strong{color:#b42318}
tr.changed td{background:#fff8e1}tr.tightest td{background:#fff3e0;font-weight:600}
td.no{color:#b42318;font-weight:600}
.note{color:#555;font-size:.9em}
figure{margin:1.2em 0}figure img{max-width:100%}figcaption{font-size:.9em;color:#555}
"""


def render_html(data: ReportData, figures: list[ReportFigure]) -> str:
    """Return the self-contained HTML page of ``data`` (figures embedded as base64 PNG)."""
    e = html.escape
    s = data.scenario
    cls = "ok" if data.feasible else "bad"
    head, _, rest = data.feasibility.partition(": ")
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{e(data.title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{e(data.title)}</h1>",
             f"<p class='stamp'>Written by tetherdeploy {e(data.version)} on {e(data.date)}.</p>",
             "<h2 id='verdict'>Verdict</h2>",
             f"<div class='verdict {cls}'><strong>{e(head.upper())}</strong>: {e(rest)}</div>"]
    if data.simulation_words:
        parts.append(f"<p>{e(data.simulation_words)}</p>")
    parts.append("<table><tr><th>key number</th><th>value</th><th>limit</th><th>slack</th>"
                 "<th>relative slack</th><th></th></tr>")
    for q in data.key_numbers:
        c = _key_cells(q)
        if isinstance(q.value, str):  # words, not a number: across the row
            parts.append(f"<tr><td>{e(c[0])}</td><td colspan='5'>{e(c[1])}</td></tr>")
            continue
        parts.append(f"<tr><td>{e(c[0])}</td>"
                     + "".join(f"<td class='num'>{e(x)}</td>" for x in c[1:5])
                     + f"<td>{e(c[5])}</td></tr>")
    for edge in data.nearest_edges:
        parts.append(f"<tr><td>nearest permissible edge of <code>{e(edge.key)}</code></td>"
                     f"<td colspan='5'>{e(edge.short())}</td></tr>")
    parts.append("</table>")
    parts.append("<h2 id='figures'>Figures</h2>")
    for f in figures:
        png = base64.b64encode(f.png).decode("ascii")
        parts.append(f"<figure><img alt='{e(f.name)}' src='data:image/png;base64,{png}'>"
                     f"<figcaption>{e(f.caption)}</figcaption></figure>")
    parts.append("<h2 id='scenario'>Scenario</h2><p class='note'>The sections in force; "
                 "values changed from the defaults are highlighted.</p>")
    for sec in data.scenario_sections:
        if sec.compact:
            parts.append(f"<p><strong>[{e(sec.name)}]</strong> <span class='note'>"
                         f"({e(sec.why)}, all at their defaults)</span>: {e(sec.line())}</p>")
            continue
        parts.append(f"<h3>[{e(sec.name)}] <span class='note'>({e(sec.why)})</span></h3>"
                     "<table><tr><th>key</th><th>value</th><th>unit</th><th>meaning</th></tr>")
        for key, v, u, doc, changed in sec.rows:
            c = " class='changed'" if changed else ""
            parts.append(f"<tr{c}><td><code>{e(key)}</code></td><td class='num'>{e(v)}</td>"
                         f"<td>{e(u)}</td><td>{e(doc)}</td></tr>")
        parts.append("</table>")
    if data.omitted_sections:
        parts.append("<p class='note'>Not shown (at their defaults and not used here): "
                     + ", ".join(f"[{e(n)}]" for n in data.omitted_sections) + ".</p>")
    parts.append("<details><summary>scenario TOML</summary><pre>"
                 f"{e(s.to_toml())}</pre></details>")
    parts.append("<h2 id='design-numbers'>Design numbers</h2><table><tr><th>quantity</th>"
                 "<th>value</th><th>JSON key</th></tr>")
    parts += [f"<tr><td>{e(a)}</td><td class='num'>{e(v)}</td><td><code>{e(k)}</code></td>"
              f"</tr>" for a, v, k in _design_rows(data)]
    parts.append("</table>")
    parts.append("<h2 id='limits'>Limits and margins</h2><table><tr><th>constraint</th>"
                 "<th>design</th><th>limit</th><th>slack (limit minus value)</th>"
                 "<th>relative slack</th><th>normalised margin</th><th>holds</th></tr>")
    for r in data.limits:
        cells = _limit_cells(r, data.tightest)
        no = " no" if cells[-1] == "NO" else ""
        tr = " class='tightest'" if r.constraint == data.tightest else ""
        parts.append(f"<tr{tr}><td>{e(cells[0])}</td>"
                     + "".join(f"<td class='num'>{e(c)}</td>" for c in cells[1:6])
                     + f"<td class='num{no}'>{e(cells[6])}</td></tr>")
    parts.append("</table><p class='note'>" + e(_LIMITS_NOTE) + " ("
                 + "; ".join(e(f"{r.label}: {r.normalisation}") for r in data.limits)
                 + ").</p>")
    parts.append("<h2 id='ranges'>Permissible ranges</h2><ul>")
    parts += [f"<li>{e(line)}</li>" for line in _ranges_words(data.ranges, s)]
    parts.append("</ul>")
    parts.append("<h2 id='best'>Best designs within these limits</h2><ul>")
    parts += [f"<li>{e(b.text())}</li>" for b in data.best_designs]
    parts.append("</ul>")
    if data.simulation_rows:
        parts.append("<h2 id='simulation'>Simulation</h2>"
                     f"<p>{e(data.simulation_words)}</p><table><tr><th>quantity</th>"
                     "<th>value</th></tr>")
        parts += [f"<tr><td>{e(q.label)}</td><td class='num'>{e(q.text())}</td></tr>"
                  for q in data.simulation_rows]
        parts.append("</table>")
    if data.comparison is not None:
        head, rows = data.comparison.table()
        parts.append(f"<h2 id='laws'>{e(COMPARISON_HEADING)}</h2>"
                     f"<p>{e(_comparison_words(data.comparison))}</p><table><tr>"
                     + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>")
        parts += ["<tr>" + f"<td>{e(r[0])}</td>"
                  + "".join(f"<td class='num'>{e(c)}</td>" for c in r[1:]) + "</tr>"
                  for r in rows]
        parts.append("</table>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def render_markdown(data: ReportData, figures: list[ReportFigure], fig_dir: str) -> str:
    """Return the Markdown report of ``data``, linking the figures as ``fig_dir/NAME.png``."""
    s = data.scenario
    lines = [f"# {data.title}", "",
             f"*Written by tetherdeploy {data.version} on {data.date}.*", "",
             "## Verdict", "", f"**{data.feasibility}**", ""]
    if data.simulation_words:
        lines += [data.simulation_words, ""]
    lines += ["| key number | value | limit | slack | relative slack | |",
              "| --- | ---: | ---: | ---: | ---: | --- |"]
    lines += ["| " + " | ".join(_key_cells(q)) + " |" for q in data.key_numbers]
    lines += [f"| nearest permissible edge of `{edge.key}` | {edge.short()} | | | | |"
              for edge in data.nearest_edges]
    lines += ["", "## Figures", ""]
    for f in figures:
        lines += [f"![{f.name}]({fig_dir}/{f.name}.png)", "", f"*{f.caption}*", ""]
    lines += ["## Scenario", "",
              "The sections in force; values changed from the defaults are in bold.", ""]
    for sec in data.scenario_sections:
        if sec.compact:
            lines += [f"**[{sec.name}]** ({sec.why}, all at their defaults): {sec.line()}", ""]
            continue
        lines += [f"### [{sec.name}] ({sec.why})", "", "| key | value | unit | meaning |",
                  "| --- | ---: | --- | --- |"]
        for key, v, u, doc, changed in sec.rows:
            v = f"**{v}**" if changed else v
            lines.append(f"| `{key}` | {v} | {u} | {doc} |")
        lines.append("")
    if data.omitted_sections:
        lines += ["Not shown (at their defaults and not used here): "
                  + ", ".join(f"[{n}]" for n in data.omitted_sections) + ".", ""]
    lines += ["## Design numbers", "", "| quantity | value | JSON key |",
              "| --- | ---: | --- |"]
    lines += [f"| {a} | {v} | `{k}` |" for a, v, k in _design_rows(data)]
    lines += ["", "## Limits and margins", "",
              "| constraint | design | limit | slack (limit minus value) | relative slack "
              "| normalised margin | holds |",
              "| --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    lines += ["| " + " | ".join(_limit_cells(r, data.tightest)) + " |" for r in data.limits]
    lines += ["", _LIMITS_NOTE + " ("
              + "; ".join(f"{r.label}: `{r.normalisation}`" for r in data.limits)
              + ").", "", "## Permissible ranges", ""]
    lines += [f"- {line}" for line in _ranges_words(data.ranges, s)]
    lines += ["", "## Best designs within these limits", ""]
    lines += [f"- {b.text()}" for b in data.best_designs]
    if data.simulation_rows:
        lines += ["", "## Simulation", "", data.simulation_words, "",
                  "| quantity | value |", "| --- | ---: |"]
        lines += [f"| {q.label} | {q.text()} |" for q in data.simulation_rows]
    if data.comparison is not None:
        head, rows = data.comparison.table()
        lines += ["", f"## {COMPARISON_HEADING}", "", _comparison_words(data.comparison),
                  "", "| " + " | ".join(head) + " |",
                  "| --- |" + " ---: |" * (len(head) - 1)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines.append("")
    return "\n".join(lines)


def write_report(
    scenario: Scenario,
    out_dir: str | Path,
    design: Design | None = None,
    trajectory=None,
    *,
    executor=None,
    title: str | None = None,
    progress: ProgressCallback | bool | None = None,
    compare: bool = False,
) -> Path:
    """Write ``report.html`` (self-contained) and ``report.md`` for one design.

    Computes the report's data (:func:`report_data`), then renders it.

    Parameters
    ----------
    scenario : Scenario
    out_dir : str or path
        Folder (created if needed). The Markdown's figures go to
        ``out_dir/report_figures/*.png``.
    design : Design, optional
        The design of ``scenario`` if already computed.
    trajectory : Trajectory, optional
        A simulation of ``scenario`` (:func:`tetherdeploy.simulation.simulate`): adds its
        summary and the spin-ripple and trajectory figures.
    executor : Executor, optional
        For the region map and margin scans; default serial.
    title : str, optional
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` of the steps of
        stage ``"report"`` (the data's :data:`DATA_STEPS`, the figures, the files), the
        first at once; True: the command line's :class:`~tetherdeploy.progress.ProgressReporter`.
        Default none.
    compare : bool
        Add the section "Against simpler reel programs": every law the elastic model
        can fly, flown on ``scenario`` (:func:`tetherdeploy.comparison.compare_laws`;
        a few seconds on the paper's baseline, so not by default).

    Returns
    -------
    Path
        The HTML page.

    Raises
    ------
    SingularLawError
        When the law of ``scenario`` is singular.
    """
    progress = progress_callback(progress)
    data = report_data(scenario, design, trajectory, executor=executor, title=title,
                       progress=progress, _steps=DATA_STEPS + 2)
    if compare not in (True, False):
        from tetherdeploy.errors import ScenarioError

        raise ScenarioError(f"compare = {compare!r} is not allowed: expected True or False")
    if compare:
        from tetherdeploy.comparison import compare_laws

        data = dataclasses.replace(data, comparison=compare_laws(scenario))
    bar = ProgressStage(progress, "report", DATA_STEPS + 2, "step", initial=DATA_STEPS)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = render_figures(data)
    bar.advance()
    page = out / "report.html"
    from tetherdeploy.output_files import make_folder, write_bytes, write_text

    fig_dir = make_folder(out / "report_figures")  # a link planted there is replaced
    for f in figs:  # the figures first: the page never points at a missing one
        write_bytes(fig_dir / f"{f.name}.png", f.png)
    write_text(page, render_html(data, figs))
    write_text(out / "report.md", render_markdown(data, figs, fig_dir.name))
    bar.advance()
    return page
