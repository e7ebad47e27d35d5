"""The feedforward law, compiled: one implementation for designs and re-plans.

The law of ``docs/method.md`` ("Feedforward law, as implemented") over one segment,
parameterised by its start: a pitch polynomial in the local time ``s = t - t0`` and the
length ``L(t0)`` and spin rate ``theta'(t0)`` it starts from. A design is the segment
that starts at ``t0 = 0`` with ``L0`` and ``w0`` and runs to ``T_F``; a closed-loop
re-plan is a segment that starts at the re-planning instant. Every entry point runs the
same compiled passes:

* :func:`law_batch`: programs and diagnostics of a batch of designs on uniform grids
  (:func:`tetherdeploy.design`, :func:`tetherdeploy.design_batch`);
* :func:`law_arrays`: the programs of one design at arbitrary times, from ``G_g`` there
  (:meth:`tetherdeploy.Design.evaluate`), with :func:`gravity_integral_at`;
* :func:`segment_law`: the reel and tension programs of a re-plan, to the reel jerk,
  callable from other compiled code (:func:`segment_programs` from Python).

The passes over the samples of a segment:

1. The Taylor coefficients ``theta_k = theta^(k)/k!``, ``k = 0..7``, of the pitch
   polynomial at every sample, by the Horner steps of
   :func:`~tetherdeploy.core.pitch_program.pitch_jet`.
2. ``sin 2theta`` and ``cos 2theta``. The C library gives them every :data:`ANCHOR`
   samples. In between, the previous sample's pair is rotated by the step
   ``2 (theta_{j+1} - theta_j)``, which is exact in floating point (the two values are
   close); its sine and cosine come from Taylor series valid to :data:`XMAX`. A larger
   step goes back to the library.
3. The gravity part ``G_g = integral 3 omega^2 sin 2theta / (4 (omega + theta'))``, by
   the two-point Hermite (Obreshkov) rule on every sample interval. The rule takes the
   Taylor coefficients of the integrand at both ends, which the jet recurrences give,
   so nothing is evaluated between samples. It uses order 5 (exact to degree 11) where
   every phase step is within :data:`XMAX`, order 7 (degree 15) up to
   :data:`PHASE_HERMITE`, and Gauss-Legendre quadrature on each interval beyond (coarse
   grids; a re-plan's few nodes). Over random valid designs at the default sampling the
   Hermite rules agree with 8-node Gauss-Legendre to the rounding of the cumulative sum
   (about 1e-17 absolute).
4. The jets of ``L`` (to order 5), ``T`` (order 3) and ``l = L / (1 + T/EF)`` (order 3)
   by the truncated Taylor recurrences (Griewank & Walther, *Evaluating Derivatives*,
   ch. 13) written out for these orders, in :func:`_length_jet` and
   :func:`_tension_reel_jet`: the one place where the law's formulas are. The
   closed-form part of the integral enters without its logarithm:
   ``L = L0 sqrt((omega + w0)/(omega + theta')) exp(-G_g)``. Designs store the orders
   they report (the compiler drops the rest); re-plans take them all.
5. The diagnostics of a design (extrema refined by a parabola, turning points of the
   cubic Hermite interpolant of ``L``, retrieval length, reel work by scipy's composite
   Simpson rule with its end correction for even ``N``).

The readable NumPy route of the same law, in ``tests/reference_law.py``, is the
independent check: ``tests/test_law_kernel.py`` holds this module to it (a few 1e-15
of each program's scale). Every design is computed alone, so a batch gives the same
bits however it is split, and :func:`tetherdeploy.design` gives the bits of
:func:`tetherdeploy.design_batch`.

Numba compiles the passes once per machine, on first use, and caches them next to this
file (``cache=True``). Numba does not track edits to jitted functions in other modules;
this file calls none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from tetherdeploy.core.pitch_program import closed_form_coefficients

__all__ = [
    "ARRAYS", "CABLE_MASS_PROGRAM_UNITS", "CABLE_MASS_SCALARS", "DEFAULT_NODES", "MIN_SAMPLES",
    "PROGRAM_UNITS", "SCALARS", "SEGMENT_ROWS", "LawParameters", "default_samples",
    "gravity_integral_at", "inertia_factor", "law_arrays", "law_batch",
    "massless_cable_scalars", "samples_each", "segment_law", "segment_programs",
]

#: Programme arrays of a design, with their units.
PROGRAM_UNITS = {
    "pitch": "rad",
    "spin_rate": "rad/s",
    "spin_accel": "rad/s^2",
    "length": "m",
    "length_rate": "m/s",
    "length_accel": "m/s^2",
    "tension": "N",
    "tension_rate": "N/s",
    "elongation": "m",
    "reel_length": "m",
    "reel_speed": "m/s",
    "reel_accel": "m/s^2",
    "gravity_torque": "N m",
    "angular_momentum": "kg m^2/s",
}


@dataclass(frozen=True)
class LawParameters:
    """Parameters of a batch of designs, each an array of shape ``(P,)`` (SI units)."""

    omega: np.ndarray  #: orbital rate, rad/s
    initial_length: np.ndarray  #: L0, m
    initial_spin_rate: np.ndarray  #: w0, rad/s
    final_spin_rate: np.ndarray  #: wF, rad/s
    turns: np.ndarray  #: n_rot
    duration: np.ndarray  #: T_F, s
    reduced_mass: np.ndarray  #: m*, kg
    axial_stiffness: np.ndarray  #: EF, N
    #: cable mass per unstretched metre, kg/m (None: massless, the paper's law); the
    #: end bodies are equal, ``end_mass = 2 m*`` each at push-off
    linear_density: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Number of designs ``P``."""
        return int(np.size(self.omega))


#: Fewest samples of a design: a slow design's count.
MIN_SAMPLES = 2001


def _resolving_intervals(rate, duration):
    """Return the intervals over ``duration`` (s) that put 8 samples in each half turn of
    ``2 theta`` at the spin ``rate`` (rad/s), unrounded to the bounds (scalars or arrays)."""
    per_interval = np.pi / (2.0 * 2.0 * np.maximum(rate, 1e-12))  # quarter period of sin 2theta
    return np.ceil(duration / per_interval)


def default_samples(p: LawParameters) -> int:
    """Return a sample count resolving the spin: at least 2001, >= 8 per half turn of 2theta."""
    rate = np.max(np.abs(np.concatenate([
        np.ravel(p.initial_spin_rate), np.ravel(p.final_spin_rate),
        np.ravel(2 * np.pi * p.turns / p.duration)
    ])))
    intervals = math.ceil(float(_resolving_intervals(float(rate), float(np.max(p.duration)))))
    return int(max(MIN_SAMPLES - 1, min(intervals, 200_000))) + 1


def samples_each(p: LawParameters) -> np.ndarray:
    """Return :func:`default_samples` of each design of ``p`` alone (int array, shape (P,)).

    A batch shares one count, set by its fastest spin and its longest duration: on a box
    of durations and turns that is up to 7 times what any one design needs. Grouping a
    batch by these lets each design be computed at the count it would get alone. A
    design whose rates are not finite gets the floor (2001): it is refused anyway.
    """
    rate = np.max(np.abs(np.stack(np.broadcast_arrays(
        np.ravel(p.initial_spin_rate), np.ravel(p.final_spin_rate),
        np.ravel(2 * np.pi * p.turns / p.duration)))), axis=0)
    with np.errstate(all="ignore"):
        intervals = _resolving_intervals(rate, np.ravel(p.duration))
    intervals = np.where(np.isfinite(intervals), intervals, 0.0)
    return (np.clip(intervals, MIN_SAMPLES - 1, 200_000) + 1).astype(np.int64)


#: Sampled arrays of one design, in the order of the kernel's output block.
ARRAYS = ("t", *PROGRAM_UNITS, "gravity_integral")

#: Scalar diagnostics of a design, in the order of the kernel's output block.
SCALARS = (
    "final_length", "initial_tension", "final_tension",
    "min_tension", "min_tension_time", "max_tension", "max_tension_time",
    "max_elongation", "max_elongation_time", "max_reel_speed", "max_reel_speed_time",
    "retrieval_length", "retrieval_start", "retrieval_end",
    "overshoot", "overshoot_time", "reel_work", "payout", "payout_time",
)

#: Rows of :func:`segment_law`'s output, with their units.
SEGMENT_ROWS = {
    "reel_length": "m",
    "reel_speed": "m/s",
    "reel_accel": "m/s^2",
    "reel_jerk": "m/s^3",
    "tension": "N",
    "tension_rate": "N/s",
    "tension_accel": "N/s^2",
    "length": "m",
}

# Rows of the output block (compile-time constants in the kernel).
(_T, _PITCH, _SPIN, _SPIN_ACC, _L, _LD, _LDD, _TEN, _TEN_D, _ELONG, _RL, _RLD, _RLDD,
 _TORQUE, _MOMENTUM, _GRAV) = range(16)
assert ARRAYS == ("t", "pitch", "spin_rate", "spin_accel", "length", "length_rate",
                  "length_accel", "tension", "tension_rate", "elongation", "reel_length",
                  "reel_speed", "reel_accel", "gravity_torque", "angular_momentum",
                  "gravity_integral")

(_FINAL_L, _T0, _TF, _TMIN, _TMIN_T, _TMAX, _TMAX_T, _EMAX, _EMAX_T, _VMAX, _VMAX_T,
 _RETR, _RETR_0, _RETR_1, _OVER, _OVER_T, _WORK, _PAY, _PAY_T) = range(19)

#: Samples between two library evaluations of ``sin 2theta``, ``cos 2theta`` and
#: ``exp(-G_g)``; each step between them adds about one rounding.
ANCHOR = 32

#: Largest phase step (rad) whose sine and cosine come from the Taylor series below
#: (the first omitted terms are below 2e-18 there); also the largest for which the
#: order-5 Hermite rule is used.
XMAX = 1.6

#: Largest phase step (rad) for the order-7 Hermite rule; beyond it the gravity
#: integral takes Gauss-Legendre quadrature on each interval.
PHASE_HERMITE = 3.2

#: Gauss-Legendre nodes per interval where the Hermite rule is not used (exact for
#: polynomials of degree 15).
DEFAULT_NODES = 8
_GL_X, _GL_W = np.polynomial.legendre.leggauss(DEFAULT_NODES)

#: Largest step of ``G_g`` whose exponential comes from the series below (the first
#: omitted term is below 2e-25).
XEXP = 1e-3

# Taylor coefficients of sin (x^3..x^21), cos (x^2..x^22) and exp (x^3..x^6)
_S3, _S5, _S7, _S9, _S11, _S13, _S15, _S17, _S19, _S21 = (
    (-1) ** i / math.factorial(2 * i + 1) for i in range(1, 11))
_C2, _C4, _C6, _C8, _C10, _C12, _C14, _C16, _C18, _C20, _C22 = (
    (-1) ** i / math.factorial(2 * i) for i in range(1, 12))
_E3, _E4, _E5, _E6 = (1.0 / math.factorial(i) for i in range(3, 7))


def hermite_weights(m: int) -> tuple[float, ...]:
    """Return ``b_k`` of the two-point Hermite rule with derivatives to order ``m``.

    ``integral_0^h f = sum_k b_k h^(k+1) [F_k(0) + (-1)^k F_k(h)]`` with the Taylor
    coefficients ``F_k = f^(k)/k!``, exact for polynomials of degree ``2m + 1``;
    ``b_k = C(m+1, k+1) / (C(2m+2, k+1) (k+1))``.
    """
    return tuple(math.comb(m + 1, k + 1) / (math.comb(2 * m + 2, k + 1) * (k + 1))
                 for k in range(m + 1))


_B5 = hermite_weights(5)
_B7 = hermite_weights(7)

# Scratch rows of one segment.
_TH = 0  # theta_0..theta_7 in rows 0..7
_STEP, _STEP_S, _STEP_C, _SIN2, _COS2, _H, _HPLUS, _HMINUS, _EXPG, _GSEG = range(8, 18)
_SCRATCH_ROWS = 18

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
# Small helpers are inlined in Numba's IR (a call left in a loop stops vectorisation);
# the passes, called once per segment, are compiled once each (inlining them all would
# triple the first compile).
_jit_inline = numba.njit(cache=True, inline="always", error_model="numpy")
_jit_pass = numba.njit(cache=True, error_model="numpy")
_jit_fast = numba.njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract", "nsz"})


@_jit_inline
def _sin_small(x):
    x2 = x * x
    p = (((((((((_S21 * x2 + _S19) * x2 + _S17) * x2 + _S15) * x2 + _S13) * x2 + _S11)
              * x2 + _S9) * x2 + _S7) * x2 + _S5) * x2 + _S3)
    return x + x * (x2 * p)


