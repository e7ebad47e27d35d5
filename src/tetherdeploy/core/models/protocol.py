"""The small protocol every dynamics model implements, and what the models share.

A model is a :class:`Model`: its state names and units, a compiled right-hand side and
monitor in the form :mod:`tetherdeploy.core.integrate` integrates, the initial state
built from the common :class:`InitialConditions`, the cable tension along a solution,
and the conversion of its states to the common spherical view (length, pitch, roll and
their rates) so that every model can be compared with every other and with the design.

Every model reads the same ``params`` vector (layout below) and a ``table`` holding
one tabulated *command* program (its value, rate and acceleration), in columns 0 to 5 (see
:mod:`tetherdeploy.core.models.reel_table`): the prescribed distance ``L(t)`` for the
rigid model, the unstretched cable length ``l(t)`` paid out by the reel for the
elastic ones.

The indices are frozen into the compiled, disk-cached model functions: renumbering
them requires deleting the models' Numba cache (``__pycache__/*.nbi``, ``*.nbc``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "N_PARAMS",
    "P_DAMPING",
    "P_EF",
    "P_H",
    "P_NODES",
    "P_OMEGA",
    "P_REDUCED_MASS",
    "P_T_FIRST",
    "SPHERICAL_NAMES",
    "SPHERICAL_UNITS",
    "InitialConditions",
    "common_parameters",
    "Model",
    "model_parameters",
    "reduced_mass",
]

P_OMEGA = 0  #: orbital rate omega, rad/s
P_REDUCED_MASS = 1  #: reduced mass m* of the two end bodies, kg
P_EF = 2  #: axial stiffness EF of the cable, N
P_DAMPING = 3  #: viscous damping of the cable stretch rate, N s/m
P_T_FIRST = 4  #: first node of the command table, s
P_H = 5  #: node spacing of the command table, s
P_NODES = 6  #: number of nodes of the command table (as a float)
N_PARAMS = 7

#: The common spherical view of a state, with units (docs/method.md's L, theta, phi).
SPHERICAL_UNITS = {
    "length": "m",
    "length_rate": "m/s",
    "pitch": "rad",
    "spin_rate": "rad/s",
    "roll": "rad",
    "roll_rate": "rad/s",
}
SPHERICAL_NAMES = tuple(SPHERICAL_UNITS)


def reduced_mass(m1: float, m2: float) -> float:
    """Return the reduced mass ``m1 m2 / (m1 + m2)`` of the two end bodies, kg.

    For the paper's equal masses ``m`` it is ``m / 2``.
    """
    return m1 * m2 / (m1 + m2)


def common_parameters(base: np.ndarray) -> np.ndarray:
    """Return ``base``: the parameters of a model that reads only the common vector."""
    return base


def model_parameters(
    omega: float, reduced_mass: float, axial_stiffness: float, damping: float, grid
) -> np.ndarray:
    """Return the ``params`` vector every model reads.

    Parameters
    ----------
    omega : float
        Orbital rate, rad/s.
    reduced_mass : float
        ``m*``, kg.
    axial_stiffness : float
        ``EF``, N (the rigid model ignores it).
    damping : float
        Viscous damping coefficient of the stretch rate ``L' - l'``, N s/m.
    grid : array_like, shape (3,)
        ``t_first`` (s), ``h`` (s) and node count of the command table, from
        :func:`tetherdeploy.core.models.reel_table.build_table`.
    """
    p = np.empty(N_PARAMS)
    p[P_OMEGA] = omega
    p[P_REDUCED_MASS] = reduced_mass
    p[P_EF] = axial_stiffness
    p[P_DAMPING] = damping
    p[P_T_FIRST], p[P_H], p[P_NODES] = (float(g) for g in grid)
    return p


@dataclass(frozen=True)
class InitialConditions:
    """The initial state in the common spherical view (SI units).

    Attributes
    ----------
    length : float
        Distance between the bodies, m.
    length_rate : float
        Its rate, m/s.
    pitch : float
        In-plane angle from the local vertical, rad.
    spin_rate : float
        Pitch rate relative to the orbital frame, rad/s.
    roll : float
        Out-of-plane angle, rad.
    roll_rate : float
        Roll rate, rad/s.
    """

    length: float
    length_rate: float
    pitch: float
    spin_rate: float
    roll: float
    roll_rate: float


@dataclass(frozen=True)
class Model:
    """One dynamics model behind the common interface.

    Attributes
    ----------
    name : str
        What ``simulate(model=...)`` calls it.
    description : str
        One line.
    state_names, state_units : tuple of str
        The integrated state, in order, and the unit of each entry.
    command : str
        What the tabulated program is: ``"length"`` (the prescribed distance between
        the bodies) or ``"unstretched_length"`` (what the reel pays out).
    monitor_meaning : str
        What a change of the monitor from > 0 to <= 0 means (an event).
    rhs : numba dispatcher
        ``rhs(t, y, params, table, dydt) -> None``.
    monitor : numba dispatcher
        ``monitor(t, y, params, table) -> float``.
    initial_state : callable
        ``initial_state(InitialConditions, params=None, table=None) -> ndarray`` of
        shape ``(n,)``. ``params`` and ``table`` are those the run integrates with: a
        model with states beyond the spherical view (the reel's) starts them on the
        command at the first node.
    tension : callable
        ``tension(t, Y, params, table) -> ndarray``: the cable tension at the sample
        times ``t`` (s) of the states ``Y`` (shape ``(m, n)``), N.
    spherical : callable
        ``spherical(t, Y, params, table, pitch0) -> dict`` of the arrays named in
        :data:`SPHERICAL_UNITS`; ``pitch0`` (rad) fixes the whole turns of a pitch
        recovered from an angle.
    parameters : callable
        ``parameters(base) -> ndarray``: the model's full ``params`` from the common
        vector of :func:`model_parameters`, with the model's own entries at their
        defaults (the reel model's: an ideal reel).
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    command: str
    monitor_meaning: str
    rhs: Any
    monitor: Any
    initial_state: Callable[[InitialConditions], np.ndarray]
    tension: Callable[..., np.ndarray]
    spherical: Callable[..., dict]
    parameters: Callable[[np.ndarray], np.ndarray] = common_parameters

    @property
    def size(self) -> int:
        """Number of state entries."""
        return len(self.state_names)
