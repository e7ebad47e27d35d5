"""optimize / pareto / best_designs: global optima against brute force, input checks, CLI."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from tetherdeploy import Scenario, design, design_batch, optimize, pareto
from tetherdeploy.cli import main
from tetherdeploy.errors import ScenarioError, SingularLawError, TargetOutOfReachError
from tetherdeploy.inverse_design import EDGE_STEPS, LINE_POINTS, REFUSE_MARGIN, target_reach
from tetherdeploy.optimization import best_designs

BASE = Scenario.default()


# --- brute force ------------------------------------------------------------------
def _values(s, keys, X, objective, sign):
    """Return sign * objective at the rows of X, +inf where the design is infeasible."""
    sc = [s.with_overrides(dict(zip(keys, map(float, x), strict=True))) for x in X]
    out = design_batch(sc, programs=False)
    f = X[:, keys.index(objective)] if objective in keys else out[objective]
    return np.where(out["feasible"].astype(bool), sign * np.asarray(f, float), np.inf)


def brute_force(s, vary, objective, sign=1, dense=81, levels=22, zoom=17):
    """A dense grid, then grids of 17^n points over +-4 spacings that halve each level."""
    keys = list(vary)
    lo = np.array([vary[k][0] for k in keys], float)
    hi = np.array([vary[k][1] for k in keys], float)
    axes = [np.linspace(a, b, dense) for a, b in zip(lo, hi, strict=True)]
    X = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], 1)
    f = _values(s, keys, X, objective, sign)
    i = int(np.argmin(f))
    x, best = X[i], f[i]
    h = (hi - lo) / (dense - 1)
    for _ in range(levels):
        axes = [np.clip(np.linspace(c - 4 * d, c + 4 * d, zoom), a, b)
                for c, d, a, b in zip(x, h, lo, hi, strict=True)]
        X = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], 1)
        f = _values(s, keys, X, objective, sign)
        i = int(np.argmin(f))
        if f[i] <= best:
            x, best = X[i], f[i]
        h = h / 2
    return sign * best, dict(zip(keys, x, strict=True))


def _span_error(r, x, vary):
    return max(abs(r.parameters[k] - x[k]) / (b - a) for k, (a, b) in vary.items())


# --- against brute force ----------------------------------------------------------
def test_slowest_reel_at_the_duration_is_interior_and_global():
    """Interior optimum (nothing binds): slowest peak reel speed, turns free."""
    vary = {"deployment.turns": (45.0, 90.0)}
    r = optimize(BASE, "max_reel_speed", vary)
    v, x = brute_force(BASE, vary, "max_reel_speed", dense=1001)
    assert r.feasible and r.binding == [] and r.at_bounds == {}
    assert r.value <= v * (1 + 1e-12)
    assert abs(r.value - v) <= 1e-10 * v
    # a smooth minimum: the value fixes the turns to ~sqrt(1e-12): 1e-6 of the span
    assert _span_error(r, x, vary) < 2e-5
    assert r.design is not None and r.design.scalars["max_reel_speed"] == r.value


def test_lowest_peak_tension_ending_at_16_m_binds_retrieval():
    """Equality target plus an edge: the tension falls with w0 until the turns band ends."""
    vary = {"deployment.initial_length": (2.0, 8.0), "deployment.initial_spin_rate": (5.0, 25.0)}
    r = optimize(BASE, "max_tension", vary, targets={"final_length": 16.0})
    assert r.feasible
    assert abs(r.targets["final_length"] - 16.0) <= 1e-9 * 16.0
    assert abs(r.design.scalars["final_length"] - 16.0) <= 1e-9 * 16.0
    assert r.binding == ["retrieval"]
    assert 0 <= r.margins["retrieval"] < 1e-6
    # Brute force: L_F is proportional to L0, so the target fixes L0 at each w0.
    w0 = np.linspace(5.0, 25.0, 4001)
    ref = [BASE.with_overrides({"deployment.initial_spin_rate": w}) for w in w0]
    lf = design_batch(ref, programs=False)["final_length"]
    L0 = 16.0 * BASE.deployment.initial_length / lf
    valid = np.isfinite(L0)
    L0 = np.where(valid, L0, 1.0)
    sc = [s.with_overrides({"deployment.initial_length": a}) for s, a in zip(ref, L0,
                                                                           strict=True)]
    out = design_batch(sc, programs=False)
    assert np.nanmax(np.abs(out["final_length"][valid] - 16.0)) < 1e-9  # proportional
    ok = valid & out["feasible"].astype(bool) & (L0 >= 2.0) & (L0 <= 8.0)
    i = int(np.argmin(np.where(ok, out["max_tension"], np.inf)))
    lo, hi = w0[max(i - 1, 0)], w0[i]  # the edge lies between the last infeasible and i
    from scipy.optimize import brentq

    def margin(w):
        s = BASE.with_overrides({"deployment.initial_spin_rate": w})
        a = 16.0 * BASE.deployment.initial_length / design(s).scalars["final_length"]
        return design_batch([s.with_overrides({"deployment.initial_length": a})],
                            programs=False)["margin"][0]

    w_edge = brentq(margin, lo, hi, xtol=1e-12)
    assert abs(r.parameters["deployment.initial_spin_rate"] - w_edge) < 1e-6 * 20.0
    s = BASE.with_overrides({"deployment.initial_spin_rate": w_edge})
    a = 16.0 * BASE.deployment.initial_length / design(s).scalars["final_length"]
    t_edge = design(s.with_overrides({"deployment.initial_length": a})).scalars["max_tension"]
    assert abs(r.value - t_edge) <= 1e-6 * t_edge
    assert r.value < out["max_tension"][i]  # better than the best grid point


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the bounded search meets inf
def test_shortest_duration_under_a_reel_speed_limit_binds_reel_speed():
    """A tangent optimum on the curved reel-speed edge (turns and duration free).

    Brute force: a dense grid; then, near its best point, the shortest feasible
    duration D(n) at each number of turns by Brent's method on the margin along the
    duration, minimised over the turns by bounded scalar minimisation.
    """
    from scipy.optimize import brentq, minimize_scalar

    s = BASE.with_overrides({"limits.max_reel_speed": 0.5})
    vary = {"deployment.duration": (20.0, 150.0), "deployment.turns": (20.0, 150.0)}
    r = optimize(s, "deployment.duration", vary)
    v, x = brute_force(s, vary, "deployment.duration", dense=61, levels=0)
    h = 130.0 / 60

    def margin(d, n):
        sc = s.with_overrides({"deployment.duration": d, "deployment.turns": n})
        return design_batch([sc], programs=False)["margin"][0]

    def shortest(n):
        ds = np.linspace(x["deployment.duration"] - 4 * h, x["deployment.duration"] + 2 * h,
                         25)
        out = design_batch([s.with_overrides({"deployment.duration": d, "deployment.turns": n})
                            for d in ds], programs=False)
        ok = np.flatnonzero(out["feasible"])
        if not ok.size or ok[0] == 0:
            return np.inf
        j = ok[0]
        return brentq(margin, ds[j - 1], ds[j], args=(n,), xtol=1e-12)

    n0 = x["deployment.turns"]
    best = minimize_scalar(shortest, bounds=(n0 - 4 * h, n0 + 4 * h), method="bounded",
                           options={"xatol": 1e-7})
    assert r.feasible and r.binding == ["reel_speed"]
    assert r.design.scalars["max_reel_speed"] <= 0.5
    assert r.value <= best.fun + 1e-9 * 130.0  # never worse than the brute force ...
    assert best.fun - r.value < 1e-6 * 130.0  # ... and not better than it can be
    assert abs(r.parameters["deployment.turns"] - best.x) < 1e-3 * 130.0  # a tangent: flat


@pytest.mark.slow
def test_longest_final_length_under_a_tension_limit_binds_two_constraints():
    """A vertex: the tension limit and the retrieval edge of the turns band."""
    s = BASE.with_overrides({"limits.max_tension": 4000.0})
    vary = {"deployment.initial_length": (2.0, 8.0), "deployment.initial_spin_rate": (5.0, 25.0)}
    r = optimize(s, "final_length", vary, sense="max")
    v, x = brute_force(s, vary, "final_length", sign=-1)
    assert r.feasible and sorted(r.binding) == ["max_tension", "retrieval"]
    assert r.value >= v - 1e-12 * v
    assert r.value - v < 1e-6 * v
    assert _span_error(r, x, vary) < 1e-5


def test_objective_flat_in_a_parameter():
    """The peak tension is set at push-off: flat in the turns, at the L0 bound."""
    vary = {"deployment.initial_length": (2.0, 6.0), "deployment.turns": (50.0, 80.0)}
    r = optimize(BASE, "max_tension", vary)
    assert r.feasible and r.at_bounds == {"deployment.initial_length": "lower"}
    assert r.parameters["deployment.initial_length"] == 2.0
    turns = r.parameters["deployment.turns"]
    assert np.isfinite(turns) and 50.0 <= turns <= 80.0
    d = design(BASE.with_overrides({"deployment.initial_length": 2.0, "deployment.turns": 60}))
    assert abs(r.value - d.scalars["max_tension"]) <= 1e-9 * r.value


def test_singular_points_are_infeasible_never_nan():
    """Most of this box is singular; the optimum lies in the band beyond."""
    r = optimize(BASE, "max_reel_speed", {"deployment.turns": (10.0, 60.0)})
    assert r.feasible and np.isfinite(r.value)
    assert 55.0 < r.parameters["deployment.turns"] < 60.0
    assert r.parameters["deployment.turns"] > 55.07  # the band's edge (range test)


def test_empty_box_says_what_excludes_it():
    r = optimize(BASE, "max_tension", {"deployment.turns": (10.0, 30.0)})
    assert not r.feasible and r.reason.startswith("no point of the box is feasible: singular")
    r = optimize(BASE, "max_tension", {"deployment.turns": (80.0, 100.0)})
    assert not r.feasible and "retrieval excludes 100%" in r.reason
    assert r.to_dict()["feasible"] is False


def test_target_not_reachable_in_the_box():
    with pytest.raises(TargetOutOfReachError, match="no design of the box reaches "
                       "final_length = 16 m"):
        optimize(BASE, "max_tension", {"deployment.initial_length": (2.0, 3.0)},
                 targets={"final_length": 16.0})


# --- an impossible ask, answered at once with the physics ---------------------------
ASK = BASE.with_overrides({"deployment.initial_length": 1.0,
                           "deployment.final_spin_rate": 0.3})


def _needed_spin(message: str) -> float:
    return float(re.search(r"needs deployment.initial_spin_rate near ([0-9.e+]+) rad/s",
                           message).group(1))


def test_out_of_reach_is_refused_before_the_grid_with_the_angular_momentum():
    """1 m to 40 m at 0.3 rad/s over three parameters: a few designs, the physics."""
    vary = {"deployment.initial_spin_rate": (5.0, 30.0), "deployment.turns": (30.0, 120.0),
            "deployment.duration": (30.0, 120.0)}
    with pytest.raises(TargetOutOfReachError) as err:
        optimize(ASK, "max_reel_speed", vary, targets={"final_length": 40.0})
    e, r = err.value, err.value.reach
    assert e.exit_code == 1 and "\n" not in str(e)
    assert r.designs < 14**3 / 10  # not the grid: a tenth of it at most
    # The ends: w0 at the box's ends (L_F grows with w0), where the designs say.
    assert r.high_at["deployment.initial_spin_rate"] == 30.0
    assert r.low_at["deployment.initial_spin_rate"] == 5.0
    high = design(ASK.with_overrides(r.high_at)).scalars["final_length"]
    assert r.high == high
    assert "the upper end at the box edge deployment.initial_spin_rate = 30 rad/s" in str(e)
    # What 40 m needs: K = m* L^2 (omega + w) constant gives w0 = (omega + wF)(40/L0)^2
    # - omega; the design's gravity-gradient factor moves it by well under 1 %.
    om = ASK.orbit.rate
    closed = (om + 0.3) * 40.0**2 - om
    assert abs(_needed_spin(str(e)) - closed) < 0.01 * closed


def test_a_bracket_that_ends_where_the_spin_reverses_says_so():
    vary = {"deployment.initial_spin_rate": (5.0, 300.0)}
    with pytest.raises(TargetOutOfReachError) as err:
        optimize(ASK, "max_reel_speed", vary, targets={"final_length": 40.0})
    r = err.value.reach
    edge = r.high_at["deployment.initial_spin_rate"]
    assert "beyond which the spin reverses" in r.high_end
    design(ASK.with_overrides({"deployment.initial_spin_rate": edge}))  # still a design
    step = 2 * 295.0 / (LINE_POINTS - 1) / 2**EDGE_STEPS  # two bisection steps beyond
    with pytest.raises(SingularLawError):
        design(ASK.with_overrides({"deployment.initial_spin_rate": edge + step}))


def test_a_reachable_target_is_not_refused():
    r = target_reach(BASE, "final_length", {"deployment.initial_length": (2.0, 8.0)}, 16.0)
    assert r.reaches(16.0) and r.high >= 16.0
    grid = design_batch([BASE.with_overrides({"deployment.initial_length": x})
                         for x in np.linspace(2.0, 8.0, 7)], programs=False)
    full = target_reach(BASE, "final_length", {"deployment.initial_length": (2.0, 8.0)})
    assert full.low == grid["final_length"].min() and full.high == grid["final_length"].max()


def test_a_target_just_beyond_the_lines_is_left_to_the_grid():
    """Within REFUSE_MARGIN of the interval the grid decides (the lines may stop short)."""
    vary = {"deployment.initial_length": (2.0, 3.0)}
    reach = target_reach(BASE, "final_length", vary)
    want = reach.high + 0.5 * REFUSE_MARGIN * (reach.high - reach.low)
    r = optimize(BASE, "max_tension", vary, targets={"final_length": want})
    assert not r.feasible and "over the grid" in r.reason
    # The grid's answer names what the target needs too: L_F is proportional to L0.
    need = float(re.search(r"needs deployment.initial_length near ([0-9.]+) m",
                           r.reason).group(1))
    assert abs(need - 3.0 * want / reach.high) < 1e-3 * need


def test_cli_optimize_and_pareto_refuse_in_one_line_exit_1(tmp_path, capsys):
    box = ["--vary", "deployment.initial_spin_rate=5:30", "--target", "final_length=40",
           "--set", "deployment.initial_length=1", "--set", "deployment.final_spin_rate=0.3"]
    assert main(["optimize", "--minimize", "max_reel_speed", *box]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "no design of the box reaches final_length = 40 m" in err
    assert _needed_spin(err) > 400
    out = tmp_path / "front.nc"
    assert main(["pareto", "--objectives", "deployment.initial_spin_rate,max_reel_speed",
                 "--out", str(out), *box]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs deployment.initial_spin_rate near" in err
    assert not out.exists()


@pytest.mark.parametrize(("args", "words"), [
    (("foo", {"deployment.turns": (45, 90)}), "objective 'foo' is not allowed: unknown key"),
    (("violations", {"deployment.turns": (45, 90)}), "is not a number"),
    (("pitch_coefficients", {"deployment.turns": (45, 90)}), "is not a number"),
    (("control.mode", {"deployment.turns": (45, 90)}), "holds a word, not a number"),
    (("deployment.duration", {"deployment.turns": (45, 90)}), "it is not varied"),
    (("max_tension", {"deployment.turnz": (45, 90)}), "unknown scenario key 'deployment.turnz'"),
    (("max_tension", {"deployment.turns": (90, 45)}), "lower < upper"),
    (("max_tension", {"deployment.turns": (45, 45)}), "lower < upper"),
    (("max_tension", {"deployment.turns": (45, float("inf"))}), "expected finite bounds"),
    (("max_tension", {"deployment.turns": (float("nan"), 90)}), "expected finite bounds"),
    (("max_tension", {"deployment.turns": ("a", 90)}), "is not a number"),
    (("max_tension", {"deployment.duration": (-5, 50)}), "the bound -5 is not allowed"),
    (("max_tension", {"control.mode": (1, 2)}), "holds a word or a distribution"),
    (("max_tension", {}), "no parameter given"),
    (("max_tension", {"deployment.turns": (4, 9), "deployment.duration": (1, 2),
                      "tether.end_mass": (1, 2), "orbit.radius": (7e6, 8e6),
                      "deployment.initial_length": (1, 2)}), "5 parameters"),
])
def test_bad_input_is_one_message(args, words):
    with pytest.raises(ScenarioError) as err:
        optimize(BASE, *args)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_bad_sense_and_targets():
    vary = {"deployment.turns": (45, 90)}
    with pytest.raises(ScenarioError, match="sense"):
        optimize(BASE, "max_tension", vary, sense="up")
    with pytest.raises(ScenarioError, match="target 'foo'"):
        optimize(BASE, "max_tension", vary, targets={"foo": 1})
    with pytest.raises(ScenarioError, match="finite"):
        optimize(BASE, "max_tension", vary, targets={"final_length": float("inf")})


# --- command line -----------------------------------------------------------------
def test_cli_and_python_give_the_same_optimum(capsys):
    rc = main(["optimize", "--minimize", "max_reel_speed", "--vary", "deployment.turns=45:90",
               "--set", "deployment.duration=60", "--json"])
    got = json.loads(capsys.readouterr().out)
    r = optimize(BASE.with_overrides({"deployment.duration": 60}), "max_reel_speed",
                 {"deployment.turns": (45, 90)})
    assert rc == 0
    assert got == json.loads(json.dumps(r.to_dict()).replace("Infinity", '"inf"'))
    assert set(got) >= {"objective", "sense", "value", "parameters", "feasible", "binding",
                        "margins", "evaluations"}


def test_cli_summary_names_the_binding_constraint(capsys):
    rc = main(["optimize", "--maximize", "final_length", "--vary",
               "deployment.initial_length=2:8", "--set", "limits.max_tension=4000"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "Maximised final length L_F" in text
    assert "the peak tension sits on limits.max_tension = 4000 N" in text
    assert "FEASIBLE" in text and "maximum tension" in text  # the design summary


def test_cli_empty_box_exits_1(capsys):
    rc = main(["optimize", "--minimize", "max_tension", "--vary", "deployment.turns=80:100",
               "--json"])
    got = json.loads(capsys.readouterr().out)
    assert rc == 1 and got["feasible"] is False and "retrieval excludes" in got["reason"]


@pytest.mark.parametrize(("argv", "words"), [
    (["--minimize", "foo", "--vary", "deployment.turns=45:90"], "--minimize 'foo'"),
    (["--maximize", "feasible", "--vary", "deployment.turns=45:90"], "not a number"),
    (["--minimize", "max_tension", "--vary", "deployment.turns=90:45"],
     "--vary deployment.turns = 90:45 is not allowed"),
    (["--minimize", "max_tension", "--vary", "deployment.turns=45:inf"], "finite"),
    (["--minimize", "max_tension", "--vary", "deployment.turns=45"], "KEY=LO:HI"),
    (["--minimize", "max_tension", "--vary", "nope.turns=45:90"], "unknown scenario key"),
    (["--minimize", "max_tension", "--vary", "deployment.turns=45:90", "--target", "x"],
     "KEY=VALUE"),
    (["--minimize", "max_tension"] + sum([["--vary", f"{k}=1:2"] for k in (
        "deployment.turns", "deployment.duration", "tether.end_mass", "orbit.mu",
        "deployment.initial_length")], []), "5 parameters"),
])
def test_cli_bad_input_is_one_line_exit_2(argv, words, capsys):
    assert main(["optimize", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err


# --- fronts -----------------------------------------------------------------------
@pytest.mark.slow
def test_pareto_front_of_duration_against_reel_speed(tmp_path, capsys):
    vary = {"deployment.duration": (40.0, 120.0), "deployment.turns": (40.0, 160.0)}
    ds = pareto(BASE, ["deployment.duration", "max_reel_speed"], vary, points=15)
    n = ds.sizes["point"]
    assert n >= 12
    a, b = ds["deployment.duration"].values, ds["max_reel_speed"].values
    assert np.all(np.diff(b) > 0) and np.all(np.diff(a) < 0)  # a trade-off, sorted
    assert np.all(ds["margin"].values >= 0)
    # The ends are the single-objective optima.
    r = optimize(BASE, "deployment.duration", vary)
    assert abs(a.max() - a.min()) > 1 and abs(a.min() - r.value) < 1e-6 * 80
    r = optimize(BASE, "max_reel_speed", vary)
    assert abs(b.min() - r.value) < 1e-8 * r.value
    # Inside, each point is the slowest reel at its duration (turns free).
    for i in (3, n // 2):
        one = optimize(BASE.with_overrides({"deployment.duration": float(a[i])}),
                       "max_reel_speed", {"deployment.turns": (40.0, 160.0)})
        assert abs(one.value - b[i]) < 1e-6 * b[i]
    assert set(ds["binding_first"].values) <= {"retrieval", "none", "reel_speed",
                                               "min_tension"} | {
        str(v) for v in ds["binding_first"].values if str(v).startswith("bound")}
    out = tmp_path / "front.nc"
    fig = tmp_path / "front.png"
    rc = main(["pareto", "--objectives", "deployment.duration,max_reel_speed", "--vary",
               "deployment.duration=40:120", "--vary", "deployment.turns=40:160",
               "--points", "15", "--out", str(out), "--figure", str(fig)])
    text = capsys.readouterr().out
    assert rc == 0 and out.exists() and fig.stat().st_size > 10_000
    assert "non-dominated designs" in text
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as back:
        np.testing.assert_array_equal(back["max_reel_speed"].values, b)


def test_pareto_cli_writes_the_front_and_its_figure(tmp_path, capsys):
    out, fig = tmp_path / "f.nc", tmp_path / "f.png"
    rc = main(["pareto", "--objectives", "max_reel_speed,-deployment.turns", "--vary",
               "deployment.turns=45:90", "--points", "8", "--out", str(out),
               "--figure", str(fig), "--json"])
    got = json.loads(capsys.readouterr().out)
    assert rc == 0 and got["points"] >= 2 and fig.stat().st_size > 10_000
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        turns, speed = ds["deployment.turns"].values, ds["max_reel_speed"].values
        # ordered by the second objective as minimised: the turns fall, so does the speed
        assert np.all(np.diff(speed) < 0) and np.all(np.diff(turns) < 0)
        assert ds.attrs["senses"] == "min,max"
        assert str(ds["binding_first"].values[0]) == "retrieval"  # the band's upper edge
        assert abs(turns[-1] - 57.352) < 1e-3  # the slowest reel (interior)


def test_pareto_bad_input(capsys, tmp_path):
    vary = {"deployment.turns": (45, 90)}
    with pytest.raises(ScenarioError, match="expected two"):
        pareto(BASE, ["max_tension"], vary)
    with pytest.raises(ScenarioError, match="different"):
        pareto(BASE, ["max_tension", "-max_tension"], vary)
    assert main(["pareto", "--objectives", "foo,max_tension", "--vary",
                 "deployment.turns=45:90", "--out", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err
    assert "--objectives 'foo' is not allowed" in err and err.count("\n") == 1
    assert main(["pareto", "--objectives", "max_tension,reel_work", "--vary",
                 "deployment.turns=45:90", "--out", str(tmp_path / "x.txt")]) == 2
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / "x.nc").exists()


# --- the report's section ---------------------------------------------------------
def test_best_designs_for_the_report():
    rows = best_designs(BASE.with_overrides({"limits.max_reel_speed": 0.7}))
    assert [r["objective"] for r in rows] == ["deployment.duration", "max_reel_speed"]
    shortest, slowest = rows
    assert shortest["feasible"] and shortest["binding"] == ["reel_speed"]
    assert shortest["value"] < 50.0 and "limits.max_reel_speed = 0.7" in shortest[
        "binding_text"]
    assert slowest["feasible"] and slowest["binding"] == []
    assert set(slowest["parameters"]) == {"deployment.turns"}
    assert slowest["value"] < BASE.limits.max_reel_speed
