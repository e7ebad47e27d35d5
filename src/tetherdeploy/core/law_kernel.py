"""The feedforward law of a batch of designs, compiled: programs and diagnostics in one pass.

The same law, programs and diagnostics as
:func:`tetherdeploy.core.deployment_law.law_batch` (SPEC.md, "The feedforward law"),
computed design by design in compiled scalar code: no array temporaries, and every
sample of a design stays in the CPU cache from the pitch polynomial to the reel work.
The NumPy route stays the readable reference; ``tests/test_law_kernel.py`` holds this
one to it. :func:`tetherdeploy.design_batch` uses this one.

Each design is a few loops over its samples. The long ones have no calls and no
loop-carried dependencies, so the compiler vectorises them across samples:

1. The Taylor coefficients ``theta_k = theta^(k)/k!``, ``k = 0..7``, of the pitch
   polynomial at every sample. The Horner steps are those of
   :func:`~tetherdeploy.core.pitch_program.pitch_jet`, so ``pitch``, ``spin_rate`` and
   ``spin_accel`` are bit for bit the NumPy route's.
2. ``sin 2theta`` and ``cos 2theta`` at the samples. The C library gives them every
   :data:`ANCHOR` samples. In between, the previous sample's pair is rotated by the
   step ``2 (theta_{j+1} - theta_j)``, which is exact in floating point (the two values
   are close); its sine and cosine come from Taylor series valid to :data:`XMAX`. A
   larger step goes back to the library.
3. The gravity part ``G_g = integral 3 omega^2 sin 2theta / (4 (omega + theta'))``, by
   the two-point Hermite (Obreshkov) rule on every sample interval. The rule takes the
   Taylor coefficients of the integrand at both ends, which the jet recurrences give,
   so nothing is evaluated between samples. It uses order 5 (exact to degree 11) where
   every phase step is within :data:`XMAX`, else order 7 (degree 15, like the NumPy
   route's 8-node Gauss-Legendre). Over random valid designs at the default sampling,
   both orders agree with Gauss-Legendre to the rounding of the cumulative sum
   (about 1e-17 absolute); order 5 degrades above 1.6 rad per step, order 7 above about
   3 rad.
4. The jets of ``L`` (order 4), ``T`` (order 2) and ``l`` (order 2), by the recurrences
   of :mod:`tetherdeploy.core.jets` written out for these orders. The closed-form part
   of the integral enters without its logarithm:
   ``L = L0 sqrt((omega + w0)/(omega + theta')) exp(-G_g)``. ``exp(-G_g)`` comes from the
   library every :data:`ANCHOR` samples; in between it is multiplied by the short
   series of each step's exponential.
5. The diagnostics of :func:`~tetherdeploy.core.deployment_law.diagnostics`, defined as
   in :mod:`tetherdeploy.core.extrema` (parabolic refinement, Hermite turning points),
   with scipy's composite Simpson rule (and its end correction for even ``N``) for the
   reel work.

The rounding differs from the NumPy route: a few sums run in another order,
reciprocals replace divisions, and the rotations and the series add a few roundings.
So the programs agree to a few 1e-15 of their scale, not bit for bit. Every design is
computed alone, so a batch gives the same bits however it is split.

Numba compiles the kernel once per machine, on first use, and caches it next to this
file (``cache=True``). Numba does not track edits to jitted functions in other modules;
this file calls none.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.deployment_law import PROGRAM_UNITS, LawParameters, default_samples
from tetherdeploy.core.pitch_program import closed_form_coefficients

__all__ = ["ARRAYS", "SCALARS", "law_batch"]

#: Sampled arrays of one design, in the order of the kernel's output block.
ARRAYS = ("t", *PROGRAM_UNITS, "gravity_integral")

#: Scalar diagnostics, in the order of :func:`tetherdeploy.core.deployment_law.diagnostics`.
SCALARS = (
    "final_length", "initial_tension", "final_tension",
    "min_tension", "min_tension_time", "max_tension", "max_tension_time",
    "max_elongation", "max_elongation_time", "max_reel_speed", "max_reel_speed_time",
    "retrieval_length", "retrieval_start", "retrieval_end",
    "overshoot", "overshoot_time", "reel_work",
)

# Rows of the output block (compile-time constants in the kernel).
(_T, _PITCH, _SPIN, _SPIN_ACC, _L, _LD, _LDD, _TEN, _TEN_D, _ELONG, _RL, _RLD, _RLDD,
 _TORQUE, _MOMENTUM, _GRAV) = range(16)
assert ARRAYS == ("t", "pitch", "spin_rate", "spin_accel", "length", "length_rate",
                  "length_accel", "tension", "tension_rate", "elongation", "reel_length",
                  "reel_speed", "reel_accel", "gravity_torque", "angular_momentum",
                  "gravity_integral")

(_FINAL_L, _T0, _TF, _TMIN, _TMIN_T, _TMAX, _TMAX_T, _EMAX, _EMAX_T, _VMAX, _VMAX_T,
 _RETR, _RETR_0, _RETR_1, _OVER, _OVER_T, _WORK) = range(17)

#: Samples between two library evaluations of ``sin 2theta``, ``cos 2theta`` and
#: ``exp(-G_g)``; each step between them adds about one rounding.
ANCHOR = 32

#: Largest phase step (rad) whose sine and cosine come from the Taylor series below
#: (the first omitted terms are below 2e-18 there); also the largest for which the
#: order-5 Hermite rule is used.
XMAX = 1.6

#: Largest phase step (rad) for the order-7 Hermite rule; beyond it (grids far coarser
#: than the default) the gravity integral takes 8-node Gauss-Legendre, as the NumPy route.
PHASE_HERMITE = 3.2

_GL_X, _GL_W = (tuple(float(v) for v in a) for a in np.polynomial.legendre.leggauss(8))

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

# Scratch rows of one design.
_TH = 0  # theta_0..theta_7 in rows 0..7
_STEP, _STEP_S, _STEP_C, _SIN2, _COS2, _H, _HPLUS, _HMINUS, _EXPG = range(8, 17)
_SCRATCH_ROWS = 17

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
# Small helpers are inlined in Numba's IR (a call left in a loop stops vectorisation);
# the passes, called once per design, are compiled once each (inlining them all would
# triple the first compile, to about 26 s).
_jit_inline = numba.njit(cache=True, inline="always", error_model="numpy")
_jit_pass = numba.njit(cache=True, error_model="numpy")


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
        # jets of sin 2theta and cos 2theta to order 7 (jets.sin_cos with f = 2 theta)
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
        # jet of the integrand without 3 omega^2 / 4: Q = S / W (jets.div), with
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


@_jit_pass
def _gauss_legendre(omega, c, t, w, n):
    """:func:`_hermite_halves_7` by 8-node Gauss-Legendre, as the NumPy route, for coarse grids.

    Far beyond :data:`PHASE_HERMITE` rad per step the Taylor polynomials of the Hermite
    rule no longer follow the oscillating integrand (and grow without bound); sampling
    it, as Gauss-Legendre does, stays bounded. Row ``_HPLUS`` takes each interval's
    integral, row ``_HMINUS`` zeros.
    """
    hp, hm = w[_HPLUS], w[_HMINUS]
    c0, c1, c2, c3, c4, c5, c6, c7 = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    for j in range(n):
        hm[j] = 0.0
        hp[j] = 0.0
    for j in range(n - 1):
        half = 0.5 * (t[j + 1] - t[j])
        mid = 0.5 * (t[j] + t[j + 1])
        acc = 0.0
        for q in range(8):
            x = mid + half * _GL_X[q]
            th = ((((((c7 * x + c6) * x + c5) * x + c4) * x + c3) * x + c2) * x + c1) * x + c0
            sp = (((((7.0 * c7 * x + 6.0 * c6) * x + 5.0 * c5) * x + 4.0 * c4) * x + 3.0 * c3)
                  * x + 2.0 * c2) * x + c1
            acc += math.sin(2.0 * th) / (omega + sp) * _GL_W[q]
        hp[j] = half * acc


@_jit_inline
def _exp_small(x):
    return 1.0 + x * (1.0 + x * (0.5 + x * (_E3 + x * (_E4 + x * (_E5 + x * _E6)))))


@_jit_pass
def _gravity_integral(omega, w, g_out, n):
    """``g_out``: the cumulative gravity integral ``G_g``; row ``_EXPG``: ``exp(-G_g)``.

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
    G = 0.0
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
def _programs(omega, L0, w0, ms, EF, w, out, r, n):
    """Every program of design in row ``r`` from the pitch jets, the sines and ``exp(-G_g)``.

    Three loops, each writing few arrays: with more, the compiler no longer proves the
    stores independent and gives up vectorising.
    """
    th0, th1, th2, th3, th4, th5 = (w[_TH], w[_TH + 1], w[_TH + 2], w[_TH + 3], w[_TH + 4],
                                    w[_TH + 5])
    sin2, cos2, ex = w[_SIN2], w[_COS2], w[_EXPG]
    L2s, L3s, L4s = w[_STEP], w[_STEP_S], w[_STEP_C]  # free again: L^(k)/k!, k = 2..4
    o_L, o_Ld, o_Ldd = out[_L, r], out[_LD, r], out[_LDD, r]
    o2 = omega * omega
    k3 = 3.0 * o2
    w0r = omega + w0
    for j in range(n):
        t1, t2, t3, t4, t5 = th1[j], th2[j], th3[j], th4[j], th5[j]
        # theta' and theta'' jets (jets.derivative)
        sp1, sp2, sp3, sp4 = 2.0 * t2, 3.0 * t3, 4.0 * t4, 5.0 * t5
        ac1, ac2, ac3 = 2.0 * sp2, 3.0 * sp3, 4.0 * sp4
        # sin 2theta jet to order 3 (jets.sin_cos with f = 2 theta; k f_k)
        f1, f2, f3 = 2.0 * t1, 2.0 * (2.0 * t2), 3.0 * (2.0 * t3)
        S0, C0 = sin2[j], cos2[j]
        S1 = f1 * C0
        C1 = -(f1 * S0)
        S2 = (f1 * C1 + f2 * C0) / 2.0
        C2 = -(f1 * S1 + f2 * S0) / 2.0
        S3 = (f1 * C2 + f2 * C1 + f3 * C0) / 3.0
        # g = (3 omega^2 sin 2theta + 2 theta'') / (4 (omega + theta')) (jets.div)
        inv = 1.0 / (4.0 * t1 + 4.0 * omega)
        d1, d2, d3 = 4.0 * sp1, 4.0 * sp2, 4.0 * sp3
        g0 = (k3 * S0 + 2.0 * sp1) * inv
        g1 = (k3 * S1 + 2.0 * ac1 - d1 * g0) * inv
        g2 = (k3 * S2 + 2.0 * ac2 - (d1 * g1 + d2 * g0)) * inv
        g3 = (k3 * S3 + 2.0 * ac3 - (d1 * g2 + d2 * g1 + d3 * g0)) * inv
        # L = L0 exp(-G) with G' = g (jets.exp), G = ln sqrt((omega + theta')/(omega + w0)) + G_g
        E0 = L0 * math.sqrt(w0r / (omega + t1)) * ex[j]
        E1 = -(g0 * E0)
        E2 = -(g0 * E1 + g1 * E0) / 2.0
        E3 = -(g0 * E2 + g1 * E1 + g2 * E0) / 3.0
        E4 = -(g0 * E3 + g1 * E2 + g2 * E1 + g3 * E0) / 4.0
        o_L[j] = E0
        o_Ld[j] = E1
        o_Ldd[j] = 2.0 * E2
        L2s[j] = E2
        L3s[j] = E3
        L4s[j] = E4
    _tension_reel(omega, ms, EF, w, out, r, n)
    o_pitch, o_spin, o_acc = out[_PITCH, r], out[_SPIN, r], out[_SPIN_ACC, r]
    o_M, o_K = out[_TORQUE, r], out[_MOMENTUM, r]
    kM = -1.5 * o2 * ms
    for j in range(n):
        o_pitch[j] = th0[j]
        o_spin[j] = th1[j]
        o_acc[j] = 2.0 * th2[j]
        L2 = o_L[j] * o_L[j]
        o_M[j] = kM * L2 * sin2[j]
        o_K[j] = ms * L2 * (omega + th1[j])


