"""Files for flight software and mission tools: the reel command table and the OEMs.

**Reel command table** (:func:`reel_table`, :func:`write_reel_table`): one row every
``1 / rate`` s from push-off (``t = 0``) over the deployment and then the hold to
``t_end``. ``reel_length`` (m), ``reel_speed`` (m/s) and ``reel_accel`` (m/s^2) are the
command: the designed law's unstretched length and its derivatives (closed form, no
finite differences) up to ``T_F``, then the reel held at ``l(T_F)`` at rest.
``tension`` (N), ``length`` (m), ``pitch`` (rad, from the local vertical, relative to
the orbital frame) and ``spin_rate`` (rad/s, relative to the orbital frame) are what
that command should give: the state of a simulation of it in a dynamics model (default
``elastic``), interpolated to the rows (cubic Hermite on the simulation's samples, with
``length_rate`` and ``spin_rate`` as the derivatives of ``length`` and ``pitch``). A
CSV file has ``#`` lines above its header: each column's unit, the time system and
epoch, the tool's version and the scenario's fingerprint; a netCDF file has the same as
attributes.

**Ephemerides** (:func:`body_ephemerides`, :func:`write_oem`): one CCSDS OEM (KVN,
version 2.0) per end body in EME2000, time system UTC, km and km/s, written with the
``oem`` package from a simulation's samples. The centre of mass flies the Kepler orbit
of ``[orbit]`` (:mod:`tetherdeploy.core.kepler`: semi-major axis ``orbit.radius``, the
orientation ``inclination``, ``raan``, ``argument_of_periapsis``); each body is the
centre of mass plus its simulated offset (``m_other / M`` of the relative vector),
rotated from the orbital frame into EME2000, with the velocity of the rotating frame
added. The OEM's epochs have microsecond resolution: each state is written at its
sample time rounded to the microsecond, the centre of mass evaluated there and the
relative motion moved there to first order (what is left is below ``|r''| dt^2 / 2``
with ``dt <= 0.5 us``, 3e-10 m on the paper's baseline).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from tetherdeploy.core import kepler
from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import Scenario, parse_epoch

__all__ = [
    "BODIES",
    "MAX_ROWS",
    "REEL_TABLE_COLUMNS",
    "ReelTable",
    "body_ephemerides",
    "check_exportable_orbit",
    "check_rate",
    "check_table",
    "orbit_elements",
    "read_reel_table",
    "reel_table",
    "scenario_fingerprint",
    "write_oem",
    "write_reel_table",
]

#: The columns of the reel table, in order, with their units.
REEL_TABLE_COLUMNS = {
    "time": "s",
    "reel_length": "m",
    "reel_speed": "m/s",
    "reel_accel": "m/s^2",
    "tension": "N",
    "length": "m",
    "pitch": "rad",
    "spin_rate": "rad/s",
}

#: Most rows of a reel table (a day at 100 Hz is 8.6 million).
MAX_ROWS = 10_000_000

#: The Earth's gravitational parameter of the scenario's default, m^3/s^2: EME2000 is
#: an Earth frame, so ephemerides are written for this central body only.
EARTH_MU = 3.986004418e14

#: File name, OBJECT_NAME and OBJECT_ID of each end body's OEM.
BODIES = {
    "lower": ("lower.oem", "TETHER LOWER BODY", "TETHERDEPLOY-LOWER"),
    "upper": ("upper.oem", "TETHER UPPER BODY", "TETHERDEPLOY-UPPER"),
}


def scenario_fingerprint(scenario: Scenario) -> str:
    """Return ``sha256:<hex>`` of the scenario's TOML (every key, in a fixed order)."""
    return "sha256:" + hashlib.sha256(scenario.to_toml().encode("utf-8")).hexdigest()


def _version() -> str:
    """``tetherdeploy.__version__``, read as it reads it (the package root is above this
    tier: it re-exports the studies)."""
    try:
        from importlib.metadata import version

        return version("tetherdeploy")
    except Exception:  # noqa: BLE001 - an uninstalled checkout still imports
        return "0+unknown"


def _epoch_text(scenario: Scenario) -> str:
    when = parse_epoch("orbit.epoch", scenario.orbit.epoch)
    return when.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