@_jit_inline
def _cos_small(x):
    x2 = x * x
    p = ((((((((((_C22 * x2 + _C20) * x2 + _C18) * x2 + _C16) * x2 + _C14) * x2 + _C12)
               * x2 + _C10) * x2 + _C8) * x2 + _C6) * x2 + _C4) * x2 + _C2)
    return 1.0 + x2 * p


@_jit_pass
def _pitch_taylor(c, t, w, n):
    """Rows 0..7 of ``w``: ``theta_k(t)``, by the Horner scheme of ``pitch_jet``.

    ``theta_k = sum_i C(i, k) c_i t^(i-k)``; the products ``C(i, k) c_i`` and the Horner
    steps are those of :func:`~tetherdeploy.core.pitch_program.pitch_jet`.
    """
    c0, c1, c2, c3, c4, c5, c6, c7 = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    b12, b13, b14, b15, b16, b17 = 2.0 * c2, 3.0 * c3, 4.0 * c4, 5.0 * c5, 6.0 * c6, 7.0 * c7
    b23, b24, b25, b26, b27 = 3.0 * c3, 6.0 * c4, 10.0 * c5, 15.0 * c6, 21.0 * c7
    b34, b35, b36, b37 = 4.0 * c4, 10.0 * c5, 20.0 * c6, 35.0 * c7
    b45, b46, b47 = 5.0 * c5, 15.0 * c6, 35.0 * c7
    b56, b57 = 6.0 * c6, 21.0 * c7
    b67 = 7.0 * c7
    r0, r1, r2, r3 = w[_TH], w[_TH + 1], w[_TH + 2], w[_TH + 3]
    r4, r5, r6, r7 = w[_TH + 4], w[_TH + 5], w[_TH + 6], w[_TH + 7]
    for j in range(n):
        x = t[j]
        r0[j] = ((((((c7 * x + c6) * x + c5) * x + c4) * x + c3) * x + c2) * x + c1) * x + c0
        r1[j] = (((((b17 * x + b16) * x + b15) * x + b14) * x + b13) * x + b12) * x + c1
        r2[j] = ((((b27 * x + b26) * x + b25) * x + b24) * x + b23) * x + c2
        r3[j] = (((b37 * x + b36) * x + b35) * x + b34) * x + c3
        r4[j] = ((b47 * x + b46) * x + b45) * x + c4
        r5[j] = (b57 * x + b56) * x + c5
        r6[j] = b67 * x + c6
        r7[j] = c7


@_jit_pass
def _sin_cos_2theta(w, n):
    """Rows ``_SIN2``, ``_COS2``: ``sin 2theta``, ``cos 2theta`` at every sample.

    Returns the largest phase step ``|2 (theta_{j+1} - theta_j)|``, rad.
    """
    th0 = w[_TH]
    step, ss, sc = w[_STEP], w[_STEP_S], w[_STEP_C]
    for j in range(n - 1):
        d = 2.0 * (th0[j + 1] - th0[j])
        step[j] = d
        ss[j] = _sin_small(d)
        sc[j] = _cos_small(d)
    sin2, cos2 = w[_SIN2], w[_COS2]
    s = 0.0
    c = 1.0
    top = 0.0
    for j in range(n):
        a = abs(step[j - 1]) if j > 0 else 0.0
        if not a <= top:
            top = a  # NaN included
        if j % ANCHOR == 0 or not a <= XMAX:
            x = 2.0 * th0[j]
            s = math.sin(x)
            c = math.cos(x)
        else:
            s, c = s * sc[j - 1] + c * ss[j - 1], c * sc[j - 1] - s * ss[j - 1]
        sin2[j] = s
        cos2[j] = c
    return top


@_jit_pass
def _hermite_halves_7(omega, w, n):
    """Rows ``_HPLUS``, ``_HMINUS``: each sample's share of its two intervals' integrals.

    The integral of ``sin 2theta / (omega + theta')`` over interval ``j`` is
    ``HPLUS[j] + HMINUS[j + 1]``. Row ``_H`` holds the interval widths shifted by one
    (``H[j]`` is the width left of sample ``j``, ``H[0] = H[n] = 0``).
    """
    th1, th2, th3, th4 = w[_TH + 1], w[_TH + 2], w[_TH + 3], w[_TH + 4]
    th5, th6, th7 = w[_TH + 5], w[_TH + 6], w[_TH + 7]
    sin2, cos2, hh = w[_SIN2], w[_COS2], w[_H]
    hp, hm = w[_HPLUS], w[_HMINUS]
    b0, b1, b2, b3, b4, b5, b6, b7 = _B7
    for j in range(n):
        # jets of sin 2theta and cos 2theta to order 7 (f = 2 theta)
        f1, f2, f3, f4 = 2.0 * th1[j], 4.0 * th2[j], 6.0 * th3[j], 8.0 * th4[j]
        f5, f6, f7 = 10.0 * th5[j], 12.0 * th6[j], 14.0 * th7[j]  # k f_k
        S0, C0 = sin2[j], cos2[j]
        S1 = f1 * C0
        C1 = -(f1 * S0)
        S2 = (f1 * C1 + f2 * C0) * 0.5
        C2 = -(f1 * S1 + f2 * S0) * 0.5
        S3 = (f1 * C2 + f2 * C1 + f3 * C0) * (1.0 / 3.0)
        C3 = -(f1 * S2 + f2 * S1 + f3 * S0) * (1.0 / 3.0)
        S4 = (f1 * C3 + f2 * C2 + f3 * C1 + f4 * C0) * 0.25
        C4 = -(f1 * S3 + f2 * S2 + f3 * S1 + f4 * S0) * 0.25
        S5 = (f1 * C4 + f2 * C3 + f3 * C2 + f4 * C1 + f5 * C0) * 0.2
        C5 = -(f1 * S4 + f2 * S3 + f3 * S2 + f4 * S1 + f5 * S0) * 0.2
        S6 = (f1 * C5 + f2 * C4 + f3 * C3 + f4 * C2 + f5 * C1 + f6 * C0) * (1.0 / 6.0)
        C6 = -(f1 * S5 + f2 * S4 + f3 * S3 + f4 * S2 + f5 * S1 + f6 * S0) * (1.0 / 6.0)
        S7 = (f1 * C6 + f2 * C5 + f3 * C4 + f4 * C3 + f5 * C2 + f6 * C1 + f7 * C0) * (
            1.0 / 7.0)
        # jet of the integrand without 3 omega^2 / 4: Q = S / W (a jet quotient), with
        # W = omega + theta', W_k = (k + 1) theta_{k+1}
        W1, W2, W3 = 2.0 * th2[j], 3.0 * th3[j], 4.0 * th4[j]
        W4, W5, W6 = 5.0 * th5[j], 6.0 * th6[j], 7.0 * th7[j]
        R0 = 1.0 / (omega + th1[j])
        Q0 = S0 * R0
        Q1 = (S1 - W1 * Q0) * R0
        Q2 = (S2 - (W1 * Q1 + W2 * Q0)) * R0
        Q3 = (S3 - (W1 * Q2 + W2 * Q1 + W3 * Q0)) * R0
        Q4 = (S4 - (W1 * Q3 + W2 * Q2 + W3 * Q1 + W4 * Q0)) * R0
        Q5 = (S5 - (W1 * Q4 + W2 * Q3 + W3 * Q2 + W4 * Q1 + W5 * Q0)) * R0
        Q6 = (S6 - (W1 * Q5 + W2 * Q4 + W3 * Q3 + W4 * Q2 + W5 * Q1 + W6 * Q0)) * R0
        Q7 = (S7 - (W1 * Q6 + W2 * Q5 + W3 * Q4 + W4 * Q3 + W5 * Q2 + W6 * Q1)) * R0
        a0, a1, a2, a3 = b0 * Q0, b1 * Q1, b2 * Q2, b3 * Q3
        a4, a5, a6, a7 = b4 * Q4, b5 * Q5, b6 * Q6, b7 * Q7
        h = hh[j + 1]
        hp[j] = h * (a0 + h * (a1 + h * (a2 + h * (a3 + h * (a4 + h * (a5 + h * (
            a6 + h * a7)))))))
        h = hh[j]
        hm[j] = h * (a0 - h * (a1 - h * (a2 - h * (a3 - h * (a4 - h * (a5 - h * (
            a6 - h * a7)))))))


@_jit_pass
def _hermite_halves_5(omega, w, n):
    """:func:`_hermite_halves_7` with the Taylor coefficients to order 5 (degree 11)."""
    th1, th2, th3, th4, th5, th6 = w[_TH + 1], w[_TH + 2], w[_TH + 3], w[_TH + 4], w[_TH + 5], w[
        _TH + 6]
    sin2, cos2, hh = w[_SIN2], w[_COS2], w[_H]
    hp, hm = w[_HPLUS], w[_HMINUS]
    b0, b1, b2, b3, b4, b5 = _B5
    for j in range(n):
        f1, f2, f3, f4, f5 = 2.0 * th1[j], 4.0 * th2[j], 6.0 * th3[j], 8.0 * th4[j], 10.0 * th5[j]
        S0, C0 = sin2[j], cos2[j]
        S1 = f1 * C0
        C1 = -(f1 * S0)
        S2 = (f1 * C1 + f2 * C0) * 0.5
        C2 = -(f1 * S1 + f2 * S0) * 0.5
        S3 = (f1 * C2 + f2 * C1 + f3 * C0) * (1.0 / 3.0)
        C3 = -(f1 * S2 + f2 * S1 + f3 * S0) * (1.0 / 3.0)
        S4 = (f1 * C3 + f2 * C2 + f3 * C1 + f4 * C0) * 0.25
        C4 = -(f1 * S3 + f2 * S2 + f3 * S1 + f4 * S0) * 0.25
        S5 = (f1 * C4 + f2 * C3 + f3 * C2 + f4 * C1 + f5 * C0) * 0.2
        W1, W2, W3, W4, W5 = 2.0 * th2[j], 3.0 * th3[j], 4.0 * th4[j], 5.0 * th5[j], 6.0 * th6[j]
        R0 = 1.0 / (omega + th1[j])
        Q0 = S0 * R0
        Q1 = (S1 - W1 * Q0) * R0
        Q2 = (S2 - (W1 * Q1 + W2 * Q0)) * R0
        Q3 = (S3 - (W1 * Q2 + W2 * Q1 + W3 * Q0)) * R0
        Q4 = (S4 - (W1 * Q3 + W2 * Q2 + W3 * Q1 + W4 * Q0)) * R0
        Q5 = (S5 - (W1 * Q4 + W2 * Q3 + W3 * Q2 + W4 * Q1 + W5 * Q0)) * R0
        a0, a1, a2, a3, a4, a5 = b0 * Q0, b1 * Q1, b2 * Q2, b3 * Q3, b4 * Q4, b5 * Q5
        h = hh[j + 1]
        hp[j] = h * (a0 + h * (a1 + h * (a2 + h * (a3 + h * (a4 + h * a5)))))
        h = hh[j]
        hm[j] = h * (a0 - h * (a1 - h * (a2 - h * (a3 - h * (a4 - h * a5)))))


@_jit_inline
def _integrand(c, omega, x):
    """``sin 2theta / (omega + theta')`` at local time ``x`` (gravity integrand / 0.75 omega^2)."""
    c0, c1, c2, c3, c4, c5, c6, c7 = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    th = ((((((c7 * x + c6) * x + c5) * x + c4) * x + c3) * x + c2) * x + c1) * x + c0
    sp = (((((7.0 * c7 * x + 6.0 * c6) * x + 5.0 * c5) * x + 4.0 * c4) * x + 3.0 * c3)
          * x + 2.0 * c2) * x + c1
    return math.sin(2.0 * th) / (omega + sp)


@_jit_inline
def _gl_piece(c, omega, a, b, xq, wq):
    """Gauss-Legendre integral of :func:`_integrand` over ``[a, b]``."""
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    acc = 0.0
    for q in range(xq.size):
        acc += _integrand(c, omega, mid + half * xq[q]) * wq[q]
    return half * acc


