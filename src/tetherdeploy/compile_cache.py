"""Where Numba caches the compiled kernels, and whether a command is about to compile.

Location
--------
Numba's disk cache (``cache=True``, and the specialised kernels of
:mod:`tetherdeploy.core.integrate` and :mod:`tetherdeploy.core.closed_loop`, which are
copies of a template function cached under the template's file: no generated source
file is written) goes to one per-user directory keyed by the installed version::

    platformdirs.user_cache_dir("tetherdeploy") / <version>    (~/.cache/tetherdeploy/0.1.0)

so that reinstalling the same version keeps it (Numba's source stamps are content
hashes, and the cache's sub-folders are named after the source folder's path, which a
reinstall into the same environment keeps). The choice, in order:

1. ``TETHERDEPLOY_CACHE_DIR``, if set: used as given (no version folder);
2. ``NUMBA_CACHE_DIR``, if the user set it: left alone;
3. the per-user directory above.

:func:`configure` sets ``NUMBA_CACHE_DIR`` accordingly; ``import tetherdeploy`` installs a
hook that calls it just before ``tetherdeploy.core`` is first imported, so before any core
module imports Numba (if Numba was imported earlier, its configuration is reloaded). The
core imports nothing of this module: it is the machinery around the compiled core (child
processes, Numba's internals), not part of it. Child processes (process pools, Dask workers started
locally) inherit the variable. A directory that cannot be created or written is not
used: Numba then caches next to the sources or in its own per-user folder, and where
neither can be written :func:`configure` adds a last locator that caches in a private
temporary folder for this process only, so that importing never fails for want of a
writable cache (the compiles are then repeated by every process).

Source stamps
-------------
Numba keys a cached kernel on the source of the file that defines it only: a kernel
that inlines (or calls) a compiled helper of another file would load its stale machine
code after an edit of that helper (a stale cache crashed runs before). :func:`configure`
therefore adds to the stamp of every function defined under a stamped tree
(:data:`STAMPED_TREES`: ``tetherdeploy/core``) the content hashes of every ``.py``
file of that tree, so that editing any of them rebuilds its kernels (and reinstalling
the same sources keeps them, the hashes being of contents).

Compile notice
--------------
:func:`compile_plan` says, without compiling anything, which kernels a job would compile
(neither in memory nor in a fresh disk-cache index for this machine) and about how long
that takes (:data:`COMPILE_SECONDS`, measured). :func:`notify_before_compiling` hands that
plan to a callback once, at the moment Numba starts its first compile in the process
(so never for a command that stops on bad input first, nor on a warm cache); the command
line prints it.
"""

from __future__ import annotations

import atexit
import functools
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass

__all__ = [
    "COMPILE_SECONDS",
    "CompilePlan",
    "cache_dir",
    "compile_plan",
    "configure",
    "default_cache_dir",
    "is_cached",
    "compile_in_background",
    "notify_before_compiling",
    "wait_for_background",
]

#: The variable that overrides the cache directory (used as given).
OVERRIDE = "TETHERDEPLOY_CACHE_DIR"

#: Cold compile of each kernel, s (2-core machine shared with other jobs; x0.7 to x1.5).
COMPILE_SECONDS = {
    "law": 11.0,
    "elastic": 9.0,
    "elastic_reel": 10.0,
    "rigid": 7.0,
    "cartesian": 7.0,
    "payout": 7.0,  # 0.85 x rigid's, cold in the same run (21.7 s vs 25.7 s, loaded)
    "closed_loop": 14.0,
}

def _model_names() -> tuple[str, ...]:
    """The models whose integrator kernels :func:`compile_plan` knows: those of the
    registry (:mod:`tetherdeploy.core.models`) whose kernel has a fixed state size
    (``capabilities.compiled_ahead``)."""
    from tetherdeploy.core.models import models

    return tuple(m.name for m in models() if m.capabilities.compiled_ahead)


def __getattr__(name: str):
    # MODEL_NAMES: built from the registry on first use (importing every model here
    # would slow down ``import tetherdeploy``).
    if name == "MODEL_NAMES":
        return _model_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

_state: dict = {"directory": None, "source": None, "writable": None}

#: The source trees whose compiled functions carry the stamps of every file of their
#: tree (their helpers live in the other files): the compiled core.
STAMPED_TREES: list[str] = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "core")]


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("tetherdeploy")
    except Exception:  # noqa: BLE001 - an uninstalled checkout still imports
        return "0+unknown"


