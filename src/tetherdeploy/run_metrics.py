"""The summary numbers of one run, shared by :func:`simulate` and the Monte Carlo runs.

:meth:`tetherdeploy.simulation.Trajectory.summary` and
:meth:`~tetherdeploy.simulation.Trajectory.numbers` (what a Monte Carlo run keeps)
compute these keys by the same rules on the same samples, so a Monte Carlo run without
errors reproduces :func:`simulate` bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tetherdeploy.core.run_reductions import reduce_run

__all__ = [
    "LENGTH_TOLERANCE",
    "RUN_NUMBER_UNITS",
    "alignment_error",
    "argmax_time",
    "half_range",
    "run_numbers",
    "slack_sentence",
]

#: How far the simulated length may leave the design (during deployment, mean and
#: oscillation amplitude after it) and still count as following it, m.
LENGTH_TOLERANCE = 1e-3

#: The keys of :func:`run_numbers`, in its order, with units.
RUN_NUMBER_UNITS = {
    "final_length_mean": "m",
    "final_length_amplitude": "m",
    "final_length_error": "m",
    "spin_rate_mean": "rad/s",
    "spin_rate_ripple": "rad/s",
    "tension_mean": "N",
    "tension_ripple": "N",
    "pitch_error_at_end": "rad",
    "max_length_deviation": "m",
    "max_length_deviation_time": "s",
    "max_roll": "rad",
    "min_tension": "N",
    "max_tension": "N",
    "slack_events": "1",
    "first_slack_time": "s",
    "min_clearance": "m",
    "min_clearance_time": "s",
    "keep_out_exit_time": "s",
    "recontact": "1",
}


def half_range(a: np.ndarray) -> float:
    """Return half the peak-to-peak range of ``a`` (NaN when empty)."""
    return float(0.5 * (np.max(a) - np.min(a))) if a.size else math.nan


def argmax_time(t: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    """Return the largest finite value of ``a`` and its time in ``t`` (NaN, NaN if none)."""
    if not a.size or not np.any(np.isfinite(a)):
        return math.nan, math.nan
    k = int(np.nanargmax(a))
    return float(a[k]), float(t[k])


def run_numbers(t: np.ndarray, variables: dict, design_length: np.ndarray, *,
                duration: float, turns: float, final_length: float, slack_events: int,
                first_slack_time: float, keep_out_radius: float = 1.0
                ) -> tuple[dict[str, Any], bool]:
    """Return the summary numbers of a run and whether its clearance recedes throughout.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Sample times, s, with ``duration`` among them.
    variables : dict of str to ndarray
        ``length`` m, ``spin_rate`` rad/s, ``tension`` N, ``pitch`` rad, ``roll`` rad
        and ``clearance`` m at ``t`` (NaN where the integration stopped).
    design_length : ndarray, shape (m,)
        The designed length at ``t``, m (only the deployment's samples are read).
    duration : float
        ``T_F``, s.
    turns : float
        Designed turns of the pitch over the deployment.
    final_length : float
        Designed final length, m.
    slack_events : int
        Slack events of the run.
    first_slack_time : float
        Time of the first, s (NaN when none).
    keep_out_radius : float
        Radius of the sphere around the spacecraft that the tether must leave and not
        re-enter, m (``spacecraft.keep_out_radius``).

    Returns
    -------
    numbers : dict
        The keys of :data:`RUN_NUMBER_UNITS`, in its order. Means and half ranges
        (amplitudes, ripples) are over the free phase ``t > T_F`` (the last finite
        sample and NaN without one); the deviation is the largest ``|L - L_design|``
        during deployment.
    recedes : bool
        Whether the clearance never decreases over the run (the tether never turns
        back towards the spacecraft).
    """
    r = reduce_run(t, variables["length"], variables["spin_rate"], variables["tension"],
                   variables["roll"], variables["clearance"], design_length,
                   duration, keep_out_radius)
    out: dict[str, Any] = {}
    out["final_length_mean"] = r["length_mean"]
    out["final_length_amplitude"] = r["length_half_range"]
    out["final_length_error"] = out["final_length_mean"] - final_length
    out["spin_rate_mean"], out["spin_rate_ripple"] = r["spin_mean"], r["spin_half_range"]
    out["tension_mean"], out["tension_ripple"] = r["tension_mean"], r["tension_half_range"]
    i_end = int(np.searchsorted(t, duration))
    out["pitch_error_at_end"] = float(variables["pitch"][i_end] - 2.0 * np.pi * turns)
    out["max_length_deviation"] = r["max_deviation"]
    out["max_length_deviation_time"] = r["max_deviation_time"]
    out["max_roll"] = r["max_abs_roll"]
    out["min_tension"] = r["min_tension"]
    out["max_tension"] = r["max_tension"]
    out["slack_events"] = int(slack_events)
    out["first_slack_time"] = float(first_slack_time)
    out["min_clearance"], out["min_clearance_time"] = r["min_clearance"], r["min_clearance_time"]
    out["keep_out_exit_time"] = r["exit_time"]
    out["recontact"] = int(r["recontact"])
    recedes = bool(r["recedes"])
    return out, recedes


def slack_sentence(out: dict) -> str:
    """Return the sentence of a run whose cable went slack (``out`` from :func:`run_numbers`)."""
    return (f"the cable went slack {out['slack_events']} time(s), first at "
            f"t = {out['first_slack_time']:.4f} s")


def alignment_error(pitch_error_at_end: float, turns: float) -> float:
    """Return the tether's angle from the local vertical at ``T_F``, rad.

    The pitch is the in-plane angle of the line from the local vertical, so at ``T_F``
    the line is ``theta(T_F) = pitch_error_at_end + 2 pi n`` from it; a line has no
    head, so the angle is taken modulo ``pi``, in ``[-pi/2, pi/2)`` (a design that ends
    with the other body up is aligned too). NaN stays NaN.

    Parameters
    ----------
    pitch_error_at_end : float
        ``theta(T_F) - 2 pi n``, rad (:func:`run_numbers`).
    turns : float
        ``n``, the designed turns.
    """
    theta = float(pitch_error_at_end) + 2.0 * math.pi * float(turns)
    return (theta + 0.5 * math.pi) % math.pi - 0.5 * math.pi
