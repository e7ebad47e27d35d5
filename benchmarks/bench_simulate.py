"""Benchmark simulate() against scipy's DOP853 on the 100-s elastic baseline run.

Also, side by side in the same process: the closed loop against the open loop on the
same 100-s elastic run with a reel of 0.02 s lag and a tension feedback of 1e-3
(m/s)/N (``[reel] lag``, ``[control] tension_feedback``, ``mode``): the closed loop
re-plans 490 times at 10 Hz, all inside one compiled function (goal: at most 2x the
open loop).

The run: the paper's baseline scenario, elastic model, compensated reel, 50 s of
deployment and 50 s of free phase at rtol = atol = 1e-10. Both routes run in this
process and integrate the same equations in the same two legs (the reel stops at T_F):

* this package: ``tetherdeploy.simulate(...)``, the whole DOP853 loop compiled
  (Numba), timed both end to end (with its dense output at about 29 000 samples, the
  summary inputs and the design comparison) and for the integration alone;
* the named baseline: ``scipy.integrate.solve_ivp(method="DOP853")`` on a plain-Python
  right-hand side (the same equations and the same quintic Hermite reel table, in
  scalar Python), with its dense output at the same samples.

Every time is the best of several runs (15 of this package's, 3 of solve_ivp's): the load of a
shared machine only ever adds time. Both must agree on the final length to 1e-6 m. Run
by hand::

    python benchmarks/bench_simulate.py          # speed ratio and step counts
    python benchmarks/bench_simulate.py --cache  # plus cold compile and cached load

``--cache`` starts two fresh processes on an empty temporary ``NUMBA_CACHE_DIR`` (the
real caches stay untouched): the first compiles everything, the second loads it.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

from scipy.integrate import solve_ivp

from tetherdeploy import Scenario, design, simulate
from tetherdeploy.core.models.reel_table import build_table

TOL = 1e-10  # rtol and atol
T_END = 100.0  # s
AGREEMENT = 1e-6  # m, on the final length
REPEATS = 15  # best of, for this package's runs (milliseconds each); 3 for solve_ivp


def python_rhs(scenario, d):
    """Return the elastic right-hand side ``f(t, y)`` in plain Python (the baseline)."""
    omega = scenario.orbit.rate
    oo = omega * omega
    m_star = scenario.tether.end_mass / 2.0
    EF = scenario.tether.axial_stiffness
    P = d.programs
    # The package's own table (quintic Hermite in power form), as Python floats.
    table, grid = build_table(d.t, [(P["reel_length"], P["reel_speed"], P["reel_accel"])])
    rows = [tuple(row) for row in table.tolist()]
    t_first, h, last = float(grid[0]), float(grid[1]), int(grid[2]) - 1

    def reel(t):
        s = (t - t_first) / h
        if s > last:
            return rows[last][0], 0.0
        if s < 0.0:
            return rows[0][0], 0.0
        i = min(int(s), last - 1)
        s -= i
        c0, c1, c2, c3, c4, c5 = rows[i]
        value = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        rate = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h
        return value, rate

    def rhs(t, y):
        L, Ld, th, thd, ph, phd = y
        l, _ = reel(t)
        T = EF * (L - l) / l if L > l else 0.0
        w = thd + omega
        st, ct = math.sin(th), math.cos(th)
        sp, cp = math.sin(ph), math.cos(ph)
        rate = Ld / L
        return [
            Ld,
            L * (phd * phd + w * w * cp * cp + oo * (3 * ct * ct * cp * cp - 1)) - T / m_star,
            thd,
            -2 * w * (rate - phd * sp / cp) - 3 * oo * st * ct,
            phd,
            -2 * rate * phd - (w * w + 3 * oo * ct * ct) * sp * cp,
        ]

    return rhs


def baseline(scenario, d, t_eval, repeats: int = 3):
    """Run solve_ivp's DOP853 in two legs with dense output at ``t_eval`` (s).

    Returns the final state, the accepted steps, the evaluations and the seconds; then
    the seconds of the same run asked for its steps only (no output samples); both
    times the best of ``repeats`` (a shared machine's load only ever adds time).
    """
    rhs = python_rhs(scenario, d)
    T_F = scenario.deployment.duration
    P = d.programs
    y0 = [P["length"][0], P["length_rate"][0], P["pitch"][0], P["spin_rate"][0], 0.0, 0.0]
    legs = ((0.0, T_F, t_eval <= T_F), (T_F, T_END, t_eval > T_F))
    start_state = list(y0)
    elapsed = bare = math.inf
    for _ in range(repeats):
        y0 = start_state
        start = time.perf_counter()
        nfev = 0
        for t0, t1, sel in legs:  # timed: the same output samples as the package's run
            sol = solve_ivp(rhs, (t0, t1), y0, method="DOP853", rtol=TOL, atol=TOL,
                            t_eval=t_eval[sel])
            nfev += sol.nfev
            y0 = sol.y[:, -1]
        elapsed = min(elapsed, time.perf_counter() - start)
        steps = 0
        y = start_state
        start = time.perf_counter()
        for t0, t1, _ in legs:  # without t_eval: no interpolant, sol.t holds every step
            sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=TOL, atol=TOL)
            steps += sol.t.size - 1
            y = sol.y[:, -1]
        bare = min(bare, time.perf_counter() - start)
    return y0, steps, nfev, elapsed, bare


def measure() -> dict:
    """Time both routes in this process and return the figures."""
    scenario = Scenario.default()
    d = design(scenario)
    start = time.perf_counter()
    simulate(scenario, model="elastic", t_end=T_END, rtol=TOL, atol=TOL, design=d)
    first = time.perf_counter() - start  # loads (or compiles) the kernel
    best_total = best_kernel = math.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        traj = simulate(scenario, model="elastic", t_end=T_END, rtol=TOL, atol=TOL, design=d)
        best_total = min(best_total, time.perf_counter() - start)
        best_kernel = min(best_kernel, traj.elapsed)
    best_whole = math.inf
    for _ in range(REPEATS):  # the whole call: design, tabulation, integration and summary
        start = time.perf_counter()
        simulate(scenario, model="elastic", t_end=T_END, rtol=TOL, atol=TOL).summary()
        best_whole = min(best_whole, time.perf_counter() - start)
    y_ref, steps_ref, nfev_ref, t_ref, t_bare = baseline(scenario, d, traj.time)
    gap = abs(traj.length[-1] - y_ref[0])
    return {
        "first_call": first,
        "total": best_total,
        "whole": best_whole,
        "kernel": best_kernel,
        "steps": traj.nsteps,
        "nfev": traj.nfev,
        "samples": traj.time.size,
        "scipy": t_ref,
        "scipy_bare": t_bare,
        "scipy_steps": steps_ref,
        "scipy_nfev": nfev_ref,
        "gap": gap,
    }


#: The closed-loop comparison: a lagging reel with tension feedback, both loops.
LOOP_SETTINGS = {"reel.lag": 0.02, "control.tension_feedback": 1e-3}


def loops(repeats: int = 7) -> dict:
    """Time the open and the closed loop on the same 100-s elastic run, s (best of)."""
    scenario = Scenario.default().with_overrides(LOOP_SETTINGS)
    d = design(scenario)
    runs = {"open": scenario,
            "closed": scenario.with_overrides({"control.mode": "closed"})}
    best = {}
    traj = {}
    for s in runs.values():
        simulate(s, t_end=T_END, rtol=TOL, atol=TOL, design=d)  # load the kernels
    for _ in range(repeats):  # interleaved, so that both see the same machine load
        for name, s in runs.items():
            start = time.perf_counter()
            traj[name] = simulate(s, t_end=T_END, rtol=TOL, atol=TOL, design=d)
            best[name] = min(best.get(name, math.inf), time.perf_counter() - start)
    return {"open": best["open"], "closed": best["closed"],
            "open_steps": traj["open"].nsteps, "closed_steps": traj["closed"].nsteps,
            "replans": traj["closed"].summary()["replans"]}


def cache_costs() -> tuple[float, float]:
    """Return the wall time of a cold and of a cached process (import + first run), s."""
    code = (
        "import time; t = time.perf_counter(); import tetherdeploy as td; "
        "td.simulate(td.Scenario.default(), 'elastic', 100.0); "
        "print(time.perf_counter() - t)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        times = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                 capture_output=True, text=True)
            times.append(float(out.stdout.strip().splitlines()[-1]))
    return times[0], times[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", action="store_true",
                        help="also time a cold-compile and a cached fresh process")
    args = parser.parse_args()
    r = measure()
    print("100-s elastic compensated baseline run, rtol = atol = 1e-10")
    print(f"  tetherdeploy.simulate : {r['total'] * 1e3:9.1f} ms end to end, "
          f"{r['kernel'] * 1e3:7.1f} ms integrating; {r['steps']} steps, {r['nfev']} "
          f"evaluations ({r['kernel'] / r['nfev'] * 1e9:.0f} ns each, all included), "
          f"{r['samples']} output samples")
    print(f"  solve_ivp DOP853 (py) : {r['scipy'] * 1e3:9.1f} ms with the same samples, "
          f"{r['scipy_bare'] * 1e3:.1f} ms for its steps only; {r['scipy_steps']} steps, "
          f"{r['scipy_nfev']} evaluations")
    print(f"  whole call            : {r['whole'] * 1e3:9.1f} ms: simulate() designing the "
          "law itself, then .summary()")
    print(f"  ratio, whole call     : {r['scipy'] / r['whole']:9.0f}x (design, tabulation, "
          "integration and summary; goal >= 100x)")
    print(f"  ratio                 : {r['scipy'] / r['total']:9.0f}x end to end, "
          f"{r['scipy'] / r['kernel']:.0f}x integrating (goal >= 100x); "
          f"{r['scipy_bare'] / r['kernel']:.0f}x against scipy's steps only")
    print(f"  steps                 : {r['steps']} vs {r['scipy_steps']} "
          f"({'no more' if r['steps'] <= r['scipy_steps'] else 'MORE'} than the baseline)")
    print(f"  final length agreement: {r['gap']:.2e} m (required < {AGREEMENT:g} m)")
    print(f"  first call in this process: {r['first_call']:.3f} s (kernel from the cache)")
    ok = r["gap"] < AGREEMENT
    lp = loops()
    print("100-s elastic run, reel lag 0.02 s, tension feedback 1e-3 (m/s)/N, same process")
    print(f"  open loop             : {lp['open'] * 1e3:9.1f} ms end to end; "
          f"{lp['open_steps']} steps")
    print(f"  closed loop           : {lp['closed'] * 1e3:9.1f} ms end to end; "
          f"{lp['closed_steps']} steps, {lp['replans']} re-plans")
    print(f"  ratio closed / open   : {lp['closed'] / lp['open']:9.2f}x (goal <= 2x); "
          f"{lp['closed'] / r['total']:.2f}x the ideal-reel baseline run above")
    if args.cache:
        cold, cached = cache_costs()
        print(f"  fresh process, empty cache (compiles): {cold:.1f} s import + first run")
        print(f"  second process, cache filled         : {cached:.1f} s import + first run")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
