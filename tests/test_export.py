"""``tetherdeploy export``: the reel command table and the OEMs, read back from the files.

The reel table is flown back through the elastic model (the reel program interpolated
from the table's rows) and must give the design's final length to 1e-6 m (measured:
-1.6e-8 m, the same as the design's own sampled program gives). The OEMs are read back
with the ``oem`` package: the bodies must be at the simulated distance (1 mm; measured
about 1e-8 m, the 15 digits of the format) and their centre of mass on the Kepler orbit
of ``[orbit]`` (checked by its invariants, not by the code that wrote it).
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import tetherdeploy
from tetherdeploy import Scenario, design
from tetherdeploy.cli import main
from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models import elastic
from tetherdeploy.core.models.protocol import InitialConditions, model_parameters
from tetherdeploy.core.models.reel_table import build_table
from tetherdeploy.flight_products import (
    REEL_TABLE_COLUMNS,
    read_reel_table,
    reel_table,
    scenario_fingerprint,
    write_reel_table,
)
from tetherdeploy.run_metrics import LENGTH_TOLERANCE

ORIENT = ["--set", "orbit.inclination=0.9", "--set", "orbit.raan=0.4",
          "--set", "orbit.argument_of_periapsis=1.1", "--set", "orbit.true_anomaly=0.3",
          "--set", "orbit.epoch=2026-03-20T06:30:00Z"]
SCENARIO = Scenario.default().with_overrides({
    "orbit.inclination": 0.9, "orbit.raan": 0.4, "orbit.argument_of_periapsis": 1.1,
    "orbit.true_anomaly": 0.3, "orbit.epoch": "2026-03-20T06:30:00Z"})
D = design(SCENARIO)
T_F = SCENARIO.deployment.duration


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The exported products of the baseline, its orbit oriented."""
    folder = tmp_path_factory.mktemp("export")
    code = main(["export", "--reel-table", str(folder / "reel.csv"), "--json", "--quiet",
                 *ORIENT])
    assert code == 0
    # the OEMs of a short hold in the rigid model: a tenth of the states to read back
    code = main(["export", "--oem", str(folder / "oem"), "--model", "rigid", "--t-end",
                 "55", "--json", "--quiet", *ORIENT])
    assert code == 0
    return folder


def test_json_answer(exported, capsys):
    code = main(["export", "--reel-table", str(exported / "again.nc"), "--rate", "4",
                 "--t-end", "60", "--json", "--quiet", *ORIENT])
    answer = json.loads(capsys.readouterr().out)
    assert code == 0
    assert answer == {"model": "elastic", "t_end": 60.0, "deployment_end": T_F,
                      "reel_table": str(exported / "again.nc"), "rate": 4.0, "rows": 241}
    back = read_reel_table(exported / "again.nc")
    assert list(back) == list(REEL_TABLE_COLUMNS)
    np.testing.assert_array_equal(back["time"], np.arange(241) / 4.0)


def test_reel_table_header_and_columns(exported):
    lines = (exported / "reel.csv").read_text(encoding="utf-8").splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    text = "\n".join(comments)
    for unit in ("reel_length m", "reel_speed m/s", "reel_accel m/s^2", "tension N",
                 "pitch rad", "spin_rate rad/s", "time s"):
        assert unit in text
    assert "# time_system: UTC" in comments
    assert "2026-03-20T06:30:00.000000Z" in text
    assert f"# version: tetherdeploy {tetherdeploy.__version__}" in comments
    assert scenario_fingerprint(SCENARIO) in text
    rows = list(csv.reader([ln for ln in lines if not ln.startswith("#")]))
    assert rows[0] == list(REEL_TABLE_COLUMNS)
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (1001, 8)  # 10 Hz over the deployment and the 50 s hold
    np.testing.assert_allclose(data[:, 0], np.arange(1001) / 10.0, rtol=0, atol=1e-12)


def test_hold_rows_keep_the_reel_still(exported):
    tab = read_reel_table(exported / "reel.csv")
    hold = tab["time"] > T_F
    l_F = float(D.evaluate([T_F])["reel_length"][0])
    assert np.all(tab["reel_length"][hold] == l_F)
    assert np.all(tab["reel_speed"][hold] == 0.0) and np.all(tab["reel_accel"][hold] == 0.0)
    # the expected state of the hold: the designed length and spin, as simulated
    L_F = D.scalars["final_length"]
    assert np.max(np.abs(tab["length"][hold] - L_F)) <= LENGTH_TOLERANCE
    assert np.max(np.abs(tab["spin_rate"][hold] - SCENARIO.deployment.final_spin_rate)) < 1e-3
    dep = ~hold
    np.testing.assert_allclose(tab["reel_length"][dep], D.evaluate(tab["time"][dep])[
        "reel_length"], rtol=0, atol=1e-12)


