"""Feasibility margins of designs against the cable and reel limits.

Two numbers per constraint, both positive when it holds and negative when it is
violated:

- the **slack**, ``slack_<constraint>``: the limit minus the value, in the
  constraint's own unit (:data:`SLACK_UNITS`: m, N, m/s, 1 for the strain), which is what a person
  reads ("77.6 N above the minimum tension");
- the **normalised margin**, ``margin_<constraint>``: the slack divided by a scale
  of the constraint (:data:`NORMALISATION`), dimensionless. It varies continuously
  with the design parameters, so permissible ranges are found by root finding on the
  smallest of them. Normalised margins of different constraints are not comparable
  in size: which one is smallest says nothing about which limit is nearest in
  parameter space (the permissible ranges say that).

A singular law has no margin and no slack (NaN); its ``singular`` constraint is the
binding one. Only the root finding of permissible ranges gives it a number,
:data:`SINGULAR_MARGIN` (:func:`root_margin`).
"""

from __future__ import annotations

import numpy as np

#: Constraint names, in the order they are checked (``singular`` is always last).
CONSTRAINTS = ("retrieval", "min_tension", "max_tension", "reel_speed", "max_strain",
               "spool", "singular")

#: Unit of each constraint's slack (limit minus value).
SLACK_UNITS = {
    "retrieval": "m",
    "min_tension": "N",
    "max_tension": "N",
    "reel_speed": "m/s",
    "max_strain": "1",
    "spool": "m",
}

#: How each normalised margin is formed (``r`` cable retrieved, ``T`` tension, ``v``
#: reel speed, ``eps = T_max / EF`` the largest strain, ``p`` the cable paid out off the
#: spool; the limits are those of ``[limits]`` and ``[reel] capacity``).
NORMALISATION = {
    "retrieval": "(retrieval_tolerance - r) / max(retrieval_tolerance, 1 mm)",
    "min_tension": "(T_min - min_tension) / max(|T(0)|, 1 N)",
    "max_tension": "(max_tension - T_max) / max_tension",
    "reel_speed": "(max_reel_speed - v_max) / max_reel_speed",
    "max_strain": "(max_strain - eps_max) / max_strain",
    "spool": "(capacity - p) / capacity",
    "singular": "NaN where the law is singular, +inf elsewhere",
}

#: The value the root finding of permissible ranges gives a singular design (below
#: every feasible margin, so that the edge next to a singular span is still bracketed).
SINGULAR_MARGIN = -1.0


