"""A design report: one self-contained HTML page and the same in Markdown.

The page holds the scenario, the summary table, the feasibility in words, the
permissible ranges of ``turns`` and ``duration`` around the design, and the figures
(embedded as base64 PNG, so the page is one file that opens anywhere); the Markdown
links the same figures, written beside it.

Two stages: :func:`report_data` computes everything the report says into a frozen
:class:`ReportData` (the design summary, the feasibility, the permissible ranges, the
region map and margin scans, the simulation summary); :func:`render_figures`,
:func:`render_html` and :func:`render_markdown` turn it into figures and pages and
compute nothing. :func:`write_report` does both.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.feedforward import SUMMARY_LABELS, SUMMARY_UNITS, Design
from tetherdeploy.feedforward import design as _design
from tetherdeploy.scenario import Scenario, key_unit

#: Section titles, in page order (the tests check that every one is present).
SECTIONS = ("Scenario", "Summary", "Feasibility", "Permissible ranges", "Figures")

#: Readable names of the summary keys.
LABELS = SUMMARY_LABELS

#: Parameters whose permissible range the report gives, with the scan window as
#: factors of the design's value.
RANGE_KEYS = {"deployment.turns": (0.5, 1.5), "deployment.duration": (0.5, 1.5)}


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
class ReportData:
    """Everything a report says, computed (:func:`report_data`); rendering only formats it.

    Attributes
    ----------
    scenario : Scenario
    title : str
    date : str
        ISO date of the computation.
    summary : dict of str to float
        The design's ``design --json`` scalars, keys and units of
        :data:`~tetherdeploy.feedforward.SUMMARY_UNITS`.
    feasible : bool
    violations : tuple of str
        One sentence per violated limit.
    margin : float
        The overall feasibility margin (>= 0 feasible, dimensionless).
    binding : str
        The constraint with the smallest margin.
    feasibility : str
        The feasibility in words.
    ranges : dict of str to RangeResult
        The permissible range of each key of :data:`RANGE_KEYS` around the design.
    simulation : dict or None
        The simulation's summary (``simulate --json``), when the report has one.
    figures : ReportFigureData
    """

    scenario: Scenario
    title: str
    date: str
    summary: dict
    feasible: bool
    violations: tuple
    margin: float
    binding: str
    feasibility: str
    ranges: dict
    simulation: dict | None
    figures: ReportFigureData


@dataclass(frozen=True)
class ReportFigure:
    """A rendered figure: file stem, caption and PNG bytes."""

    name: str
    caption: str
    png: bytes


def _ranges(scenario: Scenario) -> dict:
    """Return the permissible interval(s) of each key of :data:`RANGE_KEYS` around it."""
    from tetherdeploy.permissible import permissible_ranges

    out = {}
    for key, (lo, hi) in RANGE_KEYS.items():
        v = scenario.get(key)
        out[key] = permissible_ranges(scenario, key, lo * v, hi * v, grid=101)
    return out


def feasibility_words(d: Design, margin: float | None = None, binding: str = "") -> str:
    """Return the feasibility of ``d`` as sentences."""
    if d.feasible:
        text = ("Feasible: the reel only pays out cable, the cable stays taut and within "
                "its limits over the whole deployment.")
        if binding and margin is not None and np.isfinite(margin):
            text += (f" The closest limit is {binding.replace('_', ' ')}, with a margin of "
                     f"{margin:.3g} (dimensionless; 0 is the limit).")
        return text
    return "Infeasible: " + " ".join(v[0].upper() + v[1:] + "." for v in d.violations)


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
    progress: bool = False,
) -> ReportData:
    """Compute everything the report of one design says.

    Parameters are those of :func:`write_report` (without ``out_dir``).

    Returns
    -------
    ReportData

    Raises
    ------
    SingularLawError
        When the law of ``scenario`` is singular.
    """
    from tqdm.auto import tqdm

    from tetherdeploy.core.feasibility import CONSTRAINTS
    from tetherdeploy.feedforward import design_batch
    from tetherdeploy.region import margins, region_map

    d = design if design is not None else _design(scenario)
    s = d.scenario
    with tqdm(total=3, desc="report", unit="step", delay=1.0, disable=not progress) as bar:
        batch = design_batch([scenario], samples=len(d.t))
        margin, binding = float(batch["margin"][0]), CONSTRAINTS[batch["binding"][0]]
        ranges = _ranges(scenario)
        bar.update()
        scans = {key: margins(s, {key: r.values}, executor=executor)
                 for key, r in ranges.items()}
        (kx, (ax0, ax1)), (ky, (ay0, ay1)) = list(RANGE_KEYS.items())[:2]
        vx, vy = s.get(kx), s.get(ky)
        region = region_map(s, (kx, np.linspace(ax0 * vx, ax1 * vx, 31)),
                            (ky, np.linspace(ay0 * vy, ay1 * vy, 21)), executor=executor,
                            progress=False)
        bar.update()
        simulation = trajectory.summary() if trajectory is not None else None
        bar.update()
    dep = scenario.deployment
    title = title or (f"Deployment report: {dep.turns:g} turns in {dep.duration:g} s, "
                      f"L0 = {dep.initial_length:g} m")
    return ReportData(
        scenario=scenario, title=title, date=_dt.date.today().isoformat(),
        summary={k: float(d.scalars[k]) for k in SUMMARY_UNITS},
        feasible=bool(d.feasible), violations=tuple(d.violations), margin=margin,
        binding=binding, feasibility=feasibility_words(d, margin, binding), ranges=ranges,
        simulation=simulation,
        figures=ReportFigureData(design=d, margins=scans, region=region, mark=(vx, vy),
                                 trajectory=trajectory))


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
            f"Margin of every constraint along {key} (shaded: feasible); dashed: this design.",
            png_bytes(plot_margins_1d(ds, key, mark=s.get(key), caption=cap))))
    kx, ky = f.region.attrs["x"], f.region.attrs["y"]
    figs.append(ReportFigure(
        "region", f"Permissible region over {kx} and {ky}: binding constraint and overall "
        "margin; the star is this design.",
        png_bytes(plot_region(f.region, mark=f.mark, caption=cap))))
    if f.trajectory is not None:
        figs.append(ReportFigure(
            "spin_ripple", "Simulated spin rate after deployment (the gravity-gradient "
            "ripple at twice the spin).",
            png_bytes(plot_spin_ripple(f.trajectory, summary=data.simulation))))
        figs.append(ReportFigure("trajectory_3d", "Simulated path of the upper end body.",
                                 png_bytes(plot_trajectory_3d(f.trajectory))))
    return figs


def _summary_rows(data: ReportData) -> list[tuple[str, str, str, str]]:
    return [(LABELS[k], k, f"{data.summary[k]:.6g}", SUMMARY_UNITS[k]) for k in SUMMARY_UNITS]


def _scenario_rows(s: Scenario) -> list[tuple[str, str, str]]:
    return [(k, f"{v:g}" if isinstance(v, float) else str(v), key_unit(k))
            for k, v in s.flat().items()]


def _simulation_rows(data: ReportData) -> list[tuple[str, str]]:
    rows = []
    for k, v in (data.simulation or {}).items():
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            continue
        rows.append((k, f"{v:.6g}" if isinstance(v, float) else str(v)))
    return rows


_CSS = """
body{font-family:system-ui,sans-serif;max-width:960px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.ok{color:#1a7f37;font-weight:600}.bad{color:#b42318;font-weight:600}
figure{margin:1.2em 0}figure img{max-width:100%}figcaption{font-size:.9em;color:#555}
"""


def render_html(data: ReportData, figures: list[ReportFigure]) -> str:
    """Return the self-contained HTML page of ``data`` (figures embedded as base64 PNG)."""
    e = html.escape
    s = data.scenario
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{e(data.title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{e(data.title)}</h1>",
             f"<p>Written by tetherdeploy on {e(data.date)}.</p>",
             "<h2 id='scenario'>Scenario</h2><table><tr><th>key</th><th>value</th>"
             "<th>unit</th></tr>"]
    parts += [f"<tr><td><code>{e(k)}</code></td><td class='num'>{e(v)}</td><td>{e(u)}</td>"
              f"</tr>" for k, v, u in _scenario_rows(s)]
    parts.append("</table><details><summary>scenario TOML</summary><pre>"
                 f"{e(s.to_toml())}</pre></details>")
    parts.append("<h2 id='summary'>Summary</h2><table><tr><th>quantity</th><th>key</th>"
                 "<th>value</th><th>unit</th></tr>")
    parts += [f"<tr><td>{e(a)}</td><td><code>{e(k)}</code></td><td class='num'>{e(v)}</td>"
              f"<td>{e(u)}</td></tr>" for a, k, v, u in _summary_rows(data)]
    parts.append("</table>")
    cls = "ok" if data.feasible else "bad"
    parts.append(f"<h2 id='feasibility'>Feasibility</h2><p class='{cls}'>"
                 f"{e(data.feasibility)}</p>")
    parts.append("<h2 id='ranges'>Permissible ranges</h2><ul>")
    parts += [f"<li>{e(line)}</li>" for line in _ranges_words(data.ranges, s)]
    parts.append("</ul>")
    sim_rows = _simulation_rows(data)
    if sim_rows:
        parts.append("<h2 id='simulation'>Simulation</h2><table><tr><th>key</th>"
                     "<th>value</th></tr>")
        parts += [f"<tr><td><code>{e(k)}</code></td><td class='num'>{e(v)}</td></tr>"
                  for k, v in sim_rows]
        parts.append("</table>")
    parts.append("<h2 id='figures'>Figures</h2>")
    for f in figures:
        png = base64.b64encode(f.png).decode("ascii")
        parts.append(f"<figure><img alt='{e(f.name)}' src='data:image/png;base64,{png}'>"
                     f"<figcaption>{e(f.caption)}</figcaption></figure>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def render_markdown(data: ReportData, figures: list[ReportFigure], fig_dir: str) -> str:
    """Return the Markdown report of ``data``, linking the figures as ``fig_dir/NAME.png``."""
    s = data.scenario
    lines = [f"# {data.title}", "", "## Scenario", "", "| key | value | unit |",
             "| --- | ---: | --- |"]
    lines += [f"| `{k}` | {v} | {u} |" for k, v, u in _scenario_rows(s)]
    lines += ["", "## Summary", "", "| quantity | key | value | unit |",
              "| --- | --- | ---: | --- |"]
    lines += [f"| {a} | `{k}` | {v} | {u} |" for a, k, v, u in _summary_rows(data)]
    lines += ["", "## Feasibility", "", data.feasibility, "", "## Permissible ranges", ""]
    lines += [f"- {line}" for line in _ranges_words(data.ranges, s)]
    sim_rows = _simulation_rows(data)
    if sim_rows:
        lines += ["", "## Simulation", "", "| key | value |", "| --- | ---: |"]
        lines += [f"| `{k}` | {v} |" for k, v in sim_rows]
    lines += ["", "## Figures", ""]
    for f in figures:
        lines += [f"![{f.name}]({fig_dir}/{f.name}.png)", "", f"*{f.caption}*", ""]
    return "\n".join(lines)


def write_report(
    scenario: Scenario,
    out_dir: str | Path,
    design: Design | None = None,
    trajectory=None,
    *,
    executor=None,
    title: str | None = None,
    progress: bool = False,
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
    progress : bool
        Show a progress bar on stderr (for runs over a second).

    Returns
    -------
    Path
        The HTML page.

    Raises
    ------
    SingularLawError
        When the law of ``scenario`` is singular.
    """
    data = report_data(scenario, design, trajectory, executor=executor, title=title,
                       progress=progress)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = render_figures(data)
    page = out / "report.html"
    page.write_text(render_html(data, figs), encoding="utf-8")
    fig_dir = out / "report_figures"
    fig_dir.mkdir(exist_ok=True)
    for f in figs:
        (fig_dir / f"{f.name}.png").write_bytes(f.png)
    (out / "report.md").write_text(render_markdown(data, figs, fig_dir.name),
                                   encoding="utf-8")
    return page