def test_reel_table_flown_back_finds_the_design(exported):
    tab = read_reel_table(exported / "reel.csv")
    dep = tab["time"] <= T_F
    table, grid = build_table(tab["time"][dep], [(tab["reel_length"][dep],
                                                  tab["reel_speed"][dep],
                                                  tab["reel_accel"][dep])])
    params = model_parameters(SCENARIO.orbit.rate, SCENARIO.tether.end_mass / 2,
                              SCENARIO.tether.axial_stiffness, 0.0, grid)
    P = D.programs
    ic = InitialConditions(P["length"][0], 0.0, 0.0, P["spin_rate"][0], 0.0, 0.0)
    t = np.linspace(0.0, 2 * T_F, 401)
    Y, _, _, status, slack, _ = integrate(elastic.rhs, elastic.monitor, 0.0,
                                          elastic.initial_state(ic), t, params, table,
                                          1e-11, 1e-11)
    assert status == 0 and slack == 0
    after = t >= T_F
    miss = np.max(np.abs(Y[after, 0] - D.scalars["final_length"]))
    assert miss <= 1e-6, miss  # m


def test_csv_and_netcdf_hold_the_same_numbers(tmp_path):
    from tetherdeploy import simulate

    traj = simulate(SCENARIO, t_end=55.0, design=D)
    table = reel_table(SCENARIO, rate=2.0, trajectory=traj)
    write_reel_table(table, tmp_path / "t.csv")
    write_reel_table(table, tmp_path / "t.nc")
    a, b = read_reel_table(tmp_path / "t.csv"), read_reel_table(tmp_path / "t.nc")
    for k in REEL_TABLE_COLUMNS:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        np.testing.assert_array_equal(a[k], table.columns[k], err_msg=k)


def _states(path):
    from oem import OrbitEphemerisMessage

    message = OrbitEphemerisMessage.open(path)
    (segment,) = list(message)
    meta = segment.metadata
    states = list(segment.states)
    t0 = states[0].epoch
    t = np.array([(s.epoch - t0).sec for s in states])
    r = np.array([s.position for s in states]) * 1e3  # km -> m
    v = np.array([s.velocity for s in states]) * 1e3
    return meta, t, r, v


def test_oem_bodies_at_the_simulated_distance_and_on_the_orbit(exported):
    from tetherdeploy import simulate

    meta_lo, t, r_lo, v_lo = _states(exported / "oem" / "lower.oem")
    meta_up, t_up, r_up, v_up = _states(exported / "oem" / "upper.oem")
    for meta in (meta_lo, meta_up):
        assert (meta["REF_FRAME"], meta["TIME_SYSTEM"], meta["CENTER_NAME"]) == (
            "EME2000", "UTC", "EARTH")
    assert meta_lo["START_TIME"].isot.startswith("2026-03-20T06:30:00.000")
    np.testing.assert_array_equal(t, t_up)
    traj = simulate(SCENARIO, model="rigid", t_end=55.0, design=D, samples="fine")
    v = traj.variables
    assert t.size == traj.time.size
    # the epochs are the sample times to the microsecond; the length moves with them
    assert np.max(np.abs(t - traj.time)) <= 0.5e-6 + 1e-9
    expected = v["length"] + v["length_rate"] * (t - traj.time)
    distance = np.linalg.norm(r_up - r_lo, axis=1)
    assert np.max(np.abs(distance - expected)) <= 1e-3  # m
    # centre of mass (equal bodies): on the circle of radius orbit.radius, at the
    # circular speed, in the plane of (inclination, raan), at the orbital rate
    c, cv = 0.5 * (r_lo + r_up), 0.5 * (v_lo + v_up)
    a, mu = SCENARIO.orbit.radius, SCENARIO.orbit.mu
    np.testing.assert_allclose(np.linalg.norm(c, axis=1), a, rtol=0, atol=1e-5)  # m
    np.testing.assert_allclose(np.linalg.norm(cv, axis=1), math.sqrt(mu / a), rtol=0,
                               atol=1e-8)
    i, raan = 0.9, 0.4
    normal = np.array([math.sin(i) * math.sin(raan), -math.sin(i) * math.cos(raan),
                       math.cos(i)])
    h = np.cross(c, cv)
    np.testing.assert_allclose(h / np.linalg.norm(h, axis=1)[:, None],
                               np.broadcast_to(normal, h.shape), atol=1e-12)
    angle = np.unwrap(np.arctan2(np.einsum("ij,ij->i", np.cross(c[:1], c), normal[None]),
                                 c @ c[0]))
    np.testing.assert_allclose(angle, SCENARIO.orbit.rate * t, rtol=0, atol=1e-11)
    # at t = 0 the centre is at the argument of latitude argp + nu0 = 1.4 from the node
    node = np.array([math.cos(raan), math.sin(raan), 0.0])
    assert math.acos(c[0] @ node / a) == pytest.approx(1.1 + 0.3, abs=1e-12)
    # the velocities are the derivative of the positions: the three-point derivative on
    # uneven steps h1, h2 errs by |r'''| h1 h2 / 6, and |r'''| is the body's circular
    # motion about the centre, (spin + omega)^3 L / 2, to 10 % (the terms in L' and
    # gravity are smaller; measured 0.0131 m/s against a bound of 0.0144)
    h1, h2 = np.diff(t)[:-1, None], np.diff(t)[1:, None]
    jerk = 1.1 * np.max(np.abs(v["spin_rate"] + SCENARIO.orbit.rate) ** 3 * v["length"]) / 2
    for r, vel in ((r_lo, v_lo), (r_up, v_up)):
        mid = (h1**2 * r[2:] - h2**2 * r[:-2] + (h2**2 - h1**2) * r[1:-1]) / (
            h1 * h2 * (h1 + h2))
        err = np.linalg.norm(mid - vel[1:-1], axis=1)
        assert np.all(err <= jerk * (h1 * h2)[:, 0] / 6 + 1e-5)  # m/s