@_jit_inline
def _gravity_start(c, omega, s, xq, wq):
    """``G_g(s[0])``: the gravity integral from ``s = 0`` to the first local time ``s[0]`` (s).

    Gauss-Legendre (nodes ``xq``, weights ``wq``) on equal pieces no wider than the
    first node interval (the whole of ``[0, s[0]]`` for a single sample); 0 where
    ``s[0] = 0``.
    """
    if not s[0] > 0.0:
        return 0.0
    n = s.size
    width = s[1] - s[0] if n > 1 else s[0]
    pieces = 1
    if width > 0.0 and s[0] > width:
        pieces = int(math.ceil(s[0] / width))
    acc = 0.0
    for k in range(pieces):
        acc += _gl_piece(c, omega, s[0] * k / pieces, s[0] * (k + 1) / pieces, xq, wq)
    return 0.75 * (omega * omega) * acc


@_jit_pass
def _gauss_legendre(omega, c, t, w, n, xq, wq):
    """:func:`_hermite_halves_7` by Gauss-Legendre quadrature on each interval.

    Far beyond :data:`PHASE_HERMITE` rad per step the Taylor polynomials of the Hermite
    rule no longer follow the oscillating integrand (and grow without bound); sampling
    it, as Gauss-Legendre does, stays bounded. Row ``_HPLUS`` takes each interval's
    integral, row ``_HMINUS`` zeros.
    """
    hp, hm = w[_HPLUS], w[_HMINUS]
    for j in range(n):
        hm[j] = 0.0
        hp[j] = 0.0
    for j in range(n - 1):
        hp[j] = _gl_piece(c, omega, t[j], t[j + 1], xq, wq)


@_jit_inline
def _exp_small(x):
    return 1.0 + x * (1.0 + x * (0.5 + x * (_E3 + x * (_E4 + x * (_E5 + x * _E6)))))


@_jit_pass
def _gravity_integral(omega, w, g_out, n, G0):
    """``g_out``: the cumulative gravity integral ``G_g`` from ``G0``; row ``_EXPG``: ``exp(-G_g)``.

    ``exp(-G_g)`` comes from the library every :data:`ANCHOR` samples and after a step
    of ``G_g`` above :data:`XEXP`; in between it is multiplied by the exponential of
    each step (a short series).
    """
    hp, hm, ex = w[_HPLUS], w[_HMINUS], w[_EXPG]
    step, factor = w[_STEP], w[_STEP_S]
    k = 0.75 * (omega * omega)
    for j in range(n - 1):
        d = k * (hp[j] + hm[j + 1])
        step[j] = d
        factor[j] = _exp_small(-d)
    G = G0
    e = 1.0
    for j in range(n):
        if j % ANCHOR == 0 or not abs(step[j - 1]) <= XEXP:
            e = math.exp(-G)
        g_out[j] = G
        ex[j] = e
        if j < n - 1:
            G = G + step[j]
            e = e * factor[j]


@_jit_pass
def _segment_gravity(omega, c, t, G0, xq, wq, w, g_out, n):
    """Passes 1 to 3 over the local times ``t`` of a segment whose ``G_g(t[0]) = G0``.

    Fills the pitch jets, ``sin 2theta``, ``cos 2theta``, ``exp(-G_g)`` in ``w`` and
    ``G_g`` in ``g_out``. The quadrature follows the largest phase step (module notes).
    """
    _pitch_taylor(c, t, w, n)
    phase = _sin_cos_2theta(w, n)
    hh = w[_H]
    hh[0] = 0.0
    hh[n] = 0.0
    for j in range(n - 1):
        hh[j + 1] = t[j + 1] - t[j]
    if phase <= XMAX:
        _hermite_halves_5(omega, w, n)
    elif phase <= PHASE_HERMITE:
        _hermite_halves_7(omega, w, n)
    else:
        _gauss_legendre(omega, c, t, w, n, xq, wq)
    _gravity_integral(omega, w, g_out, n, G0)


@_jit_inline
def _sin_cos_jet(t1, t2, t3, t4, S0, C0):
    """Jets of ``sin 2theta`` to order 4 and ``cos 2theta`` to order 3 (``f = 2 theta``)."""
    f1, f2, f3, f4 = 2.0 * t1, 2.0 * (2.0 * t2), 3.0 * (2.0 * t3), 4.0 * (2.0 * t4)  # k f_k
    S1 = f1 * C0
    C1 = -(f1 * S0)
    S2 = (f1 * C1 + f2 * C0) / 2.0
    C2 = -(f1 * S1 + f2 * S0) / 2.0
    S3 = (f1 * C2 + f2 * C1 + f3 * C0) / 3.0
    C3 = -(f1 * S2 + f2 * S1 + f3 * S0) / 3.0
    S4 = (f1 * C3 + f2 * C2 + f3 * C1 + f4 * C0) / 4.0
    return S1, S2, S3, S4, C1, C2, C3


@_jit_inline
def _length_jet(omega, L0, w0r, t1, t2, t3, t4, t5, t6, S0, C0, ex):
    """Return ``L^(k)/k!``, ``k = 0..5``: the length law ``L = L0 exp(-G)``, ``G' = g``.

    ``g = (3 omega^2 sin 2theta + 2 theta'') / (4 (omega + theta'))``;
    ``exp(-G) = sqrt((omega + w0)/(omega + theta')) exp(-G_g)`` with ``w0r = omega + w0``
    and ``ex = exp(-G_g)``. ``t_k = theta^(k)/k!``; ``S0, C0 = sin 2theta, cos 2theta``.
    """
    k3 = 3.0 * (omega * omega)
    # theta' and theta'' jets
    sp1, sp2, sp3, sp4, sp5 = 2.0 * t2, 3.0 * t3, 4.0 * t4, 5.0 * t5, 6.0 * t6
    ac1, ac2, ac3, ac4 = 2.0 * sp2, 3.0 * sp3, 4.0 * sp4, 5.0 * sp5
    S1, S2, S3, S4, _, _, _ = _sin_cos_jet(t1, t2, t3, t4, S0, C0)
    # g (a quotient of jets)
    inv = 1.0 / (4.0 * t1 + 4.0 * omega)
    d1, d2, d3, d4 = 4.0 * sp1, 4.0 * sp2, 4.0 * sp3, 4.0 * sp4
    g0 = (k3 * S0 + 2.0 * sp1) * inv
    g1 = (k3 * S1 + 2.0 * ac1 - d1 * g0) * inv
    g2 = (k3 * S2 + 2.0 * ac2 - (d1 * g1 + d2 * g0)) * inv
    g3 = (k3 * S3 + 2.0 * ac3 - (d1 * g2 + d2 * g1 + d3 * g0)) * inv
    g4 = (k3 * S4 + 2.0 * ac4 - (d1 * g3 + d2 * g2 + d3 * g1 + d4 * g0)) * inv
    # L = L0 exp(-G) (the exponential of a jet)
    E0 = L0 * math.sqrt(w0r / (omega + t1)) * ex
    E1 = -(g0 * E0)
    E2 = -(g0 * E1 + g1 * E0) / 2.0
    E3 = -(g0 * E2 + g1 * E1 + g2 * E0) / 3.0
    E4 = -(g0 * E3 + g1 * E2 + g2 * E1 + g3 * E0) / 4.0
    E5 = -(g0 * E4 + g1 * E3 + g2 * E2 + g3 * E1 + g4 * E0) / 5.0
    return E0, E1, E2, E3, E4, E5


@_jit_inline
def _tension_reel_jet(omega, ms, inv_EF, t1, t2, t3, t4, S0, C0, E0, E1, E2, E3, E4, E5):
    """Return the jets ``T^(k)/k!`` and ``l^(k)/k!``, ``k = 0..3``, from the length jet.

    ``T = m* {-L'' + L [(omega + theta')^2 + 3 omega^2 cos^2 theta - omega^2]}`` and the
    unstretched length ``l = L / (1 + T/EF)``. ``T_k`` takes ``E_(k+2)``.
    """
    o2 = omega * omega
    k15 = 1.5 * o2
    S1, S2, _, _, C1, C2, C3 = _sin_cos_jet(t1, t2, t3, t4, S0, C0)
    W0, W1, W2, W3 = t1 + omega, 2.0 * t2, 3.0 * t3, 4.0 * t4  # omega + theta'
    B0 = W0 * W0 + k15 * C0 + k15 - o2  # 3 cos^2 theta = 1.5 (1 + cos 2theta)
    B1 = (W0 * W1 + W1 * W0) + k15 * C1
    B2 = (W0 * W2 + W1 * W1 + W2 * W0) + k15 * C2
    B3 = (W0 * W3 + W1 * W2 + W2 * W1 + W3 * W0) + k15 * C3
    T0 = ms * (-(2.0 * E2) + E0 * B0)
    T1 = ms * (-(6.0 * E3) + (E0 * B1 + E1 * B0))
    T2 = ms * (-(12.0 * E4) + (E0 * B2 + E1 * B1 + E2 * B0))
    T3 = ms * (-(20.0 * E5) + (E0 * B3 + E1 * B2 + E2 * B1 + E3 * B0))
    q1, q2, q3 = T1 * inv_EF, T2 * inv_EF, T3 * inv_EF
    rr = 1.0 / (T0 * inv_EF + 1.0)
    l0 = E0 * rr
    l1 = (E1 - q1 * l0) * rr
    l2 = (E2 - (q1 * l1 + q2 * l0)) * rr
    l3 = (E3 - (q1 * l2 + q2 * l1 + q3 * l0)) * rr
    return T0, T1, T2, T3, l0, l1, l2, l3


@_jit_pass
def _programs(omega, L0, w0, ms, EF, w, out, r, n):
    """Every program of the design in row ``r`` from the pitch jets, sines and ``exp(-G_g)``.

    Three loops, each writing few arrays: with more, the compiler no longer proves the
    stores independent and gives up vectorising.
    """
    th0, th1, th2, th3, th4, th5, th6 = (w[_TH], w[_TH + 1], w[_TH + 2], w[_TH + 3],
                                         w[_TH + 4], w[_TH + 5], w[_TH + 6])
    sin2, cos2, ex = w[_SIN2], w[_COS2], w[_EXPG]
    L2s, L3s, L4s = w[_STEP], w[_STEP_S], w[_STEP_C]  # free again: L^(k)/k!, k = 2..4
    o_L, o_Ld, o_Ldd = out[_L, r], out[_LD, r], out[_LDD, r]
    w0r = omega + w0
    for j in range(n):
        E0, E1, E2, E3, E4, _ = _length_jet(omega, L0, w0r, th1[j], th2[j], th3[j], th4[j],
                                            th5[j], th6[j], sin2[j], cos2[j], ex[j])
        o_L[j] = E0
        o_Ld[j] = E1
        o_Ldd[j] = 2.0 * E2
        L2s[j] = E2
        L3s[j] = E3
        L4s[j] = E4
    _tension_reel(omega, ms, EF, w, out, r, n)
    o_pitch, o_spin, o_acc = out[_PITCH, r], out[_SPIN, r], out[_SPIN_ACC, r]
    o_M, o_K = out[_TORQUE, r], out[_MOMENTUM, r]
    kM = -1.5 * (omega * omega) * ms
    for j in range(n):
        o_pitch[j] = th0[j]
        o_spin[j] = th1[j]
        o_acc[j] = 2.0 * th2[j]
        L2 = o_L[j] * o_L[j]
        o_M[j] = kM * L2 * sin2[j]  # gravity-gradient torque -3 omega^2 m* L^2 sin cos
        o_K[j] = ms * L2 * (omega + th1[j])  # relative angular momentum


@_jit_pass
def _tension_reel(omega, ms, EF, w, out, r, n):
    """Tension and reel command of a design (:func:`_tension_reel_jet` to order 2)."""
    th1, th2, th3, th4 = w[_TH + 1], w[_TH + 2], w[_TH + 3], w[_TH + 4]
    sin2, cos2 = w[_SIN2], w[_COS2]
    L2s, L3s, L4s = w[_STEP], w[_STEP_S], w[_STEP_C]
    o_L, o_Ld = out[_L, r], out[_LD, r]
    o_T, o_Td, o_el = out[_TEN, r], out[_TEN_D, r], out[_ELONG, r]
    o_l, o_ld, o_ldd = out[_RL, r], out[_RLD, r], out[_RLDD, r]
    inv_EF = 1.0 / EF
    for j in range(n):
        E0 = o_L[j]
        T0, T1, _, _, l0, l1, l2, _ = _tension_reel_jet(
            omega, ms, inv_EF, th1[j], th2[j], th3[j], th4[j], sin2[j], cos2[j],
            E0, o_Ld[j], L2s[j], L3s[j], L4s[j], 0.0)
        o_T[j] = T0
        o_Td[j] = T1
        o_el[j] = E0 - l0
        o_l[j] = l0
        o_ld[j] = l1
        o_ldd[j] = 2.0 * l2


@_jit_inline
def _value(y, j, mode):
    v = y[j]
    if mode == 1:
        return -v
    if mode == 2:
        return abs(v)
    return v