# --- the reel table ------------------------------------------------------------------
@dataclass(frozen=True)
class ReelTable:
    """A reel command table: the columns of :data:`REEL_TABLE_COLUMNS` and what they are.

    Attributes
    ----------
    columns : dict of str to ndarray
        One array per column, SI units (:data:`REEL_TABLE_COLUMNS`).
    rate : float
        Rows per second, Hz.
    deployment_end, t_end : float
        ``T_F`` (the reel stops) and the last time of the hold, s.
    model : str
        The dynamics model whose state the ``tension``, ``length``, ``pitch`` and
        ``spin_rate`` columns hold.
    attributes : dict of str to str
        The header: units, time system and epoch, version, fingerprint, what each
        column is.
    """

    columns: dict
    rate: float
    deployment_end: float
    t_end: float
    model: str
    attributes: dict

    def header_lines(self) -> list[str]:
        """Return the ``#`` lines above a CSV file's header."""
        return [f"# {k}: {v}" for k, v in self.attributes.items()]


def check_rate(rate, name: str = "rate") -> float:
    """Return a table rate (Hz) if finite and > 0, or raise a ScenarioError naming it."""
    try:
        value = float(rate)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(rate, bool) or not (math.isfinite(value) and value > 0):
        raise ScenarioError(f"{name} = {rate!r} is not allowed: expected a finite number of "
                            "rows per second > 0 (Hz)")
    return value


def check_table(rate, t_end: float, name: str = "rate") -> int:
    """Return the rows of a table at ``rate`` Hz over ``[0, t_end]`` s, checked.

    Raises
    ------
    ScenarioError
        The rate is not a finite number > 0, or there would be more than
        :data:`MAX_ROWS` rows.
    """
    rate = check_rate(rate, name)
    rows = math.floor(t_end * rate * (1 + 1e-15)) + 1
    if rows > MAX_ROWS:
        raise ScenarioError(f"{name} = {rate:g} Hz is not allowed with t_end = {t_end:g} s: "
                            f"{rows} rows, more than {MAX_ROWS}; expected a lower rate")
    return rows


def _hermite(t_s, y, dy, t):
    from scipy.interpolate import CubicHermiteSpline

    return CubicHermiteSpline(t_s, y, dy)(t)


def reel_table(scenario: Scenario, *, rate: float = 10.0, t_end=None, model: str = "elastic",
               trajectory=None) -> ReelTable:
    """Return the reel command table of ``scenario``'s design (module docstring).

    Parameters
    ----------
    scenario : Scenario
    rate : float
        Rows per second, Hz (default 10); the rows are at ``k / rate`` s.
    t_end : float, optional
        End of the hold, s, ``>= deployment.duration`` (default twice it, as
        :func:`~tetherdeploy.simulation.simulate`).
    model : str
        Dynamics model whose state fills the expected columns (default ``elastic``).
    trajectory : Trajectory, optional
        A simulation of ``scenario`` to take them from instead (its ``t_end`` is used).

    Raises
    ------
    ScenarioError
        A rate that is not a finite number > 0, more than :data:`MAX_ROWS` rows, a bad
        ``t_end`` or model, or a design that cannot be made.
    """
    from tetherdeploy.simulation import check_t_end, simulate

    rate = check_rate(rate)
    if trajectory is None:
        t_end = check_t_end(t_end, scenario)
        check_table(rate, t_end)
        trajectory = simulate(scenario, model=model, t_end=t_end, samples="fine")
    traj = trajectory
    t_end = float(traj.time[-1])
    t = np.arange(check_table(rate, t_end)) / rate
    T_F = scenario.deployment.duration
    d = traj.design
    dep = t <= T_F
    law = d.evaluate(t[dep])
    end = d.evaluate([T_F])
    cols = {"time": t}
    for k in ("reel_length", "reel_speed", "reel_accel"):
        held = end["reel_length"][0] if k == "reel_length" else 0.0
        cols[k] = np.where(dep, 0.0, held)
        cols[k][dep] = law[k]
    v, ts = traj.variables, traj.time
    cols["tension"] = _hermite(ts, v["tension"], np.gradient(v["tension"], ts), t)
    cols["length"] = _hermite(ts, v["length"], v["length_rate"], t)
    cols["pitch"] = _hermite(ts, v["pitch"], v["spin_rate"], t)
    cols["spin_rate"] = _hermite(ts, v["spin_rate"], np.gradient(v["spin_rate"], ts), t)
    attrs = {
        "title": "tetherdeploy reel command table",
        "version": f"tetherdeploy {_version()}",
        "scenario_fingerprint": scenario_fingerprint(scenario),
        "time_system": "UTC",
        "epoch": f"{_epoch_text(scenario)} (orbit.epoch: time = 0 s is push-off)",
        "units": ", ".join(f"{k} {u}" for k, u in REEL_TABLE_COLUMNS.items()),
        "rate": f"{rate:g} Hz",
        "phases": (f"deployment 0 to {T_F:g} s, then the hold to {t_end:g} s (the reel "
                   f"stopped at reel_length(T_F) = {end['reel_length'][0]:.9g} m)"),
        "command": "reel_length, reel_speed, reel_accel: the designed law, then held",
        "expected": (f"tension, length, pitch, spin_rate: simulated, {traj.model} model "
                     "(pitch from the local vertical, spin_rate relative to the orbital "
                     "frame)"),
    }
    return ReelTable(columns=cols, rate=rate, deployment_end=T_F, t_end=t_end,
                     model=traj.model, attributes=attrs)


