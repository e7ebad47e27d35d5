"""Memory, time and disk of a large sweep: the main process must not grow with the grid.

Run by hand::

    python benchmarks/bench_sweep_scale.py --points 1000000 [--dask-workers 2 | --workers 2
        | --serial] [--programs] [--dir DIR] [--keep]

It runs ``tetherdeploy sweep`` (the command line's own entry point, in this process) on a
square grid of ``deployment.turns`` x ``deployment.duration`` with about ``--points``
points, without programs unless ``--programs``, into an empty folder, and prints:

* the peak resident memory of the main process (``VmHWM``, what ``ru_maxrss`` reports);
* the peak of every worker process, sampled from ``/proc`` every 0.2 s (the process
  pool's workers are children of its fork server, a Dask cluster's of their nannies:
  every descendant of this process is followed);
* the wall time, the size of the final file and the peak disk use of the folder (the
  partial store and the final file coexist while the file is written).

Linux only (``/proc``).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path


def _status(pid: int | str) -> dict[str, str]:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return {}
    return dict(line.split(":", 1) for line in text.splitlines() if ":" in line)


def _kib(pid: int | str, field: str) -> int:
    value = _status(pid).get(field, "0 kB").split()
    return int(value[0]) if value else 0


def _children() -> dict[int, int]:
    """Return ``{pid: parent pid}`` of every process on the machine."""
    parents = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            ppid = _status(name).get("PPid", "").strip()
            if ppid.isdigit():
                parents[int(name)] = int(ppid)
    return parents


def _descendants(root: int) -> list[int]:
    parents = _children()
    found, frontier = [], {root}
    while frontier:
        frontier = {pid for pid, ppid in parents.items() if ppid in frontier}
        found += sorted(frontier)
    return found


def _disk(folder: Path) -> int:
    total = 0
    for dirpath, _, files in os.walk(folder):
        for name in files:
            try:
                total += os.lstat(os.path.join(dirpath, name)).st_blocks * 512
            except OSError:
                pass
    return total


class Sampler(threading.Thread):
    """Record the peak memory of every descendant and the peak disk use of a folder."""

    def __init__(self, folder: Path, period: float = 0.2) -> None:
        super().__init__(daemon=True)
        self.folder, self.period = folder, period
        self.workers: dict[int, tuple[str, int]] = {}
        self.disk = 0
        self.stop = threading.Event()

    def run(self) -> None:
        me = os.getpid()
        while not self.stop.is_set():
            for pid in _descendants(me):
                hwm = _kib(pid, "VmHWM")
                name = _status(pid).get("Name", "?").strip()
                if hwm:
                    self.workers[pid] = (name, max(hwm, self.workers.get(pid, ("", 0))[1]))
            self.disk = max(self.disk, _disk(self.folder))
            self.stop.wait(self.period)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--points", type=int, default=1_000_000)
    x = p.add_mutually_exclusive_group()
    x.add_argument("--workers", type=int)
    x.add_argument("--dask-workers", type=int)
    x.add_argument("--serial", action="store_true")
    p.add_argument("--programs", action="store_true", help="store programs (201 samples)")
    p.add_argument("--dir", help="folder for the output (default: a temporary one)")
    p.add_argument("--keep", action="store_true", help="keep the output")
    args = p.parse_args()

    from tetherdeploy.cli import main as cli

    side = math.isqrt(args.points)
    n_turns, n_durations = side, math.ceil(args.points / side)
    folder = Path(tempfile.mkdtemp(prefix="bench-scale-", dir=args.dir))
    out = folder / "sweep.nc"
    argv = ["sweep", "--param", f"deployment.turns=50:80:{n_turns}",
            "--param", f"deployment.duration=40:60:{n_durations}", "--out", str(out),
            "--quiet"]
    if not args.programs:
        argv.append("--no-programs")
    if args.serial:
        argv.append("--serial")
    elif args.dask_workers:
        argv += ["--dask-workers", str(args.dask_workers)]
    elif args.workers:
        argv += ["--workers", str(args.workers)]
    n = n_turns * n_durations
    print(f"{n} points ({n_turns} x {n_durations}), load {os.getloadavg()[0]:.2f}; "
          f"tetherdeploy {' '.join(argv)}", flush=True)
    sampler = Sampler(folder)
    sampler.start()
    start = time.perf_counter()
    code = cli(argv)
    wall = time.perf_counter() - start
    sampler.stop.set()
    sampler.join()
    main_peak = _kib("self", "VmHWM") / 1024
    size = out.stat().st_size if out.exists() else 0
    print(f"exit {code}; wall {wall:.1f} s ({wall / n * 1e6:.1f} us a point); load "
          f"{os.getloadavg()[0]:.2f}")
    print(f"main process peak RSS {main_peak:.0f} MB ({main_peak * 2**20 / n:.0f} B a point)")
    for pid, (name, hwm) in sorted(sampler.workers.items()):
        if hwm > 50 * 1024:  # leave out the shells and small helpers
            print(f"  descendant {pid} ({name}): peak RSS {hwm / 1024:.0f} MB")
    print(f"final file {size / 1e6:.0f} MB ({size / n:.0f} B a point); peak disk use "
          f"{sampler.disk / 1e6:.0f} MB ({sampler.disk / n:.0f} B a point)")
    if not args.keep:
        shutil.rmtree(folder, ignore_errors=True)
    else:
        print(f"kept {out}")
    sys.exit(0)


if __name__ == "__main__":
    main()