@_jit_inline
def _refine(t, y, mode, i, best):
    """Parabolic refinement of ``extrema.refined_max`` around the first maximum ``i``."""
    n = y.size
    k = min(max(i, 1), n - 2)
    ym, y0, yp = _value(y, k - 1, mode), _value(y, k, mode), _value(y, k + 1, mode)
    curv = yp - 2.0 * y0 + ym
    if 0 < i < n - 1 and curv < 0:
        return y0 - 0.125 * (yp - ym) ** 2 / curv, t[k] + 0.5 * (ym - yp) / curv * (t[1] - t[0])
    return best, t[i]


@_jit_pass
def _refined_max(t, y, mode):
    """``extrema.refined_max`` of ``y`` (mode 0), ``-y`` (1) or ``|y|`` (2), NaN included."""
    n = y.size
    i = 0
    best = _value(y, 0, mode)
    if best == best:
        for j in range(1, n):
            v = _value(y, j, mode)
            if v > best or v != v:
                i = j
                best = v
                if v != v:
                    break
    return _refine(t, y, mode, i, best)


@_jit_inline
def _hermite_turn(t, y, dy, j):
    """Turning value and time of the cubic Hermite interpolant in ``[t_j, t_j+1]``."""
    h = t[j + 1] - t[j]
    d0, d1 = dy[j], dy[j + 1]
    s = d0 / (d0 - d1)
    s2 = s * s
    s3 = s2 * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    return h00 * y[j] + h10 * h * d0 + h01 * y[j + 1] + h11 * h * d1, t[j] + s * h


@_jit_pass
def _diagnostics(t, out, r, scal, i):
    """Scalar diagnostics of design ``i`` (docs/method.md, extrema and retrieval).

    One pass finds every extremum and the retrieval; a design with a NaN or an
    infinity in its programs takes :func:`_diagnostics_exact` instead, which follows
    NumPy's rules for them (``argmax`` stops at the first NaN).
    """
    L, Ld, T, el, v = out[_L, r], out[_LD, r], out[_TEN, r], out[_ELONG, r], out[_RLD, r]
    n = L.size
    bad = (L[0] + Ld[0] + T[0] + el[0] + v[0]) * 0.0
    iTmax = iTmin = iE = iV = iL = 0
    Tmax = Tmin = T[0]
    Emax = el[0]
    Vmax = abs(v[0])
    Lmax = L[0]
    big = abs(Ld[0])
    total = 0.0
    turn_max = -np.inf
    turn_t = 0.0
    for j in range(1, n):
        Tj, Ej, Vj, Lj, dj = T[j], el[j], abs(v[j]), L[j], Ld[j]
        bad += (Tj + Ej + Vj + Lj + dj) * 0.0
        if Tj > Tmax:
            Tmax, iTmax = Tj, j
        if Tj < Tmin:
            Tmin, iTmin = Tj, j
        if Ej > Emax:
            Emax, iE = Ej, j
        if Vj > Vmax:
            Vmax, iV = Vj, j
        if Lj > Lmax:
            Lmax, iL = Lj, j
        big = max(big, abs(dj))
        d0 = Ld[j - 1]
        if d0 * dj < 0:
            Lt, tt = _hermite_turn(t, L, Ld, j - 1)
            drop = Lt - Lj if d0 > 0 else L[j - 1] - Lt
            if d0 > 0 and Lt > turn_max:
                turn_max, turn_t = Lt, tt
        else:
            drop = max(0.0, L[j - 1] - Lj)
        total += max(drop, 0.0)
    if not bad == 0.0:
        _diagnostics_exact(t, out, r, scal, i)
        return
    scal[_FINAL_L, i] = L[n - 1]
    scal[_T0, i] = T[0]
    scal[_TF, i] = T[n - 1]
    vmin, tmin = _refine(t, T, 1, iTmin, -Tmin)
    scal[_TMIN, i], scal[_TMIN_T, i] = -vmin, tmin
    scal[_TMAX, i], scal[_TMAX_T, i] = _refine(t, T, 0, iTmax, Tmax)
    scal[_EMAX, i], scal[_EMAX_T, i] = _refine(t, el, 0, iE, Emax)
    scal[_VMAX, i], scal[_VMAX_T, i] = _refine(t, v, 2, iV, Vmax)
    Lmax_t = t[iL]
    if turn_max > Lmax:
        Lmax, Lmax_t = turn_max, turn_t
    noise = 1e-9 * big
    first = -1
    for j in range(n):
        if Ld[j] < -noise:
            first = j
            break
    last = -1
    for j in range(n - 1, -1, -1):
        if Ld[j] < -noise:
            last = j
            break
    scal[_RETR, i] = total
    scal[_RETR_0, i] = t[first] if first >= 0 else np.nan
    scal[_RETR_1, i] = t[last] if last >= 0 else np.nan
    scal[_OVER, i] = max(Lmax - L[n - 1], 0.0)
    scal[_OVER_T, i] = Lmax_t
    scal[_WORK, i] = _reel_work(t, T, Ld)
    _payout(t, out, r, scal, i)


@_jit_pass
def _reel_work(t, T, Ld):
    """``scipy.integrate.simpson(T * L', dx=1) * dt`` (composite Simpson, scipy's end rule)."""
    n = T.size
    acc = 0.0
    stop = n - 2 if n % 2 == 1 else n - 3
    for j in range(0, stop, 2):
        acc += T[j] * Ld[j] + 4.0 * (T[j + 1] * Ld[j + 1]) + T[j + 2] * Ld[j + 2]
    work = acc * (1.0 / 3.0)
    if n % 2 == 0:
        work += ((5.0 / 12.0) * (T[n - 1] * Ld[n - 1]) + (4.0 / 6.0) * (T[n - 2] * Ld[n - 2])
                 - (1.0 / 12.0) * (T[n - 3] * Ld[n - 3]))
    return work * (t[1] - t[0])


@_jit_pass
def _payout(t, out, r, scal, i):
    """Cable paid out off the spool: the largest reel length less the one at push-off, m."""
    rl = out[_RL, r]
    top, when = _refined_max(t, rl, 0)
    scal[_PAY, i] = top - rl[0]
    scal[_PAY_T, i] = when


@_jit_pass
def _diagnostics_exact(t, out, r, scal, i):
    """:func:`_diagnostics` in several passes, with NumPy's rules for NaN."""
    L, Ld, T = out[_L, r], out[_LD, r], out[_TEN, r]
    n = L.size
    scal[_FINAL_L, i] = L[n - 1]
    scal[_T0, i] = T[0]
    scal[_TF, i] = T[n - 1]
    v, tv = _refined_max(t, T, 1)
    scal[_TMIN, i], scal[_TMIN_T, i] = -v, tv
    scal[_TMAX, i], scal[_TMAX_T, i] = _refined_max(t, T, 0)
    scal[_EMAX, i], scal[_EMAX_T, i] = _refined_max(t, out[_ELONG, r], 0)
    scal[_VMAX, i], scal[_VMAX_T, i] = _refined_max(t, out[_RLD, r], 2)
    # retrieval (extrema.retrieval_length) and overshoot (extrema.hermite_max)
    total = 0.0
    Lmax = L[0]
    Lmax_t = t[0]
    big = abs(Ld[0])
    for j in range(1, n):
        if L[j] > Lmax or (L[j] != L[j] and Lmax == Lmax):
            Lmax, Lmax_t = L[j], t[j]
        if not abs(Ld[j]) <= big:
            big = abs(Ld[j]) if big == big else big  # a NaN stays
    turn_max = -np.inf
    turn_t = 0.0
    for j in range(n - 1):
        d0, d1 = Ld[j], Ld[j + 1]
        if d0 * d1 < 0:
            Lt, tt = _hermite_turn(t, L, Ld, j)
            drop = Lt - L[j + 1] if d0 > 0 else L[j] - Lt
            if d0 > 0 and Lt > turn_max:
                turn_max, turn_t = Lt, tt
        else:
            drop = max(0.0, L[j] - L[j + 1])
        total += max(drop, 0.0)
    if turn_max > Lmax:
        Lmax, Lmax_t = turn_max, turn_t
    noise = 1e-9 * big
    first = -1
    last = -1
    for j in range(n):
        if Ld[j] < -noise:
            if first < 0:
                first = j
            last = j
    scal[_RETR, i] = total
    scal[_RETR_0, i] = t[first] if first >= 0 else np.nan
    scal[_RETR_1, i] = t[last] if last >= 0 else np.nan
    scal[_OVER, i] = max(Lmax - L[n - 1], 0.0)
    scal[_OVER_T, i] = Lmax_t
    scal[_WORK, i] = _reel_work(t, T, Ld)
    _payout(t, out, r, scal, i)


@_jit_pass
def _design(i, r, params, coeffs, lin, skip, xq, wq, out, scal, w):
    """Fill ``scal[:, i]`` and ``out[:, r]`` (``r = i``, or 0 when ``out`` is scratch).

    Design ``i`` is the segment from ``t0 = 0`` with ``L0``, ``w0`` and ``G_g(0) = 0``.
    ``w`` is scratch of shape ``(_SCRATCH_ROWS, N + 1)``.
    """
    omega, L0, w0, ms, EF, TF = (params[i, 0], params[i, 1], params[i, 2], params[i, 3],
                                 params[i, 4], params[i, 5])
    n = lin.size
    t = out[_T, r]
    for j in range(n):
        t[j] = TF * lin[j]
    if skip[i]:
        for k in range(1, out.shape[0]):
            out[k, r, :] = np.nan
        scal[:, i] = np.nan
        return
    _segment_gravity(omega, coeffs[i], t, 0.0, xq, wq, w, out[_GRAV, r], n)
    _programs(omega, L0, w0, ms, EF, w, out, r, n)
    _diagnostics(t, out, r, scal, i)


@_jit
def _kernel(params, coeffs, lin, skip, xq, wq, out, scal, keep):
    w = np.empty((_SCRATCH_ROWS, lin.size + 1))
    for i in range(params.shape[0]):
        _design(i, i if keep else 0, params, coeffs, lin, skip, xq, wq, out, scal, w)


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _kernel_parallel(params, coeffs, lin, skip, xq, wq, out, scal, keep):
    for k in numba.prange(params.shape[0]):
        i = np.int64(k)  # the parfor index is unsigned: keep r an int64
        w = np.empty((_SCRATCH_ROWS, lin.size + 1))
        _design(i, i if keep else np.int64(0), params, coeffs, lin, skip, xq, wq, out, scal, w)


@_jit
def segment_law(c, s, omega, L0, w0, m_star, EF, xq, wq, out):
    """Fill ``out`` (8, n) with the reel and tension programs of a segment at local times ``s``.

    The segment starts at ``s = 0`` with length ``L0`` (m) and spin rate ``w0`` (rad/s);
    ``c`` (8,) is its pitch polynomial in ``s``; ``s`` increases from ``s[0] >= 0``. The
    gravity integral starts at ``s = 0``: over ``[0, s[0]]`` by Gauss-Legendre with nodes
    ``xq`` and weights ``wq`` on pieces no wider than the first node interval, between
    the nodes as a design does (Hermite rule, or Gauss-Legendre with ``xq``, ``wq``
    beyond :data:`PHASE_HERMITE` rad per interval). Rows in the order of
    :data:`SEGMENT_ROWS`: reel_length m, reel_speed m/s, reel_accel m/s^2, reel_jerk
    m/s^3, tension N, tension_rate N/s, tension_accel N/s^2, length m.
    """
    n = s.size
    if n == 0:
        return
    w = np.empty((_SCRATCH_ROWS, n + 1))
    G0 = _gravity_start(c, omega, s, xq, wq)
    _segment_gravity(omega, c, s, G0, xq, wq, w, w[_GSEG], n)
    th1, th2, th3, th4 = w[_TH + 1], w[_TH + 2], w[_TH + 3], w[_TH + 4]
    th5, th6 = w[_TH + 5], w[_TH + 6]
    sin2, cos2, ex = w[_SIN2], w[_COS2], w[_EXPG]
    w0r = omega + w0
    inv_EF = 1.0 / EF
    for j in range(n):
        S0, C0 = sin2[j], cos2[j]
        E0, E1, E2, E3, E4, E5 = _length_jet(omega, L0, w0r, th1[j], th2[j], th3[j], th4[j],
                                             th5[j], th6[j], S0, C0, ex[j])
        T0, T1, T2, T3, l0, l1, l2, l3 = _tension_reel_jet(
            omega, m_star, inv_EF, th1[j], th2[j], th3[j], th4[j], S0, C0,
            E0, E1, E2, E3, E4, E5)
        out[0, j] = l0
        out[1, j] = l1
        out[2, j] = 2.0 * l2
        out[3, j] = 6.0 * l3
        out[4, j] = T0
        out[5, j] = T1
        out[6, j] = 2.0 * T2
        out[7, j] = E0


