"""The feedforward law in readable NumPy: the independent check of the compiled law.

The package computes the law once, in :mod:`tetherdeploy.core.deployment_law`
(compiled). This module is the same law of ``docs/method.md`` written the plain way,
vectorised over a leading design axis, with the jets (truncated Taylor series) as
arrays: the tests hold the compiled law to it. Nothing in the package imports it.

A *jet* of order K is an array ``f`` of shape ``(K + 1, ...)`` holding the normalised
Taylor coefficients ``f[k] = f^(k)(t) / k!`` at every time of the trailing axes. Sums
and scalar products of jets are plain array operations; products, quotients, powers
and the elementary functions follow the standard recurrences (Griewank & Walther,
*Evaluating Derivatives*, ch. 13).

Length program: from the in-plane pitch equation, ``L'/L = -g`` with
``g = (3 omega^2 sin 2theta + 2 theta'') / (4 (omega + theta'))``, so
``L(t) = L0 exp(-G(t))``, ``G = integral_0^t g``. The ``theta''`` part integrates in
closed form, ``(1/2) ln((omega + theta')/(omega + w0))``; only the gravity part ``G_g``
needs a quadrature, here composite Gauss-Legendre on the sample intervals (the compiled
law uses a Hermite rule between samples where it can).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import simpson

from tetherdeploy.core import extrema
from tetherdeploy.core.deployment_law import LawParameters, default_samples
from tetherdeploy.core.pitch_program import closed_form_coefficients, pitch_jet

#: Highest derivative of L carried by :func:`law_arrays` (T needs L'', T' needs L''').
LENGTH_ORDER = 4

#: Gauss-Legendre nodes per sample interval (exact for degree 15 polynomials).
DEFAULT_NODES = 8


# --- jets ---------------------------------------------------------------------------
def mul(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Return the jet of ``f * g`` (Cauchy product, truncated)."""
    K = min(len(f), len(g))
    return np.stack([sum(f[j] * g[k - j] for j in range(k + 1)) for k in range(K)])