def default_cache_dir() -> str:
    """Return the per-user, per-version cache directory (not created)."""
    try:
        from platformdirs import user_cache_dir

        base = user_cache_dir("tetherdeploy", appauthor=False)
    except ImportError:  # platformdirs is a dependency; a broken environment still runs
        base = os.path.join(os.path.expanduser("~"), ".cache", "tetherdeploy")
    return os.path.join(base, _version())


def _writable(directory: str) -> bool:
    """Create ``directory`` if needed; return whether a file can be written in it."""
    try:
        os.makedirs(directory, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def configure() -> str | None:
    """Point Numba's disk cache at the tetherdeploy cache directory; return it.

    Idempotent. Returns the directory Numba caches in (``NUMBA_CACHE_DIR``), or None
    when the chosen one cannot be written and Numba's own locations apply.
    """
    if _state["source"] is not None:
        return os.environ.get("NUMBA_CACHE_DIR") or None
    if os.environ.get(OVERRIDE):
        directory, source = os.path.abspath(os.environ[OVERRIDE]), OVERRIDE
    elif os.environ.get("NUMBA_CACHE_DIR"):
        directory, source = os.environ["NUMBA_CACHE_DIR"], "NUMBA_CACHE_DIR"
    else:
        directory, source = default_cache_dir(), "default"
    writable = _writable(directory)
    _state.update(directory=directory, source=source, writable=writable)
    if writable:
        os.environ["NUMBA_CACHE_DIR"] = directory
    elif source != "NUMBA_CACHE_DIR":
        os.environ.pop("NUMBA_CACHE_DIR", None)
    if "numba" in sys.modules:  # imported before us: re-read the variable
        from numba.core import config

        config.reload_config()
    _add_last_locator()
    _add_tree_stamps()
    return os.environ.get("NUMBA_CACHE_DIR") or None


def cache_dir() -> dict:
    """Return the cache directory chosen, where the choice came from and if it is writable.

    ``{"directory": str, "source": "TETHERDEPLOY_CACHE_DIR" | "NUMBA_CACHE_DIR" |
    "default", "writable": bool}``.
    """
    configure()
    return dict(_state)


def _add_last_locator() -> None:
    """Make Numba cache in a private temporary folder where nothing else is writable.

    Without it a function with ``cache=True`` whose every cache location is read-only
    makes its module fail to import ("no locator available").
    """
    from numba.core import caching

    if any(getattr(c, "_tetherdeploy", False) for c in caching.CacheImpl._locator_classes):
        return

    class _ProcessTemporaryLocator(caching.UserProvidedCacheLocator):
        """Cache in a folder of this process, removed at exit (nothing persists)."""

        _tetherdeploy = True
        _folder: str | None = None

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            if type(self)._folder is None:
                folder = tempfile.mkdtemp(prefix="tetherdeploy-numba-")
                atexit.register(shutil.rmtree, folder, True)
                type(self)._folder = folder
            self._cache_path = os.path.join(type(self)._folder,
                                            self.get_suitable_cache_subpath(py_file))

        @classmethod
        def from_function(cls, py_func, py_file):
            return caching._SourceFileBackedLocatorMixin.from_function.__func__(
                cls, py_func, py_file)

    caching.CacheImpl._locator_classes.append(_ProcessTemporaryLocator)


def _tree_stamp(py_file: str):
    """Return the content hashes of the ``.py`` files of the stamped tree holding
    ``py_file`` (sorted by path), or None outside every tree."""
    path = os.path.abspath(py_file)
    for tree in STAMPED_TREES:
        if path.startswith(os.path.join(tree, "")):
            return _tree_hashes(tree)
    return None


@functools.cache
def _tree_hashes(tree: str) -> tuple:
    """Return ``(relative path, sha256)`` of every ``.py`` file under ``tree``, once per
    process (the modules are imported once: an edit counts from the next process)."""
    import hashlib

    stamps = []
    for folder, dirs, files in os.walk(tree):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith(".py"):
                f = os.path.join(folder, name)
                with open(f, "rb") as handle:
                    stamps.append((os.path.relpath(f, tree),
                                   hashlib.sha256(handle.read()).digest()))
    return tuple(stamps)


def _add_tree_stamps() -> None:
    """Make the source stamp of a function under :data:`STAMPED_TREES` carry its tree's
    files (see "Source stamps" above). Idempotent."""
    from numba.core import caching

    mixin = caching._SourceFileBackedLocatorMixin
    if getattr(mixin.get_source_stamp, "_tetherdeploy", False):
        return
    own_file = mixin.get_source_stamp

    def get_source_stamp(self):
        stamp = own_file(self)
        tree = _tree_stamp(self._py_file)
        return stamp if tree is None else (stamp, tree)

    get_source_stamp._tetherdeploy = True
    mixin.get_source_stamp = get_source_stamp


# ---------------------------------------------------------------------------------
# Will this job compile?
# ---------------------------------------------------------------------------------
def is_cached(dispatcher) -> bool:
    """Return whether ``dispatcher`` runs without compiling: compiled in this process, or
    with a fresh entry for this machine in its disk cache.

    Reads the cache's index only (the source stamp, Numba's version and the entries'
    target), so it costs about a millisecond. A specialised kernel's entry must also carry
    its model's key (see :class:`tetherdeploy.core.integrate._SpecialisedCache`).
    """
    if dispatcher.overloads:
        return True
    cache = getattr(dispatcher, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:  # NullCache: compiled by every process
        return False
    try:
        index = cache_file._load_index()
        magic = dispatcher.targetctx.codegen().magic_tuple()
    except Exception:  # noqa: BLE001 - an unreadable index is a miss
        return False
    model_key = getattr(cache, "_model_key", None)
    return any(
        len(key) > 1 and key[1] == magic and (model_key is None or key[-1] == model_key)
        for key in index
    )


def _model(name: str):
    from tetherdeploy.core.models import get_model

    return get_model(name)


def _kernels(law: bool, models: Iterable[str], closed_loop: bool) -> list:
    """Return ``(name, dispatcher)`` of the kernels a job needs (none is compiled)."""
    out = []
    if law:
        from tetherdeploy.core import deployment_law

        out.append(("law", deployment_law._kernel))
    for name in models:
        if name not in _model_names():
            continue
        spec = _model(name)
        if closed_loop:
            from tetherdeploy.core import closed_loop as loop

            out.append((f"{name} closed loop", loop._kernel(
                spec.rhs, spec.monitor, spec.size, spec.output_row, spec.output_rows)))
        else:
            from tetherdeploy.core import integrate

            kernel = integrate._specialise(spec.rhs, spec.monitor, spec.size)
            if kernel is not None:
                out.append((name, kernel))
    return out


@dataclass(frozen=True)
class CompilePlan:
    """What a job will compile: kernel names and the estimated seconds."""

    kernels: tuple[str, ...]
    seconds: float

    @property
    def expected(self) -> bool:
        """True when at least one kernel will be compiled."""
        return bool(self.kernels)

    def describe(self) -> str:
        """Return e.g. ``"the deployment law and the elastic model"``."""
        names = ["deployment law" if k == "law" else f"{k} model" for k in self.kernels]
        names = ["the " + n for n in names]
        if len(names) == 1:
            return names[0]
        return ", ".join(names[:-1]) + " and " + names[-1]


def compile_plan(*, law: bool = True, models: Iterable[str] = (),
                 closed_loop: bool = False) -> CompilePlan:
    """Return which kernels a job would compile and the estimated time; compiles nothing.

    Parameters
    ----------
    law : bool
        The job designs (every command but ``scenario``): the fused law kernel.
    models : iterable of str
        Models it integrates (unknown names are ignored).
    closed_loop : bool
        It flies them under closed-loop re-planning (the closed-loop kernel instead of
        the integrator's).
    """
    configure()
    pending = []
    seconds = 0.0
    for name, dispatcher in _kernels(law, models, closed_loop):
        if not is_cached(dispatcher):
            pending.append(name)
            base = name.split(" ")[0]
            seconds += COMPILE_SECONDS["closed_loop" if closed_loop and base != "law"
                                       else base]
    return CompilePlan(tuple(pending), seconds)


# ---------------------------------------------------------------------------------
# Say so when compiling starts
# ---------------------------------------------------------------------------------
_notice: dict = {"callback": None, "job": None, "listener": None}


def notify_before_compiling(callback, *, law: bool = True, models: Iterable[str] = (),
                            closed_loop: bool = False) -> None:
    """Call ``callback(plan)`` once, when Numba first starts compiling in this process.

    ``plan`` is :func:`compile_plan` of the job described by ``law``, ``models`` and
    ``closed_loop``, evaluated at that moment; the callback is not called when it expects
    no compile (a small helper compiling alone), nor ever if nothing compiles. A new call
    replaces a callback not yet called.
    """
    from numba.core import event

    _notice.update(callback=callback, job=(law, tuple(models), closed_loop))
    if _notice["listener"] is None:

        class _FirstCompile(event.Listener):
            def on_start(self, ev):
                callback, job = _notice["callback"], _notice["job"]
                if callback is None:
                    return
                _notice["callback"] = None
                plan = compile_plan(law=job[0], models=job[1], closed_loop=job[2])
                if plan.expected and "law" in plan.kernels and not job[2]:
                    # The law compiles here; the models meanwhile in child processes.
                    started = compile_in_background(k for k in plan.kernels if k != "law")
                    if started:
                        rest = sum(COMPILE_SECONDS[k] for k in plan.kernels
                                   if k not in ("law", *started))
                        plan = CompilePlan(plan.kernels, max(
                            COMPILE_SECONDS["law"] + rest,
                            max(COMPILE_SECONDS[k] for k in started) + 2.0))
                if plan.expected:
                    callback(plan)

            def on_end(self, ev):
                pass

        _notice["listener"] = _FirstCompile()
        event.register("numba:compile", _notice["listener"])


# ---------------------------------------------------------------------------------
# Compiling a model's kernel in a child process, while this one compiles the law
# ---------------------------------------------------------------------------------
#: Set to 0 to compile everything in the process that needs it.
BACKGROUND = "TETHERDEPLOY_BACKGROUND_COMPILE"

_background: dict = {}


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def compile_in_background(models: Iterable[str]) -> tuple[str, ...]:
    """Start a child process compiling each cold model kernel into the disk cache.

    Only where the cache can be written, there is a second CPU, and ``BACKGROUND`` is not
    ``0``. :func:`tetherdeploy.core.integrate.compile_kernel` waits for the child of its
    model (then loads the kernel from the cache) instead of compiling it a second time:
    the core calls :func:`wait_for_background` through the hook of
    :mod:`tetherdeploy.core.background`, which this function sets.
    Children still running at exit are stopped (they write nothing half-done: Numba
    writes its cache files by rename). Returns the models started.
    """
    if os.environ.get(BACKGROUND, "1") == "0" or _cpus() < 2 or not cache_dir()["writable"]:
        return ()
    from tetherdeploy.core import background

    background.set_waiter(wait_for_background)
    started = []
    for name in models:
        if name not in _model_names() or name in _background:
            continue
        code = ("from tetherdeploy.compile_cache import _compile_model; "
                f"_compile_model({name!r})")
        try:
            child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError:
            continue
        _background[name] = child
        atexit.register(_stop, child)
        started.append(name)
    return tuple(started)


def _stop(child) -> None:
    if child.poll() is None:
        child.terminate()
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()


def _compile_model(name: str) -> None:
    """Compile (or load) a model's integrator kernel: the child's whole job."""
    from tetherdeploy.core import integrate

    spec = _model(name)
    integrate.compile_kernel(spec.rhs, spec.monitor, n_states=spec.size, wait=False)


def wait_for_background(rhs, timeout: float = 300.0) -> None:
    """Wait for the child compiling the kernel of the model of ``rhs``, if one runs.

    While it still runs, this process compiles (or loads) the small kernels of the run's
    summary first (:func:`warm_summary`): they would be compiled after the flight anyway,
    one after the other (about 2 s cold), and the wait is idle time.
    """
    for name, child in list(_background.items()):
        if _model(name).rhs is rhs:
            if child.poll() is None:
                warm_summary()
            try:
                child.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _stop(child)
            _background.pop(name, None)


_warmed: list = []


def warm_summary() -> None:
    """Compile (or load) the small kernels of a run's tabulation and summary, once.

    Called through their wrappers on small inputs, which fix the argument types, so that
    the signatures are those of a run's calls.
    """
    if _warmed:
        return
    _warmed.append(True)
    import numpy as np

    from tetherdeploy.core import clearance, run_reductions, sampled, spectrum
    from tetherdeploy.core.models import reel_table

    t = np.linspace(0.0, 1.0, 8)
    x = np.sin(7.0 * t)
    spectrum.detrended_windowed(t, x, x)
    spectrum.padded_dft_magnitudes(x, np.arange(3), 64)
    run_reductions.reduce_run(t, x, x, x, x, x, x, 0.5, 0.1)
    flags = np.zeros(t.size, bool)
    run_reductions.reel_reductions(t, x, x, x, flags, flags)
    sampled.gradient(x, t)
    table, grid = reel_table.build_table(t, [(x, x, x)])
    reel_table.programs_at(table, grid, 0, t)
    sampled.program_values(table, grid, 0, t)
    clearance.clearance_series(t, x + 2.0, x, x, (0.1, 0.0, 0.0), 1e-3, 1.0, 1.0)
