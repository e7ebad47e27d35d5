"""Uncertainty model: distributions of the push-off and hardware errors, and sampling.

Every sample's values depend only on ``(seed, sample index)`` for plain random
sampling (one ``SeedSequence.spawn`` child per sample), and only on ``(seed, n)`` for
the Latin hypercube and Sobol designs, which are drawn whole before any work is
dispatched. So results never depend on the number of workers or on batching.
"""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.stats import qmc

from tetherdeploy.errors import ScenarioError

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
#: How far in sigmas a normal draw can reach (the uniforms are clipped to [1e-12, 1 - 1e-12]:
#: ``norm.ppf(1e-12) = -7.03``), with a margin.
_NORMAL_REACH = 8.0
_FORM = re.compile(rf"^\s*(normal|uniform)\s*\(\s*({_NUMBER})\s*(?:,\s*({_NUMBER})\s*)?\)\s*$")


@dataclass(frozen=True)
class Distribution:
    """A one-dimensional distribution: ``kind`` in {"fixed", "normal", "uniform"}.

    ``a``, ``b`` are (value, unused), (mean, sigma) or (low, high), in the key's unit.
    """

    kind: str
    a: float
    b: float = 0.0

    @property
    def random(self) -> bool:
        """True unless the distribution is a fixed value."""
        return self.kind != "fixed" and not (self.kind == "normal" and self.b == 0)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Map uniform draws in (0, 1) to this distribution."""
        if self.kind == "fixed":
            return np.full(np.shape(u), self.a)
        if self.kind == "normal":
            return self.a + self.b * stats.norm.ppf(u)
        return self.a + (self.b - self.a) * np.asarray(u)

    @property
    def std(self) -> float:
        """Standard deviation, in the key's unit."""
        if self.kind == "normal":
            return self.b
        if self.kind == "uniform":
            return (self.b - self.a) / np.sqrt(12.0)
        return 0.0


def parse_distribution(key: str, text) -> Distribution:
    """Parse ``"normal(sigma)"``, ``"normal(mean, sigma)"``, ``"uniform(lo, hi)"`` or a number."""
    raw = str(text).strip()
    allowed = ('expected a number, "normal(sigma)", "normal(mean, sigma)" or'
               ' "uniform(low, high)"')
    try:
        value = float(raw)
    except ValueError:
        pass
    else:
        if not np.isfinite(value):
            raise ScenarioError(f"{key} = {text!r} is not allowed: {allowed}")
        return Distribution("fixed", value)
    m = _FORM.match(raw)
    if not m:
        raise ScenarioError(f"{key} = {text!r} is not allowed: {allowed}")
    kind, a, b = m.group(1), float(m.group(2)), m.group(3)
    if not all(np.isfinite(float(x)) for x in (a, b or 0.0)):  # "1e999" reads as inf
        raise ScenarioError(f"{key} = {text!r} is not allowed: its parameters must be finite "
                            f"numbers (of magnitude below 1.8e308)")
    if kind == "normal":
        mean, sigma = (0.0, a) if b is None else (a, float(b))
        if sigma < 0:
            raise ScenarioError(f"{key} = {text!r} is not allowed: sigma must be >= 0")
        # Draws reach mean +- 7.03 sigma (uniforms clipped to 1e-12): keep them finite.
        if not np.isfinite(abs(mean) + _NORMAL_REACH * sigma):
            raise ScenarioError(f"{key} = {text!r} is not allowed: its draws overflow; "
                                f"expected |mean| + {_NORMAL_REACH:g} sigma below 1.8e308")
        return Distribution("normal", mean, sigma)
    if b is None or float(b) <= a:
        raise ScenarioError(f"{key} = {text!r} is not allowed: uniform(low, high) with high > low")
    if not np.isfinite(float(b) - a):
        raise ScenarioError(f"{key} = {text!r} is not allowed: its width high - low overflows;"
                            f" expected a width below 1.8e308")
    return Distribution("uniform", a, float(b))


def distributions(uncertainty) -> dict[str, Distribution]:
    """Return the distribution of every dispersed quantity of an ``Uncertainty`` section."""
    return {
        f.name: parse_distribution(f"uncertainty.{f.name}", getattr(uncertainty, f.name))
        for f in dataclasses.fields(uncertainty)
        if f.metadata.get("check") == "distribution"
    }


#: The ``[uncertainty]`` keys added after the others (the orbit's and the cable's
#: density): drawn only when dispersed, after the others.
LATER_KEYS = ("eccentricity", "true_anomaly", "linear_density")