@_jit_pass
def _tension_reel(omega, ms, EF, w, out, r, n):
    """Tension (``tension.tension_jet``) and reel command (``tension.reel_jet``) jets."""
    th1, th2, th3 = w[_TH + 1], w[_TH + 2], w[_TH + 3]
    sin2, cos2 = w[_SIN2], w[_COS2]
    L2s, L3s, L4s = w[_STEP], w[_STEP_S], w[_STEP_C]
    o_L, o_Ld = out[_L, r], out[_LD, r]
    o_T, o_Td, o_el = out[_TEN, r], out[_TEN_D, r], out[_ELONG, r]
    o_l, o_ld, o_ldd = out[_RL, r], out[_RLD, r], out[_RLDD, r]
    o2 = omega * omega
    k15 = 1.5 * o2
    inv_EF = 1.0 / EF
    for j in range(n):
        t1, t2, t3 = th1[j], th2[j], th3[j]
        E0, E1, E2, E3, E4 = o_L[j], o_Ld[j], L2s[j], L3s[j], L4s[j]
        f1, f2 = 2.0 * t1, 2.0 * (2.0 * t2)
        S0, C0 = sin2[j], cos2[j]
        S1 = f1 * C0
        C1 = -(f1 * S0)
        C2 = -(f1 * S1 + f2 * S0) / 2.0
        # m* (-L'' + L [(omega + theta')^2 + 3 omega^2 cos^2 theta - omega^2])
        W0, W1, W2 = t1 + omega, 2.0 * t2, 3.0 * t3
        B0 = W0 * W0 + k15 * C0 + k15 - o2
        B1 = (W0 * W1 + W1 * W0) + k15 * C1
        B2 = (W0 * W2 + W1 * W1 + W2 * W0) + k15 * C2
        T0 = ms * (-(2.0 * E2) + E0 * B0)
        T1 = ms * (-(6.0 * E3) + (E0 * B1 + E1 * B0))
        T2 = ms * (-(12.0 * E4) + (E0 * B2 + E1 * B1 + E2 * B0))
        # l = L / (1 + T/EF)
        q1, q2 = T1 * inv_EF, T2 * inv_EF
        r = 1.0 / (T0 * inv_EF + 1.0)
        l0 = E0 * r
        l1 = (E1 - q1 * l0) * r
        l2 = (E2 - (q1 * l1 + q2 * l0)) * r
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
    """Scalar diagnostics of design ``i`` (``deployment_law.diagnostics``).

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


@_jit_pass
def _design(i, r, params, coeffs, lin, skip, out, scal, w):
    """Fill ``scal[:, i]`` and ``out[:, r]`` (``r = i``, or 0 when ``out`` is scratch).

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
    _pitch_taylor(coeffs[i], t, w, n)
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
        _gauss_legendre(omega, coeffs[i], t, w, n)
    _gravity_integral(omega, w, out[_GRAV, r], n)
    _programs(omega, L0, w0, ms, EF, w, out, r, n)
    _diagnostics(t, out, r, scal, i)


