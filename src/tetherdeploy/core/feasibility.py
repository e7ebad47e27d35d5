"""Feasibility margins of designs against the cable and reel limits.

Each margin is dimensionless, positive when the constraint holds and negative when
it is violated, and varies continuously with the design parameters, so permissible
ranges can be found by root finding on it.
"""

from __future__ import annotations

import numpy as np

#: Constraint names, in the order they are checked.
CONSTRAINTS = ("retrieval", "min_tension", "max_tension", "reel_speed", "singular")

#: Margin given to a design whose law is singular (always the binding one).
SINGULAR_MARGIN = -1.0


def margins(d: dict, limits: dict, singular: np.ndarray | None = None) -> dict:
    """Return the margin of every constraint.

    Parameters
    ----------
    d : dict of ndarray
        Scalar diagnostics from :func:`tetherdeploy.core.deployment_law.law_batch`.
    limits : dict of array_like
        ``retrieval_tolerance`` m, ``min_tension`` N, ``max_tension`` N,
        ``max_reel_speed`` m/s.
    singular : ndarray of bool, optional
        Designs whose law is singular.

    Returns
    -------
    dict of ndarray
        One margin per name in :data:`CONSTRAINTS`:
        retrieval ``(tol - r) / max(tol, 1 mm)``, min tension
        ``(T_min - limit) / max(|T(0)|, 1 N)``, max tension ``(limit - T_max) / limit``,
        reel speed ``(limit - v_max) / limit``; singular ``-1`` or ``+inf``.
    """
    tol = np.asarray(limits["retrieval_tolerance"], dtype=float)
    tmin = np.asarray(limits["min_tension"], dtype=float)
    tmax = np.asarray(limits["max_tension"], dtype=float)
    vmax = np.asarray(limits["max_reel_speed"], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = {
            "retrieval": (tol - d["retrieval_length"]) / np.maximum(tol, 1e-3),
            "min_tension": (d["min_tension"] - tmin)
            / np.maximum(np.abs(d["initial_tension"]), 1.0),
            "max_tension": np.where(np.isinf(tmax), np.inf, 1.0 - d["max_tension"] / tmax),
            "reel_speed": np.where(np.isinf(vmax), np.inf, 1.0 - d["max_reel_speed"] / vmax),
        }
    shape = np.shape(m["retrieval"])
    sing = np.zeros(shape, bool) if singular is None else np.asarray(singular, bool)
    m["singular"] = np.where(sing, SINGULAR_MARGIN, np.inf)
    for name in CONSTRAINTS[:-1]:  # a singular design has no meaningful other margins
        m[name] = np.where(sing, np.nan, m[name])
    return m


def overall_margin(m: dict) -> tuple[np.ndarray, np.ndarray]:
    """Return the smallest margin and the index (into CONSTRAINTS) of the binding one."""
    stack = np.stack([np.nan_to_num(m[c], nan=np.inf) for c in CONSTRAINTS])
    idx = np.argmin(stack, axis=0)
    return np.take_along_axis(stack, idx[None], 0)[0], idx
