"""The sample reductions of a run's summary, in one compiled pass.

:func:`tetherdeploy.run_metrics.run_numbers` reads a dozen means, extrema and first
crossings off a run's 10 000 - 30 000 samples; as NumPy reductions with their masks
and copies they cost about as much as a tenth of the run's integration. Here they are
one loop, with the same definitions (samples where the integration stopped are
skipped; the first of equal extrema is taken, as ``argmax`` does). Sums are compensated
(Kahan), so means agree with NumPy's pairwise ones to rounding
(tests/test_simulate.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["reduce_run", "reel_reductions", "RUN_REDUCTIONS"]

#: The values of :func:`reduce_run`, in order (units of the inputs; times in s).
RUN_REDUCTIONS = (
    "length_mean", "length_half_range", "spin_mean", "spin_half_range", "tension_mean",
    "tension_half_range", "max_deviation", "max_deviation_time", "max_abs_roll",
    "min_tension", "max_tension", "recedes", "min_clearance", "min_clearance_time",
    "exit_time", "recontact",
)


@numba.njit(cache=True, inline="always")
def _kahan_add(v, total, carry):
    """One step of a Kahan-compensated sum: the new ``(total, carry)``."""
    y = v - carry
    s = total + y
    return s, (s - total) - y


@numba.njit(cache=True, inline="always")
def _means_half_ranges(a, b, c, lo, hi, ok, out):
    """Kahan-compensated means and half ranges of ``a``, ``b``, ``c`` over ``[lo, hi)``
    where ``ok``, into ``out[0:6]``; return the count.

    The three sums side by side in one loop: each is a latency-bound chain of four
    dependent additions a sample, and three independent chains fill the pipeline (each
    sum's operations, in order, are those of its own loop: the same numbers).
    """
    ta = ca = tb = cb = tc = cc = 0.0
    a_hi = b_hi = c_hi = -np.inf
    a_lo = b_lo = c_lo = np.inf
    count = 0
    for k in range(lo, hi):
        if ok[k]:
            va = a[k]
            vb = b[k]
            vc = c[k]
            ta, ca = _kahan_add(va, ta, ca)
            tb, cb = _kahan_add(vb, tb, cb)
            tc, cc = _kahan_add(vc, tc, cc)
            a_hi = max(a_hi, va)
            a_lo = min(a_lo, va)
            b_hi = max(b_hi, vb)
            b_lo = min(b_lo, vb)
            c_hi = max(c_hi, vc)
            c_lo = min(c_lo, vc)
            count += 1
    if count == 0:
        for j in range(6):
            out[j] = math.nan
        return 0
    out[0] = ta / count
    out[1] = 0.5 * (a_hi - a_lo)
    out[2] = tb / count
    out[3] = 0.5 * (b_hi - b_lo)
    out[4] = tc / count
    out[5] = 0.5 * (c_hi - c_lo)
    return count


@numba.njit(cache=True)
def _reduce(t, L, spin, T, roll, clearance, design_length, i_free, radius, out):
    m = t.size
    nan = math.nan
    ok = np.empty(m, np.bool_)
    last = -1
    for k in range(m):
        ok[k] = math.isfinite(L[k])
        if ok[k]:
            last = k
    # Free phase (t > duration, finite samples): mean and half range of L, spin, T.
    count = _means_half_ranges(L, spin, T, i_free, m, ok, out)
    if count == 0:  # no free phase flown: the last finite sample
        out[0] = L[last] if last >= 0 else nan
        out[2] = spin[last] if last >= 0 else nan
        out[4] = T[last] if last >= 0 else nan
    # Deployment: the largest |L - L_design| (NaN skipped, the first of equal ones).
    dev_max = -np.inf
    dev_time = nan
    for k in range(i_free):
        d = abs(L[k] - design_length[k])
        if d > dev_max:
            dev_max = d
            dev_time = t[k]
    out[6] = dev_max if dev_max > -np.inf else nan
    out[7] = dev_time
    max_roll = -np.inf
    t_min = np.inf
    t_max = -np.inf
    for k in range(m):  # NaN fails every comparison: skipped
        r = abs(roll[k])
        if r > max_roll:
            max_roll = r
        if T[k] < t_min:
            t_min = T[k]
        if T[k] > t_max:
            t_max = T[k]
    out[8] = max_roll if last >= 0 and max_roll > -np.inf else nan
    out[9] = t_min if last >= 0 and t_min < np.inf else nan
    out[10] = t_max if last >= 0 and t_max > -np.inf else nan
    # Clearance over the finite samples: does it ever fall; the closest approach after
    # the first sample at or beyond the keep-out radius.
    recedes = True
    previous = nan
    exit_k = -1
    for k in range(m):
        if ok[k]:
            c = clearance[k]
            if c - previous < 0.0:  # False while previous is NaN
                recedes = False
            previous = c
            if exit_k < 0 and c >= radius:
                exit_k = k
    out[11] = 1.0 if recedes else 0.0
    if exit_k < 0:
        out[12] = nan
        out[13] = nan
        out[14] = nan
        out[15] = 0.0
        return
    best = clearance[exit_k]
    best_k = exit_k
    for k in range(exit_k + 1, m):
        if ok[k] and clearance[k] < best:
            best = clearance[k]
            best_k = k
    out[12] = best
    out[13] = t[best_k]
    out[14] = t[exit_k]
    out[15] = 1.0 if best < radius else 0.0


def reduce_run(t, length, spin_rate, tension, roll, clearance, design_length,
               duration: float, radius: float) -> dict[str, float]:
    """Return the reductions of :data:`RUN_REDUCTIONS` of one run's samples.

    ``t`` (s, increasing); ``length`` (m, NaN where the integration stopped: samples
    without a finite length are skipped), ``spin_rate`` (rad/s), ``tension`` (N), ``roll`` (rad),
    ``clearance`` (m) and ``design_length`` (m, read during deployment) at ``t``;
    ``duration`` is ``T_F`` (s), ``radius`` the keep-out radius (m). Means and half
    ranges are over the free phase ``t > T_F`` (the last finite sample and NaN without
    one); the deviation is the largest ``|L - L_design|`` during deployment.
    """
    arrays = [np.ascontiguousarray(a, dtype=float)
              for a in (t, length, spin_rate, tension, roll, clearance, design_length)]
    out = np.empty(len(RUN_REDUCTIONS))
    # The free phase starts after the last sample at or before T_F (found here: NumPy's
    # search costs nothing, Numba's half a second of compiling).
    i_free = int(np.searchsorted(arrays[0], float(duration), side="right"))
    _reduce(*arrays, i_free, float(radius), out)
    return dict(zip(RUN_REDUCTIONS, out.tolist(), strict=True))


@numba.njit(cache=True)
def _reel(t, err, speed, L, speed_sat, accel_sat, out):
    best = -np.inf
    best_k = -1
    finite = False
    for k in range(err.size):  # the largest |error| (NaN skipped, the first of equal)
        e = abs(err[k])
        finite = finite or math.isfinite(e)
        if e > best:
            best = e
            best_k = k
    out[0] = best if finite else math.nan
    out[1] = t[best_k] if finite else math.nan
    flown = False
    for k in range(L.size):
        if math.isfinite(L[k]):
            flown = True
            break
    top = -np.inf
    seen = False
    for k in range(speed.size):
        r = abs(speed[k])
        if r == r:  # NaN skipped
            seen = True
            if r > top:
                top = r
    out[2] = top if flown and seen else math.nan
    out[3] = 0.0
    out[4] = 0.0
    for k in range(speed_sat.size):
        if speed_sat[k]:
            out[3] = 1.0
            break
    for k in range(accel_sat.size):
        if accel_sat[k]:
            out[4] = 1.0
            break


def reel_reductions(t, tracking_error, reel_speed, length, speed_saturated,
                    accel_saturated) -> tuple[float, float, float, int, int]:
    """Return what the reel did, in one compiled pass over the samples.

    The largest ``|tracking_error|`` (m) and its time (s; NaN, NaN without a finite
    one), the largest ``|reel_speed|`` (m/s; NaN when no sample has a finite
    ``length``), and whether the speed and the acceleration ever saturated (0 or 1):
    the definitions of ``argmax_time``, ``np.nanmax`` and ``np.any`` on 1-D samples.
    """
    out = np.empty(5)
    _reel(np.ascontiguousarray(t, dtype=float),
          np.ascontiguousarray(tracking_error, dtype=float),
          np.ascontiguousarray(reel_speed, dtype=float),
          np.ascontiguousarray(length, dtype=float),
          np.ascontiguousarray(speed_saturated, dtype=np.bool_),
          np.ascontiguousarray(accel_saturated, dtype=np.bool_), out)
    r = out.tolist()
    return r[0], r[1], r[2], int(r[3]), int(r[4])