#: Seeds must be below this: ``numpy.random.SeedSequence`` takes larger ones, but a
#: netCDF attribute holds at most an unsigned 64-bit integer (``2**64`` raises
#: "Object dtype dtype('O') has no native HDF5 equivalent" when the study is written,
#: after all the work).
SEED_LIMIT = 2**64

#: Peak memory of :func:`sample` per run, bytes, measured with ``tracemalloc`` over
#: 65536 runs of the reference set: 681 for random sampling (one ``SeedSequence`` child
#: per run), 241 for ``lhs`` and 243 for ``sobol``; the largest, rounded up.
SAMPLE_BYTES_PER_RUN = 700

#: Fraction of the physical memory a study may plan to hold.
MEMORY_FRACTION = 0.5


def physical_memory() -> int:
    """Return this machine's physical memory in bytes (8 GiB where it cannot be read)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):  # not POSIX
        return 8 * 2**30


def check_memory(name: str, count: int, bytes_each: float, what: str) -> None:
    """Refuse ``count`` items of ``bytes_each`` bytes that would not fit in memory.

    Raises
    ------
    ScenarioError
        Naming ``name``, the estimate in bytes and the most items this machine holds
        (:data:`MEMORY_FRACTION` of :func:`physical_memory`).
    """
    budget = MEMORY_FRACTION * physical_memory()
    need = float(count) * float(bytes_each)
    if need > budget:
        raise ScenarioError(
            f"{name} = {count} is not allowed: the {what} would hold about {need:.2g} bytes "
            f"in memory ({bytes_each:.0f} bytes each); expected at most "
            f"{int(budget // bytes_each)} on this machine ({MEMORY_FRACTION:g} of its "
            f"{physical_memory():.3g} bytes of physical memory)"
        )


def check_runs_and_seed(runs: int, seed: int, bytes_per_run: float) -> None:
    """Refuse a seed that cannot be stored and more runs than memory holds (up front).

    ``runs`` and ``seed`` must already be integers (>= 1 and >= 0); ``bytes_per_run``
    is the study's memory per run, the draws included.
    """
    if seed >= SEED_LIMIT:
        raise ScenarioError(
            f"seed = {seed} is not allowed: expected an integer from 0 to 2**64 - 1 "
            f"(the study's files store it as an unsigned 64-bit integer)"
        )
    check_memory("runs", runs, bytes_per_run, "study")


def sample(uncertainty, n: int, seed: int) -> dict[str, np.ndarray]:
    """Draw ``n`` samples of every dispersed quantity.

    Parameters
    ----------
    uncertainty : tetherdeploy.scenario.Uncertainty
        The distributions and the sampling method.
    n : int
        Number of samples (runs).
    seed : int
        Root seed.

    Returns
    -------
    dict of str to ndarray, shape (n,)
        One array per key of the ``[uncertainty]`` section, in its unit.
    """
    if n < 1:
        raise ScenarioError(f"runs = {n!r} is not allowed: expected an integer >= 1")
    check_runs_and_seed(int(n), int(seed), SAMPLE_BYTES_PER_RUN)
    dists = distributions(uncertainty)
    # The keys added later draw only when dispersed: a study without them keeps every
    # draw of before (the Latin hypercube and Sobol designs depend on the dimension).
    names = [k for k in dists if k not in LATER_KEYS or dists[k].random]
    method = uncertainty.sampling
    if method == "random":
        children = np.random.SeedSequence(seed).spawn(n)
        u = np.array([np.random.default_rng(c).random(len(names)) for c in children])
    elif method == "lhs":
        u = qmc.LatinHypercube(d=len(names), seed=np.random.default_rng(seed)).random(n)
    else:
        u = qmc.Sobol(d=len(names), scramble=True, seed=np.random.default_rng(seed)).random(n)
    u = np.clip(u, 1e-12, 1 - 1e-12)
    out = {name: dists[name].ppf(u[:, j]) for j, name in enumerate(names)}
    for name in LATER_KEYS:  # fixed: the value, no draw
        if name not in out:
            out[name] = dists[name].ppf(np.full(n, 0.5))
    out["reel_lag"] = np.abs(out["reel_lag"])  # a lag cannot be negative: folded
    return out


#: The reference uncertainty set of the README (all 1-sigma).
REFERENCE_SET = {
    "uncertainty.spin_rate": "normal(0.01)",
    "uncertainty.pitch": f"normal({np.deg2rad(2.0):.10g})",
    "uncertainty.roll": f"normal({np.deg2rad(2.0):.10g})",
    "uncertainty.roll_rate": "normal(0.05)",
    "uncertainty.stiffness": "normal(0.1)",
    "uncertainty.mass_mismatch": "normal(0.02)",
    "uncertainty.reel_lag": "normal(0.05)",
}
