"""The design report: one self-contained HTML page and Markdown, every section named."""

from __future__ import annotations

import math
import re
from html.parser import HTMLParser

import pytest

from tetherdeploy import Scenario
from tetherdeploy.report import SECTIONS, write_report

BASE = Scenario.default()


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.h2, self.srcs, self._in_h2 = [], [], False

    def handle_starttag(self, tag, attrs):
        self._in_h2 = tag == "h2"
        if tag == "img":
            self.srcs.append(dict(attrs)["src"])

    def handle_data(self, data):
        if self._in_h2:
            self.h2.append(data.strip())
            self._in_h2 = False


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    # the comparison costs about a second, and the brake's fit (cached) some 10 s
    return write_report(BASE, out, compare=True)


def test_page_opens_and_names_every_section(report):
    page = _Page()
    page.feed(report.read_text(encoding="utf-8"))
    assert page.h2[: len(SECTIONS)] == list(SECTIONS)
    assert len(page.srcs) >= 4
    assert all(s.startswith("data:image/png;base64,") for s in page.srcs)  # self-contained


def test_page_content(report):
    text = report.read_text(encoding="utf-8")
    assert "FEASIBLE" in text and "final_length" in text and "15.4842" in text
    assert "deployment.turns (now 70)" in text and "55.08 to 73.62" in text
    assert "deployment.duration (now 50 s)" in text
    assert not re.search(r"""src=['"](?!data:)""", text)


