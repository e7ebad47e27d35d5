"""Laws whose output is the tension: a passive brake and a tension controller.

The length is not prescribed: the cable pays out under its tension against the reel.
With the in-plane equations of two bodies joined by an inextensible cable
(docs/method.md, the rigid model with ``phi = 0`` and the length as a state)::

    theta'' = -2 (omega + theta') L' / L - 3 omega^2 sin theta cos theta
    L''     = L [(omega + theta')^2 + omega^2 (3 cos^2 theta - 1)] - T / m*

the law gives ``T`` (N) from the state (:class:`TensionLaw`)::

    T = T0 + k1 (L - L_F) + k2 L' [+ m* L ((omega + theta')^2 + omega^2 (3 cos^2 theta - 1))]

- ``friction`` (the passive deployer): ``T = T_c + c L'``, Coulomb ``T_c`` and viscous
  ``c``, found by least squares so that the cable stops (``L' = 0``) at ``L_F`` at
  ``T_F`` (:func:`brake_law`);
- ``tension`` (Rupp's type): ``T = k1 (L - L_F) + k2 L'`` plus the feed-forward of the
  centrifugal and gravity-gradient force of the measured state (the bracket), which makes
  the length error ``x = L - L_F`` obey ``x'' + 2 w_n x' + w_n^2 x = 0`` exactly, with
  ``k1 = m* w_n^2`` and ``k2 = 2 m* w_n`` (critically damped). Its closed form
  ``x(t) = (x0 + (v0 + w_n x0) t) exp(-w_n t)`` gives the gain rule
  (:func:`tension_gains`): ``w_n`` is the smallest for which
  ``(|x0| + |v0 + w_n x0| T_F) exp(-w_n T_F)`` is ``tolerance / SETTLE_MARGIN``.

Plain numbers in, plain numbers out (SI units); the integration is
:func:`scipy.integrate.solve_ivp` (DOP853).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, least_squares

__all__ = ["MAX_STIFFNESS", "SETTLE_MARGIN", "TENSION_KINDS", "BrakeFit", "PlanarStart",
           "TensionLaw", "brake_law", "fly_planar", "tension_gains"]

#: The kinds whose output is the tension.
TENSION_KINDS = ("friction", "tension")

#: The tension law's gains put the closed-form bound of the length error at ``T_F`` at
#: the length tolerance divided by this (the pitch coupling and the integration then
#: stay far inside it).
SETTLE_MARGIN = 10.0

#: Largest ``rate * T_F`` (the law's fastest rate, 1/s, times the deployment, s) the
#: explicit integrator is given: beyond it the steps (about one per ``1 / rate``) exceed
#: what a run may take, so the law is refused as too stiff.
MAX_STIFFNESS = 1e6


@dataclass(frozen=True)
class PlanarStart:
    """The deployment a tension law is designed for (SI units).

    Attributes
    ----------
    omega : float
        Orbital rate, rad/s.
    reduced_mass : float
        ``m*``, kg.
    initial_length, initial_length_rate : float
        ``L0`` m and ``L'(0)`` m/s.
    initial_spin_rate : float
        ``theta'(0)`` relative to the orbital frame, rad/s (``theta(0) = 0``).
    final_length : float
        ``L_F``, m.
    duration : float
        ``T_F``, s.
    """

    omega: float
    reduced_mass: float
    initial_length: float
    initial_length_rate: float
    initial_spin_rate: float
    final_length: float
    duration: float


@dataclass(frozen=True)
class TensionLaw:
    """``T = offset + stiffness (L - final_length) + damping L'`` (+ the feed-forward).

    Attributes
    ----------
    kind : str
        One of :data:`TENSION_KINDS`.
    offset : float
        ``T0``, N (the brake's Coulomb ``T_c``; 0 for the tension law).
    stiffness : float
        ``k1``, N/m (0 for the brake).
    damping : float
        ``k2`` (or the brake's ``c``), N s/m.
    final_length : float
        ``L_F``, m.
    feed_forward : bool
        Whether ``m* L [(omega + theta')^2 + omega^2 (3 cos^2 theta - 1)]`` is added.
    natural_frequency : float
        ``w_n``, rad/s, of the tension law (NaN for the brake).
    """

    kind: str
    offset: float
    stiffness: float
    damping: float
    final_length: float
    feed_forward: bool
    natural_frequency: float = math.nan

    def tension(self, theta, spin_rate, length, length_rate, omega: float,
                reduced_mass: float):
        """Return the law's tension, N, at the state(s) (rad, rad/s, m, m/s)."""
        T = self.offset + self.stiffness * (length - self.final_length) \
            + self.damping * length_rate
        if self.feed_forward:
            T = T + reduced_mass * length * _centrifugal(theta, spin_rate, omega)
        return T

    def fastest_rate(self, reduced_mass: float) -> float:
        """Return the law's fastest rate, 1/s: ``k2 / m*`` and ``sqrt(|k1| / m*)``."""
        return max(abs(self.damping) / reduced_mass,
                   math.sqrt(abs(self.stiffness) / reduced_mass))


def _centrifugal(theta, spin_rate, omega):
    """``(omega + theta')^2 + omega^2 (3 cos^2 theta - 1)``, 1/s^2."""
    return (omega + spin_rate) ** 2 + omega**2 * (3.0 * np.cos(theta) ** 2 - 1.0)


def fly_planar(start: PlanarStart, law: TensionLaw, t_eval, *, rtol: float = 1e-10,
               atol: float = 1e-10) -> np.ndarray:
    """Integrate the in-plane equations under ``law`` over ``[0, T_F]``.

    Returns
    -------
    ndarray, shape (4, len(t_eval))
        ``theta`` rad, ``theta'`` rad/s, ``L`` m, ``L'`` m/s at ``t_eval`` (s).

    Raises
    ------
    ValueError
        When the law is too stiff for the explicit integrator (:data:`MAX_STIFFNESS`)
        or the integration fails (the reason in the message).
    """
    ms, om = start.reduced_mass, start.omega
    TF = start.duration
    rate = law.fastest_rate(ms)
    if not rate * TF <= MAX_STIFFNESS:
        raise ValueError(f"its rate {rate:.4g} 1/s over T_F = {TF:g} s is too stiff for "
                         f"the explicit integrator (rate * T_F above {MAX_STIFFNESS:.0e})")

    def rhs(t, y):
        th, thd, L, Ld = y
        T = law.tension(th, thd, L, Ld, om, ms)
        return (thd, -2.0 * (om + thd) * Ld / L - 1.5 * om * om * math.sin(2.0 * th),
                Ld, L * _centrifugal(th, thd, om) - T / ms)

    t_eval = np.asarray(t_eval, dtype=float)
    with np.errstate(all="ignore"):
        sol = solve_ivp(rhs, (0.0, TF), [0.0, start.initial_spin_rate,
                                         start.initial_length, start.initial_length_rate],
                        method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
    if sol.status != 0 or sol.y.shape[1] != t_eval.size or not np.all(np.isfinite(sol.y)):
        raise ValueError(f"its in-plane motion cannot be integrated ({sol.message})")
    return sol.y


def tension_gains(start: PlanarStart, tolerance: float) -> TensionLaw:
    """Return the critically damped tension law that ends within ``tolerance`` of L_F.

    ``w_n`` is the root of ``(|x0| + |v0 + w_n x0| T_F) exp(-w_n T_F) = tolerance /
    SETTLE_MARGIN`` (``x0 = L0 - L_F``, ``v0 = L'(0)``), the bound of the closed-form
    length error at ``T_F``; ``k1 = m* w_n^2``, ``k2 = 2 m* w_n``, with the feed-forward.

    Parameters
    ----------
    start : PlanarStart
    tolerance : float
        Length tolerance at ``T_F``, m.
    """
    x0 = start.initial_length - start.final_length
    v0 = start.initial_length_rate
    TF = start.duration
    target = math.log(tolerance / SETTLE_MARGIN)

    def gap(u):  # log of the bound minus log of the target, u = w_n T_F
        bound = abs(x0) + abs(v0 * TF + u * x0)
        return math.log(max(bound, 1e-300)) - u - target

    if gap(1.0) <= 0.0:
        u = 1.0  # already within the tolerance at w_n T_F = 1
    else:
        u = brentq(gap, 1.0, 2000.0, xtol=1e-12)
    wn = u / TF
    ms = start.reduced_mass
    return TensionLaw(kind="tension", offset=0.0, stiffness=ms * wn * wn,
                      damping=2.0 * ms * wn, final_length=start.final_length,
                      feed_forward=True, natural_frequency=wn)


@dataclass(frozen=True)
class BrakeFit:
    """The brake of :func:`brake_law` and how well it stops the cable.

    Attributes
    ----------
    law : TensionLaw
    length_miss : float
        ``L(T_F) - L_F``, m.
    rate_miss : float
        ``L'(T_F)``, m/s.
    """

    law: TensionLaw
    length_miss: float
    rate_miss: float


@functools.lru_cache(maxsize=32)
def brake_law(start: PlanarStart, tolerance: float) -> BrakeFit:
    """Fit the brake ``T = T_c + c L'`` that stops the cable at ``L_F`` at ``T_F``.

    Cached (plain numbers in, a frozen result out): a fit costs some 10 s on the
    baseline and a comparison, its report and a Monte Carlo study of one scenario ask
    for the same one.

    Least squares on ``(T_c, c)`` of the two misses ``(L(T_F) - L_F) / |L_F - L0|`` and
    ``L'(T_F) T_F / |L_F - L0|``, from a few starts scaled by the centrifugal force at
    ``L_F`` of the angular momentum at push-off, until one ends within ``tolerance`` m
    of ``L_F`` and with ``|L'(T_F)| T_F`` within ``tolerance``; else the best fit is
    returned (the caller judges its misses).
    """
    ms, om, TF = start.reduced_mass, start.omega, start.duration
    L0, LF = start.initial_length, start.final_length
    span = abs(LF - L0)
    spin_F = (om + start.initial_spin_rate) * (L0 / LF) ** 2  # inertial, K conserved
    force = ms * LF * (spin_F**2 + 2.0 * om**2)
    t_end = np.array([TF])

    def law(q) -> TensionLaw:
        return TensionLaw(kind="friction", offset=q[0] * force,
                          damping=q[1] * force * TF / span, stiffness=0.0,
                          final_length=LF, feed_forward=False)

    def misses(q):
        try:
            y = fly_planar(start, law(q), t_end)[:, -1]
        except ValueError:
            return [1e3, 1e3]
        return [(y[2] - LF) / span, y[3] * TF / span]

    best = None
    for q0 in ((1.0, 1.0), (1.0, 0.3), (0.3, 3.0), (3.0, 0.3)):
        fit = least_squares(misses, q0, bounds=([0.0, 0.0], [np.inf, np.inf]),
                            xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=200)
        if best is None or fit.cost < best.cost:
            best = fit
        r = best.fun  # stop at the first start that stops the cable within tolerance
        if abs(r[0]) * span <= tolerance and abs(r[1]) * span <= tolerance:
            break
    r = best.fun
    return BrakeFit(law=law(best.x), length_miss=float(r[0] * span),
                    rate_miss=float(r[1] * span / TF))
