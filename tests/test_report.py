"""The design report: one self-contained HTML page and Markdown, every section named."""

from __future__ import annotations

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
    return write_report(BASE, out)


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
    # labels and units, never raw keys or the integrator's message
    for raw in ("final_length_mean", "spin_rate_ripple", "nfev", "t_eval", "flown_model"):
        assert raw not in sim, raw
    assert "[reel] (used by the simulation, all at their defaults)" in text
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "| final length (mean after deployment) | 15.4842 m |" in md