def max_strain(d: dict, limits: dict) -> np.ndarray:
    """Return the largest strain ``T_max / EF`` (dimensionless).

    ``d["max_strain"]`` where the diagnostics hold it, else ``d["max_tension"]``
    divided by ``limits["axial_stiffness"]`` (the same division, the same bits).
    """
    if "max_strain" in d:
        return np.asarray(d["max_strain"], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(d["max_tension"], dtype=float) / np.asarray(
            limits["axial_stiffness"], dtype=float)


def slacks(d: dict, limits: dict, singular: np.ndarray | None = None) -> dict:
    """Return the slack of every constraint but ``singular``, in its own unit.

    Parameters
    ----------
    d : dict of ndarray
        Scalar diagnostics from :func:`tetherdeploy.core.deployment_law.law_batch`.
    limits : dict of array_like
        ``retrieval_tolerance`` m, ``min_tension`` N, ``max_tension`` N,
        ``max_reel_speed`` m/s, ``max_strain`` (1), the cable's ``axial_stiffness``
        ``EF`` N (what the strain is measured against) and the spool's ``capacity`` m
        (``[reel] capacity``, what ``d["payout"]`` is measured against).
    singular : ndarray of bool, optional
        Designs whose law is singular: NaN.

    Returns
    -------
    dict of ndarray
        One slack per key of :data:`SLACK_UNITS` (limit minus value, unit there;
        ``+inf`` where the limit is ``inf``): retrieval ``tol - r`` m, min tension
        ``T_min - limit`` N, max tension ``limit - T_max`` N, reel speed
        ``limit - v_max`` m/s, max strain ``limit - T_max / EF`` (dimensionless), spool
        ``capacity - payout`` m.
    """
    tol = np.asarray(limits["retrieval_tolerance"], dtype=float)
    tmin = np.asarray(limits["min_tension"], dtype=float)
    tmax = np.asarray(limits["max_tension"], dtype=float)
    vmax = np.asarray(limits["max_reel_speed"], dtype=float)
    emax = np.asarray(limits["max_strain"], dtype=float)
    cap = np.asarray(limits["capacity"], dtype=float)
    with np.errstate(invalid="ignore"):
        s = {
            "retrieval": tol - d["retrieval_length"],
            "min_tension": d["min_tension"] - tmin,
            "max_tension": np.where(np.isinf(tmax), np.inf, tmax - d["max_tension"]),
            "reel_speed": np.where(np.isinf(vmax), np.inf, vmax - d["max_reel_speed"]),
            "max_strain": np.where(np.isinf(emax), np.inf, emax - max_strain(d, limits)),
            "spool": np.where(np.isinf(cap), np.inf, cap - d["payout"]),
        }
    if singular is not None:
        sing = np.asarray(singular, bool)
        s = {k: np.where(sing, np.nan, v) for k, v in s.items()}
    return s


def margins(d: dict, limits: dict, singular: np.ndarray | None = None) -> dict:
    """Return the normalised margin of every constraint.

    Parameters
    ----------
    d : dict of ndarray
        Scalar diagnostics from :func:`tetherdeploy.core.deployment_law.law_batch`.
    limits : dict of array_like
        ``retrieval_tolerance`` m, ``min_tension`` N, ``max_tension`` N,
        ``max_reel_speed`` m/s, ``max_strain`` (1), the cable's ``axial_stiffness``
        ``EF`` N (what the strain is measured against) and the spool's ``capacity`` m
        (``[reel] capacity``, what ``d["payout"]`` is measured against).
    singular : ndarray of bool, optional
        Designs whose law is singular.

    Returns
    -------
    dict of ndarray
        One dimensionless margin per name in :data:`CONSTRAINTS`, formed as
        :data:`NORMALISATION` says: retrieval ``(tol - r) / max(tol, 1 mm)``, min
        tension ``(T_min - limit) / max(|T(0)|, 1 N)``, max tension
        ``(limit - T_max) / limit``, reel speed ``(limit - v_max) / limit``, max strain
        ``(limit - T_max / EF) / limit``, spool ``(capacity - payout) / capacity``
        (``+inf`` where a limit is ``inf``); singular
        ``+inf``. A singular design has NaN in
        every entry.
    """
    tol = np.asarray(limits["retrieval_tolerance"], dtype=float)
    tmin = np.asarray(limits["min_tension"], dtype=float)
    tmax = np.asarray(limits["max_tension"], dtype=float)
    vmax = np.asarray(limits["max_reel_speed"], dtype=float)
    emax = np.asarray(limits["max_strain"], dtype=float)
    cap = np.asarray(limits["capacity"], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = {
            "retrieval": (tol - d["retrieval_length"]) / np.maximum(tol, 1e-3),
            "min_tension": (d["min_tension"] - tmin)
            / np.maximum(np.abs(d["initial_tension"]), 1.0),
            "max_tension": np.where(np.isinf(tmax), np.inf, 1.0 - d["max_tension"] / tmax),
            "reel_speed": np.where(np.isinf(vmax), np.inf, 1.0 - d["max_reel_speed"] / vmax),
            "max_strain": np.where(np.isinf(emax), np.inf,
                                   1.0 - max_strain(d, limits) / emax),
            "spool": np.where(np.isinf(cap), np.inf, 1.0 - d["payout"] / cap),
        }
    shape = np.shape(m["retrieval"])
    sing = np.zeros(shape, bool) if singular is None else np.asarray(singular, bool)
    m["singular"] = np.where(sing, np.nan, np.inf)
    for name in CONSTRAINTS[:-1]:  # a singular design has no meaningful other margins
        m[name] = np.where(sing, np.nan, m[name])
    return m


def overall_margin(m: dict) -> tuple[np.ndarray, np.ndarray]:
    """Return the smallest margin and the index (into CONSTRAINTS) of the binding one.

    A singular design (NaN ``singular`` margin) has a NaN overall margin, and
    ``singular`` binds.
    """
    stack = np.stack([np.nan_to_num(m[c], nan=np.inf) for c in CONSTRAINTS[:-1]])
    idx = np.argmin(stack, axis=0)
    margin = np.take_along_axis(stack, idx[None], 0)[0]
    sing = np.isnan(m["singular"])
    return (np.where(sing, np.nan, margin),
            np.where(sing, len(CONSTRAINTS) - 1, idx))


def root_margin(margin, singular) -> np.ndarray:
    """Return the overall margin with :data:`SINGULAR_MARGIN` where the law is singular.

    The function whose sign changes the permissible ranges bracket and whose roots
    Brent's method finds; elsewhere a singular design has no margin (NaN).
    """
    return np.where(np.asarray(singular, bool), SINGULAR_MARGIN, np.asarray(margin, float))