def _text(html_page: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", html_page))


def test_page_opens_with_the_verdict_and_key_numbers(report):
    import tetherdeploy

    text = _text(report.read_text(encoding="utf-8"))
    verdict = text[: text.index("Figures")]
    assert f"tetherdeploy {tetherdeploy.__version__}" in verdict
    for words in ("FEASIBLE", "final length L_F (designed) 15.4842 m",
                  "final spin rate wF (designed) 1 rad/s", "peak tension 4500.65 N",
                  "peak reel speed 0.811464 m/s",
                  "deployment.turns = 73.62 (retrieval), 3.62 turns away",
                  "deployment.duration = 47.54 s (retrieval), 2.46 s away"):
        assert words in verdict, words
    assert "closest limit" not in text and "margin of 0.0172" not in text
    # the limits in their own units
    assert "77.588 N" in text[text.index("Limits and margins"):]
    # each limit with its slack in its own unit and its relative slack, the strain in %
    for words in ("minimum tension 77.588 N 0 N 77.59 N 100 % at t = 50.00 s "
                  "(limits.min_tension)",
                  "peak tension 4500.65 N no limit",
                  "largest strain T/EF 1.731 % 5 % 3.269 % 65.4 %",
                  "cable the reel must retrieve 0 m 0.001 m 0.001 m 100 %",
                  "tightest limit (smallest relative slack) cable strain T/EF: 1.731 % "
                  "against the limit 5 %, slack 3.269 % (relative slack 65.4 %)",
                  "The tightest limit is the cable strain T/EF: 1.731 % against the limit 5 %"):
        assert words in verdict, words
    assert "(limits.max_strain = 0.05)" not in verdict  # no second unit on the strain row
    limits = text[text.index("Limits and margins"):text.index("Permissible ranges")]
    assert "cable strain T/EF (tightest) 1.731 % 5 % 3.269 % 65.4 %" in limits
    design_numbers = text[text.index("Design numbers"):text.index("Limits and margins")]
    assert "maximum strain T/EF 1.731 % max_strain" in design_numbers


def test_scenario_shows_only_the_sections_in_force(tmp_path):
    page = write_report(BASE.with_overrides({"uncertainty.roll": "normal(0.01)"}), tmp_path)
    text = _text(page.read_text(encoding="utf-8"))
    scen = text[text.index("Scenario"):text.index("Design numbers")]
    assert "[uncertainty] (changed from the defaults)" in scen and "[limits]" in scen
    assert "[reel]" not in scen.split("Not shown")[0]  # no simulation: not in force
    assert "Not shown" in scen and "[reel]" in scen.split("Not shown")[1]
    html_page = page.read_text(encoding="utf-8")
    assert "<tr class='changed'><td><code>uncertainty.roll</code>" in html_page


def test_markdown_and_its_figures(report):
    md = (report.parent / "report.md").read_text(encoding="utf-8")
    for s in SECTIONS:
        assert f"## {s}" in md
    for name in re.findall(r"\]\((report_figures/[^)]+)\)", md):
        assert (report.parent / name).stat().st_size > 5_000


def test_the_comparison_of_laws_is_its_last_section(report):
    from tetherdeploy.report import COMPARISON_HEADING

    page = _Page()
    page.feed(report.read_text(encoding="utf-8"))
    assert page.h2[-1] == COMPARISON_HEADING == "Against simpler reel programs"
    md = (report.parent / "report.md").read_text(encoding="utf-8")
    section = md.split(f"## {COMPARISON_HEADING}")[1]
    rows = [r for r in section.splitlines() if r.startswith("| ") and "---" not in r][1:]
    assert [r.split(" | ")[0].strip("| ") for r in rows] == [  # every law (issue 18)
        "paper", "smoothstep", "exponential", "constant_speed", "friction", "tension"]
    angle = [abs(float(r.split(" | ")[1])) for r in rows]  # from the vertical at T_F
    assert angle[0] < 0.01 and min(angle[1:]) > 0.1  # only the paper's law ends aligned
    assert (report.parent / "report_figures" / "laws.png").stat().st_size > 5_000


def test_infeasible_design_in_words(tmp_path):
    page = write_report(BASE.with_overrides({"deployment.turns": 85}), tmp_path)
    text = page.read_text(encoding="utf-8")
    assert "INFEASIBLE" in text and "retrieve" in text
    words = "The nearest permissible edges are deployment.turns = 73.62 (retrieval), 11.4 turns"
    assert words in _text(text)


@pytest.mark.slow
def test_report_command(tmp_path, capsys):
    from tetherdeploy.cli import main

    assert main(["report", "--out", str(tmp_path), "--set", "deployment.turns=72",
                 "--quiet"]) == 0
    assert (tmp_path / "report.html").exists() and (tmp_path / "report.md").exists()
    capsys.readouterr()
    assert main(["report", "--out", str(tmp_path), "--set", "deployment.turns=10"]) == 2
    err = capsys.readouterr().err
    assert "singular" in err and len(err.strip().splitlines()) == 1


def test_report_with_a_simulation(tmp_path):
    from tetherdeploy import simulate

    traj = simulate(BASE, model="rigid")
    page = write_report(BASE, tmp_path, trajectory=traj)
    parsed = _Page()
    parsed.feed(page.read_text(encoding="utf-8"))
    assert "Simulation" in parsed.h2 and len(parsed.srcs) >= 6
    assert (tmp_path / "report_figures" / "trajectory_3d.png").exists()
    text = _text(page.read_text(encoding="utf-8"))
    sim = text[text.index("Simulated with the rigid model"):]
    assert "final length (mean after deployment) 15.4842 m" in sim
    assert "first slack at never" in sim and "The flight follows the design" in sim
    assert "alignment error at T_F (open loop): angle of the tether from the local " in sim
    # labels and units, never raw keys or the integrator's message
    for raw in ("final_length_mean", "spin_rate_ripple", "nfev", "t_eval", "flown_model"):
        assert raw not in sim, raw
    assert "[reel] (used by the simulation, all at their defaults)" in text
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "| final length (mean after deployment) | 15.4842 m |" in md


# The limits with their slack, and the tightest of them named


@pytest.fixture(scope="module")
def peak():
    from tetherdeploy import design

    return float(design(BASE).scalars["max_tension"])


@pytest.fixture(scope="module")
def tension_bound(peak):
    """The baseline with limits.max_tension 1 % above its peak tension."""
    return BASE.with_overrides({"limits.max_tension": round(1.01 * peak, 1)})


def test_slack_in_its_own_unit_and_relative(tension_bound, peak):
    from tetherdeploy import design
    from tetherdeploy.report import limit_rows, relative_slack

    rows = {r.constraint: r for r in limit_rows(design(tension_bound))}
    r = rows["max_tension"]
    limit = tension_bound.limits.max_tension
    assert r.unit == "N" and r.limit == limit and r.value == pytest.approx(peak, rel=1e-12)
    assert r.slack == pytest.approx(limit - peak, rel=1e-9)
    assert r.relative == pytest.approx((limit - peak) / limit, rel=1e-9)
    assert r.limit_text() == f"{limit:.6g} N" and r.slack_text().endswith(" N")
    # the strain in one unit, per cent: value, limit and slack
    e = rows["max_strain"]
    assert e.value_text().endswith(" %") and e.limit_text() == "5 %"
    assert e.slack_text().endswith(" %")
    assert float(e.slack_text()[:-2]) == pytest.approx(100 * e.slack, rel=1e-3)
    # a lower limit of 0 is 100 % away; no limit is no relative slack
    assert rows["min_tension"].relative == 1.0
    assert relative_slack(1.0, math.inf, math.inf) == math.inf
    assert relative_slack(0.0, 0.0, 0.0) == 0.0
    assert relative_slack(600.0, 500.0, -100.0) == pytest.approx(-1 / 6)  # violated


def test_tightest_limit_is_the_smallest_relative_slack(tension_bound):
    from tetherdeploy import design
    from tetherdeploy.report import feasibility_words, limit_rows, tightest_limit

    # tension 1 % below its limit binds, though its normalised margin is not the smallest
    d = design(tension_bound)
    rows = limit_rows(d)
    tight = tightest_limit(rows)
    assert tight.constraint == "max_tension"
    assert tight.relative == min(r.relative for r in rows if math.isfinite(r.limit))
    words = feasibility_words(d, (), tight)
    assert "The tightest limit is the maximum tension: 4500.65 N against the limit" in words
    # without a tension limit the strain, 1.73 % of 5 %, is the tightest
    assert tightest_limit(limit_rows(design(BASE))).constraint == "max_strain"
    # a violated limit is tighter than any that holds
    d = design(tension_bound.with_overrides({"limits.max_reel_speed": 0.5}))
    assert tightest_limit(limit_rows(d)).constraint == "reel_speed"


@pytest.mark.slow
def test_report_names_the_tightest_limit_and_the_slacks(tension_bound, peak, tmp_path):
    page = write_report(tension_bound, tmp_path)
    text = _text(page.read_text(encoding="utf-8"))
    verdict = text[: text.index("Figures")]
    limit = tension_bound.limits.max_tension
    slack = f"{limit - peak:.4g} N"
    assert f"peak tension 4500.65 N {limit:.6g} N {slack}" in verdict  # limit, slack
    assert "tightest limit (smallest relative slack) maximum tension: 4500.65 N" in verdict
    assert "The tightest limit is the maximum tension" in verdict
    assert "largest strain T/EF 1.731 % 5 % 3.269 %" in verdict  # one unit
    limits = text[text.index("Limits and margins"):text.index("Permissible ranges")]
    assert f"maximum tension (tightest) 4500.65 N {limit:.6g} N {slack}" in limits
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert f"| peak tension | 4500.65 N | {limit:.6g} N | {slack} |" in md
    assert "| maximum tension (tightest) |" in md


def test_alignment_error_is_the_line_from_the_vertical():
    from tetherdeploy.run_metrics import alignment_error

    # 2 pi n rounds to a few 1e-14 rad at n ~ 70: far inside 1e-12
    assert alignment_error(1e-3, 70) == pytest.approx(1e-3, abs=1e-12)
    assert alignment_error(-1e-3, 70.5) == pytest.approx(-1e-3, abs=1e-12)  # other body up
    assert alignment_error(math.pi - 1e-3, 3) == pytest.approx(-1e-3, abs=1e-12)  # a line
    assert math.isnan(alignment_error(math.nan, 70))


def test_simulation_rows_add_deflection_and_alignment():
    from tetherdeploy.report import _simulation_rows

    summary = {"pitch_error_at_end": 2e-3, "max_roll": 0.0, "mode": "open",
               "max_transverse_deflection": 0.0123}
    rows = {q.label: q for q in _simulation_rows(summary, BASE)}
    q = rows["largest transverse deflection of the cable (bead chain)"]
    assert q.text() == "0.0123 m"
    q, = [q for label, q in rows.items() if label.startswith("alignment error at T_F")]
    assert "open loop" in q.label and "local vertical" in q.label and q.unit == "rad"
    assert q.value == pytest.approx(2e-3, abs=1e-12)
    # a run without the bead chain has no deflection row
    rows = _simulation_rows({"pitch_error_at_end": 0.0, "mode": "closed"}, BASE)
    assert [q.label for q in rows][-1].startswith("alignment error at T_F (closed loop)")
    assert not any("deflection" in q.label for q in rows)
