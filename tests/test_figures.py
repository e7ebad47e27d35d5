"""The paper's figures: every figure function runs headless and writes a non-empty file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tetherdeploy import Scenario, design
from tetherdeploy import paper_figures as pf
from tetherdeploy.plotting import paper as draw

BASE = Scenario.default()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    from tetherdeploy.plotting import plt

    plt.close("all")


@pytest.fixture(scope="module")
def turns():
    return pf.turns_study(BASE, np.linspace(45, 90, 6), time_samples=51)


@pytest.fixture(scope="module")
def r0():
    return pf.r0_study(BASE, [2.0, 2.5, 2.9], time_samples=51)


def _written(fig, path):
    fig.savefig(path)
    assert path.stat().st_size > 5_000
    return path


def test_headless_backend():
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"


@pytest.mark.parametrize("number", sorted(pf.TURNS_FIGURES))
def test_turns_figures(turns, tmp_path, number):
    program, label = pf.TURNS_FIGURES[number]
    fig = draw.plot_turns_surface(turns, program, label=label, number=number)
    assert fig.axes[0].get_zlabel() == label and "[" in label
    _written(fig, tmp_path / "s.png")
    fig = draw.plot_turns_map(turns, program, band=[(55.08, 73.62)], paper_band=(60, 80),
                             number=number)
    assert "scenario:" in fig._suptitle.get_text() and f"Fig. {number}" in fig._suptitle.get_text()
    _written(fig, tmp_path / "m.pdf")


@pytest.mark.parametrize("program", ["length", "length_rate"])
def test_r0_figures(r0, tmp_path, program):
    _written(draw.plot_r0_programs(r0, program, number=9), tmp_path / "l.png")
    _written(draw.plot_r0_surface(r0, program, number=10), tmp_path / "s.png")
    assert np.allclose(r0["deployment.initial_length"].values, 2 * r0["r0"].values)


def test_gravity_torque_figure(tmp_path):
    fig = draw.plot_gravity_torque(pf.gravity_torque(design(BASE, samples=4001)))
    assert fig.axes[0].get_ylabel() == "gravitational torque M [N m]"
    _written(fig, tmp_path / "g.png")


def test_write_figures_small_grid(tmp_path):
    res = pf.write_figures(tmp_path, BASE, formats=("png",), turns=np.linspace(50, 80, 4),
                           r0=[2.0, 2.9], progress=False)
    stems = {p.stem for p in res.paths}
    for number, (program, _) in pf.TURNS_FIGURES.items():
        assert f"fig{number:02d}_{program}_surface" in stems
        assert f"fig{number:02d}_{program}_map" in stems
    assert {"fig09_r0_length", "fig10_r0_length_rate", "fig11_gravity_torque"} <= stems
    for p in res.paths:
        assert p.stat().st_size > 0
    c = json.loads((tmp_path / "comparison.json").read_text())
    # Fig. 9: the final lengths the paper prints, to its two decimals
    assert np.allclose(c["r0_final_lengths_m"]["this_project"], [15.48, 22.45], atol=0.005)
    assert abs(c["initial_length_for_16_m"]["this_project_m"] - 4.1333) < 1e-3
    assert (tmp_path / "comparison.md").read_text().startswith("| quantity |")
    if 12 in res.missing:  # without the simulation, the reason is given
        assert res.missing[12]
    else:
        assert "fig12_spin_ripple" in stems and "fig13_trajectory_3d" in stems


@pytest.mark.slow
def test_figures_command_writes_png_and_pdf(tmp_path, capsys):
    from tetherdeploy.cli import main

    assert main(["figures", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "(55.08, 73.62)" in out and "15.48 -> 22.45 m" in out
    for number in range(2, 12):
        assert list(tmp_path.glob(f"fig{number:02d}_*.png"))
        assert list(tmp_path.glob(f"fig{number:02d}_*.pdf"))
