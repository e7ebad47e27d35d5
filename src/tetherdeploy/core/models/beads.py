"""Lumped-mass ("bead") tether: the end bodies joined by a chain of point masses.

The cable with mass, resolved: the deployer body ``D`` (the lower body, the first of
the pair) and the far body ``F`` (the upper one) joined by beads and unilateral,
viscously damped spring segments with the cable's ``EF``, each node moving in the
orbital frame with the full Coriolis, Euler and gravity-gradient terms of the
cartesian model (docs/method.md; :mod:`tetherdeploy.core.models.cartesian`)::

    x_i'' =  2 nu' y_i' + nu'' y_i + (nu'^2 + 2 k) x_i + F_i,x / m_i
    y_i'' = -2 nu' x_i' - nu'' x_i + (nu'^2 -   k) y_i + F_i,y / m_i
    z_i'' =                                   - k z_i  + F_i,z / m_i

with the frame turning at the true anomaly's rate ``nu'(t)`` of the Kepler orbit of
the centre of mass and the gravity gradient ``k = mu / r(t)^3``
(:func:`tetherdeploy.core.orbit_motion.kepler_frame`). On a circle (``nu' = omega``,
``nu'' = -0.0``, ``k = omega^2`` exactly) these are the Hill equations,
``3 omega^2 x_i`` and nothing in ``y_i``, bit for bit: ``nu'^2 + 2 k`` rounds to the
same double as ``3 omega^2``, and the ``nu''`` and ``nu'^2 - k`` terms add zeros. Left
out, as in every model: the gradient's terms beyond the linear one, of relative size
``|r_i| / r`` (2e-6 for 15 m in low orbit).

with ``F_i`` the pull of the segments on either side of node ``i``: a segment of
unstretched length ``l_j`` and length ``L_j`` pulls with
``T_j = EF (L_j - l_j) / l_j + c (l / l_j) (L_j' - l_j')`` while taut (clipped at
zero, zero when slack), so the damping of the whole chain in series is the cable's
``c`` on its total stretch rate, as in the elastic model. The positions are taken
from the centre of mass of the whole system: the equations are linear and the
segment forces cancel in pairs, so it stays at the origin (the centre of mass itself
drifts by Clohessy-Wiltshire from its separation velocity, as in every model).

Mesh and pay-out (the scheme)
-----------------------------
The nominal segment length is ``ds = l_F / segments`` (``l_F`` the final unstretched
length of the command, ``[tether] segments``). Every segment is ``ds`` long except the
*deployer segment* next to ``D``, which takes the reel's pay-out: its unstretched
length is ``lambda(t) = l(t) - k ds`` (``k`` full segments), in ``[ds/2, 3 ds/2)``.

Masses: a full segment's ``rho ds`` is lumped half on each of its nodes; the deployer
segment's ``rho lambda`` is lumped on ``D`` together with the cable still on the
reel. So the paid-out cable never changes node: ``D``'s mass is constant between
insertions, and the chain between insertions is a closed system of point masses with
central forces, which conserves momentum and (``mu = 0``) angular momentum exactly.

When ``lambda`` reaches ``3 ds / 2`` a node is inserted: the deployer segment is cut at
the point that leaves ``ds`` on the far side and ``ds / 2`` next to ``D``, on the
straight line between its nodes at the same strain (so every tension is continuous).
Its velocity is that of the cable material there: across the line the segment's
rotation, interpolated; along it the node beyond's, less the stretch rate of the
``ds`` between them (:func:`_material_velocity`). The paid-out cable slides out of
the reel and the whole segment's material moves outward at the pay-out speed; a
velocity interpolated from ``D`` would give the new node a radial deficit of two
thirds of ``lambda'`` and kick the chain's undamped axial modes by about
``lambda' sqrt(EF rho)`` (tens of N at the baseline's 0.8 m/s, against the 77 N at
the end of the deployment: the spurious slack events of the first version, 16, 908
and 1869 at 10, 20 and 40 segments). ``D`` gives up ``rho ds`` (the new full
segment): half to the new node, half to the node beyond. Moving that mass from ``D``
moves the centre of mass and changes the momentum and angular momentum by small amounts
(the lumping at ``D`` overstates the paid-out cable's moment arm); a rigid-body motion
of the whole chain -- a translation, a uniform velocity and a rigid rotation rate
``Omega = I^-1 dH`` about the centre of mass -- gives them back exactly. A rigid motion
changes no segment's length or its rate, so no tension jumps. The insertion is a
discontinuity of the state: :func:`integrate_flight` integrates in legs between
insertions, restarting the integrator at each (as at ``T_F``). After the last one the
mesh is uniform: ``segments`` segments of ``ds``.

Push-off
--------
The chain starts straight, ``ic.length`` between the bodies, in the quasi-static
balance of the spinning chain (each segment carries the centripetal pull of what lies
beyond it: the law's tension profile, lumped), turning as one line
(:func:`initial_state`). Two lumping errors of the deployer segment are of the order
``rho lambda^2``: its moment of inertia (its cable sits on ``D``) and, at the same
length, its equilibrium tension. The line is given the continuous cable's angular
momentum ``I (omega + theta')`` (docs/method.md), which the chain then conserves to
the final spin (so the line starts 1.5e-3 below ``ic.spin_rate`` at 10 segments on
the baseline, 2.6e-4 at 40: a lumped chain cannot match both); the remaining
mismatch of the tension level rings the fundamental axial mode by 0.14 % of the
push-off tension at 10 segments (6 N), 0.08 % at 20 and 0.01 % at 40.

Why not split a node off at the same position and velocity (exact without any
correction)? The new segment between the coincident nodes would start at zero length,
with an unbounded stiffness ``EF / l`` (or a slack coil and a snap): the explicit step
would collapse. The deployer segment here stays between ``ds/2`` and ``3 ds/2``.

State
-----
A fixed maximum of ``segments + 1`` nodes (slots): slot 0 is ``D``, the last slot
``F``; the beads fill the slots next to ``F`` first, and each inserted node takes the
free slot next to the active ones, so nothing is ever renumbered. Inactive slots are
parked at the origin, frozen (zero derivative). Per slot ``i``: position ``node{i}_x``,
``_y``, ``_z`` (m), then all velocities ``node{i}_x_rate`` ... (m/s). The number of
active nodes of a leg is ``params[P_ACTIVE]``; 0 (the library default, and a plain
one-leg integration) means the count at the first value of the command, without
insertions.

The monitor is the smallest stretch ``L_j - l_j`` over the segments (m): any segment
going slack is an event. The tension is that of the deployer segment (at the
deployer's end).

The reel
--------
:func:`model_for` with ``reel=True`` adds two states after the velocities: the
paid-out unstretched length ``l`` (m) and the reel speed (m/s) of the elastic reel
model's servo (:func:`tetherdeploy.core.models.elastic_reel.reel_law`: lag, dead band,
speed and acceleration limits, tension feedback on the deployer segment's elastic
tension against the planned one, program 1 of the table), with its parameters after
the chain's (:data:`P_REEL`). The deployer segment is then ``l - k ds`` with the
reel's ``l`` in place of the command, and a node is inserted when that ``l`` reaches
``(k + 3/2) ds`` (:func:`_flight_with_reel`). The cached functions of this file are
rebuilt after an edit of the modules they inline (``elastic_reel``, ``elastic``,
``reel_table``): their source stamps carry every file of the core
(:mod:`tetherdeploy.compile_cache`, "Source stamps").

References
----------
.. [1] docs/method.md, "System and equations of motion".
.. [2] W. H. Clohessy, R. S. Wiltshire, "Terminal guidance system for satellite
       rendezvous", J. Aerospace Sci. 27 (1960) 653-658.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np
from scipy.optimize import brentq

from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models.elastic_reel import reel_law, reel_parameters
from tetherdeploy.core.models.protocol import (
    N_PARAMS,
    P_DAMPING,
    P_ECCENTRICITY,
    P_EF,
    P_H,
    P_MEAN_ANOMALY,
    P_NODES,
    P_OMEGA,
    P_REDUCED_MASS,
    P_T_FIRST,
    Capabilities,
    FlightSetup,
    InitialConditions,
    Model,
    frame_rate,
)
from tetherdeploy.core.models.reel_table import program_at, programs_at
from tetherdeploy.core.orbit_motion import kepler_frame

__all__ = [
    "DEFAULT_DENSITY",
    "DEFAULT_SEGMENTS",
    "MODEL",
    "P_ACTIVE",
    "P_DENSITY",
    "P_DEPLOYER_MASS",
    "P_FAR_MASS",
    "P_MESH_DS",
    "P_MESH_L0",
    "P_SEGMENTS",
    "bead_parameters",
    "chain",
    "insert_node",
    "insertion_times",
    "integrate_flight",
    "integrate_span",
    "invariants",
    "model_for",
    "monitor",
    "rhs",
]

P_DENSITY = N_PARAMS  #: linear density rho of the cable, kg/m
P_SEGMENTS = N_PARAMS + 1  #: segments of the final length (as a float)
P_ACTIVE = N_PARAMS + 2  #: active nodes of the leg (0: as at the first command value)
P_DEPLOYER_MASS = N_PARAMS + 3  #: deployer body at push-off with the cable on its reel, kg
P_FAR_MASS = N_PARAMS + 4  #: far body, kg
#: Nominal segment length ``ds`` (m) and unstretched length paid out at push-off (m) of
#: the mesh; 0 takes them from the table (``ds`` from its last command value over the
#: segments, the push-off length from its first): a table of one re-planning interval
#: (the closed loop, :mod:`tetherdeploy.core.closed_loop_beads`) has neither.
P_MESH_DS = N_PARAMS + 5
P_MESH_L0 = N_PARAMS + 6
N_BEAD_PARAMS = N_PARAMS + 7
#: First of the reel's entries (lag .. tension gain, as in the elastic reel model),
#: present when the chain carries the reel's states.
P_REEL = N_BEAD_PARAMS
N_BEAD_REEL_PARAMS = N_BEAD_PARAMS + 5

#: Linear density of the library default parameters (the conformance test), kg/m; a
#: flight takes ``[tether] linear_density``.
DEFAULT_DENSITY = 0.02
#: Segments of the default model (``[tether] segments``).
DEFAULT_SEGMENTS = 10


# ---------------------------------------------------------------------------------
# Compiled
# ---------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _mesh(params, table):
    """Return ``(ds, l0, k0)``: nominal segment, first command value, its full segments."""
    last = int(params[P_NODES]) - 1
    ds = params[P_MESH_DS] if params[P_MESH_DS] > 0.0 else table[last, 0] / params[P_SEGMENTS]
    l0 = params[P_MESH_L0] if params[P_MESH_L0] > 0.0 else table[0, 0]
    k0 = int(math.floor(l0 / ds - 0.5))
    if k0 < 0:
        k0 = 0
    return ds, l0, k0


@numba.njit(cache=True, inline="always")
def _active(params, k0):
    n = int(params[P_ACTIVE])
    return n if n > 0 else k0 + 2


@numba.njit(cache=True, inline="always")
def _slot(j, n, n_max):
    """Slot of the ``j``-th active node (0 the deployer, ``n - 1`` the far body)."""
    return 0 if j == 0 else n_max - n + j


@numba.njit(cache=True, inline="always")
def _mass(j, n, params, ds, l0):
    """Mass of the ``j``-th of ``n`` active nodes, kg (see the module docstring)."""
    rho = params[P_DENSITY]
    if j == 0:
        return params[P_DEPLOYER_MASS] + rho * (l0 - (n - 2) * ds)
    if j == n - 1:
        return params[P_FAR_MASS] + (0.5 * rho * ds if n >= 3 else 0.0)
    return 0.5 * rho * ds if j == 1 else rho * ds


@numba.njit(cache=True, inline="always")
def _pay_out(t, y, params, table, n, n_max, ds):
    """Return ``(l, l', v', v_d unclipped, speed clipped, accel clipped)`` of the pay-out.

    With the reel's states (``y.size = 6 n_max + 2``: paid-out length ``l``, m, and
    reel speed, m/s, last) the reel servo of the elastic reel model, its tension
    feedback measuring the deployer segment; otherwise the command (program 0).
    """
    if y.size == 6 * n_max + 2:
        b_ = _slot(1, n, n_max)
        v0 = 3 * n_max
        dx = y[3 * b_] - y[0]
        dy = y[3 * b_ + 1] - y[1]
        dz = y[3 * b_ + 2] - y[2]
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        Ld = (dx * (y[v0 + 3 * b_] - y[v0]) + dy * (y[v0 + 3 * b_ + 1] - y[v0 + 1])
              + dz * (y[v0 + 3 * b_ + 2] - y[v0 + 2])) / L
        l = y[6 * n_max]
        ld, vd, raw, sc, ac, _ = reel_law(
            t, l, y[6 * n_max + 1], l - (n - 2) * ds, L, Ld, params, params[P_REEL],
            params[P_REEL + 1], params[P_REEL + 2], params[P_REEL + 3], params[P_REEL + 4],
            table)
        return l, ld, vd, raw, sc, ac
    l, ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    return l, ld, 0.0, ld, 0.0, 0.0


@numba.njit(cache=True, error_model="numpy")
def rhs(t, y, params, table, dydt):
    """Write the derivative of the chain's positions and velocities at ``t`` (s).

    Written for the explicit stepper's cost, which is this function's (12 calls a
    step): one division per segment (``1 / L``) and four per call (the end masses',
    the deployer segment's and ``1 / ds``); every other quotient is a product with a
    reciprocal computed once. The segment tension is
    :func:`tetherdeploy.core.models.elastic.cable_tension`'s,
    ``EF (L - l_j) / l_j + c (l / l_j) (L_j' - l_j')`` clipped at zero, with the
    quotients so rewritten (the same numbers to rounding).
    """
    ds, l0, k0 = _mesh(params, table)
    n_max = y.size // 6
    n = _active(params, k0)
    l, ld, vd, _, _, _ = _pay_out(t, y, params, table, n, n_max, ds)
    v0 = 3 * n_max
    _, omega, omega_d, k_g = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                          params[P_MEAN_ANOMALY])
    radial = omega * omega + 2.0 * k_g  # 3 omega^2 on a circle, to the last bit
    along = omega * omega - k_g  # exactly 0 on a circle
    EF = params[P_EF]
    c = params[P_DAMPING]
    rho = params[P_DENSITY]
    # reciprocals of the masses (see _mass) and of the segments' unstretched lengths
    inv_full = 1.0 / (rho * ds) if n >= 3 else 0.0
    inv_first = 2.0 * inv_full
    inv_d = 1.0 / (params[P_DEPLOYER_MASS] + rho * (l0 - (n - 2) * ds))
    inv_f = 1.0 / (params[P_FAR_MASS] + (0.5 * rho * ds if n >= 3 else 0.0))
    lam = l - (n - 2) * ds
    inv_lam = 1.0 / lam
    inv_ds = 1.0 / ds
    for i in range(6 * n_max):
        dydt[i] = 0.0
    if y.size == 6 * n_max + 2:
        dydt[6 * n_max] = ld
        dydt[6 * n_max + 1] = vd
    # the segments' pulls, summed as forces in the velocities' slots
    for j in range(n - 1):
        a_ = _slot(j, n, n_max)
        b_ = _slot(j + 1, n, n_max)
        dx = y[3 * b_] - y[3 * a_]
        dy = y[3 * b_ + 1] - y[3 * a_ + 1]
        dz = y[3 * b_ + 2] - y[3 * a_ + 2]
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        if j == 0:
            lj = lam
            inv_lj = inv_lam
            ldj = ld
        else:
            lj = ds
            inv_lj = inv_ds
            ldj = 0.0
        stretch = L - lj
        if not stretch > 0.0:
            continue
        inv_L = 1.0 / L
        ux = y[v0 + 3 * b_] - y[v0 + 3 * a_]
        uy = y[v0 + 3 * b_ + 1] - y[v0 + 3 * a_ + 1]
        uz = y[v0 + 3 * b_ + 2] - y[v0 + 3 * a_ + 2]
        Ld = (dx * ux + dy * uy + dz * uz) * inv_L
        T = EF * stretch * inv_lj + c * l * inv_lj * (Ld - ldj)
        if not T > 0.0:
            continue
        k = T * inv_L
        dydt[v0 + 3 * a_] += k * dx
        dydt[v0 + 3 * a_ + 1] += k * dy
        dydt[v0 + 3 * a_ + 2] += k * dz
        dydt[v0 + 3 * b_] -= k * dx
        dydt[v0 + 3 * b_ + 1] -= k * dy
        dydt[v0 + 3 * b_ + 2] -= k * dz
    for j in range(n):
        s = _slot(j, n, n_max)
        if j == 0:
            inv_m = inv_d
        elif j == n - 1:
            inv_m = inv_f
        elif j == 1:
            inv_m = inv_first
        else:
            inv_m = inv_full
        p = 3 * s
        vx = y[v0 + p]
        vy = y[v0 + p + 1]
        vz = y[v0 + p + 2]
        dydt[p] = vx
        dydt[p + 1] = vy
        dydt[p + 2] = vz
        dydt[v0 + p] = dydt[v0 + p] * inv_m + (2.0 * omega * vy + radial * y[p]
                                               + omega_d * y[p + 1])
        dydt[v0 + p + 1] = dydt[v0 + p + 1] * inv_m + (-2.0 * omega * vx + along * y[p + 1]
                                                       - omega_d * y[p])
        dydt[v0 + p + 2] = dydt[v0 + p + 2] * inv_m - k_g * y[p + 2]


@numba.njit(cache=True, error_model="numpy")
def monitor(t, y, params, table):
    """Return the smallest stretch ``L_j - l_j`` of the segments, m (<= 0: a slack one)."""
    ds, l0, k0 = _mesh(params, table)
    n_max = y.size // 6
    n = _active(params, k0)
    if y.size == 6 * n_max + 2:
        l = y[6 * n_max]
    else:
        l, _, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    least = np.inf
    for j in range(n - 1):
        a_ = _slot(j, n, n_max)
        b_ = _slot(j + 1, n, n_max)
        dx = y[3 * b_] - y[3 * a_]
        dy = y[3 * b_ + 1] - y[3 * a_ + 1]
        dz = y[3 * b_ + 2] - y[3 * a_ + 2]
        lj = l - (n - 2) * ds if j == 0 else ds
        stretch = math.sqrt(dx * dx + dy * dy + dz * dz) - lj
        if stretch < least:
            least = stretch
    return least


@numba.njit(cache=True)
def _pay_outs(times, Y, params, table, active, out):
    ds, _, _ = _mesh(params, table)
    n_max = Y.shape[1] // 6
    for k in range(times.size):
        l, ld, _, raw, sc, ac = _pay_out(times[k], Y[k], params, table, active[k], n_max,
                                         ds)
        out[0, k] = l
        out[1, k] = ld
        out[2, k] = raw
        out[3, k] = sc
        out[4, k] = ac


def pay_out(t, Y, params, table, active) -> np.ndarray:
    """Return the pay-out at the samples: rows ``l`` (m), ``l'`` (m/s), the demanded
    reel speed (m/s), speed and acceleration limit in force (1 or 0).

    ``Y`` holds one state per sample (a single state is taken as one sample) and
    ``active`` the active nodes of each.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    Y = np.ascontiguousarray(np.atleast_2d(Y), dtype=float)
    out = np.full((5, t.size), np.nan)
    act = np.ascontiguousarray(np.broadcast_to(np.asarray(active, dtype=np.int64), t.shape))
    _pay_outs(t, Y, np.ascontiguousarray(params, dtype=float), np.ascontiguousarray(table),
              act, out)
    return out


def has_reel(y) -> bool:
    """True when the state ``y`` (or states, one a row) carries the reel's two states."""
    return np.shape(y)[-1] % 6 == 2


# ---------------------------------------------------------------------------------
# The chain in Python
# ---------------------------------------------------------------------------------
def _mesh_py(params, table):
    last = int(params[P_NODES]) - 1
    ds = float(params[P_MESH_DS] if params[P_MESH_DS] > 0.0
               else table[last, 0] / params[P_SEGMENTS])
    l0 = float(params[P_MESH_L0] if params[P_MESH_L0] > 0.0 else table[0, 0])
    return ds, l0, max(0, int(math.floor(l0 / ds - 0.5)))


def chain(y, params, table, active=None):
    """Return the active nodes of a state: ``(slots, masses, positions, velocities)``.

    ``slots`` (ints, deployer first, far body last), masses (kg), positions (m) and
    velocities (m/s), shape ``(n, 3)``. ``active`` overrides ``params[P_ACTIVE]``.
    """
    ds, l0, k0 = _mesh_py(params, table)
    n_max = y.size // 6
    n = int(active if active is not None else params[P_ACTIVE]) or k0 + 2
    slots = np.array([0] + [n_max - n + j for j in range(1, n)])
    rho = params[P_DENSITY]
    m = np.full(n, rho * ds)
    m[0] = params[P_DEPLOYER_MASS] + rho * (l0 - (n - 2) * ds)
    if n >= 3:
        m[1] = 0.5 * rho * ds
        m[-1] = params[P_FAR_MASS] + 0.5 * rho * ds
    else:
        m[-1] = params[P_FAR_MASS]
    pos = y[:3 * n_max].reshape(n_max, 3)[slots]
    vel = y[3 * n_max:6 * n_max].reshape(n_max, 3)[slots]
    return slots, m, pos, vel


def invariants(y, params, table, active=None):
    """Return total mass (kg), centre of mass (m), momentum (kg m/s) and angular
    momentum about the centre of mass (kg m^2/s) of the active chain."""
    _, m, r, v = chain(y, params, table, active)
    M = m.sum()
    c = (m[:, None] * r).sum(axis=0) / M
    P = (m[:, None] * v).sum(axis=0)
    H = (m[:, None] * np.cross(r - c, v - P / M)).sum(axis=0)
    return M, c, P, H


def _material_velocity(r0, v0, rb, vb, f, lam, ds, lam_rate):
    """Return the velocity of the cable material at ``f`` of the deployer segment, m/s.

    Across the line: the rotation of the segment, interpolated (``f`` from the
    deployer). Along it: the node beyond less the stretch rate of the ``ds`` of cable
    between them, ``ds eps'``: the paid-out cable slides out of the reel at
    ``(1 + eps) lambda'`` and the whole segment's material moves outward with it, so a
    linear interpolation of the velocity (the deployer's along the line at ``f = 0``)
    would give the new node a radial velocity deficit of about ``(1 - f) lambda'`` and a
    kick of order ``lambda' sqrt(EF rho)`` to the axial modes (tens of N at the
    baseline's 0.8 m/s: the spurious slack events of the first version).
    """
    d = rb - r0
    L = float(np.linalg.norm(d))
    e = d / L
    strain = L / lam - 1.0
    strain_rate = (float(np.dot(vb - v0, e)) - (1.0 + strain) * lam_rate) / lam
    v = v0 + f * (vb - v0)
    along = float(np.dot(vb, e)) - ds * strain_rate
    return v + (along - float(np.dot(v, e))) * e


def insert_node(y, params, table, t):
    """Insert a node next to the deployer at ``t`` (s); return the new state and params.

    The scheme of the module docstring: the deployer segment is cut at the same strain,
    ``D`` gives up ``rho ds`` (half to the new node, half to the node beyond), and a
    rigid-body motion of the chain restores the centre of mass, the momentum and the
    angular momentum about the centre of mass.
    """
    ds, l0, k0 = _mesh_py(params, table)
    n_max = y.size // 6
    n = int(params[P_ACTIVE]) or k0 + 2
    if n >= n_max:
        raise ValueError(f"no free node slot: {n} of {n_max} active")
    l, l_rate = (float(x) for x in pay_out(t, y, params, table, n)[:2, 0])
    M0, c0, P0, H0 = invariants(y, params, table, n)
    new = y.copy()
    pos = new[:3 * n_max].reshape(n_max, 3)
    vel = new[3 * n_max:6 * n_max].reshape(n_max, 3)
    lam = l - (n - 2) * ds
    beyond = n_max - n + 1  # the first node beyond the deployer segment
    f = (lam - ds) / lam  # the new node leaves lam - ds on the deployer side
    slot = n_max - n
    pos[slot] = pos[0] + f * (pos[beyond] - pos[0])
    vel[slot] = _material_velocity(pos[0], vel[0], pos[beyond], vel[beyond], f, lam, ds,
                                   l_rate)
    p2 = params.copy()
    p2[P_ACTIVE] = n + 1
    # Rigid-body correction: translation, uniform velocity, rotation rate.
    _, m, r, v = chain(new, p2, table)
    slots = np.array([0] + [n_max - n - 1 + j for j in range(1, n + 1)])
    M = m.sum()
    c = (m[:, None] * r).sum(axis=0) / M
    pos[slots] += c0 - c
    vel[slots] += (P0 - (m[:, None] * v).sum(axis=0)) / M
    _, m, r, v = chain(new, p2, table)
    Vc = P0 / M
    H = (m[:, None] * np.cross(r - c0, v - Vc)).sum(axis=0)
    rel = r - c0
    inertia = (m[:, None, None] * ((rel * rel).sum(axis=1)[:, None, None] * np.eye(3)
                                   - rel[:, :, None] * rel[:, None, :])).sum(axis=0)
    # Least squares, not solve: nodes on one straight line (a planar chain of three at
    # the first insertion) have no inertia about it, and no angular momentum about it
    # either; the minimum-norm rotation rate is then the exact one.
    Omega = np.linalg.lstsq(inertia, H0 - H, rcond=None)[0]
    vel[slots] += np.cross(Omega, rel)
    return new, p2


def bead_parameters(base: np.ndarray, *, linear_density: float = DEFAULT_DENSITY,
                    segments: int = DEFAULT_SEGMENTS, deployer_mass: float | None = None,
                    far_mass: float | None = None, active: int = 0,
                    reel: dict | None = None, segment_length: float = 0.0,
                    initial_paid_out: float = 0.0) -> np.ndarray:
    """Return the bead model's ``params``: the common vector and the chain's entries.

    ``deployer_mass`` and ``far_mass`` (kg) default to twice the reduced mass (equal
    end bodies); ``active`` 0 takes the node count of the first command value.
    ``reel``: the keyword arguments of
    :func:`tetherdeploy.core.models.elastic_reel.reel_parameters` (``lag``, s,
    ``max_speed``, m/s, ``max_accel``, m/s^2, ``dead_band``, m, ``tension_gain``,
    (m/s)/N) for a chain paid out by the reel servo (:func:`model_for` with
    ``reel=True``); None for the ideal reel. ``segment_length`` (the mesh's ``ds``, m)
    and ``initial_paid_out`` (the unstretched length paid out at push-off, m): 0 takes
    them from the table flown (:data:`P_MESH_DS`).
    """
    m = 2.0 * float(base[P_REDUCED_MASS])
    p = np.empty(N_BEAD_PARAMS if reel is None else N_BEAD_REEL_PARAMS)
    p[:N_PARAMS] = base[:N_PARAMS]
    p[P_DENSITY] = linear_density
    p[P_SEGMENTS] = float(segments)
    p[P_ACTIVE] = float(active)
    p[P_DEPLOYER_MASS] = m if deployer_mass is None else deployer_mass
    p[P_FAR_MASS] = m if far_mass is None else far_mass
    p[P_MESH_DS] = segment_length
    p[P_MESH_L0] = initial_paid_out
    if reel is not None:
        p[P_REEL:] = reel_parameters(base, **reel)[N_PARAMS:]
    return p


def _field_along(u, du, omega, frame=None):
    """Return ``B`` (1/s^2): the outward pull per unit mass and metre along the line.

    A point at ``rho`` along the unit vector ``u`` turning at ``du`` (its rate in the
    Hill frame) needs ``-rho |du|^2`` along ``u`` to stay on the line; the Coriolis and
    gravity-gradient terms of the equations of motion give it ``rho (a . u)`` with
    ``a`` those terms at ``(u, du)``. The tension must supply the difference,
    ``-B rho``. Planar: ``B = (omega + theta')^2 + omega^2 (3 cos^2 theta - 1)``, the
    law's bracket (docs/method.md, "Tension along the cable"). ``frame``: the orbital
    frame's ``(nu', nu'', mu / r^3)`` of an elliptic orbit (rad/s, rad/s^2, 1/s^2), the
    terms of :func:`rhs`; None, the circle of rate ``omega``.
    """
    if frame is None:
        a = np.array([2.0 * omega * du[1] + 3.0 * omega * omega * u[0],
                      -2.0 * omega * du[0], -omega * omega * u[2]])
    else:
        w, wd, k = frame
        a = np.array([2.0 * w * du[1] + (w * w + 2.0 * k) * u[0] + wd * u[1],
                      -2.0 * w * du[0] + (w * w - k) * u[1] - wd * u[0], -k * u[2]])
    return float(np.dot(du, du) + np.dot(a, u))


def _spinning_profile(m, lengths, L, B, EF):
    """Return the nodes' distances from the deployer along a straight spinning chain, m.

    The quasi-static balance of each node, ``T_in - T_out = m_j B r_j`` (``r_j`` from
    the centre of mass; the far body ``T = m B r``), gives the tensions' shape; their
    level is set by the total length ``L``: ``sum l_j (1 + T_j / EF) = L``, so a length
    off the design's (an initial error) is a uniform extra stretch, as in the elastic
    model. Solved by fixed point (the strain moves the masses by under 2 %; it
    contracts by about the strain). ``B`` only picks the shape's sign; returns the
    uniform strain if the chain is not taut (``L <= sum l_j``) or not spinning.
    """
    s = np.concatenate([[0.0], np.cumsum(lengths)]) * (L / lengths.sum())
    if not (L > lengths.sum() and B > 0.0):
        return s
    M = m.sum()
    for _ in range(100):
        r = s - np.dot(m, s) / M
        # the shape for B = 1: from the far body in, T_in = T_out + m_j r_j
        shape = np.cumsum((m * r)[::-1])[::-1][1:]
        beta = EF * (L - lengths.sum()) / np.dot(lengths, shape)
        new = np.concatenate([[0.0], np.cumsum(lengths * (1.0 + beta * shape / EF))])
        if np.max(np.abs(new - s)) <= 1e-15 * L:
            return new
        s = new
    return s


def initial_state(ic: InitialConditions, params=None, table=None) -> np.ndarray:
    """Return the chain at push-off: straight, in its spinning equilibrium, turning as one.

    The nodes lie on the line from ``D`` to ``F`` at the strain of the quasi-static
    balance of the spinning chain (:func:`_spinning_profile`: each segment carries the
    centripetal pull of the cable and body beyond it, the tension profile of
    docs/method.md, "A cable with mass", lumped), with the distance between the bodies
    ``ic.length``. A uniform strain instead leaves every segment off that profile by
    up to the tension's variation along the cable (28 N at push-off on the 0.05 kg/m
    baseline), which rings the chain's undamped axial modes. The velocities are those
    of the line's rotation and stretch, in proportion to each node's distance from the
    centre of mass, which is at rest at the origin.
    """
    if params is None or table is None:
        raise ValueError("the bead model needs params and table to build its chain")
    ds, l0, k0 = _mesh_py(params, table)
    n_max = int(params[P_SEGMENTS]) + 1
    n = int(params[P_ACTIVE]) or k0 + 2
    ct, st = math.cos(ic.pitch), math.sin(ic.pitch)
    cp, sp = math.cos(ic.roll), math.sin(ic.roll)
    u = np.array([cp * ct, cp * st, sp])
    du_dtheta = np.array([-cp * st, cp * ct, 0.0])
    du_dphi = np.array([-sp * ct, -sp * st, cp])
    du = ic.spin_rate * du_dtheta + ic.roll_rate * du_dphi
    dr = ic.length_rate * u + ic.length * du
    lam = l0 - (n - 2) * ds
    lengths = np.concatenate([[lam], np.full(n - 2, ds)])
    y = np.zeros(6 * n_max)
    slots, m, _, _ = chain(y, params, table, n)
    omega = float(params[P_OMEGA])
    frame = None
    if params[P_ECCENTRICITY] != 0.0:  # the frame's rate and gradient at push-off
        frame = kepler_frame(0.0, float(params[P_ECCENTRICITY]), omega,
                             float(params[P_MEAN_ANOMALY]))[1:]
        omega = frame[0]
    s = _spinning_profile(m, lengths, ic.length, _field_along(u, du, omega, frame),
                          float(params[P_EF]))
    sigma = (s - np.dot(m, s) / m.sum()) / ic.length
    # The angular momentum of the continuous cable: lumping the deployer segment's
    # cable on D overstates the moment of inertia by about rho lambda^2 |r_D| (8e-4 of
    # it at push-off on the baseline, 10 or 20 segments), and the (nearly conserved)
    # angular momentum carries that error to the final spin. The line turns at the
    # rate that gives the chain the straight uniform cable's I (omega + theta').
    rho = float(params[P_DENSITY])
    m1, m2, mc = float(params[P_DEPLOYER_MASS]), float(params[P_FAR_MASS]), rho * l0
    inertia = ic.length ** 2 * (m1 * m2 + (m1 + m2) * mc / 3.0 + mc * mc / 12.0) / (
        m1 + m2 + mc)
    lumped = ic.length ** 2 * float(np.dot(m, sigma * sigma))
    w = np.cross(u, du) + np.array([0.0, 0.0, omega])
    w -= np.dot(w, u) * u
    du = np.cross(inertia / lumped * w - np.array([0.0, 0.0, omega]), u)
    dr = ic.length_rate * u + ic.length * du
    pos = y[:3 * n_max].reshape(n_max, 3)
    vel = y[3 * n_max:6 * n_max].reshape(n_max, 3)
    pos[slots] = sigma[:, None] * (ic.length * u)
    vel[slots] = sigma[:, None] * dr
    if params.size == N_BEAD_REEL_PARAMS:  # the reel starts on the command
        l_c, v_c, _ = program_at(np.ascontiguousarray(table), 0, params[P_T_FIRST],
                                 params[P_H], params[P_NODES], params[P_T_FIRST])
        y = np.concatenate([y, [l_c, v_c]])
    return y


def _relative(Y):
    n_max = Y.shape[1] // 6
    r = Y[:, 3 * (n_max - 1):3 * n_max] - Y[:, 0:3]
    v = Y[:, 3 * n_max + 3 * (n_max - 1):6 * n_max] - Y[:, 3 * n_max:3 * n_max + 3]
    return r, v


def spherical(t, Y, params, table, pitch0: float = 0.0) -> dict:
    """Return the common spherical view of the line between the end bodies.

    The length is the distance between the bodies, the pitch and spin those of the
    line between them; the pitch is unwrapped from the samples (see the cartesian
    model).
    """
    r, v = _relative(Y)
    x, y, z = r.T
    vx, vy, vz = v.T
    rho2 = x * x + y * y
    rho = np.sqrt(rho2)
    L = np.sqrt(rho2 + z * z)
    rho_d = (x * vx + y * vy) / rho
    with np.errstate(invalid="ignore", divide="ignore"):
        pitch = np.unwrap(np.arctan2(y, x))
        if pitch.size:
            pitch += 2.0 * np.pi * np.round((pitch0 - pitch[0]) / (2.0 * np.pi))
        return {
            "length": L,
            "length_rate": (x * vx + y * vy + z * vz) / L,
            "pitch": pitch,
            "spin_rate": (x * vy - y * vx) / rho2,
            "roll": np.arctan2(z, rho),
            "roll_rate": (rho * vz - z * rho_d) / (L * L),
        }


def _deployer_tension(t, Y, params, table, active):
    """Tension of the deployer segment at the samples, N (``active`` per sample)."""
    ds, _, _ = _mesh_py(params, table)
    n_max = Y.shape[1] // 6
    l, ld = pay_out(t, Y, params, table, active)[:2] if t.size else np.zeros((2, 0))
    beyond = n_max - active + 1
    rows = np.arange(t.size)
    pos = Y[:, :3 * n_max].reshape(-1, n_max, 3)
    vel = Y[:, 3 * n_max:6 * n_max].reshape(-1, n_max, 3)
    d = pos[rows, beyond] - pos[:, 0]
    u = vel[rows, beyond] - vel[:, 0]
    L = np.sqrt(np.sum(d * d, axis=1))
    Ld = np.sum(d * u, axis=1) / L
    lam = l - (active - 2) * ds
    stretch = L - lam
    T = params[P_EF] * stretch / lam + params[P_DAMPING] * (l / lam) * (Ld - ld)
    return np.where(stretch > 0.0, np.maximum(T, 0.0), 0.0)


def _active_of(params, table, n_samples):
    ds, l0, k0 = _mesh_py(params, table)
    return np.full(n_samples, int(params[P_ACTIVE]) or k0 + 2)


def tension(t, Y, params, table) -> np.ndarray:
    """Return the tension at the deployer's end at the samples (one leg), N."""
    t = np.asarray(t, dtype=float)
    return _deployer_tension(t, Y, params, table, _active_of(params, table, t.size))


def transverse_deflection(Y, active) -> np.ndarray:
    """Return the largest distance of a node from the line between the bodies, m."""
    n_max = Y.shape[1] // 6
    pos = Y[:, :3 * n_max].reshape(-1, n_max, 3)
    r = pos[:, -1] - pos[:, 0]
    e = r / np.linalg.norm(r, axis=1)[:, None]
    rel = pos - pos[:, :1]
    along = np.sum(rel * e[:, None, :], axis=2)
    dist = np.linalg.norm(rel - along[:, :, None] * e[:, None, :], axis=2)
    slots = np.arange(n_max)[None, :]
    parked = (slots > 0) & (slots < n_max - active[:, None] + 1)
    dist[parked] = 0.0
    return dist.max(axis=1)


# ---------------------------------------------------------------------------------
# Flight in legs between insertions
# ---------------------------------------------------------------------------------
def insertion_times(params, table, T_F: float) -> np.ndarray:
    """Return the times (s, in ``(0, T_F)``) at which a node is inserted.

    The deployer segment reaches ``3 ds / 2`` when the command ``l(t)`` reaches
    ``(k + 3/2) ds`` with ``k`` full segments; the first upward crossing of each.

    Raises
    ------
    ValueError
        If the reel takes cable back in so far that the deployer segment would fall
        below ``ds / 4`` after an insertion (nodes are never removed).
    """
    ds, l0, k0 = _mesh_py(params, table)
    n_seg = int(params[P_SEGMENTS])
    grid = params[[P_T_FIRST, P_H, P_NODES]]
    tg = np.linspace(0.0, T_F, max(2, 4 * int(params[P_NODES])))
    lg = programs_at(table, grid, 0, tg)[0]

    def l_at(s):
        return float(program_at(table, 0, grid[0], grid[1], grid[2], s)[0])

    times = []
    start = 0
    for k in range(k0, n_seg - 1):
        target = (k + 1.5) * ds
        above = np.flatnonzero(lg[start:] >= target)
        if not above.size:
            break
        i = start + int(above[0])
        if i == 0:
            times.append(0.0)
            continue
        ti = brentq(lambda s, g=target: l_at(s) - g, tg[i - 1], tg[i], xtol=1e-14,
                    rtol=4 * np.finfo(float).eps)
        times.append(ti)
        start = i
        if np.min(lg[i:]) - (k + 1) * ds < 0.25 * ds:
            raise ValueError("the reel takes cable back in: the deployer segment would "
                             "fall below a quarter of a segment after a node insertion")
    return np.array(times)


def integrate_flight(y0, t_eval, T_F, params, table, rtol, atol, max_steps, on_time=None):
    """Integrate the chain over ``t_eval`` in legs: between insertions and at ``T_F``.

    Returns ``(Y, nsteps, nfev, status, n_events, t_first_event, active)`` as
    :func:`tetherdeploy.core.integrate.integrate`, with ``active`` the number of
    active nodes at each sample. The insertion times are those of
    :func:`insertion_times`; a sample at an insertion belongs to the leg before it.
    ``on_time(t)``, if given, is called with the time reached (s) after each leg (a
    progress report; it does not change the run).
    """
    t_eval = np.asarray(t_eval, dtype=float)
    if has_reel(y0):
        return _flight_with_reel(y0, t_eval, T_F, params, table, rtol, atol, max_steps,
                                 on_time)
    inserts = [float(s) for s in insertion_times(params, table, T_F)]
    if inserts and inserts[0] == 0.0:
        raise ValueError("the first command value already needs a node insertion")
    bounds = [0.0, *inserts, T_F, float(t_eval[-1])]
    n_max = y0.size // 6
    Y = np.full((t_eval.size, y0.size), np.nan)
    active = np.zeros(t_eval.size, dtype=int)
    p = params.copy()
    ds, l0, k0 = _mesh_py(p, table)
    if not p[P_ACTIVE]:
        p[P_ACTIVE] = k0 + 2
    y = np.asarray(y0, dtype=float).copy()
    nsteps = nfev = n_events = 0
    t_first = math.nan
    status = 0
    for leg in range(len(bounds) - 1):
        a, b = bounds[leg], bounds[leg + 1]
        if b <= a and leg > 0:
            continue
        sel = (t_eval > a) & (t_eval <= b) if leg else (t_eval <= b)
        times = t_eval[sel]
        if not times.size or times[-1] < b:
            times = np.append(times, b)
        Yl, ns, nf, status, ne, tf = integrate(
            rhs, monitor, a, y, times, p, table, rtol, atol,
            max_steps=max(0, max_steps - nsteps))
        nsteps += ns
        nfev += nf
        n_events += ne
        if math.isnan(t_first) and ne:
            t_first = tf
        k = int(np.count_nonzero(sel))
        Y[sel] = Yl[:k]
        active[sel] = int(p[P_ACTIVE])
        if on_time is not None:
            on_time(b)
        if status != 0:
            break
        y = Yl[-1].copy()
        if leg < len(inserts) and int(p[P_ACTIVE]) < n_max:
            y, p = insert_node(y, p, table, b)
    active[active == 0] = int(p[P_ACTIVE])
    return Y, nsteps, nfev, status, n_events, t_first, active


#: Search samples per chunk of a reel flight (where the paid-out length is checked).
SEARCH_SAMPLES = 64


def _flight_with_reel(y0, t_eval, T_F, params, table, rtol, atol, max_steps, on_time=None):
    """:func:`integrate_flight` for a chain paid out by the reel servo.

    The insertions follow the reel's own paid-out length ``l`` (a state), not the
    command: each leg is integrated in chunks of a quarter of a segment at the
    command's top speed, ``l`` checked at :data:`SEARCH_SAMPLES` dense-output samples
    of each; where it first reaches ``(k + 3/2) ds`` the crossing time is interpolated
    linearly between the two samples (within micrometres of the ``3 ds / 2``: the cut
    takes the actual ``lambda``) and the leg is flown again from the chunk's start to
    it, so that the slack events and the samples are those of the chain before the
    insertion. Restarts as in :func:`integrate_flight`, at ``T_F`` too.

    Raises
    ------
    ValueError
        If the reel takes cable back in until the deployer segment is shorter than a
        quarter of a segment (nodes are never removed).
    """
    ds, l0, k0 = _mesh_py(params, table)
    n_max = y0.size // 6
    p = params.copy()
    if not p[P_ACTIVE]:
        p[P_ACTIVE] = k0 + 2
    grid = params[[P_T_FIRST, P_H, P_NODES]]
    top = float(np.max(np.abs(programs_at(
        table, grid, 0, np.linspace(0.0, T_F, max(2, 4 * int(params[P_NODES]))))[1])))
    chunk = 0.25 * ds / top if top > 0.0 else T_F
    Y = np.full((t_eval.size, y0.size), np.nan)
    active = np.zeros(t_eval.size, dtype=int)
    _, (_, p, nsteps, nfev, status, n_events, t_first) = _fly_chunks(
        y0, p, table, 0.0, (T_F, float(t_eval[-1])), chunk, ds,
        lambda t, Ys, q, n: np.atleast_2d(Ys)[:, 6 * n_max],  # the reel's own state
        t_eval, Y, active, rtol, atol, max_steps, on_time)
    active[active == 0] = int(p[P_ACTIVE])
    return Y, nsteps, nfev, status, n_events, t_first, active


def _fly_chunks(y, p, table, a, stops, chunk, ds, paid_at, t_eval, Y, active,
                rtol, atol, max_steps, on_time=None):
    """Fly the chain from ``a`` (s) to ``stops[-1]`` (s), inserting nodes on the way.

    The legs of :func:`_flight_with_reel` and :func:`integrate_span`: chunks of at most
    ``chunk`` (s) that end at each of ``stops`` (a restart there), the paid-out length
    ``paid_at(t, Y, params, n)`` (m, one value per state of ``Y``, a single state taken
    as one sample) checked at :data:`SEARCH_SAMPLES` dense-output samples of each, the
    crossing of ``(k + 3/2) ds`` interpolated linearly and the chunk flown again up to
    it (the cut takes the actual ``lambda``). The samples of ``t_eval`` flown are written
    into ``Y`` and their active node counts into ``active``; ``p`` itself is not changed.
    ``on_time(t)``, if given, gets the time reached (s) after each chunk.

    Returns
    -------
    (indices, (y_end, params_end, nsteps, nfev, status, n_events, t_first_event))
        The samples written, in order, and the state and parameters at the end.

    Raises
    ------
    ValueError
        If the deployer segment falls below a quarter of a segment.
    """
    n_max = y.size // 6
    t_end = stops[-1]
    y = np.asarray(y, dtype=float).copy()
    t_cur = a
    nsteps = nfev = n_events = status = 0
    t_first = math.nan
    written = []

    def fly(a_, b_, search):
        sel = (t_eval > a_) & (t_eval <= b_) if a_ > 0.0 else (t_eval <= b_)
        times = np.union1d(t_eval[sel], search) if search.size else t_eval[sel]
        if not times.size or times[-1] < b_:
            times = np.append(times, b_)
        out = integrate(rhs, monitor, a_, y, times, p, table, rtol, atol,
                        max_steps=max(0, max_steps - nsteps))
        return sel, times, out

    while status == 0 and t_cur < t_end:
        n = int(p[P_ACTIVE])
        bound = next(x for x in stops if t_cur < x)
        target = (n - 0.5) * ds if n < n_max else math.inf  # (k + 3/2) ds, k = n - 2
        e = min(bound, t_cur + chunk) if n < n_max else bound
        search = np.linspace(t_cur, e, SEARCH_SAMPLES + 1)[1:] if n < n_max else np.zeros(0)
        sel, times, (Yl, ns, nf, status, ne, tf) = fly(t_cur, e, search)
        nsteps += ns
        nfev += nf
        paid = paid_at(times, Yl, p, n)
        if np.nanmin(paid) - (n - 2) * ds < 0.25 * ds:
            raise ValueError("the reel takes cable back in: the deployer segment falls "
                             "below a quarter of a segment (nodes are never removed)")
        crossing = np.flatnonzero(paid >= target) if status == 0 else np.zeros(0, int)
        if crossing.size:  # fly again up to the interpolated crossing
            i = int(crossing[0])
            ta, la = (times[i - 1], paid[i - 1]) if i else (t_cur, paid_at(t_cur, y, p, n)[0])
            tb, lb = times[i], paid[i]
            e = float(ta + (tb - ta) * (target - la) / (lb - la)) if lb > la else float(tb)
            if e > t_cur:
                sel, times, (Yl, ns, nf, status, ne, tf) = fly(t_cur, e, np.zeros(0))
                nsteps += ns
                nfev += nf
            else:
                sel, ne = np.zeros(t_eval.size, bool), 0
        n_events += ne
        if math.isnan(t_first) and ne:
            t_first = tf
        idx = np.searchsorted(times, t_eval[sel])
        Y[sel] = Yl[idx]
        active[sel] = n
        written.append(np.flatnonzero(sel))
        if status != 0:
            break
        if e > t_cur:
            y = Yl[-1].copy()
        t_cur = e
        if on_time is not None:
            on_time(t_cur)
        if crossing.size:
            y, p = insert_node(y, p, table, t_cur)
    indices = np.concatenate(written) if written else np.zeros(0, int)
    return indices, (y, p, nsteps, nfev, status, n_events, t_first)


def integrate_span(y, params, table, a, b, t_eval, Y, active, rtol, atol, max_steps,
                   on_time=None):
    """Integrate the chain from ``a`` to ``b`` (s) on one table, inserting nodes on the way.

    The legs of :func:`_flight_with_reel` for either pay-out (the reel's state or, ideal
    reel, the command): chunks of a quarter of a segment at the table's top speed, the
    paid-out length checked at :data:`SEARCH_SAMPLES` dense-output samples of each, the
    crossing of ``(k + 3/2) ds`` interpolated linearly and the chunk flown again up to
    it (the cut takes the actual ``lambda``). The samples of ``t_eval`` in ``(a, b]``
    (``[0, b]`` from ``a = 0``) are written into ``Y`` and their active node counts into
    ``active``. Used by the closed loop (:mod:`tetherdeploy.core.closed_loop_beads`), whose
    table changes at every re-plan. ``on_time(t)``, if given, gets the time reached (s)
    after each chunk.

    Returns
    -------
    (indices, (y_end, params_end, nsteps, nfev, status, n_events, t_first_event))
        The samples written, and the state and parameters at ``b`` (``params`` itself is
        not changed).

    Raises
    ------
    ValueError
        If the deployer segment falls below a quarter of a segment (nodes are never
        removed).
    """
    ds, _, _ = _mesh_py(params, table)
    n_max = y.size // 6
    p = params.copy()
    grid = p[[P_T_FIRST, P_H, P_NODES]]
    top = float(np.max(np.abs(programs_at(
        table, grid, 0, np.linspace(a, b, max(2, 4 * int(p[P_NODES]))))[1])))
    if has_reel(y):  # the reel may run faster than the command for a while
        top = max(top, abs(float(y[6 * n_max + 1])))
    chunk = 0.25 * ds / top if top > 0.0 else b - a
    return _fly_chunks(y, p, table, a, (b,), chunk, ds,
                       lambda t, Ys, q, n: pay_out(t, Ys, q, table, n)[0],
                       t_eval, Y, active, rtol, atol, max_steps, on_time)


def flight_outputs(t, Y, params, table, active) -> dict:
    """Return the run's outputs: the deployer-end tension, the pay-out and the command
    (the same keys as the elastic models': ``reel_length``, m, ``tracking_error``
    command minus paid out, m, ``reel_speed``, m/s, the limits in force), the
    deflection."""
    grid = params[[P_T_FIRST, P_H, P_NODES]]
    command = programs_at(table, grid, 0, t) if t.size else np.zeros((3, 0))
    with np.errstate(all="ignore"):
        T = _deployer_tension(t, Y, params, table, active)
        deflection = transverse_deflection(Y, active)
        paid = pay_out(t, Y, params, table, active) if t.size else np.zeros((5, 0))
    return {"tension": T, "reel_length": paid[0], "reel_command": command[0],
            "tracking_error": command[0] - paid[0], "reel_speed": paid[1],
            "speed_saturated": paid[3] > 0.5, "accel_saturated": paid[4] > 0.5,
            "transverse_deflection": deflection, "active_nodes": active.astype(float)}


# ---------------------------------------------------------------------------------
# The model's hooks (:class:`~tetherdeploy.core.models.protocol.Model`)
# ---------------------------------------------------------------------------------
def setup(s: FlightSetup) -> tuple[Model, np.ndarray, np.ndarray]:
    """Return the chain of ``s.segments`` (with the reel's states when ``s.reel``), its
    parameters from the plant and its push-off state."""
    spec = model_for(int(s.segments), reel=s.reel is not None)
    params = bead_parameters(
        s.base, linear_density=s.linear_density, segments=int(s.segments),
        deployer_mass=s.deployer_mass, far_mass=s.far_mass, reel=s.reel)
    if s.closed_loop:  # the mesh of the design's command: each re-planned interval's
        # table holds only that interval (P_MESH_DS)
        params[P_MESH_DS], params[P_MESH_L0], _ = _mesh_py(params, s.table)
    return spec, params, spec.initial_state(s.initial, params, s.table)


def fly(y0, t_eval, T_F, params, table, rtol, atol, max_steps, on_time=None):
    """Fly the chain open loop in legs between node insertions (:func:`integrate_flight`)
    and return ``(Y, outputs, nsteps, nfev, status, n_events, t_first)``."""
    Y, nsteps, nfev, status, n_events, t_first, active = integrate_flight(
        y0, t_eval, T_F, params, table, rtol, atol, max_steps, on_time)
    return (Y, flight_outputs(t_eval, Y, params, table, active), nsteps, nfev, status,
            n_events, t_first)


def fly_closed(y0, t_eval, params, table, replan, noise, *, reel, rtol, atol,
               max_steps=10_000_000, on_time=None):
    """Fly the chain under closed-loop re-planning with the law of a cable with mass
    (:func:`tetherdeploy.core.closed_loop_beads.fly_closed_loop_beads`)."""
    from tetherdeploy.core.closed_loop_beads import fly_closed_loop_beads  # imports this

    return fly_closed_loop_beads(y0, t_eval, params, table, replan, noise, reel=reel,
                                 rtol=rtol, atol=atol, max_steps=max_steps, on_time=on_time)


def _groups(Y, params, table, active):
    """Yield ``(rows, n, masses, positions, velocities)`` per run of samples with ``n``
    active nodes: masses (kg, shape (n,)), positions (m) and velocities (m/s) of the
    active nodes about the centre of mass and its velocity, shape (k, n, 3)."""
    n_max = Y.shape[1] // 6
    active = np.asarray(active).astype(int)
    for n in np.unique(active):
        rows = np.flatnonzero(active == n)
        slots, m, _, _ = chain(Y[rows[0]], params, table, int(n))
        pos = Y[rows, :3 * n_max].reshape(-1, n_max, 3)[:, slots]
        vel = Y[rows, 3 * n_max:6 * n_max].reshape(-1, n_max, 3)[:, slots]
        M = m.sum()
        pos = pos - np.einsum("i,kia->ka", m, pos)[:, None, :] / M
        vel = vel - np.einsum("i,kia->ka", m, vel)[:, None, :] / M
        yield rows, int(n), m, pos, vel


def angular_momentum(t, Y, params, table, variables) -> np.ndarray:
    """Return the chain's inertial angular momentum about the orbit normal (``z``) about
    its centre of mass, kg m^2/s: ``sum m_i [(r_i x v_i)_z + omega (x_i^2 + y_i^2)]``,
    ``omega`` the orbital frame's rate (``nu'(t)`` in an elliptic orbit).

    Conserved without gravity, across the node insertions too (they give back the
    angular momentum the moved mass changes, see the module docstring).
    """
    omega = np.broadcast_to(frame_rate(t, params), np.shape(t))
    out = np.full(Y.shape[0], np.nan)
    with np.errstate(all="ignore"):
        for rows, _, m, r, v in _groups(Y, params, table, variables["active_nodes"]):
            x, y = r[..., 0], r[..., 1]
            w = omega[rows][:, None]
            out[rows] = ((x * v[..., 1] - y * v[..., 0] + w * (x * x + y * y)) @ m)
    return out


def jacobi_integral(t, Y, params, table, variables) -> np.ndarray:
    """Return the chain's Jacobi-like energy about its centre of mass, J.

    ``sum m_i [|v_i|^2 / 2 - 3 omega^2 x_i^2 / 2 + omega^2 z_i^2 / 2] + sum_j EF
    (L_j - l_j)^2 / (2 l_j)`` over the taut segments (the deployer segment's ``l_j``
    from the paid-out ``variables["reel_length"]``); conserved at a constant paid-out
    length without damping (the free phase), on a circle (``omega`` the orbital rate;
    in an elliptic orbit the frame's rate changes and no such energy is conserved).
    """
    omega = params[P_OMEGA]
    EF = params[P_EF]
    ds, _, _ = _mesh_py(params, table)
    paid = np.asarray(variables["reel_length"], dtype=float)
    out = np.full(Y.shape[0], np.nan)
    with np.errstate(all="ignore"):
        for rows, n, m, r, v in _groups(Y, params, table, variables["active_nodes"]):
            kinetic = 0.5 * np.sum(v * v, axis=2) @ m
            potential = (-1.5 * omega**2 * r[..., 0] ** 2 + 0.5 * omega**2 * r[..., 2] ** 2) @ m
            L = np.linalg.norm(np.diff(r, axis=1), axis=2)  # (k, n - 1)
            lj = np.full(L.shape, ds)
            lj[:, 0] = paid[rows] - (n - 2) * ds
            stretch = np.maximum(L - lj, 0.0)
            out[rows] = kinetic + potential + np.sum(EF * stretch**2 / (2.0 * lj), axis=1)
    return out


def extra_outputs(variables) -> dict:
    """Return ``max_transverse_deflection``: the largest distance of a node from the
    line between the bodies over the run, m."""
    return {"max_transverse_deflection": float(np.nanmax(variables["transverse_deflection"]))}


# ---------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------
@functools.cache
def model_for(segments: int, reel: bool = False) -> Model:
    """Return the bead model with ``segments`` segments of the final length.

    ``reel``: the chain is paid out by the reel servo, whose paid-out length
    ``reel_length`` (m) and speed ``reel_speed`` (m/s) are its last two states.
    """
    n_max = int(segments) + 1
    names = tuple(f"node{i}_{a}" for i in range(n_max) for a in "xyz")
    names += tuple(f"node{i}_{a}_rate" for i in range(n_max) for a in "xyz")
    units = ("m",) * (3 * n_max) + ("m/s",) * (3 * n_max)
    if reel:
        names += ("reel_length", "reel_speed")
        units += ("m", "m/s")
    return Model(
        name="beads",
        description="lumped-mass cable: beads and spring segments in the Hill frame, "
                    "nodes inserted as the reel pays out",
        state_names=names,
        state_units=units,
        command="unstretched_length",
        monitor_meaning="the stretch L_j - l_j of a segment reaches zero (it goes slack)",
        rhs=rhs,
        monitor=monitor,
        initial_state=initial_state,
        tension=tension,
        spherical=spherical,
        parameters=functools.partial(_segments_parameters, segments=int(segments),
                                     reel=bool(reel)),
        capabilities=Capabilities(cable_mass=True, measured_length_source=False,
                                  compiled_ahead=False),
        setup=setup,
        fly=fly,
        fly_closed=fly_closed,
        angular_momentum=angular_momentum,
        jacobi_integral=jacobi_integral,
        extra_outputs=extra_outputs,
        extra_output_units=(("max_transverse_deflection", "m"),),
    )


def _segments_parameters(base: np.ndarray, segments: int, reel: bool = False) -> np.ndarray:
    return bead_parameters(base, segments=segments, reel={} if reel else None)


MODEL = model_for(DEFAULT_SEGMENTS)
