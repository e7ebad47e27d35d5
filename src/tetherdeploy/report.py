"""A design report: one self-contained HTML page and the same in Markdown.

The page holds the scenario, the summary table, the feasibility in words, the
permissible ranges of ``turns`` and ``duration`` around the design, and the figures
(embedded as base64 PNG, so the page is one file that opens anywhere); the Markdown
links the same figures, written beside it.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
from dataclasses import dataclass
from pathlib import Path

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
class _Figure:
    name: str
    caption: str
    png: bytes


def _png(fig) -> bytes:
    from tetherdeploy.plotting import plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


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


def _figures(d: Design, ranges: dict, trajectory, executor) -> list[_Figure]:
    from tetherdeploy.plotting import _caption, plot_law
    from tetherdeploy.plotting.region import plot_margins_1d, plot_region
    from tetherdeploy.region import margins, region_map

    s = d.scenario
    cap = _caption(s)
    figs = [_Figure("law", "The feedforward law: length, length rate, spin rate and tension "
                    "against time (dashed: the unstretched length the reel pays out).",
                    _png(plot_law(d)))]
    for key, r in ranges.items():
        ds = margins(s, {key: r.values}, executor=executor)
        figs.append(_Figure(
            f"margins_{key.split('.')[-1]}",
            f"Margin of every constraint along {key} (shaded: feasible); dashed: this design.",
            _png(plot_margins_1d(ds, key, mark=s.get(key), caption=cap))))
    (kx, (ax0, ax1)), (ky, (ay0, ay1)) = list(RANGE_KEYS.items())[:2]
    vx, vy = s.get(kx), s.get(ky)
    reg = region_map(s, (kx, np.linspace(ax0 * vx, ax1 * vx, 31)),
                     (ky, np.linspace(ay0 * vy, ay1 * vy, 21)), executor=executor,
                     progress=False)
    figs.append(_Figure("region", f"Permissible region over {kx} and {ky}: binding "
                        "constraint and overall margin; the star is this design.",
                        _png(plot_region(reg, mark=(vx, vy), caption=cap))))
    if trajectory is not None:
        from tetherdeploy import plotting_dynamics as pdyn

        figs.append(_Figure("spin_ripple", "Simulated spin rate after deployment (the "
                            "gravity-gradient ripple at twice the spin).",
                            _png(pdyn.plot_spin_ripple(trajectory))))
        figs.append(_Figure("trajectory_3d", "Simulated path of the upper end body.",
                            _png(pdyn.plot_trajectory_3d(trajectory))))
    return figs


def _summary_rows(d: Design) -> list[tuple[str, str, str, str]]:
    return [(LABELS[k], k, f"{d.scalars[k]:.6g}", SUMMARY_UNITS[k]) for k in SUMMARY_UNITS]


def _scenario_rows(s: Scenario) -> list[tuple[str, str, str]]:
    return [(k, f"{v:g}" if isinstance(v, float) else str(v), key_unit(k))
            for k, v in s.flat().items()]


def _trajectory_rows(trajectory) -> list[tuple[str, str]]:
    if trajectory is None or not hasattr(trajectory, "summary"):
        return []
    rows = []
    for k, v in trajectory.summary().items():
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


def _html(d: Design, words: str, ranges: list[str], figs: list[_Figure], trajectory,
          title: str) -> str:
    e = html.escape
    s = d.scenario
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{e(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{e(title)}</h1>",
             f"<p>Written by tetherdeploy on {_dt.date.today().isoformat()}.</p>",
             "<h2 id='scenario'>Scenario</h2><table><tr><th>key</th><th>value</th>"
             "<th>unit</th></tr>"]
    parts += [f"<tr><td><code>{e(k)}</code></td><td class='num'>{e(v)}</td><td>{e(u)}</td>"
              f"</tr>" for k, v, u in _scenario_rows(s)]
    parts.append("</table><details><summary>scenario TOML</summary><pre>"
                 f"{e(s.to_toml())}</pre></details>")
    parts.append("<h2 id='summary'>Summary</h2><table><tr><th>quantity</th><th>key</th>"
                 "<th>value</th><th>unit</th></tr>")
    parts += [f"<tr><td>{e(a)}</td><td><code>{e(k)}</code></td><td class='num'>{e(v)}</td>"
              f"<td>{e(u)}</td></tr>" for a, k, v, u in _summary_rows(d)]
    parts.append("</table>")
    cls = "ok" if d.feasible else "bad"
    parts.append(f"<h2 id='feasibility'>Feasibility</h2><p class='{cls}'>{e(words)}</p>")
    parts.append("<h2 id='ranges'>Permissible ranges</h2><ul>")
    parts += [f"<li>{e(line)}</li>" for line in ranges]
    parts.append("</ul>")
    traj_rows = _trajectory_rows(trajectory)
    if traj_rows:
        parts.append("<h2 id='simulation'>Simulation</h2><table><tr><th>key</th>"
                     "<th>value</th></tr>")
        parts += [f"<tr><td><code>{e(k)}</code></td><td class='num'>{e(v)}</td></tr>"
                  for k, v in traj_rows]
        parts.append("</table>")
    parts.append("<h2 id='figures'>Figures</h2>")
    for f in figs:
        data = base64.b64encode(f.png).decode("ascii")
        parts.append(f"<figure><img alt='{e(f.name)}' src='data:image/png;base64,{data}'>"
                     f"<figcaption>{e(f.caption)}</figcaption></figure>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def _markdown(d: Design, words: str, ranges: list[str], figs: list[_Figure], trajectory,
              title: str, fig_dir: str) -> str:
    s = d.scenario
    lines = [f"# {title}", "", "## Scenario", "", "| key | value | unit |",
             "| --- | ---: | --- |"]
    lines += [f"| `{k}` | {v} | {u} |" for k, v, u in _scenario_rows(s)]
    lines += ["", "## Summary", "", "| quantity | key | value | unit |",
              "| --- | --- | ---: | --- |"]
    lines += [f"| {a} | `{k}` | {v} | {u} |" for a, k, v, u in _summary_rows(d)]
    lines += ["", "## Feasibility", "", words, "", "## Permissible ranges", ""]
    lines += [f"- {line}" for line in ranges]
    traj_rows = _trajectory_rows(trajectory)
    if traj_rows:
        lines += ["", "## Simulation", "", "| key | value |", "| --- | ---: |"]
        lines += [f"| `{k}` | {v} |" for k, v in traj_rows]
    lines += ["", "## Figures", ""]
    for f in figs:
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
    from tqdm.auto import tqdm

    from tetherdeploy.core.feasibility import CONSTRAINTS
    from tetherdeploy.feedforward import design_batch

    d = design if design is not None else _design(scenario)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=3, desc="report", unit="step", delay=1.0, disable=not progress)
    batch = design_batch([scenario], samples=len(d.t))
    words = feasibility_words(d, float(batch["margin"][0]), CONSTRAINTS[batch["binding"][0]])
    ranges = _ranges(scenario)
    bar.update()
    figs = _figures(d, ranges, trajectory, executor)
    bar.update()
    dep = scenario.deployment
    title = title or (f"Deployment report: {dep.turns:g} turns in {dep.duration:g} s, "
                      f"L0 = {dep.initial_length:g} m")
    range_lines = _ranges_words(ranges, scenario)
    page = out / "report.html"
    page.write_text(_html(d, words, range_lines, figs, trajectory, title), encoding="utf-8")
    fig_dir = out / "report_figures"
    fig_dir.mkdir(exist_ok=True)
    for f in figs:
        (fig_dir / f"{f.name}.png").write_bytes(f.png)
    (out / "report.md").write_text(
        _markdown(d, words, range_lines, figs, trajectory, title, fig_dir.name),
        encoding="utf-8")
    bar.update()
    bar.close()
    return page