def write_reel_table(table: ReelTable, path: str | Path) -> Path:
    """Write ``table`` as CSV (``#`` header lines, then the column names) or netCDF (.nc)."""
    from tetherdeploy.output_files import write_text

    path = Path(path)
    if path.suffix.lower() == ".nc":
        import xarray as xr

        from tetherdeploy.netcdf_files import write_netcdf

        data = {k: ("time", v, {"units": REEL_TABLE_COLUMNS[k]})
                for k, v in table.columns.items() if k != "time"}
        ds = xr.Dataset(data, coords={"time": ("time", table.columns["time"],
                                               {"units": "s"})},
                        attrs=dict(table.attributes))
        return write_netcdf(ds, path)
    names = list(REEL_TABLE_COLUMNS)
    block = np.column_stack([table.columns[k] for k in names])
    lines = table.header_lines() + [",".join(names)]
    lines += [",".join(repr(float(x)) for x in row) for row in block]
    return write_text(path, "\n".join(lines) + "\n")


def read_reel_table(path: str | Path) -> dict:
    """Read a reel table written by :func:`write_reel_table`: ``{column: ndarray}``."""
    path = Path(path)
    if path.suffix.lower() == ".nc":
        import xarray as xr

        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return {k: np.asarray(ds[k].values, dtype=float) for k in REEL_TABLE_COLUMNS}
    with path.open(encoding="utf-8") as fh:
        lines = [ln for ln in fh.read().splitlines() if ln and not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return {k: data[:, i] for i, k in enumerate(names)}


# --- the ephemerides -----------------------------------------------------------------
def orbit_elements(scenario: Scenario) -> kepler.Elements:
    """Return the Kepler elements of the centre of mass from ``[orbit]``.

    ``orbit.radius`` is the semi-major axis; ``eccentricity`` and ``true_anomaly`` (at
    push-off) as the scenario gives them.
    """
    o = scenario.orbit
    return kepler.Elements(
        semi_major_axis=o.radius, eccentricity=o.eccentricity, inclination=o.inclination,
        raan=o.raan, argument_of_periapsis=o.argument_of_periapsis,
        true_anomaly=o.true_anomaly, mu=o.mu)


def check_exportable_orbit(scenario: Scenario) -> None:
    """Refuse a central body that is not the Earth (EME2000) or no gravity (no orbit)."""
    mu = scenario.orbit.mu
    if mu != EARTH_MU:
        raise ScenarioError(
            f"orbit.mu = {mu!r} is not allowed for ephemerides: they are written in EME2000 "
            f"about the Earth; expected the Earth's mu = {EARTH_MU!r} m^3/s^2")


@dataclass(frozen=True)
class BodyEphemeris:
    """Inertial states of one end body: times since epoch (s), position (m), velocity (m/s).

    ``time`` is rounded to the microsecond (what the OEM writes); ``position`` and
    ``velocity`` have shape (n, 3), EME2000 axes, from the centre of the central body.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray


def body_ephemerides(trajectory) -> dict:
    """Return ``{"lower": BodyEphemeris, "upper": BodyEphemeris, "centre": ...}``.

    From a simulation's samples (module docstring); ``centre`` is the centre of mass on
    its Kepler orbit.
    """
    traj = trajectory
    s = traj.scenario
    check_exportable_orbit(s)
    v = traj.variables
    t = np.asarray(traj.time, dtype=float)
    tw = np.round(t * 1e6) / 1e6  # the epochs the OEM can write
    dt = tw - t
    L, th, ph = v["length"], v["pitch"], v["roll"]
    Ld, thd, phd = v["length_rate"], v["spin_rate"], v["roll_rate"]
    cp, sp, ct, st = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th)
    rel = np.stack([L * cp * ct, L * cp * st, L * sp])  # lower -> upper, orbital frame
    rel_d = np.stack([Ld * cp * ct - L * sp * phd * ct - L * cp * st * thd,
                      Ld * cp * st - L * sp * phd * st + L * cp * ct * thd,
                      Ld * sp + L * cp * phd])
    rel = rel + rel_d * dt  # moved to the written epoch, to first order
    plant = traj.plant
    m1, m2 = (plant.mass_lower, plant.mass_upper) if plant is not None else (1.0, 1.0)
    r_c, v_c = kepler.states(orbit_elements(s), tw)
    Q = kepler.orbital_frames(r_c, v_c)  # (n, 3, 3), columns x y z
    rate = kepler.frame_rate(r_c, v_c)
    out = {"centre": BodyEphemeris(tw, r_c.T.copy(), v_c.T.copy())}
    for name, share in (("lower", -m2 / (m1 + m2)), ("upper", m1 / (m1 + m2))):
        d, dd = share * rel, share * rel_d
        # velocity in the rotating frame plus the frame's rotation, nu' z x d
        dd = dd + np.stack([-rate * d[1], rate * d[0], np.zeros_like(rate)])
        pos = r_c.T + np.einsum("nij,jn->ni", Q, d)
        vel = v_c.T + np.einsum("nij,jn->ni", Q, dd)
        out[name] = BodyEphemeris(tw, pos, vel)
    return out


def _iso(epoch: datetime, seconds: float) -> str:
    when = epoch + timedelta(microseconds=int(round(seconds * 1e6)))
    return when.strftime("%Y-%m-%dT%H:%M:%S.%f")


def write_oem(trajectory, folder: str | Path) -> list[Path]:
    """Write one CCSDS OEM per end body into ``folder`` (created if missing).

    Returns the paths written (``lower.oem``, ``upper.oem``, :data:`BODIES`).
    """
    from astropy.time import Time
    from oem import OrbitEphemerisMessage
    from oem.components import EphemerisSegment, HeaderSection, MetaDataSection

    from tetherdeploy.output_files import make_folder, write_with

    s = trajectory.scenario
    eph = body_ephemerides(trajectory)
    epoch = parse_epoch("orbit.epoch", s.orbit.epoch)
    folder = make_folder(folder)
    created = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")
    written = []
    for name, (file, object_name, object_id) in BODIES.items():
        e = eph[name]
        iso = [_iso(epoch, x) for x in e.time]
        header = HeaderSection({"CCSDS_OEM_VERS": "2.0", "CREATION_DATE": created,
                                "ORIGINATOR": f"tetherdeploy {_version()}"})
        meta = MetaDataSection({
            "OBJECT_NAME": object_name, "OBJECT_ID": object_id, "CENTER_NAME": "EARTH",
            "REF_FRAME": "EME2000", "TIME_SYSTEM": "UTC", "START_TIME": iso[0],
            "STOP_TIME": iso[-1]})
        km, kms = e.position / 1e3, e.velocity / 1e3
        data = (Time(iso, format="isot", scale="utc", precision=6),
                *(km[:, i] for i in range(3)), *(kms[:, i] for i in range(3)))
        message = OrbitEphemerisMessage(header, [EphemerisSegment(meta, data)])
        written.append(write_with(folder / file, lambda p, m=message: m.save_as(p)))
    return written