@_jit
def _at_times(params, c, t, G, out):
    """Rows of ``out[:, 0]``: the programs of one design at times ``t``, where ``G_g = G``."""
    n = t.size
    w = np.empty((_SCRATCH_ROWS, n + 1))
    _pitch_taylor(c, t, w, n)
    _sin_cos_2theta(w, n)
    ex = w[_EXPG]
    o_t, o_G = out[_T, 0], out[_GRAV, 0]
    for j in range(n):
        ex[j] = math.exp(-G[j])
        o_t[j] = t[j]
        o_G[j] = G[j]
    _programs(params[0], params[1], params[2], params[3], params[4], w, out, 0, n)


@_jit
def _gravity_at(t, t_grid, table, c, omega, xq, wq, out):
    """``G_g`` at times ``t`` from the grid table: the table plus one piece from the grid."""
    m = t_grid.size
    k = 0.75 * (omega * omega)
    for j in range(t.size):
        x = t[j]
        i = np.searchsorted(t_grid, x, side="right") - 1
        i = min(max(i, 0), m - 2)
        out[j] = table[i] + k * _gl_piece(c, omega, t_grid[i], x, xq, wq)


# --- a cable with mass (docs/method.md, "A cable with mass") ---------------------------
#: Jet order of the massive law's per-sample solve. The cable's slow-manifold relation
#: ties ``l_k`` to ``l_(k+2)`` through ``L''`` in the tension; the two top orders are
#: estimated (the stretch at order 0 applied to the length jet), and their error reaches
#: ``l`` multiplied by ``(l m* dI/dl / (I EF) nu^2)^(K/2)`` with ``nu`` the fastest rate
#: of the programs. Measured against order 14 (what the law used before; one process,
#: 2001 samples, the baseline at 0.05 and 0.2 kg/m, and 0.2 kg/m on EF = 2.6e4 N, 0.1 kg/m
#: on EF = 1e4 N; benchmarks/bench_cable_mass_law.py --check-order): order 6 agrees to
#: 3e-15 of each program's scale, order 5 to 6e-11 and order 4 to 6e-6 (``tension_rate``).
#: A sweep's cost goes with ``K^2``: order 6 takes a quarter of order 14's time.
MASS_ORDER = 6

#: Largest number of fixed-point sweeps of one sample's jets.
MASS_ITER = 200

# Rows of the massive law's scratch jets (each of length MASS_ORDER + 1).
(_ZS, _ZC, _ZW, _ZWW, _ZB, _ZNUM, _ZDEN, _ZG, _ZE, _ZLU, _ZLN, _ZJ, _ZH, _ZL, _ZA, _ZP,
 _ZQ, _ZBP, _ZBQ, _ZX, _ZY, _ZLX, _ZLL, _ZLLY, _ZTB, _ZR) = range(26)
_Z_ROWS = 26

#: Programs of a design on a cable with mass, beyond :data:`PROGRAM_UNITS`
#: (``tension`` is the tension at the deployer end, where the reel is).
CABLE_MASS_PROGRAM_UNITS = {
    "tension_deployer": "N",
    "tension_far": "N",
    "tension_max_along": "N",
    "tension_min_along": "N",
    "deployer_mass": "kg",
    "cable_mass": "kg",
}

#: Scalars of every design beyond :data:`SCALARS` (massless: the tension is the same
#: everywhere and the deployer keeps its mass).
CABLE_MASS_SCALARS = ("deployer_tension_max", "deployer_tension_max_time",
                      "far_tension_max", "far_tension_max_time", "min_deployer_mass")

# Extra rows of the output block of a massive batch, after those of ARRAYS.
_TFAR, _TPEAK, _TLOW, _M1, _MC = range(len(ARRAYS), len(ARRAYS) + 5)
_MASS_ROWS = len(ARRAYS) + 5
_DEP_TMAX, _DEP_TMAX_T, _FAR_TMAX, _FAR_TMAX_T, _MIN_M1 = range(
    len(SCALARS), len(SCALARS) + 5)
_MASS_SCALARS = len(SCALARS) + 5


@_jit_inline
def _jmul(z, a, b, o, K):
    """``z[o] = z[a] * z[b]`` (jets to order ``K`` in rows of ``z``; ``o`` is neither ``a``
    nor ``b``). Rows, not views: a view costs a reference count per call, more than the
    product at this order."""
    for k in range(K + 1):
        acc = 0.0
        for j in range(k + 1):
            acc += z[a, j] * z[b, k - j]
        z[o, k] = acc


@_jit_inline
def _jdiv(z, a, b, o, K):
    """``z[o] = z[a] / z[b]`` (jets to order ``K`` in rows of ``z``; ``o`` is neither)."""
    r = 1.0 / z[b, 0]
    for k in range(K + 1):
        acc = z[a, k]
        for j in range(1, k + 1):
            acc -= z[b, j] * z[o, k - j]
        z[o, k] = acc * r


@_jit_inline
def _jpow(z, a, p, o, K):
    """``z[o] = z[a] ** p`` (jets to order ``K`` in rows of ``z``, ``z[a, 0] > 0``)."""
    a0 = z[a, 0]
    z[o, 0] = a0 ** p
    for k in range(1, K + 1):
        acc = 0.0
        for j in range(1, k + 1):
            acc += ((p + 1.0) * j - k) * z[a, j] * z[o, k - j]
        z[o, k] = acc / (k * a0)


# The jet operations at the shipped order written out (orders 0..6 and 0..4): the
# coefficients stay in registers, 1.6 times faster than the loops above (measured on two
# products); other orders (benchmarks/bench_cable_mass_law.py --check-order) take the loops.
@_jit_inline
def _jmul7(z, a, b, o):
    a0, a1, a2, a3, a4, a5, a6 = z[a, 0], z[a, 1], z[a, 2], z[a, 3], z[a, 4], z[a, 5], z[a, 6]
    b0, b1, b2, b3, b4, b5, b6 = z[b, 0], z[b, 1], z[b, 2], z[b, 3], z[b, 4], z[b, 5], z[b, 6]
    z[o, 0] = a0 * b0
    z[o, 1] = a0 * b1 + a1 * b0
    z[o, 2] = a0 * b2 + a1 * b1 + a2 * b0
    z[o, 3] = a0 * b3 + a1 * b2 + a2 * b1 + a3 * b0
    z[o, 4] = a0 * b4 + a1 * b3 + a2 * b2 + a3 * b1 + a4 * b0
    z[o, 5] = a0 * b5 + a1 * b4 + a2 * b3 + a3 * b2 + a4 * b1 + a5 * b0
    z[o, 6] = a0 * b6 + a1 * b5 + a2 * b4 + a3 * b3 + a4 * b2 + a5 * b1 + a6 * b0


@_jit_inline
def _jmul5(z, a, b, o):
    a0, a1, a2, a3, a4 = z[a, 0], z[a, 1], z[a, 2], z[a, 3], z[a, 4]
    b0, b1, b2, b3, b4 = z[b, 0], z[b, 1], z[b, 2], z[b, 3], z[b, 4]
    z[o, 0] = a0 * b0
    z[o, 1] = a0 * b1 + a1 * b0
    z[o, 2] = a0 * b2 + a1 * b1 + a2 * b0
    z[o, 3] = a0 * b3 + a1 * b2 + a2 * b1 + a3 * b0
    z[o, 4] = a0 * b4 + a1 * b3 + a2 * b2 + a3 * b1 + a4 * b0


@_jit_inline
def _jdiv7(z, a, b, o):
    r = 1.0 / z[b, 0]
    b1, b2, b3, b4, b5, b6 = z[b, 1], z[b, 2], z[b, 3], z[b, 4], z[b, 5], z[b, 6]
    q0 = z[a, 0] * r
    q1 = (z[a, 1] - b1 * q0) * r
    q2 = (z[a, 2] - (b1 * q1 + b2 * q0)) * r
    q3 = (z[a, 3] - (b1 * q2 + b2 * q1 + b3 * q0)) * r
    q4 = (z[a, 4] - (b1 * q3 + b2 * q2 + b3 * q1 + b4 * q0)) * r
    q5 = (z[a, 5] - (b1 * q4 + b2 * q3 + b3 * q2 + b4 * q1 + b5 * q0)) * r
    q6 = (z[a, 6] - (b1 * q5 + b2 * q4 + b3 * q3 + b4 * q2 + b5 * q1 + b6 * q0)) * r
    z[o, 0], z[o, 1], z[o, 2], z[o, 3], z[o, 4], z[o, 5], z[o, 6] = q0, q1, q2, q3, q4, q5, q6


@_jit_inline
def _jdiv5(z, a, b, o):
    r = 1.0 / z[b, 0]
    b1, b2, b3, b4 = z[b, 1], z[b, 2], z[b, 3], z[b, 4]
    q0 = z[a, 0] * r
    q1 = (z[a, 1] - b1 * q0) * r
    q2 = (z[a, 2] - (b1 * q1 + b2 * q0)) * r
    q3 = (z[a, 3] - (b1 * q2 + b2 * q1 + b3 * q0)) * r
    q4 = (z[a, 4] - (b1 * q3 + b2 * q2 + b3 * q1 + b4 * q0)) * r
    z[o, 0], z[o, 1], z[o, 2], z[o, 3], z[o, 4] = q0, q1, q2, q3, q4


@_jit_inline
def _jrsqrt7(z, a, o):
    """``z[o] = z[a] ** -0.5`` to order 6 (``h_k = sum_j ((1/2) j - k) a_j h_(k-j) / (k a0)``)."""
    a0 = z[a, 0]
    a1, a2, a3, a4, a5, a6 = z[a, 1], z[a, 2], z[a, 3], z[a, 4], z[a, 5], z[a, 6]
    r = 1.0 / a0
    h0 = 1.0 / math.sqrt(a0)
    h1 = (-0.5 * a1 * h0) * r
    h2 = ((-1.5 * a1) * h1 + (-1.0 * a2) * h0) * (0.5 * r)
    h3 = ((-2.5 * a1) * h2 + (-2.0 * a2) * h1 + (-1.5 * a3) * h0) * (r / 3.0)
    h4 = ((-3.5 * a1) * h3 + (-3.0 * a2) * h2 + (-2.5 * a3) * h1 + (-2.0 * a4) * h0) * (
        0.25 * r)
    h5 = ((-4.5 * a1) * h4 + (-4.0 * a2) * h3 + (-3.5 * a3) * h2 + (-3.0 * a4) * h1
          + (-2.5 * a5) * h0) * (0.2 * r)
    h6 = ((-5.5 * a1) * h5 + (-5.0 * a2) * h4 + (-4.5 * a3) * h3 + (-4.0 * a4) * h2
          + (-3.5 * a5) * h1 + (-3.0 * a6) * h0) * (r / 6.0)
    z[o, 0], z[o, 1], z[o, 2], z[o, 3], z[o, 4], z[o, 5], z[o, 6] = h0, h1, h2, h3, h4, h5, h6


if MASS_ORDER == 6:
    _jmul_top, _jmul_low, _jdiv_top, _jdiv_low = _jmul7, _jmul5, _jdiv7, _jdiv5
    _jrsqrt_top = _jrsqrt7
else:
    @_jit_inline
    def _jmul_top(z, a, b, o):
        _jmul(z, a, b, o, MASS_ORDER)

    @_jit_inline
    def _jmul_low(z, a, b, o):
        _jmul(z, a, b, o, MASS_ORDER - 2)

    @_jit_inline
    def _jdiv_top(z, a, b, o):
        _jdiv(z, a, b, o, MASS_ORDER)

    @_jit_inline
    def _jdiv_low(z, a, b, o):
        _jdiv(z, a, b, o, MASS_ORDER - 2)

    @_jit_inline
    def _jrsqrt_top(z, a, o):
        _jpow(z, a, -0.5, o, MASS_ORDER)