@pytest.mark.parametrize("argv, words", [
    (["--rate", "0", "--reel-table", "x.csv"], "--rate"),
    (["--rate", "nan", "--reel-table", "x.csv"], "--rate"),
    (["--rate", "5", "--oem", "o"], "--rate"),
    ([], "--reel-table"),
    (["--reel-table", "x.txt"], "--reel-table"),
    (["--oem", "o", "--t-end", "10"], "--t-end"),
    (["--oem", "o", "--set", "orbit.epoch=2026-13-01T00:00:00Z"], "orbit.epoch"),
    (["--oem", "o", "--set", "orbit.epoch=yesterday"], "orbit.epoch"),
    (["--oem", "o", "--set", "orbit.inclination=nan"], "orbit.inclination"),
    (["--oem", "o", "--set", "orbit.raan=inf"], "orbit.raan"),
    (["--oem", "o", "--set", "orbit.argument_of_periapsis=-inf"],
     "orbit.argument_of_periapsis"),
    (["--oem", "o", "--set", "orbit.mu=4.9e12"], "orbit.mu"),
    (["--reel-table", "x.csv", "--rate", "1e9", "--t-end", "1e5"], "--rate"),
])
def test_bad_input_is_one_line_exit_2(argv, words, capsys, tmp_path, monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    code = main(["export", *argv])
    out, err = capsys.readouterr()
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and words in err, err
    assert "Traceback" not in err
    assert not any(tmp_path.iterdir())  # nothing written


def test_infeasible_design_writes_nothing(capsys, tmp_path):
    code = main(["export", "--reel-table", str(tmp_path / "t.csv"), "--oem",
                 str(tmp_path / "o"), "--set", "reel.capacity=5", "--quiet"])
    out, _ = capsys.readouterr()
    assert code == 1 and "reel.capacity" in out
    assert not any(tmp_path.iterdir())


# --- the [orbit] keys of the export ------------------------------------------------------
def test_epoch_forms(tmp_path):
    from tetherdeploy.errors import ScenarioError

    base = Scenario.default()
    assert base.with_overrides({"orbit.epoch": "2026-03-20T06:30:00"}).orbit.epoch == \
        "2026-03-20T06:30:00"  # no offset: read as UTC
    base.with_overrides({"orbit.epoch": "2026-03-20T06:30:00.250+00:00"})
    for bad in ("2026-03-20T06:30:00+02:00", "2026-03-20T23:59:60Z", "20 March", ""):
        with pytest.raises(ScenarioError, match="orbit.epoch"):
            base.with_overrides({"orbit.epoch": bad})
    # a TOML date-time (not quoted) is an epoch too; written back as text
    f = tmp_path / "s.toml"
    f.write_text("[orbit]\nepoch = 2026-03-20T06:30:00Z\ninclination = 1.7\n")
    s = Scenario.from_toml(f)
    assert s.orbit.inclination == 1.7
    again = tmp_path / "again.toml"
    again.write_text(s.to_toml())
    assert Scenario.from_toml(again) == s


def test_orientation_changes_no_design_number():
    turned = SCENARIO.with_overrides({"orbit.inclination": 2.0, "orbit.raan": -1.0,
                                      "orbit.argument_of_periapsis": 3.0})
    assert design(turned).summary() == D.summary()