def div(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Return the jet of ``f / g``."""
    K = min(len(f), len(g))
    h: list[np.ndarray] = []
    for k in range(K):
        acc = f[k] - sum(g[j] * h[k - j] for j in range(1, k + 1))
        h.append(acc / g[0])
    return np.stack(h)


def power(f: np.ndarray, a: float) -> np.ndarray:
    """Return the jet of ``f ** a`` for real ``a`` (``f[0]`` must be positive)."""
    h = [f[0] ** a]
    for k in range(1, len(f)):
        acc = sum(((a + 1.0) * j - k) * f[j] * h[k - j] for j in range(1, k + 1))
        h.append(acc / (k * f[0]))
    return np.stack(h)


def exp(f: np.ndarray) -> np.ndarray:
    """Return the jet of ``exp(f)``."""
    h = [np.exp(f[0])]
    for k in range(1, len(f)):
        h.append(sum(j * f[j] * h[k - j] for j in range(1, k + 1)) / k)
    return np.stack(h)


def sin_cos(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the jets of ``sin(f)`` and ``cos(f)``."""
    s = [np.sin(f[0])]
    c = [np.cos(f[0])]
    for k in range(1, len(f)):
        s.append(sum(j * f[j] * c[k - j] for j in range(1, k + 1)) / k)
        c.append(-sum(j * f[j] * s[k - j] for j in range(1, k + 1)) / k)
    return np.stack(s), np.stack(c)


def derivative(f: np.ndarray) -> np.ndarray:
    """Return the jet of ``df/dt`` (one order lower)."""
    k = np.arange(1, len(f)).reshape((-1,) + (1,) * (f.ndim - 1))
    return f[1:] * k


def integral(f: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Return the jet of the antiderivative of ``f`` whose value is ``value``."""
    k = np.arange(1, len(f) + 1).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.concatenate([np.asarray(value)[None] * np.ones_like(f[:1]), f / k])


def derivatives(f: np.ndarray) -> np.ndarray:
    """Return ``f, f', f'', ...`` (unnormalised) from a jet."""
    k = np.array([math.factorial(i) for i in range(len(f))], dtype=float)
    return f * k.reshape((-1,) + (1,) * (f.ndim - 1))


# --- length program -------------------------------------------------------------------
def gravity_integrand(coeffs: np.ndarray, omega, t) -> np.ndarray:
    """Return ``3 omega^2 sin(2 theta) / (4 (omega + theta'))`` at ``t``, 1/s."""
    th = pitch_jet(coeffs, t, 1)
    return 3.0 * np.asarray(omega) ** 2 * np.sin(2.0 * th[0]) / (4.0 * (omega + th[1]))


def gravity_integral_table(coeffs: np.ndarray, omega, t_grid: np.ndarray,
                           nodes: int = DEFAULT_NODES) -> np.ndarray:
    """Return ``G_g`` at every grid time (cumulative Gauss-Legendre), shape of ``t_grid``.

    ``coeffs`` (8, ...) trailing axes broadcast with ``t_grid[..., 0]``; ``t_grid``
    (..., N) increases from 0.
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    a, b = t_grid[..., :-1], t_grid[..., 1:]
    half = 0.5 * (b - a)
    tq = (0.5 * (a + b))[..., None] + half[..., None] * x  # (..., N-1, q)
    cq = coeffs[..., None, None]
    om = np.asarray(omega)[..., None, None]
    fq = gravity_integrand(cq, om, tq)
    pieces = half * np.sum(fq * w, axis=-1)
    zero = np.zeros(pieces.shape[:-1] + (1,))
    return np.concatenate([zero, np.cumsum(pieces, axis=-1)], axis=-1)


def gravity_integral_at(t, t_grid, table, coeffs, omega, nodes: int = DEFAULT_NODES):
    """Return ``G_g(t)`` at arbitrary times of one design from its grid table."""
    t = np.asarray(t, dtype=float)
    i = np.clip(np.searchsorted(t_grid, t, side="right") - 1, 0, len(t_grid) - 2)
    a = t_grid[i]
    x, w = np.polynomial.legendre.leggauss(nodes)
    half = 0.5 * (t - a)
    tq = (0.5 * (a + t))[..., None] + half[..., None] * x
    fq = gravity_integrand(coeffs[(...,) + (None,) * tq.ndim], omega, tq)
    return table[i] + half * np.sum(fq * w, axis=-1)


def length_jet(coeffs, omega, initial_length, initial_spin_rate, t, gravity_integral,
               order: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the jets of ``L`` (order ``order``) and of ``theta`` (order ``order + 1``)."""
    omega = np.asarray(omega, dtype=float)
    th = pitch_jet(coeffs, t, order + 1)
    s2, _ = sin_cos(2.0 * th[:order])
    spin = derivative(th)  # theta' jet, order `order`
    accel = derivative(spin)  # theta'' jet, order `order - 1`
    num = 3.0 * omega**2 * s2 + 2.0 * accel
    den = 4.0 * spin[:order]
    den[0] = den[0] + 4.0 * omega
    g = div(num, den)
    G0 = 0.5 * np.log((omega + spin[0]) / (omega + initial_spin_rate)) + gravity_integral
    G = integral(g, G0)
    return initial_length * exp(-G), th


# --- tension and reel -------------------------------------------------------------------
def tension_jet(L: np.ndarray, theta: np.ndarray, omega, reduced_mass) -> np.ndarray:
    """Return the jet (order ``len(L) - 3``) of the in-plane tension, N.

    ``T = m* {-L'' + L [(omega + theta')^2 + 3 omega^2 cos^2 theta - omega^2]}``
    (paper (20) with ``cos^2 phi``).
    """
    K = len(L) - 1
    o2 = np.asarray(omega, dtype=float) ** 2
    n = K - 1  # entries of the result
    spin = derivative(theta)[:n].copy()
    spin[0] = spin[0] + omega
    _, c2 = sin_cos(2.0 * theta[:n])
    bracket = mul(spin, spin) + 1.5 * o2 * c2
    bracket[0] = bracket[0] + 1.5 * o2 - o2  # 3 cos^2 = 1.5 (1 + cos 2theta)
    accel = derivative(derivative(L))
    return reduced_mass * (-accel + mul(L[:n], bracket))


def reel_jet(L: np.ndarray, T: np.ndarray, axial_stiffness) -> np.ndarray:
    """Return the jet of the unstretched length the reel pays out, ``l = L / (1 + T/EF)``, m."""
    n = len(T)
    den = T / axial_stiffness
    den[0] = den[0] + 1.0
    return div(L[:n], den)


def gravity_torque(L, theta, omega, reduced_mass) -> np.ndarray:
    """Return ``M = -3 omega^2 m* L^2 sin theta cos theta``, N m."""
    return -1.5 * np.asarray(omega) ** 2 * reduced_mass * L**2 * np.sin(2.0 * theta)


def angular_momentum(L, spin_rate, omega, reduced_mass) -> np.ndarray:
    """Return the relative angular momentum ``m* L^2 (omega + theta')``, kg m^2/s."""
    return reduced_mass * L**2 * (omega + spin_rate)


# --- the law ----------------------------------------------------------------------------
def law_arrays(p: LawParameters, coeffs: np.ndarray, t: np.ndarray, G_grav: np.ndarray) -> dict:
    """Return every program at times ``t`` (parameters and coefficients broadcast with ``t``)."""
    L, th = length_jet(coeffs, p.omega, p.initial_length, p.initial_spin_rate, t, G_grav,
                       LENGTH_ORDER)
    T = tension_jet(L, th, p.omega, p.reduced_mass)
    rl = reel_jet(L, T, p.axial_stiffness)
    Ld, Td, thd, rld = derivatives(L), derivatives(T), derivatives(th), derivatives(rl)
    return {
        "pitch": thd[0],
        "spin_rate": thd[1],
        "spin_accel": thd[2],
        "length": Ld[0],
        "length_rate": Ld[1],
        "length_accel": Ld[2],
        "tension": Td[0],
        "tension_rate": Td[1],
        "elongation": Ld[0] - rld[0],
        "reel_length": rld[0],
        "reel_speed": rld[1],
        "reel_accel": rld[2],
        "gravity_torque": gravity_torque(Ld[0], thd[0], p.omega, p.reduced_mass),
        "angular_momentum": angular_momentum(Ld[0], thd[1], p.omega, p.reduced_mass),
    }


def segment_arrays(coeffs, s, *, omega, initial_length, initial_spin_rate, reduced_mass,
                   axial_stiffness, nodes: int = DEFAULT_NODES) -> dict:
    """The rows of the compiled ``segment_law`` at local times ``s`` from 0 (jets to L^(5))."""
    s = np.asarray(s, dtype=float)
    grid = np.concatenate([[0.0], s]) if s[0] > 0 else s
    G = gravity_integral_table(coeffs, omega, grid, nodes)[-s.size:]
    L, th = length_jet(coeffs, omega, initial_length, initial_spin_rate, s, G, 5)
    T = tension_jet(L, th, omega, reduced_mass)
    rl = reel_jet(L, T, axial_stiffness)
    Ld, Td, rld = derivatives(L), derivatives(T), derivatives(rl)
    return {"reel_length": rld[0], "reel_speed": rld[1], "reel_accel": rld[2],
            "reel_jerk": rld[3], "tension": Td[0], "tension_rate": Td[1],
            "tension_accel": Td[2], "length": Ld[0]}


def _col(a) -> np.ndarray:
    return np.asarray(a, dtype=float).reshape(-1, 1)


def law_batch(p: LawParameters, samples: int | None = None) -> dict:
    """Return programs and scalar diagnostics of a batch of designs: the keys of the compiled
    :func:`tetherdeploy.core.deployment_law.law_batch`, with the same shapes and units."""
    n = samples or default_samples(p)
    t = _col(p.duration) * np.linspace(0.0, 1.0, n)
    coeffs = closed_form_coefficients(
        p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega
    )
    cb = coeffs[..., None]
    G = gravity_integral_table(coeffs, p.omega, t)
    cols = LawParameters(*(_col(getattr(p, f)) for f in LawParameters.__dataclass_fields__))
    out = law_arrays(cols, cb, t, G)
    out["t"] = t
    out["coefficients"] = coeffs
    out["gravity_integral"] = G
    out.update(diagnostics(t, out))
    return out


def diagnostics(t: np.ndarray, prog: dict) -> dict:
    """Return the scalar diagnostics of sampled programs (see :func:`law_batch`)."""
    L, T = prog["length"], prog["tension"]
    d: dict[str, np.ndarray] = {}
    d["final_length"] = L[..., -1]
    d["initial_tension"] = T[..., 0]
    d["final_tension"] = T[..., -1]
    d["min_tension"], d["min_tension_time"] = extrema.refined_min(t, T)
    d["max_tension"], d["max_tension_time"] = extrema.refined_max(t, T)
    d["max_elongation"], d["max_elongation_time"] = extrema.refined_max(t, prog["elongation"])
    speed = np.abs(prog["reel_speed"])
    d["max_reel_speed"], d["max_reel_speed_time"] = extrema.refined_max(t, speed)
    d["retrieval_length"], d["retrieval_start"], d["retrieval_end"] = extrema.retrieval_length(
        t, L, prog["length_rate"]
    )
    Lmax, Lmax_t = extrema.hermite_max(t, L, prog["length_rate"])
    d["overshoot"] = np.maximum(Lmax - L[..., -1], 0.0)
    d["overshoot_time"] = Lmax_t
    power = T * prog["length_rate"]
    dt = t[..., 1] - t[..., 0]
    d["reel_work"] = simpson(power, dx=1.0, axis=-1) * dt
    top, top_t = extrema.refined_max(t, prog["reel_length"])
    d["payout"] = top - prog["reel_length"][..., 0]
    d["payout_time"] = top_t
    return d