@_jit_inline
def _massless_jets(omega, L0, w0r, th, S0, C0, ex, z):
    """Rows of ``z`` that do not depend on the cable: ``sin 2theta``, ``cos 2theta``,
    ``W = omega + theta'``, ``B = W^2 + omega^2 (3 cos^2 theta - 1)``, ``g`` and the
    massless length ``E = L0 sqrt((omega + w0)/W) exp(-G)``, jets to :data:`MASS_ORDER`.

    ``th`` holds ``theta_k``, ``k = 0..7``, at the sample.
    """
    K = MASS_ORDER
    z[_ZS, 0] = S0
    z[_ZC, 0] = C0
    if K == 6:  # written out (module notes of _jmul7)
        f1, f2, f3 = 2.0 * th[1], 2.0 * (2.0 * th[2]), 3.0 * (2.0 * th[3])  # j f_j
        f4, f5, f6 = 4.0 * (2.0 * th[4]), 5.0 * (2.0 * th[5]), 6.0 * (2.0 * th[6])
        S1 = f1 * C0
        C1 = -(f1 * S0)
        S2 = (f1 * C1 + f2 * C0) / 2.0
        C2 = -(f1 * S1 + f2 * S0) / 2.0
        S3 = (f1 * C2 + f2 * C1 + f3 * C0) / 3.0
        C3 = -(f1 * S2 + f2 * S1 + f3 * S0) / 3.0
        S4 = (f1 * C3 + f2 * C2 + f3 * C1 + f4 * C0) / 4.0
        C4 = -(f1 * S3 + f2 * S2 + f3 * S1 + f4 * S0) / 4.0
        S5 = (f1 * C4 + f2 * C3 + f3 * C2 + f4 * C1 + f5 * C0) / 5.0
        C5 = -(f1 * S4 + f2 * S3 + f3 * S2 + f4 * S1 + f5 * S0) / 5.0
        S6 = (f1 * C5 + f2 * C4 + f3 * C3 + f4 * C2 + f5 * C1 + f6 * C0) / 6.0
        C6 = -(f1 * S5 + f2 * S4 + f3 * S3 + f4 * S2 + f5 * S1 + f6 * S0) / 6.0
        z[_ZS, 1], z[_ZS, 2], z[_ZS, 3], z[_ZS, 4], z[_ZS, 5], z[_ZS, 6] = S1, S2, S3, S4, S5, S6
        z[_ZC, 1], z[_ZC, 2], z[_ZC, 3], z[_ZC, 4], z[_ZC, 5], z[_ZC, 6] = C1, C2, C3, C4, C5, C6
    else:
        for k in range(1, K + 1):
            s = 0.0
            c = 0.0
            for j in range(1, min(k, 7) + 1):
                fj = j * (2.0 * th[j])  # j f_j, f = 2 theta
                s += fj * z[_ZC, k - j]
                c += fj * z[_ZS, k - j]
            z[_ZS, k] = s / k
            z[_ZC, k] = -c / k
    z[_ZW, 0] = omega + th[1]
    for k in range(1, K + 1):
        z[_ZW, k] = (k + 1) * th[k + 1] if k + 1 <= 7 else 0.0
    _jmul_top(z, _ZW, _ZW, _ZWW)
    o2 = omega * omega
    k15 = 1.5 * o2
    z[_ZB, 0] = z[_ZW, 0] * z[_ZW, 0] + k15 * z[_ZC, 0] + k15 - o2
    for k in range(1, K + 1):
        z[_ZB, k] = z[_ZWW, k] + k15 * z[_ZC, k]
    k3 = 3.0 * o2
    for k in range(K + 1):
        acc = (k + 1) * (k + 2) * th[k + 2] if k + 2 <= 7 else 0.0
        z[_ZNUM, k] = k3 * z[_ZS, k] + 2.0 * acc
        z[_ZDEN, k] = 4.0 * z[_ZW, k]
    _jdiv_top(z, _ZNUM, _ZDEN, _ZG)
    E0 = L0 * math.sqrt(w0r / (omega + th[1])) * ex
    z[_ZE, 0] = E0
    if K == 6:  # E' = -g E, written out
        g0, g1, g2, g3, g4, g5 = z[_ZG, 0], z[_ZG, 1], z[_ZG, 2], z[_ZG, 3], z[_ZG, 4], z[_ZG, 5]
        E1 = -(g0 * E0)
        E2 = -(g0 * E1 + g1 * E0) / 2.0
        E3 = -(g0 * E2 + g1 * E1 + g2 * E0) / 3.0
        E4 = -(g0 * E3 + g1 * E2 + g2 * E1 + g3 * E0) / 4.0
        E5 = -(g0 * E4 + g1 * E3 + g2 * E2 + g3 * E1 + g4 * E0) / 5.0
        E6 = -(g0 * E5 + g1 * E4 + g2 * E3 + g3 * E2 + g4 * E1 + g5 * E0) / 6.0
        z[_ZE, 1], z[_ZE, 2], z[_ZE, 3], z[_ZE, 4], z[_ZE, 5], z[_ZE, 6] = E1, E2, E3, E4, E5, E6
        return
    for k in range(1, K + 1):
        acc = 0.0
        for i in range(k):
            acc += z[_ZG, i] * z[_ZE, k - 1 - i]
        z[_ZE, k] = -acc / k


@_jit_inline
def _cable_sweep(m, rho, inv_EF, l0, inv_M, inv_J0, z):
    """One sweep of the cable's fixed point: ``z[_ZLN]`` from the unstretched guess ``z[_ZLU]``.

    Masses ``m1 = m - rho (l - l0)``, ``m_c = rho l``, ``m2 = m``; inertia
    ``I = L^2 J``, ``J = [m1 m2 + (m1 + m2) m_c/3 + m_c^2/12] / M``, a quadratic in ``l``:
    ``J M = a m + rho (a - 2 m) l/3 - rho^2 l^2/4`` with ``a = m + rho l0``; length
    ``L = E (J(l)/J0)^(-1/2)``; ``P = L (m1 + m_c/2)/M = L (a - rho l/2)/M`` (far body
    from the centre of mass), ``Q = L/l`` (stretch); ``X = B P - P''``, ``Y = B Q - Q''``;
    mean tension over the unstretched cable ``Tbar = m X + rho l X/2 - rho l^2 Y/6``;
    ``l = L / (1 + Tbar/EF)``. Orders ``0..K-2`` come out; returns nothing.
    """
    K = MASS_ORDER
    _jmul_top(z, _ZLU, _ZLU, _ZLL)
    a = m + rho * l0
    s = inv_M * inv_J0
    c1 = rho * (a - 2.0 * m) * (1.0 / 3.0) * s
    c2 = -0.25 * (rho * rho) * s
    cA = -0.5 * rho * inv_M
    for k in range(K + 1):
        z[_ZJ, k] = c1 * z[_ZLU, k] + c2 * z[_ZLL, k]
        z[_ZA, k] = cA * z[_ZLU, k]
    z[_ZJ, 0] += a * m * s
    z[_ZA, 0] += a * inv_M
    _jrsqrt_top(z, _ZJ, _ZH)
    _jmul_top(z, _ZE, _ZH, _ZL)
    _jmul_top(z, _ZL, _ZA, _ZP)
    _jdiv_top(z, _ZL, _ZLU, _ZQ)
    _jmul_low(z, _ZB, _ZP, _ZBP)
    _jmul_low(z, _ZB, _ZQ, _ZBQ)
    for k in range(K - 1):
        z[_ZX, k] = z[_ZBP, k] - (k + 1) * (k + 2) * z[_ZP, k + 2]
        z[_ZY, k] = z[_ZBQ, k] - (k + 1) * (k + 2) * z[_ZQ, k + 2]
    _jmul_low(z, _ZLU, _ZX, _ZLX)
    _jmul_low(z, _ZLL, _ZY, _ZLLY)
    for k in range(K - 1):
        z[_ZTB, k] = (m * z[_ZX, k] + 0.5 * rho * z[_ZLX, k]
                      - (rho / 6.0) * z[_ZLLY, k]) * inv_EF
    z[_ZTB, 0] += 1.0
    _jdiv_low(z, _ZL, _ZTB, _ZLN)


@_jit_inline
def _inertia_factor(m, rho, l0, inv_M, l):
    """``J(l) = [m1 m2 + (m1 + m2) m_c/3 + m_c^2/12] / M`` (kg) with ``m1 = m - rho (l - l0)``,
    ``m2 = m``, ``m_c = rho l`` (``I = L^2 J``, docs/method.md)."""
    m1 = m - rho * (l - l0)
    mc = rho * l
    return (m1 * m + (m1 + m) * mc / 3.0 + mc * mc / 12.0) * inv_M


def inertia_factor(l: float, *, end_mass: float, linear_density: float,
                   initial_paid_out: float) -> tuple[float, float]:
    """Return ``J(l)`` (kg) and ``dJ/dl`` (kg/m) of ``I = L^2 J`` (docs/method.md).

    ``J = [m1 m2 + (m1 + m2) m_c/3 + m_c^2/12] / M`` with ``m1 = m - rho (l - l(0))``,
    ``m2 = m``, ``m_c = rho l``, ``M = 2 m + rho l(0)``: the compiled law's
    :func:`_inertia_factor`, and its derivative.
    """
    m, rho = end_mass, linear_density
    M = 2.0 * m + rho * initial_paid_out
    J = _inertia_factor.py_func(m, rho, initial_paid_out, 1.0 / M, l)
    m1 = m - rho * (l - initial_paid_out)
    mc = rho * l
    # dm1/dl = -rho, dmc/dl = rho
    dJ = (-rho * m + (-rho) * mc / 3.0 + (m1 + m) * rho / 3.0 + mc * rho / 6.0) / M
    return J, dJ


@_jit_inline
def _start_state(m, rho, first, l, state):
    """Update ``state = (l0, 1/M, 1/J0, ...)`` from the current guess ``l`` of the start's
    paid-out length (m): all three at push-off (``first == 1``), ``1/J0`` only for a
    law started mid-deployment (``first == 2``); nothing otherwise."""
    if first == 1:
        M = 2.0 * m + rho * l
        J0 = (m * m + 2.0 * m * (rho * l) / 3.0 + (rho * l) ** 2 / 12.0) / M
        state[0], state[1], state[2] = l, 1.0 / M, 1.0 / J0
    elif first == 2:
        state[2] = 1.0 / _inertia_factor(m, rho, state[0], state[1], l)


@_jit_inline
def _newton_factor(m, rho, inv_EF, l0, inv_M, z):
    """``1 / (1 - lambda)``, ``lambda = dl_new/dl`` of the last sweep at order 0.

    The sweep's derivative with respect to the guess through the masses (``J``, ``P``,
    ``Q``, the mean tension) at fixed derivatives: the diagonal of its Jacobian, the same
    at every jet order. Dividing the sweep's change by ``1 - lambda`` removes the
    contraction ``lambda`` (about ``rho L / (6 m)``, plus the stretch); what is left is
    the ``l''`` coupling and the jets' own variation, both small.
    """
    l = z[_ZLU, 0]
    m1 = m - rho * (l - l0)
    mc = rho * l
    J = (m1 * m + (m1 + m) * mc / 3.0 + mc * mc / 12.0) * inv_M
    dJ = (-rho * m - rho * mc / 3.0 + (m1 + m) * rho / 3.0 + mc * rho / 6.0) * inv_M
    L = z[_ZL, 0]
    dL = -0.5 * L * dJ / J
    A = (m1 + 0.5 * mc) * inv_M
    dA = -0.5 * rho * inv_M
    B = z[_ZB, 0]
    dX = B * (dL * A + L * dA)
    dY = B * (dL / l - L / (l * l))
    X, Y = z[_ZX, 0], z[_ZY, 0]
    dT = (m * dX + 0.5 * rho * (X + l * dX) - (rho / 6.0) * (2.0 * l * Y + l * l * dY)) * inv_EF
    TB = z[_ZTB, 0]
    lam = (dL * TB - L * dT) / (TB * TB)
    return 1.0 / (1.0 - lam)


