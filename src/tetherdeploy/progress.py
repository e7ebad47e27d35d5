"""Progress of long computations: what the library reports, and the one display of it.

The library never prints. A long function (:func:`~tetherdeploy.sweeps.sweep`,
:func:`~tetherdeploy.montecarlo.monte_carlo`, :func:`~tetherdeploy.optimization.optimize`,
:func:`~tetherdeploy.optimization.pareto`, :func:`~tetherdeploy.simulation.simulate`,
:func:`~tetherdeploy.report.write_report`, ...) takes ``progress``, a callable that it
calls with a :class:`ProgressUpdate` when a stage of its work starts (``done`` 0) and as
it advances: points of a sweep, runs of a Monte Carlo study, designs of an
optimisation's grid and its refinements, simulated seconds of one simulation.

:class:`ProgressReporter` is the one display, used by every command of the command
line: on a terminal one bar (redrawn every second, with the time elapsed and an
estimate of the time left), cleared when its stage ends; elsewhere (stderr piped or
written to a file) one plain line when a stage starts and then about every 10 % of it.

Examples
--------
>>> seen = []
>>> stage = ProgressStage(seen.append, "sweep", 4, "point")  # reports 0 done at once
>>> stage.advance(4)
>>> [(u.done, u.total) for u in seen]
[(0, 4), (4, 4)]
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import IO, Any

__all__ = [
    "ProgressCallback",
    "ProgressReporter",
    "ProgressStage",
    "ProgressUpdate",
    "progress_callback",
]


@dataclass(frozen=True)
class ProgressUpdate:
    """How far one stage of a computation has come.

    Attributes
    ----------
    stage : str
        What is being done, e.g. ``"sweep"``, ``"optimize: grid"``, ``"simulate"``.
        A new name starts a new stage (a new bar).
    done : float
        Work done so far in ``unit`` (0 when the stage starts; a resumed study starts
        at what was already done).
    total : float or None
        All the work of the stage in ``unit``; None when it is not known beforehand.
    unit : str
        Unit of ``done`` and ``total``: ``"point"``, ``"run"``, ``"design"``, ``"s"``
        (simulated seconds), ...
    budget : float or None
        Where ``total`` is None: the most that ``done`` can reach (an evaluation
        budget), for an estimate of the time left at most.
    note : str
        A few words more (``"312 designs evaluated"``), shown after the count.
    """

    stage: str
    done: float
    total: float | None = None
    unit: str = ""
    budget: float | None = None
    note: str = ""

    @property
    def fraction(self) -> float | None:
        """Return ``done / total`` (or of the budget) in [0, 1]; None when unknown."""
        whole = self.total if self.total is not None else self.budget
        if whole is None:
            return None
        if not whole > 0:  # nothing to do: done
            return 1.0
        return min(max(self.done / whole, 0.0), 1.0)


#: What a long function calls as it goes (see :class:`ProgressUpdate`).
ProgressCallback = Callable[[ProgressUpdate], None]


def progress_callback(progress: Any) -> ProgressCallback | None:
    """Return the callback a long function was given as ``progress``.

    Parameters
    ----------
    progress : callable, bool or None
        A callable taking a :class:`ProgressUpdate`; None or False: none; True: a
        :class:`ProgressReporter` on stderr (the display of the command line).

    Returns
    -------
    callable or None

    Raises
    ------
    TypeError
        If `progress` is none of those.
    """
    if progress is None or progress is False:
        return None
    if progress is True:
        return ProgressReporter()
    if callable(progress):
        return progress
    raise TypeError(f"progress must be a callable, a bool or None, got {type(progress)!r}")


class ProgressStage:
    """One stage of a long function, reported to a callback (a no-op without one).

    Reports ``done`` = `initial` when created, so that the display starts at once.

    Parameters
    ----------
    progress : callable, bool or None
        As :func:`progress_callback` takes it.
    stage, total, unit, budget
        As in :class:`ProgressUpdate`.
    initial : float
        Work already done when the stage starts (a resumed study).
    note : str
        As in :class:`ProgressUpdate`.
    """

    def __init__(self, progress: Any, stage: str, total: float | None, unit: str = "", *,
                 budget: float | None = None, initial: float = 0, note: str = "") -> None:
        self.callback = progress_callback(progress)
        self.stage, self.total, self.unit, self.budget = stage, total, unit, budget
        self.done = initial
        self.note = note
        self.report()

    def report(self, done: float | None = None, note: str | None = None) -> None:
        """Report `done` (default: unchanged) with `note` (default: unchanged)."""
        if done is not None:
            self.done = done
        if note is not None:
            self.note = note
        if self.callback is not None:
            self.callback(ProgressUpdate(self.stage, self.done, self.total, self.unit,
                                         self.budget, self.note))

    def advance(self, amount: float = 1) -> None:
        """Report `amount` more work done."""
        self.report(self.done + amount)

    @contextlib.contextmanager
    def part(self, amount: float = 1) -> Iterator[ProgressCallback | None]:
        """Give the next `amount` of this stage to an inner computation.

        Yields the callback to pass it (None without one): each of its updates with a
        known fraction moves this stage by that fraction of `amount`; on exit the stage
        is `amount` further.
        """
        base = self.done
        if self.callback is None:
            yield None
        else:
            def inner(update: ProgressUpdate) -> None:
                fraction = update.fraction
                if fraction is not None:
                    self.report(base + amount * fraction)

            yield inner
        self.report(base + amount)


def _clock(seconds: float) -> str:
    """Return ``seconds`` as ``M:SS`` or ``H:MM:SS``."""
    s = int(max(seconds, 0.0) + 0.5)
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def _unit_words(u: ProgressUpdate) -> str:
    """Return the unit as counted: ``" points"``, ``" point"`` for one, ``" s"``; or ""."""
    if not u.unit:
        return ""
    one = (u.total if u.total is not None else u.done) == 1
    return f" {u.unit}" if u.unit == "s" or one else f" {u.unit}s"


def _amount(value: float, unit: str) -> str:
    """Return a count as an integer, or simulated seconds with one decimal."""
    if float(value).is_integer() and unit != "s":
        return f"{int(value)}"
    return f"{value:.1f}"


class ProgressReporter:
    """Show :class:`ProgressUpdate` s on a stream: one bar on a terminal, lines elsewhere.

    Call it with each update (it is a :data:`ProgressCallback`). On a terminal it keeps
    one bar (tqdm) for the current stage, redrawn every `refresh` seconds while it is
    open as a context manager, and cleared when the stage is complete, another starts
    or the reporter is closed. On
    a stream that is not a terminal it writes one line when a stage starts and then one
    each time the stage passes another `step` of its total (and at its end), e.g.::

        sweep: 30/100 points (30 %), 0:12 elapsed, about 0:28 left

    Parameters
    ----------
    stream : file, optional
        Where to write; default ``sys.stderr`` (looked up when first written).
    enabled : bool
        False: show nothing (``--quiet``).
    interactive : bool, optional
        Draw a bar (True) or write lines (False); default: whether `stream` is a
        terminal.
    step : float
        Fraction of a stage between two lines when not interactive (default 0.1).
    refresh : float
        Seconds between two redraws of the bar, s; also, for a stage of unknown total
        when not interactive, the fewest seconds between two of its lines is
        ``100 * refresh``.
    clock : callable
        Source of the time in seconds (a monotonic clock; tests pass their own).
    """

    def __init__(self, stream: IO[str] | None = None, *, enabled: bool = True,
                 interactive: bool | None = None, step: float = 0.1,
                 refresh: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        self._stream = stream
        self.enabled = enabled
        self._interactive = interactive
        self.step = float(step)
        self.refresh = float(refresh)
        self._clock = clock
        self._lock = threading.RLock()
        self._last: ProgressUpdate | None = None
        self._start = 0.0  # clock at the start of the stage
        self._initial = 0.0  # done at the start of the stage
        self._rate_start = 0.0  # clock when the stage's work began (the last 0 done)
        self._bucket = -1  # last step written (lines)
        self._line_time = 0.0
        self._written: ProgressUpdate | None = None  # last update written as a line
        self._bar = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # --- the stream ---------------------------------------------------------------
    @property
    def stream(self) -> IO[str]:
        return self._stream if self._stream is not None else sys.stderr

    @property
    def interactive(self) -> bool:
        if self._interactive is None:
            isatty = getattr(self.stream, "isatty", None)
            try:
                self._interactive = bool(isatty and isatty())
            except (OSError, ValueError):
                self._interactive = False
        return self._interactive

    # --- the callback ---------------------------------------------------------------
    def __call__(self, update: ProgressUpdate) -> None:
        if not self.enabled:
            return
        with self._lock:
            last = self._last
            if last is None or update.stage != last.stage:
                self._finish()
                self._start = self._clock()
                self._initial = float(update.done)
                self._bucket = -1
                self._line_time = -math.inf
            if update.done <= self._initial:  # nothing done yet (a model compiling...):
                self._rate_start = self._clock()  # the rate counts from the work's start
            self._last = update
            if self.interactive:
                self._draw(update)
            else:
                self._line(update)

    def close(self) -> None:
        """End the current stage (clear its bar) and stop redrawing."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self._thread = None
        with self._lock:
            self._finish()

    def __enter__(self) -> ProgressReporter:
        if self.enabled and self.interactive and self.refresh > 0:
            self._stop.clear()
            self._thread = threading.Thread(target=self._redraw, name="progress",
                                            daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- estimates ------------------------------------------------------------------
    def elapsed(self) -> float:
        """Return the seconds since the current stage started, s."""
        return self._clock() - self._start

    def left(self, update: ProgressUpdate) -> float | None:
        """Return the estimated seconds left of `update`'s stage (None: not known yet).

        From the mean rate since the stage's work began (its last report of nothing
        done: a model compiled first is not counted, nor is work done before the stage,
        as in a resumed study); against the budget where the total is unknown.
        """
        whole = update.total if update.total is not None else update.budget
        done = float(update.done) - self._initial
        if whole is None or done <= 0:
            return None
        spent = self._clock() - self._rate_start
        return max(float(whole) - float(update.done), 0.0) * spent / done

    def _text(self, u: ProgressUpdate) -> str:
        unit = _unit_words(u)
        if u.total is not None:
            head = f"{_amount(u.done, u.unit)}/{_amount(u.total, u.unit)}{unit}"
            frac = u.fraction
            if frac is not None:
                head += f" ({100 * frac:.0f} %)"
        else:
            head = f"{_amount(u.done, u.unit)}{unit}"
        if u.note:
            head += f", {u.note}"
        parts = [f"{u.stage}: {head}", f"{_clock(self.elapsed())} elapsed"]
        left = self.left(u)
        complete = u.total is not None and u.done >= u.total
        if left is not None and not complete:
            parts.append(("at most " if u.total is None else "about ") + _clock(left)
                         + " left")
        return ", ".join(parts)

    # --- lines (not a terminal) -----------------------------------------------------
    def _line(self, u: ProgressUpdate) -> None:
        frac = u.fraction
        now = self._clock()
        if frac is not None:
            bucket = math.floor(frac / self.step + 1e-9) if self.step > 0 else 0
            if bucket <= self._bucket:
                return
            self._bucket = bucket
        elif now - self._line_time < 100 * self.refresh:
            return
        self._line_time = now
        self._written = u
        self.stream.write(self._text(u) + "\n")
        self.stream.flush()

    # --- the bar (a terminal) -------------------------------------------------------
    def _postfix(self, u: ProgressUpdate) -> str:
        """Return what follows the bar's elapsed time: the note, the time left."""
        extra = [u.note] if u.note else []
        left = self.left(u)
        if left is not None:
            extra.append(("at most " if u.total is None else "about ") + _clock(left)
                         + " left")
        return ", ".join(extra)

    def _draw(self, u: ProgressUpdate) -> None:
        from tqdm.std import tqdm

        if u.total is not None and u.done >= u.total:  # complete: cleared, not redrawn
            if self._bar is not None:
                self._bar.close()
                self._bar = None
            return
        if self._bar is None:
            count = "{n:.1f}/{total:.1f}" if u.unit == "s" else "{n_fmt}/{total_fmt}"
            # The time left is this reporter's (from the work's start), not tqdm's.
            self._bar = tqdm(
                total=u.total, initial=u.done, desc=u.stage, unit=_unit_words(u),
                file=self.stream, leave=False, dynamic_ncols=True, mininterval=0.0,
                miniters=0, postfix=self._postfix(u) or None,
                bar_format=("{l_bar}{bar}| " + count + "{unit} [{elapsed}{postfix}]"
                            if u.total is not None else
                            "{desc}: {n_fmt}{unit} [{elapsed}{postfix}]"))
        self._bar.n = u.done
        self._redraw_now()

    def _redraw_now(self) -> None:
        if self._bar is not None and self._last is not None:
            self._bar.set_postfix_str(self._postfix(self._last), refresh=False)
            self._bar.refresh()

    def _redraw(self) -> None:
        while not self._stop.wait(self.refresh):
            with self._lock:
                self._redraw_now()

    def _finish(self) -> None:
        """End the current stage: clear its bar, or write its last line."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        u = self._last
        if u is not None and not self.interactive and u.fraction is None and \
                u is not self._written:
            # A stage of unknown total: its last count.
            self.stream.write(self._text(u) + "\n")
            self.stream.flush()
        self._last = self._written = None
