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
    assert "Feasible:" in text and "final_length" in text and "15.4842" in text
    assert "deployment.turns (now 70)" in text and "55.08 to 73.62" in text
    assert "deployment.duration (now 50 s)" in text
    assert not re.search(r"""src=['"](?!data:)""", text)


def test_markdown_and_its_figures(report):
    md = (report.parent / "report.md").read_text(encoding="utf-8")
    for s in SECTIONS:
        assert f"## {s}" in md
    for name in re.findall(r"\]\((report_figures/[^)]+)\)", md):
        assert (report.parent / name).stat().st_size > 5_000


def test_infeasible_design_in_words(tmp_path):
    page = write_report(BASE.with_overrides({"deployment.turns": 85}), tmp_path)
    text = page.read_text(encoding="utf-8")
    assert "Infeasible:" in text and "retrieve" in text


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