@_jit_fast
def _cable_solve(m, rho, inv_EF, state, first, tau, t, z):
    """Solve one sample's cable jets; return the number of sweeps (-1: failed).

    ``state = (l0, 1/M, 1/J0, have_jet, t_prev, l/E)``; with ``first == 1`` (``t = 0``)
    they are solved too, from ``l(0)`` (the deployer's mass is ``m`` there); with
    ``first == 2`` (a law started mid-deployment, :func:`segment_law_cable`) only
    ``1/J0`` is, from the start's ``l`` with the push-off ``l0`` and ``M`` kept.
    ``state[3] == 1`` says that row ``_ZR`` holds the jet of ``l`` solved at ``t_prev``:
    the guess is then that jet shifted to ``t`` (a Taylor predictor) where
    ``|t - t_prev| <= tau``, else the massless length jet times the ratio ``l/E`` there.
    Each sweep maps the guess to a new jet (:func:`_cable_sweep`); the guess is accepted
    when the change of ``l, l', l'', l'''`` (in ``tau^k`` units) is below 1e-15 of ``l``
    (the rows of ``z`` are then those of the accepted guess), else moved by the change
    over ``1 - lambda`` (:func:`_newton_factor`).
    """
    K = MASS_ORDER
    h = t - state[4]
    if first == 0 and state[3] == 1.0 and abs(h) <= tau:
        for k in range(K + 1):
            z[_ZLU, k] = z[_ZR, k]
        for j in range(K):  # the Taylor shift by h (repeated synthetic division)
            for i in range(K - 1, j - 1, -1):
                z[_ZLU, i] += h * z[_ZLU, i + 1]
    elif first == 0 and state[3] == 1.0:
        r = state[5]
        for k in range(K + 1):
            z[_ZLU, k] = z[_ZE, k] * r
    else:
        for k in range(K + 1):
            z[_ZLU, k] = z[_ZE, k]
    state[3] = 0.0
    for it in range(MASS_ITER):
        _start_state(m, rho, first, z[_ZLU, 0], state)
        _cable_sweep(m, rho, inv_EF, state[0], state[1], state[2], z)
        delta = 0.0
        f = 1.0
        for k in range(min(4, K - 1)):  # the orders the sweep gives, to l'''
            delta += abs(z[_ZLN, k] - z[_ZLU, k]) * f
            f *= tau
        if not delta == delta:
            break
        q = _newton_factor(m, rho, inv_EF, state[0], state[1], z)
        if delta <= 1e-15 * abs(z[_ZLU, 0]):
            for k in range(K - 1):  # the paid-out length: the last step too
                z[_ZLU, k] += (z[_ZLN, k] - z[_ZLU, k]) * q
            for k in range(K + 1):
                z[_ZR, k] = z[_ZLU, k]
            state[3] = 1.0
            state[4] = t
            state[5] = z[_ZLU, 0] / z[_ZE, 0]
            return it + 1
        for k in range(K - 1):
            z[_ZLU, k] += (z[_ZLN, k] - z[_ZLU, k]) * q
        r = 1.0 / z[_ZTB, 0]  # the top orders: the stretch at order 0
        z[_ZLU, K - 1] = z[_ZL, K - 1] * r
        z[_ZLU, K] = z[_ZL, K] * r
    return -1


@_jit_fast
def _cable_sample(omega, L0, w0r, m, rho, EF, th, S0, C0, ex, state, first, t, z, out, r,
                  j):
    """Every program of a massive design at sample ``j`` (row ``r`` of ``out``)."""
    _massless_jets(omega, L0, w0r, th, S0, C0, ex, z)
    tau = 1.0 / (2.0 * abs(omega + th[1]) + 1e-300)
    it = _cable_solve(m, rho, 1.0 / EF, state, first, tau, t, z)
    bad = 0.0 if it > 0 else np.nan
    # tension along the unstretched cable from the far body: T(s) = m X + rho X s - rho Y s^2/2
    X0, Y0 = z[_ZX, 0], z[_ZY, 0]
    Tfar = m * X0
    l = z[_ZLU, 0]
    Tdep0 = m * X0 + rho * z[_ZLX, 0] - 0.5 * rho * z[_ZLLY, 0]
    Tdep1 = m * z[_ZX, 1] + rho * z[_ZLX, 1] - 0.5 * rho * z[_ZLLY, 1]
    hi = max(Tfar, Tdep0)
    lo = min(Tfar, Tdep0)
    if Y0 != 0.0:
        sv = X0 / Y0
        if 0.0 < sv < l:
            Tv = m * X0 + 0.5 * rho * X0 * sv
            if Y0 > 0.0:
                hi = max(hi, Tv)
            else:
                lo = min(lo, Tv)
    L0_ = z[_ZL, 0]
    out[_L, r, j] = L0_ + bad
    out[_LD, r, j] = z[_ZL, 1] + bad
    out[_LDD, r, j] = 2.0 * z[_ZL, 2] + bad
    out[_TEN, r, j] = Tdep0 + bad
    out[_TEN_D, r, j] = Tdep1 + bad
    out[_ELONG, r, j] = L0_ - l + bad
    out[_RL, r, j] = l + bad
    out[_RLD, r, j] = z[_ZLU, 1] + bad
    out[_RLDD, r, j] = 2.0 * z[_ZLU, 2] + bad
    I0 = L0_ * L0_ * (z[_ZJ, 0] / state[2])
    out[_TORQUE, r, j] = -1.5 * (omega * omega) * I0 * S0 + bad
    out[_MOMENTUM, r, j] = I0 * (omega + th[1]) + bad
    out[_TFAR, r, j] = Tfar + bad
    out[_TPEAK, r, j] = hi + bad
    out[_TLOW, r, j] = lo + bad
    # the deployer's mass even where the solve failed: it may have run out
    out[_M1, r, j] = m - rho * (l - state[0])
    out[_MC, r, j] = rho * l + bad


@_jit_pass
def _cable_programs(omega, L0, w0, m, rho, EF, w, z, th, state, out, r, n, start):
    """:func:`_cable_sample` at every sample; ``start``: sample 0 is ``t = 0`` (solves ``l0``)."""
    w0r = omega + w0
    sin2, cos2, ex = w[_SIN2], w[_COS2], w[_EXPG]
    for j in range(n):
        for k in range(8):
            th[k] = w[_TH + k, j]
        _cable_sample(omega, L0, w0r, m, rho, EF, th, sin2[j], cos2[j], ex[j], state,
                      1 if start and j == 0 else 0, out[_T, r, j], z, out, r, j)
    o_pitch, o_spin, o_acc = out[_PITCH, r], out[_SPIN, r], out[_SPIN_ACC, r]
    for j in range(n):
        o_pitch[j] = w[_TH, j]
        o_spin[j] = w[_TH + 1, j]
        o_acc[j] = 2.0 * w[_TH + 2, j]


@_jit_pass
def _cable_diagnostics(t, out, r, scal, i):
    """:func:`_diagnostics`, then the tensions along the cable and the deployer's mass."""
    _diagnostics(t, out, r, scal, i)
    v, tv = _refined_max(t, out[_TLOW, r], 1)
    scal[_TMIN, i], scal[_TMIN_T, i] = -v, tv
    scal[_TMAX, i], scal[_TMAX_T, i] = _refined_max(t, out[_TPEAK, r], 0)
    scal[_DEP_TMAX, i], scal[_DEP_TMAX_T, i] = _refined_max(t, out[_TEN, r], 0)
    scal[_FAR_TMAX, i], scal[_FAR_TMAX_T, i] = _refined_max(t, out[_TFAR, r], 0)
    m1 = out[_M1, r]
    low = np.inf
    for j in range(m1.size):
        if m1[j] < low:
            low = m1[j]
    scal[_MIN_M1, i] = low if low < np.inf else np.nan


@_jit_pass
def _design_cable(i, r, params, coeffs, lin, skip, xq, wq, out, scal, w, z, th, state):
    """:func:`_design` on a cable with mass (``params[i, 6] > 0``) or without (today's)."""
    rho = params[i, 6]
    if rho == 0.0 or skip[i]:
        _design(i, r, params, coeffs, lin, skip, xq, wq, out, scal, w)
        return
    omega, L0, w0, ms, EF, TF = (params[i, 0], params[i, 1], params[i, 2], params[i, 3],
                                 params[i, 4], params[i, 5])
    n = lin.size
    t = out[_T, r]
    for j in range(n):
        t[j] = TF * lin[j]
    _segment_gravity(omega, coeffs[i], t, 0.0, xq, wq, w, out[_GRAV, r], n)
    _cable_programs(omega, L0, w0, 2.0 * ms, rho, EF, w, z, th, state, out, r, n, True)
    _cable_diagnostics(t, out, r, scal, i)


@_jit
def _kernel_cable(params, coeffs, lin, skip, xq, wq, out, scal, keep):
    w = np.empty((_SCRATCH_ROWS, lin.size + 1))
    z = np.zeros((_Z_ROWS, MASS_ORDER + 1))
    th = np.empty(8)
    state = np.zeros(6)
    for i in range(params.shape[0]):
        _design_cable(i, i if keep else 0, params, coeffs, lin, skip, xq, wq, out, scal, w,
                      z, th, state)


@_jit
def _at_times_cable(params, c, t, G, out):
    """:func:`_at_times` on a cable with mass: ``l0`` solved again at ``t = 0`` first."""
    n = t.size
    w = np.empty((_SCRATCH_ROWS, n + 1))
    z = np.zeros((_Z_ROWS, MASS_ORDER + 1))
    th = np.empty(8)
    state = np.zeros(6)
    omega, L0, w0, m, EF, rho = params[0], params[1], params[2], 2.0 * params[3], params[4], \
        params[5]
    # t = 0: the masses at push-off
    t0 = np.zeros(1)
    w1 = np.empty((_SCRATCH_ROWS, 2))
    _pitch_taylor(c, t0, w1, 1)
    for k in range(8):
        th[k] = w1[_TH + k, 0]
    x = 2.0 * th[0]
    scratch = np.empty((_MASS_ROWS, 1, 1))
    _cable_sample(omega, L0, omega + w0, m, rho, EF, th, math.sin(x), math.cos(x), 1.0, state,
                  1, 0.0, z, scratch, 0, 0)
    _pitch_taylor(c, t, w, n)
    _sin_cos_2theta(w, n)
    ex = w[_EXPG]
    o_t, o_G = out[_T, 0], out[_GRAV, 0]
    for j in range(n):
        ex[j] = math.exp(-G[j])
        o_t[j] = t[j]
        o_G[j] = G[j]
    _cable_programs(omega, L0, w0, m, rho, EF, w, z, th, state, out, 0, n, False)


#: Rows of :func:`segment_law_cable`: those of :data:`SEGMENT_ROWS` (``tension`` at the
#: deployer's end), then these.
SEGMENT_CABLE_ROWS = {**SEGMENT_ROWS, "mean_tension": "N", "deployer_mass": "kg"}


@_jit
def segment_law_cable(c, s, omega, L0, w0, m, rho, EF, l_push, xq, wq, out):
    """:func:`segment_law` on a cable with mass: the massive law started mid-deployment.

    Fills ``out`` (10, n) with the rows of :data:`SEGMENT_CABLE_ROWS` at the local times
    ``s`` (``s[0] >= 0``, increasing). The segment starts at ``s = 0`` with length
    ``L0`` (m), spin rate ``w0`` (rad/s) and pitch polynomial ``c`` (8,) in ``s``; ``m``
    (kg) is each body's mass at push-off, ``rho`` (kg/m) the cable's density, ``EF`` (N)
    its stiffness and ``l_push`` (m) the unstretched length paid out at push-off. The
    masses are those of the push-off bookkeeping (``m1 = m - rho (l - l_push)``,
    ``M = 2 m + rho l_push``), so the law from ``s = 0`` is the push-off law's
    ``I(t) = I(0) (omega + w0)/(omega + theta') exp(-2 G_g)`` with ``I(0) = L0^2 J(l(0))``
    and ``l(0)`` the law's own (slow) paid-out length at ``L0``, solved with the jets
    (docs/method.md, "A cable with mass"; ``_cable_solve`` mode 2).
    """
    n = s.size
    if n == 0:
        return
    w = np.empty((_SCRATCH_ROWS, n + 1))
    z = np.zeros((_Z_ROWS, MASS_ORDER + 1))
    th = np.empty(8)
    state = np.zeros(6)
    state[0] = l_push
    state[1] = 1.0 / (2.0 * m + rho * l_push)
    state[2] = np.nan
    w0r = omega + w0
    # s = 0 first: J(l(0)) of the start
    for k in range(8):
        th[k] = c[k]
    x = 2.0 * c[0]
    scratch = np.empty((_MASS_ROWS, 1, 1))
    _cable_sample(omega, L0, w0r, m, rho, EF, th, math.sin(x), math.cos(x), 1.0, state,
                  2, 0.0, z, scratch, 0, 0)
    G0 = _gravity_start(c, omega, s, xq, wq)  # the gravity integral from s = 0
    _segment_gravity(omega, c, s, G0, xq, wq, w, w[_GSEG], n)
    sin2, cos2, ex = w[_SIN2], w[_COS2], w[_EXPG]
    for j in range(n):
        for k in range(8):
            th[k] = w[_TH + k, j]
        _massless_jets(omega, L0, w0r, th, sin2[j], cos2[j], ex[j], z)
        tau = 1.0 / (2.0 * abs(omega + th[1]) + 1e-300)
        it = _cable_solve(m, rho, 1.0 / EF, state, 0, tau, s[j], z)
        bad = 0.0 if it > 0 else np.nan
        out[0, j] = z[_ZLU, 0] + bad
        out[1, j] = z[_ZLU, 1] + bad
        out[2, j] = 2.0 * z[_ZLU, 2] + bad
        out[3, j] = 6.0 * z[_ZLU, 3] + bad
        for k in range(3):  # the deployer's tension T = m X + rho l X - rho l^2 Y / 2
            out[4 + k, j] = (m * z[_ZX, k] + rho * z[_ZLX, k] - 0.5 * rho * z[_ZLLY, k]) * (
                1.0 if k < 2 else 2.0) + bad
        out[7, j] = z[_ZL, 0] + bad
        out[8, j] = (z[_ZTB, 0] - 1.0) * EF + bad
        out[9, j] = m - rho * (z[_ZLU, 0] - state[0])