@_jit
def _kernel(params, coeffs, lin, skip, out, scal, keep):
    w = np.empty((_SCRATCH_ROWS, lin.size + 1))
    for i in range(params.shape[0]):
        _design(i, i if keep else 0, params, coeffs, lin, skip, out, scal, w)


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _kernel_parallel(params, coeffs, lin, skip, out, scal, keep):
    for k in numba.prange(params.shape[0]):
        i = np.int64(k)  # the parfor index is unsigned: keep r an int64
        w = np.empty((_SCRATCH_ROWS, lin.size + 1))
        _design(i, i if keep else np.int64(0), params, coeffs, lin, skip, out, scal, w)


def law_batch(p: LawParameters, samples: int | None = None, *, skip=None,
              programs: bool = True, parallel: bool = False) -> dict:
    """Return programs and scalar diagnostics for a batch of designs, compiled.

    The drop-in equivalent of :func:`tetherdeploy.core.deployment_law.law_batch`: the
    same keys, shapes, dtypes and units.

    Parameters
    ----------
    p : LawParameters
        Parameter arrays of shape ``(P,)``.
    samples : int, optional
        Samples per program, at least 3 (default :func:`default_samples`).
    skip : array_like of bool, shape (P,), optional
        Designs not to compute (singular ones): their programs and diagnostics are NaN,
        their times and coefficients are filled.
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

    Returns
    -------
    dict
        As :func:`tetherdeploy.core.deployment_law.law_batch`. The (P, N) arrays are
        views into one block of shape ``(len(ARRAYS), P, N)``, the diagnostics views
        into one of shape ``(len(SCALARS), P)``.
    """
    n = int(samples or default_samples(p))
    if n < 3:
        raise ValueError(f"samples = {n} is too few for the compiled law: at least 3")
    P = p.size
    coeffs = closed_form_coefficients(
        p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega
    )
    params = np.ascontiguousarray(np.stack([
        p.omega, p.initial_length, p.initial_spin_rate, p.reduced_mass, p.axial_stiffness,
        p.duration,
    ], axis=-1), dtype=float).reshape(P, 6)
    skip = np.zeros(P, bool) if skip is None else np.ascontiguousarray(skip, dtype=bool)
    out = np.empty((len(ARRAYS), P if programs else 1, n))
    scal = np.empty((len(SCALARS), P))
    kernel = _kernel_parallel if parallel else _kernel
    kernel(params, np.ascontiguousarray(coeffs.T), np.linspace(0.0, 1.0, n), skip, out, scal,
           bool(programs))
    res: dict = {}
    if programs:
        res.update({k: out[ARRAYS.index(k)] for k in PROGRAM_UNITS})
        res["t"] = out[_T]
    res["coefficients"] = coeffs
    if programs:
        res["gravity_integral"] = out[_GRAV]
    res.update({k: scal[m] for m, k in enumerate(SCALARS)})
    return res
