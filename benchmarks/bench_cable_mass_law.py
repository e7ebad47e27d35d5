"""The law on a cable with mass against the massless design, side by side in one run.

    python benchmarks/bench_cable_mass_law.py [--density 0.05 0.2] [--repeat 20]
        [--check-order 14]

For each density: the best of ``--repeat`` CPU times of :func:`tetherdeploy.design` of
the baseline with ``[tether] linear_density`` (compiled kernels loaded first), the
massless design of the same scenario timed in the same loop (the variants take turns),
and the ratio. Issue 16's goal: at most 3.

``--check-order K`` also compiles a copy of ``core/deployment_law.py`` with
``MASS_ORDER = K`` (the law before used 14) in a temporary folder and prints the largest
difference of every program from the shipped law, relative to the program's scale, on
the baseline and on softer cables: the truncation of the jets, measured (a compile of
about a minute).
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tetherdeploy import Scenario, design
from tetherdeploy.core import deployment_law
from tetherdeploy.feedforward import law_parameters

#: Programs compared by ``--check-order``.
PROGRAMS = ("length", "length_rate", "length_accel", "tension", "tension_rate",
            "reel_length", "reel_speed", "reel_accel", "tension_far", "tension_max_along",
            "tension_min_along", "angular_momentum")

#: Cables of ``--check-order``: the baseline's, and softer ones (a larger coupling).
CHECK_CASES = (
    {"tether.linear_density": 0.05},
    {"tether.linear_density": 0.2},
    {"tether.linear_density": 0.2, "tether.axial_stiffness": 2.6e4},
    {"tether.linear_density": 0.1, "tether.axial_stiffness": 1.0e4},
)


def best_of(variants: dict, repeat: int) -> dict:
    """Best CPU time (s) of each of ``variants`` (name -> function), taking turns."""
    times: dict = {k: [] for k in variants}
    for _ in range(repeat):
        for k, fn in variants.items():
            t = time.process_time()
            fn()
            times[k].append(time.process_time() - t)
    return {k: min(v) for k, v in times.items()}


def law_with_order(order: int, folder: Path):
    """Import a copy of the compiled law with ``MASS_ORDER = order``."""
    src = Path(deployment_law.__file__).read_text()
    src, n = re.subn(r"^MASS_ORDER = \d+$", f"MASS_ORDER = {order}", src, flags=re.M)
    if n != 1:
        raise SystemExit("MASS_ORDER not found in core/deployment_law.py")
    path = folder / f"law_order_{order}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = mod
    spec.loader.exec_module(mod)
    return mod


def check_order(order: int) -> None:
    print(f"\nlargest difference from MASS_ORDER = {order}, relative to each program's scale"
          f" (shipped: MASS_ORDER = {deployment_law.MASS_ORDER})")
    with tempfile.TemporaryDirectory() as tmp:
        other = law_with_order(order, Path(tmp))
        for case in CHECK_CASES:
            p = law_parameters([Scenario.default().with_overrides(case)])
            a, b = deployment_law.law_batch(p), other.law_batch(p)
            worst = max((float(np.max(np.abs(a[k] - b[k])) / np.max(np.abs(b[k]))), k)
                        for k in PROGRAMS)
            print(f"  {case}: {worst[0]:.1e} ({worst[1]})")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--density", type=float, nargs="+", default=[0.05, 0.2])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--check-order", type=int, default=None)
    a = ap.parse_args(argv)
    base = Scenario.default()
    design(base)
    print("| linear_density (kg/m) | with cable mass (ms) | massless (ms) | ratio |")
    print("| --- | --- | --- | --- |")
    for rho in a.density:
        s = base.with_overrides({"tether.linear_density": rho})
        design(s)  # the kernels loaded
        t = best_of({"mass": lambda s=s: design(s), "massless": lambda: design(base)},
                    a.repeat)
        print(f"| {rho:g} | {t['mass'] * 1e3:.2f} | {t['massless'] * 1e3:.3f} | "
              f"{t['mass'] / t['massless']:.1f} |", flush=True)
    if a.check_order is not None:
        check_order(a.check_order)


if __name__ == "__main__":
    main()