# --- Python entry points ----------------------------------------------------------------
def law_batch(p: LawParameters, samples: int | None = None, *, skip=None,
              programs: bool = True, parallel: bool = False,
              coefficients: np.ndarray | None = None) -> dict:
    """Return programs and scalar diagnostics for a batch of designs.

    Parameters
    ----------
    p : LawParameters
        Parameter arrays of shape ``(P,)``.
    samples : int, optional
        Samples per program, at least 3 (default :func:`default_samples`).
    skip : array_like of bool, shape (P,), optional
        Designs not to compute (singular ones): their programs and diagnostics are NaN,
        their times and coefficients are filled. A singular design not skipped gives
        non-finite numbers, not an error.
    programs : bool
        Return the sampled programs, ``"t"`` and ``"gravity_integral"``. Without them
        only ``"coefficients"`` and the diagnostics come back, and no (P, N) array is
        allocated: the programs of a grid take more memory bandwidth to store than to
        compute.
    parallel : bool
        Spread the designs over Numba's threads. On a shared 2-core machine this gains
        1.2x (diagnostics only) to 1.5x (with programs, where storing them dominates)
        in wall-clock time, for 2.4 s more of compilation on first use. Numba's default
        (workqueue) threading layer aborts the process when such a function is called
        from two Python threads at once, and the executors already spread work over
        processes: :func:`tetherdeploy.design_batch` stays serial.
    coefficients : ndarray, shape (8, P), optional
        The pitch coefficients of :func:`closed_form_coefficients` of ``p``, when the
        caller has them already (a single design checks them before it is computed).

    Returns
    -------
    dict
        ``"t"`` (P, N) times in s on ``T_F * linspace(0, 1, N)``, ``"coefficients"``
        (8, P), the programs of :data:`PROGRAM_UNITS` as (P, N) arrays,
        ``"gravity_integral"`` (P, N), and the scalar diagnostics of :data:`SCALARS` as
        (P,) arrays: ``final_length`` m, ``initial_tension``, ``final_tension``,
        ``min_tension``, ``max_tension`` N (with ``*_time`` s), ``max_elongation`` m,
        ``max_reel_speed`` m/s (with time), ``retrieval_length`` m (with
        ``retrieval_start``, ``retrieval_end`` s), ``overshoot`` m (with time),
        ``reel_work`` J. The (P, N) arrays are views into one block of shape
        ``(len(ARRAYS), P, N)``, the diagnostics views into one of shape
        ``(len(SCALARS), P)``.
    """
    n = int(samples or default_samples(p))
    if n < 3:
        raise ValueError(f"samples = {n} is too few for the law: at least 3")
    P = p.size
    if coefficients is None:
        coefficients = closed_form_coefficients(
            p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega)
    coeffs = np.asarray(coefficients, dtype=float).reshape(8, P)
    params = np.ascontiguousarray(np.stack([
        np.ravel(a) for a in (p.omega, p.initial_length, p.initial_spin_rate, p.reduced_mass,
                              p.axial_stiffness, p.duration)
    ], axis=-1), dtype=float).reshape(P, 6)
    skip = np.zeros(P, bool) if skip is None else np.ascontiguousarray(skip, dtype=bool)
    rho = (np.zeros(P) if p.linear_density is None
           else np.ascontiguousarray(np.ravel(p.linear_density), dtype=float).reshape(P))
    if np.any(rho != 0.0):
        return _law_batch_cable(params, coeffs, n, skip, programs, rho)
    out = np.empty((len(ARRAYS), P if programs else 1, n))
    scal = np.empty((len(SCALARS), P))
    kernel = _kernel_parallel if parallel else _kernel
    kernel(params, np.ascontiguousarray(coeffs.T), np.linspace(0.0, 1.0, n), skip, _GL_X,
           _GL_W, out, scal, bool(programs))
    res: dict = {}
    if programs:
        res.update({k: out[ARRAYS.index(k)] for k in PROGRAM_UNITS})
        res["t"] = out[_T]
    res["coefficients"] = coeffs
    if programs:
        res["gravity_integral"] = out[_GRAV]
    res.update({k: scal[m] for m, k in enumerate(SCALARS)})
    return res


def massless_cable_scalars(res: dict, reduced_mass) -> None:
    """Add the :data:`CABLE_MASS_SCALARS` of massless designs to a :func:`law_batch` answer.

    One tension along the cable, and the deployer keeps its mass ``2 m*``. A batch with
    a massive design returns them already (this fills nothing there).
    """
    if "deployer_tension_max" in res:
        return
    res["deployer_tension_max"] = res["max_tension"].copy()
    res["deployer_tension_max_time"] = res["max_tension_time"].copy()
    res["far_tension_max"] = res["max_tension"].copy()
    res["far_tension_max_time"] = res["max_tension_time"].copy()
    res["min_deployer_mass"] = np.where(np.isnan(res["max_tension"]), np.nan,
                                        2.0 * np.ravel(reduced_mass))


def _law_batch_cable(params, coeffs, n, skip, programs, rho) -> dict:
    """:func:`law_batch` of a batch holding designs on a cable with mass (serial)."""
    P = params.shape[0]
    pc = np.ascontiguousarray(np.column_stack([params, rho]))
    out = np.empty((_MASS_ROWS, P if programs else 1, n))
    scal = np.empty((_MASS_SCALARS, P))
    _kernel_cable(pc, np.ascontiguousarray(coeffs.T), np.linspace(0.0, 1.0, n), skip, _GL_X,
                  _GL_W, out, scal, bool(programs))
    light = (rho == 0.0) & ~skip  # massless designs of the batch: today's law
    if programs and light.any():
        for row in (_TFAR, _TPEAK, _TLOW):
            out[row, light] = out[_TEN, light]
        out[_M1, light] = 2.0 * params[light, 3][:, None]
        out[_MC, light] = 0.0
    res: dict = {}
    if programs:
        res.update({k: out[ARRAYS.index(k)] for k in PROGRAM_UNITS})
        res["t"] = out[_T]
    res["coefficients"] = coeffs
    if programs:
        res["gravity_integral"] = out[_GRAV]
        res["tension_deployer"] = out[_TEN]
        for k, row in zip(("tension_far", "tension_max_along", "tension_min_along",
                           "deployer_mass", "cable_mass"), (_TFAR, _TPEAK, _TLOW, _M1, _MC),
                          strict=True):
            res[k] = out[row]
    res.update({k: scal[m] for m, k in enumerate(SCALARS)})
    res.update({k: scal[len(SCALARS) + m] for m, k in enumerate(CABLE_MASS_SCALARS)})
    if light.any():
        part: dict = {k: scal[m, light] for m, k in enumerate(SCALARS)}
        massless_cable_scalars(part, params[light, 3])
        for k in CABLE_MASS_SCALARS:
            res[k][light] = part[k]
    return res


def _scalar(a) -> float:
    v = np.asarray(a, dtype=float)
    if v.size != 1:
        raise ValueError("law_arrays evaluates one design: give scalar parameters")
    return float(v.reshape(()))


def law_arrays(p: LawParameters, coeffs, t, G_grav) -> dict:
    """Return every program of one design at arbitrary times ``t``.

    Parameters
    ----------
    p : LawParameters
        One design's parameters (scalars, or arrays of one element).
    coeffs : array_like, 8 values
        Pitch polynomial in the time ``t`` (trailing axes of length 1 are allowed).
    t : array_like
        Times, s, any shape and order.
    G_grav : array_like, shape of ``t``
        Gravity part of the length-law integral at ``t`` (:func:`gravity_integral_at`).

    Returns
    -------
    dict of str to ndarray, shape of ``t``
        Keys and units in :data:`PROGRAM_UNITS`.
    """
    t = np.asarray(t, dtype=float)
    G = np.broadcast_to(np.asarray(G_grav, dtype=float), t.shape)
    params = np.array([_scalar(x) for x in (p.omega, p.initial_length, p.initial_spin_rate,
                                            p.reduced_mass, p.axial_stiffness)])
    c = np.ascontiguousarray(np.asarray(coeffs, dtype=float).reshape(8))
    rho = 0.0 if p.linear_density is None else _scalar(p.linear_density)
    if rho != 0.0:
        out = np.empty((_MASS_ROWS, 1, t.size))
        _at_times_cable(np.append(params, rho), c, np.ascontiguousarray(t.ravel()),
                        np.ascontiguousarray(G.ravel()), out)
        res = {k: out[ARRAYS.index(k), 0].reshape(t.shape) for k in PROGRAM_UNITS}
        res["tension_deployer"] = res["tension"]
        for k, row in zip(CABLE_MASS_PROGRAM_UNITS, (_TEN, _TFAR, _TPEAK, _TLOW, _M1, _MC),
                          strict=True):
            res[k] = out[row, 0].reshape(t.shape)
        return res
    out = np.empty((len(ARRAYS), 1, t.size))
    _at_times(params, c, np.ascontiguousarray(t.ravel()), np.ascontiguousarray(G.ravel()), out)
    return {k: out[ARRAYS.index(k), 0].reshape(t.shape) for k in PROGRAM_UNITS}


def gravity_integral_at(t, t_grid: np.ndarray, table: np.ndarray, coeffs: np.ndarray, omega,
                        nodes: int = DEFAULT_NODES) -> np.ndarray:
    """Return ``G_g(t)`` at arbitrary times of one design from its grid table.

    Parameters
    ----------
    t : array_like
        Times in ``[0, T]``, s.
    t_grid, table : ndarray, shape (N,)
        The design's grid and its ``gravity_integral`` program there.
    coeffs : ndarray, shape (8,)
    omega : float
    nodes : int
        Gauss-Legendre nodes of the piece from the grid time below ``t`` to ``t``.
    """
    t = np.asarray(t, dtype=float)
    xq, wq = (_GL_X, _GL_W) if nodes == DEFAULT_NODES else np.polynomial.legendre.leggauss(
        nodes)
    out = np.empty(t.size)
    _gravity_at(np.ascontiguousarray(t.ravel()), np.ascontiguousarray(t_grid, dtype=float),
                np.ascontiguousarray(table, dtype=float),
                np.ascontiguousarray(np.asarray(coeffs, dtype=float).reshape(8)), float(omega),
                xq, wq, out)
    return out.reshape(t.shape)


def segment_programs(coefficients, s, *, omega: float, initial_length: float,
                     initial_spin_rate: float, reduced_mass: float,
                     axial_stiffness: float, nodes: int = DEFAULT_NODES) -> dict:
    """Return the reel and tension programs of a segment at local times ``s`` (from 0).

    Parameters
    ----------
    coefficients : ndarray, shape (8,)
        The segment's pitch polynomial in local time (rad/s^i).
    s : ndarray, shape (n,)
        Local times, s, increasing from ``s[0] >= 0``; the gravity integral starts at 0.
    omega, initial_length, initial_spin_rate, reduced_mass, axial_stiffness : float
        rad/s, m, rad/s, kg, N (the segment's ``L`` and ``theta'`` at ``s = 0``).
    nodes : int
        Gauss-Legendre nodes per interval where the quadrature takes them.

    Returns
    -------
    dict of str to ndarray, shape (n,)
        The rows of :func:`segment_law`, keys and units in :data:`SEGMENT_ROWS`.
    """
    s = np.ascontiguousarray(s, dtype=float)
    xq, wq = (_GL_X, _GL_W) if nodes == DEFAULT_NODES else np.polynomial.legendre.leggauss(
        nodes)
    out = np.empty((8, s.size))
    segment_law(np.ascontiguousarray(coefficients, dtype=float), s, float(omega),
                float(initial_length), float(initial_spin_rate), float(reduced_mass),
                float(axial_stiffness), xq, wq, out)
    return dict(zip(SEGMENT_ROWS, out, strict=True))
