"""Run a batched study so that it keeps its results as it goes and resumes when stopped.

:func:`run_batched` is the one entry point: it splits ``n_items`` into batches, runs a
batch function on an executor (:mod:`tetherdeploy.executors`), and returns the results
assembled in item order. Given a :class:`ResultStore`, every finished batch is written
at once to ``OUTPUT.partial/`` (one ``.npz`` per batch, written to a temporary file and
renamed, so a kill never leaves a half-written batch, and its SHA-256 recorded in the
manifest: a batch file that does not match is discarded and computed again; so is one
that does not fit the study: items outside it or not those of its name, another
study's fingerprint, other variables, types or shapes, items overlapping another
batch, pickled objects (never loaded), or items whose status says OK that hold only
NaN). A missing or unreadable manifest is rebuilt from the batch files, each of which
names its items and its study. No link is ever followed: a partial directory that is
a link is refused (``restart=True`` removes the link, not what it points to), and only
the store's own files are deleted. Started again with the same
inputs after Ctrl-C, a killed worker or a killed process, it loads what is done,
computes only the rest, and returns exactly what an uninterrupted run returns. The
caller writes the final file through :meth:`ResultStore.finalize` (to a temporary file
in the partial directory, then renamed), which removes the partial directory only once
that file is in place. Disk-full and permission failures raise a one-line
:class:`~tetherdeploy.errors.StoreError` (exit code 3) and keep the partial results;
batches whose workers died are never stored as failed items (``BatchFailedError``, an
:class:`~tetherdeploy.errors.ExecutorError`): the run stops and a re-run completes it.

Per-item outcomes travel with the results: a batch function may return a ``status``
array of integer codes (0 = OK; see ``tetherdeploy.errors.Status``) and a ``reason``
array of strings; missing ones are filled with 0 and ``""``.

Examples
--------
A sweep that writes netCDF (``evaluate_points`` is a module-level function)::

    fn = functools.partial(evaluate_points, scenario, grid_values)
    store = ResultStore("sweep.nc", fingerprint(scenario, grid_values, __version__))
    with make_executor("processes", workers=4) as executor:
        arrays = run_batched(fn, n_points, executor=executor, store=store, desc="sweep")
    store.finalize(lambda path: to_dataset(arrays).to_netcdf(path, engine="h5netcdf"))
"""

from __future__ import annotations

import collections
import contextlib
import errno
import hashlib
import io
import json
import os
import re
import shutil
import stat
import warnings
import zipfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.errors import EXIT_BAD_INPUT, ExecutorError, StoreError
from tetherdeploy.executors import (
    BatchFailure,
    BatchFn,
    Executor,
    SerialExecutor,
    auto_batch_size,
    batches,
)
from tetherdeploy.output_files import (
    TEMPORARY_SUFFIX,
    open_for_writing,
    remove_file,
    temporary_path,
)
from tetherdeploy.progress import ProgressCallback, ProgressStage

try:  # POSIX; elsewhere two runs on one store are not prevented
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

__all__ = [
    "STATUS_OK",
    "BatchFailedError",
    "FingerprintMismatchError",
    "ResultStore",
    "StoreLockedError",
    "StoredResults",
    "fingerprint",
    "run_batched",
]

STATUS_OK = 0
"""Status code of an item computed without trouble."""

_FORMAT = "tetherdeploy-partial"
# 2: a SHA-256 of every batch file in the manifest; 3: every batch names its items, its
# study's fingerprint and item count, and the manifest records the variables' schema.
_VERSION = 3
_MANIFEST = "manifest.json"
_JOURNAL = "manifest.journal"  # "NAME SHA256" lines appended as batches are saved
_JOURNAL_LINE = re.compile(r"^(items-\d+-\d+\.npz) ([0-9a-f]{64})$")
_LOCK = "lock"
_BATCH = re.compile(r"^items-(\d+)-(\d+)\.npz$")
_FAILED = re.compile(r"^failed-\d+-\d+\.txt$")
_FINAL_TMP = "final.writing"  # of format 2; removed when met
#: Keys of a batch file besides its variables (``a<i>``, ``o<i>``).
_META_KEYS = ("names", "items", "fingerprint")


def _store_file(name: str) -> bool:
    """Tell whether `name` is a file that the store writes into its directory."""
    return (name in (_MANIFEST, _JOURNAL, _LOCK, _FINAL_TMP) or bool(_BATCH.match(name))
            or bool(_FAILED.match(name))
            or (name.startswith(".") and name.endswith((TEMPORARY_SUFFIX, ".tmp"))))


class FingerprintMismatchError(StoreError):
    """The partial results on disk belong to a study with other inputs.

    Bad input rather than a fault (exit code 2): run with the same inputs to resume, or
    with ``restart=True`` to discard them.
    """

    exit_code = EXIT_BAD_INPUT


class StoreLockedError(StoreError):
    """Another process is running the same study into the same partial directory."""


class BatchFailedError(ExecutorError):
    """Whole batches failed (an exception escaped ``fn``, or a worker died).

    The other batches ran to the end and, with a store, are saved; running the study
    again retries only the failed ones.

    Attributes
    ----------
    failures : list of (range, BatchFailure)
        The items of each failed batch and what went wrong.
    """

    def __init__(self, failures: list[tuple[range, BatchFailure]], message: str) -> None:
        super().__init__(message)
        self.failures = failures


def fingerprint(*parts: Any) -> str:
    """Hash the inputs that determine a study's results into a hex digest.

    The digest is ``dask.base.tokenize(*parts)`` with deterministic hashing enforced:
    it is the same in every process and on every machine with the same Dask version.
    Two calls agree exactly when their parts have the same values: numbers (an int
    differs from the equal float, ``0.0`` from ``-0.0``), strings, NumPy arrays (dtype,
    shape and bytes), lists, tuples, dicts (in any order), sets, enums, paths and
    dataclasses of those. Include whatever changes the results (scenario, grid, model,
    seed, and the package version), and leave out what does not (executor, worker
    count, batch size).

    Another Dask version may hash the same inputs differently: the store then refuses
    the old partial results as another study's (a refusal, never a wrong resume).

    Returns
    -------
    str
        A hex digest (32 characters).

    Raises
    ------
    TypeError
        A part cannot be hashed deterministically (an arbitrary object).
    """
    import dask
    from dask.base import tokenize

    try:
        with dask.config.set({"tokenize.ensure-deterministic": True}):
            return tokenize(*parts)
    except Exception as exc:  # dask.tokenize.TokenizationError, a RuntimeError
        bad = next((p for p in parts if not _hashable(p)), parts)
        raise TypeError(
            f"cannot fingerprint a {type(bad).__qualname__}: pass the values it is built "
            "from (numbers, strings, arrays, lists, dicts, dataclasses)"
        ) from exc


def _hashable(part: Any) -> bool:
    import dask
    from dask.base import tokenize

    try:
        with dask.config.set({"tokenize.ensure-deterministic": True}):
            tokenize(part)
    except Exception:  # noqa: BLE001 - any failure means "not this part"
        return False
    return True


def _atomic_write(path: Path, data: bytes) -> str:
    """Write beside the target then rename: a kill leaves the old file or the new one.

    Goes through :mod:`tetherdeploy.output_files` (a new temporary file, never a link
    followed). Returns the SHA-256 of `data`.
    """
    with open_for_writing(path, "wb") as f:
        f.write(data)
    return hashlib.sha256(data).hexdigest()


def _open_no_follow(path: Path) -> int:
    """Open the regular file `path` for reading, refusing a link or a special file."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0)
                 | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0))
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OSError(errno.EINVAL, "not a regular file", str(path))
    return fd


class ResultStore:
    """The finished batches of one study, kept in ``OUTPUT.partial/`` until it is done.

    Parameters
    ----------
    output : str or path-like
        The study's final output file, ``FILE.nc``; the batches live in
        ``FILE.nc.partial/`` beside it.
    fingerprint : str
        Identifies the study's inputs, see :func:`fingerprint`. Partial results with
        another fingerprint are refused (:class:`FingerprintMismatchError`).
    restart : bool, optional
        Discard whatever partial results are on disk and start over.

    Notes
    -----
    :func:`run_batched` opens the store (taking a lock, so that two runs cannot write
    one study) and leaves it open on success; :meth:`finalize` writes the final file and
    removes the directory. Use the store as a context manager, or call :meth:`close`, to
    release the lock without finalizing.

    The store never follows a symbolic link: a partial directory that is a link is
    refused (``restart=True`` removes the link, not what it points to), links planted
    in place of its files are removed, not written through, and it deletes only the
    files it writes itself (batches, manifest, journal, lock, failure notes and its
    temporary files).
    """

    def __init__(self, output: str | os.PathLike, fingerprint: str, *, restart: bool = False):
        if not isinstance(fingerprint, str) or not fingerprint:
            raise TypeError(
                f"fingerprint must be a non-empty str (use result_store.fingerprint(...)), "
                f"got {fingerprint!r}"
            )
        self.output = Path(output)
        self.directory = self.output.with_name(self.output.name + ".partial")
        self.fingerprint = fingerprint
        self.restart = restart
        self.n_items: int | None = None
        self._lock_file = None
        self._checksums: dict[str, str] = {}
        self._schema: dict[str, list] | None = None
        self._wanted: dict = {}

    def __repr__(self) -> str:
        return f"ResultStore({str(self.output)!r}, fingerprint={self.fingerprint[:12]!r}...)"

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def open(self, n_items: int) -> None:
        """Create the partial directory, or check that the one on disk is this study's.

        Every batch file on disk is checked before it is used, and discarded with a
        warning (then computed again) when it does not fit: its checksum is not the
        one in the manifest (corrupted, torn, replaced, or written by a run killed
        before it recorded it); it cannot be read without unpickling; the items,
        fingerprint and item count it names are not its file name's and this study's;
        its variables' types and shapes are not the study's; it overlaps another
        batch; or items it says are OK hold nothing but NaN. Each saved batch appends
        its SHA-256 to ``manifest.journal``; opening folds the journal into
        ``manifest.json``. A missing or unreadable manifest is rebuilt from the batch
        files that name this study.

        Parameters
        ----------
        n_items : int
            Number of items in the study; part of its identity.

        Raises
        ------
        FingerprintMismatchError
            The directory holds another study's results and `restart` is false.
        StoreLockedError
            Another process has the directory open.
        StoreError
            The directory cannot be created or written (permissions, disk full), the
            output is a directory, or the partial directory is a link.
        """
        if self._lock_file is not None:
            if n_items != self.n_items:
                raise ValueError(f"store open for {self.n_items} items, not {n_items}")
            return
        if self.output.is_dir() and not self.output.is_symlink():
            raise StoreError(f"{self.output} is a directory: give the name of a file to write")
        self._make_directory()
        self._lock()
        try:
            self._check_manifest(n_items)
            self._check_batches(n_items)
            # Fold the journal into the manifest: one rewrite per run, not per batch.
            self._write_manifest()
            remove_file(self.directory / _JOURNAL)
            self._remove_stray_final_files()
        except OSError as exc:
            self.close()
            raise _store_error(f"cannot use {self.directory}", exc) from None
        except BaseException:
            self.close()
            raise
        self.n_items = n_items

    def _make_directory(self) -> None:
        try:
            info = os.lstat(self.directory)
        except FileNotFoundError:
            info = None
        except OSError as exc:
            raise _store_error(f"cannot use {self.directory}", exc) from None
        try:
            if info is not None and stat.S_ISLNK(info.st_mode):
                if not self.restart:
                    raise StoreError(
                        f"{self.directory} is a symbolic link, not a folder of partial "
                        "results this tool made: remove it, or run with restart=True, "
                        "which removes the link (not what it points to) and starts over")
                os.unlink(self.directory)
                info = None
            elif info is not None and not stat.S_ISDIR(info.st_mode):
                raise StoreError(
                    f"{self.directory} is a file, not a folder of partial results: "
                    "remove it or give another output name")
            self.directory.mkdir(parents=False, exist_ok=True)
        except FileNotFoundError:
            raise StoreError(
                f"cannot create {self.directory}: the folder {self.output.parent} does not "
                "exist"
            ) from None
        except OSError as exc:
            raise _store_error(f"cannot create {self.directory}", exc) from None

    def _entries(self) -> list[tuple[str, os.stat_result]]:
        """Return ``(name, lstat)`` of every entry of the directory (links not followed)."""
        out = []
        with os.scandir(self.directory) as it:
            for entry in it:
                with contextlib.suppress(FileNotFoundError):
                    out.append((entry.name, entry.stat(follow_symlinks=False)))
        return out

    def _discard(self, name: str, why: str) -> None:
        warnings.warn(f"discarding batch file {self.directory / name}: {why}; it is "
                      "computed again", stacklevel=4)
        self._checksums.pop(name, None)
        with contextlib.suppress(IsADirectoryError):
            remove_file(self.directory / name)

    def _check_batches(self, n_items: int) -> None:
        """Keep the batch files that fit this study; discard the others (see open)."""
        # name -> (items, schema): one batch is in memory at a time, not the study.
        kept: dict[str, tuple[range, dict]] = {}
        for name, info in self._entries():
            if name == _LOCK or name in (_MANIFEST, _JOURNAL):
                continue
            if (name.startswith(".") and name.endswith((TEMPORARY_SUFFIX, ".tmp"))) or \
                    name == _FINAL_TMP or _FAILED.match(name):
                # Left by a killed run; failed batches are retried now.
                with contextlib.suppress(IsADirectoryError):
                    remove_file(self.directory / name)
                continue
            if not _BATCH.match(name):
                continue  # not the store's: left alone
            if not stat.S_ISREG(info.st_mode):
                self._discard(name, "it is not a regular file (a link, a folder, ...)")
                continue
            expected = self._checksums.get(name)
            if expected is None:
                self._discard(name, "not in the manifest")
                continue
            try:
                data = _read_no_follow(self.directory / name)
            except OSError as exc:
                self._discard(name, f"it cannot be read ({exc.strerror or exc})")
                continue
            if hashlib.sha256(data).hexdigest() != expected:
                self._discard(name, "its checksum does not match the manifest's")
                continue
            why, items, arrays = _read_batch(name, data, self.fingerprint, n_items)
            if why:
                self._discard(name, why)
                continue
            kept[name] = (items, _schema_of(arrays))
            del arrays, data
        # The variables' types and shapes: the manifest's, else those of most items.
        if self._schema is None and kept:
            weights: collections.Counter = collections.Counter()
            for items, schema in kept.values():
                weights[json.dumps(schema)] += len(items)
            self._schema = json.loads(weights.most_common(1)[0][0])
        for name, (_, schema) in list(kept.items()):
            why = _unlike(self._schema, schema) if self._schema is not None else ""
            if why:
                del kept[name]
                self._discard(name, why)
        # Batches that overlap: a run never writes them, and which one holds the true
        # items cannot be told; all of them go, and their items are computed again.
        group: list[tuple[str, range]] = []
        group_stop = 0
        for name, items in sorted(((n, v[0]) for n, v in kept.items()),
                                  key=lambda nv: (nv[1].start, nv[1].stop)):
            if group and items.start >= group_stop:
                self._discard_overlapping(group, kept)
                group = []
            group.append((name, items))
            group_stop = max(group_stop, items.stop) if len(group) > 1 else items.stop
        self._discard_overlapping(group, kept)
        for name in [name for name in self._checksums if name not in kept]:
            del self._checksums[name]
        if not kept:
            self._schema = None  # the first batch saved sets it

    def _discard_overlapping(self, group: list[tuple[str, range]], kept: dict) -> None:
        if len(group) < 2:
            return
        span = f"{group[0][1].start}..{max(items.stop for _, items in group) - 1}"
        for name, items in group:
            del kept[name]
            self._discard(name, f"its items {items.start}..{items.stop - 1} overlap "
                          f"another batch's (items {span})")

    def _remove_stray_final_files(self) -> None:
        # Final files of runs killed while writing them, beside the output.
        stem = re.escape(self.output.name[:96])
        pattern = re.compile(rf"^\.{stem}\.(\d+)(\.[0-9a-f]+)?\.writing$")
        for path in self.output.parent.iterdir():
            match = pattern.match(path.name)
            if match and not _pid_alive(int(match[1])):
                with contextlib.suppress(OSError):
                    remove_file(path)

    def _lock(self) -> None:
        path = self.directory / _LOCK
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | \
            getattr(os, "O_CLOEXEC", 0)
        try:
            try:
                fd = os.open(path, flags, 0o666)
            except OSError as exc:
                if exc.errno != errno.ELOOP:
                    raise
                os.unlink(path)  # a link planted in its place: the link goes, not its target
                fd = os.open(path, flags | os.O_EXCL, 0o666)
        except OSError as exc:
            raise _store_error(f"cannot use {self.directory}", exc) from None
        lock_file = os.fdopen(fd, "r+")  # held until close()
        if fcntl is not None:
            try:
                fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                lock_file.seek(0)
                owner = lock_file.read(32).strip() or "?"
                lock_file.close()
                raise StoreLockedError(
                    f"{self.directory} is in use by another run (pid {owner}); wait for it "
                    "to end, or stop it and run again to resume"
                ) from None
        lock_file.seek(0)
        lock_file.truncate()
        lock_file.write(str(os.getpid()))
        lock_file.flush()
        self._lock_file = lock_file

    def _identity(self, n_items: int) -> dict:
        return {
            "format": _FORMAT,
            "version": _VERSION,
            "fingerprint": self.fingerprint,
            "n_items": n_items,
        }

    def _check_manifest(self, n_items: int) -> None:
        path = self.directory / _MANIFEST
        wanted = self._identity(n_items)
        self._checksums = {}
        self._schema = None
        self._wanted = wanted
        if self.restart:
            self._clear()
            return
        batch_files = [name for name, _ in self._entries() if _BATCH.match(name)]
        try:
            found = json.loads(_read_no_follow(path, limit=64 * 2**20))
        except (OSError, ValueError, RecursionError):  # missing, a link, garbage
            found = None
        if not isinstance(found, dict) or found.get("format") != _FORMAT or \
                not isinstance(found.get("batches", {}), dict):
            if batch_files:
                self._rebuild_manifest(batch_files, n_items)
            return
        checksums = found.pop("batches", {})
        schema = found.pop("schema", None)
        if found == wanted:
            self._checksums = {str(k): str(v) for k, v in checksums.items()}
            if _valid_schema(schema):
                self._schema = schema
            self._read_journal()
            return
        raise FingerprintMismatchError(_mismatch_message(self.directory, found, wanted))

    def _rebuild_manifest(self, batch_files: list[str], n_items: int) -> None:
        """Vouch again for the batch files that name this study (the manifest is lost)."""
        foreign = 0
        for name in batch_files:
            try:
                data = _read_no_follow(self.directory / name)
            except OSError:
                continue  # discarded by _check_batches: not in the manifest
            why, _, _ = _read_batch(name, data, self.fingerprint, n_items)
            if why:
                foreign += 1
            else:
                self._checksums[name] = hashlib.sha256(data).hexdigest()
        if not self._checksums and foreign:
            raise FingerprintMismatchError(
                f"{self.directory} has no readable {_MANIFEST} and none of its "
                f"{len(batch_files)} batch files is of this study: run with restart=True, "
                f"which discards them, to start over")
        warnings.warn(
            f"{self.directory / _MANIFEST} is missing or unreadable: rebuilt from the "
            f"{len(self._checksums)} batch files of this study there"
            + (f" ({foreign} others discarded)" if foreign else ""), stacklevel=4)

    def _read_journal(self) -> None:
        try:
            text = _read_no_follow(self.directory / _JOURNAL).decode(errors="replace")
        except OSError:
            return
        for line in text.splitlines():  # a line torn by a kill matches nothing
            match = _JOURNAL_LINE.match(line)
            if match:
                self._checksums[match[1]] = match[2]

    def _write_manifest(self) -> None:
        manifest = {**self._wanted, "batches": dict(sorted(self._checksums.items()))}
        if self._schema is not None:
            manifest["schema"] = self._schema
        _atomic_write(self.directory / _MANIFEST, json.dumps(manifest, indent=1).encode())

    def _clear(self) -> None:
        """Delete the store's own files (never following a link); leave anything else."""
        for name, _ in self._entries():
            if name != _LOCK and _store_file(name):
                with contextlib.suppress(IsADirectoryError):
                    remove_file(self.directory / name)

    def close(self) -> None:
        """Release the lock; the partial results stay on disk. Idempotent."""
        lock_file, self._lock_file = self._lock_file, None
        if lock_file is not None:
            lock_file.close()  # closing the file releases the flock

    def _require_open(self) -> int:
        if self._lock_file is None or self.n_items is None:
            raise RuntimeError(f"{self!r} is not open: call open(n_items) first")
        return self.n_items

    def done(self) -> list[range]:
        """Return the item ranges of the batches stored (and checked), in item order."""
        self._require_open()
        found = []
        for name in self._checksums:
            match = _BATCH.match(name)
            if match:
                found.append(range(int(match[1]), int(match[2])))
        return sorted(found, key=lambda r: r.start)

    def missing(self) -> list[range]:
        """Return the maximal runs of items that no batch on disk holds, in order."""
        n_items = self._require_open()
        gaps, cursor = [], 0
        for items in self.done():
            if items.start > cursor:
                gaps.append(range(cursor, items.start))
            cursor = max(cursor, items.stop)
        if cursor < n_items:
            gaps.append(range(cursor, n_items))
        return gaps

    def _batch_path(self, items: range) -> Path:
        return self.directory / f"items-{items.start:09d}-{items.stop:09d}.npz"

    def save(self, items: range, arrays: Mapping[str, np.ndarray]) -> None:
        """Write one finished batch, atomically.

        Parameters
        ----------
        items : range
            The batch's item indices.
        arrays : mapping of str to numpy.ndarray
            Its results, items along axis 0; no object arrays.
        """
        n_items = self._require_open()
        names = list(arrays)
        # Names go in an array of their own: any string is then a valid variable name.
        payload: dict[str, np.ndarray] = {}
        for i, name in enumerate(names):
            arr = np.asarray(arrays[name])
            if arr.dtype.kind == "U" and arr.ndim == 1:
                # Ragged UTF-8 (bytes a<i> and offsets o<i>), not fixed width: a batch
                # whose longest reason has 196 characters would take 784 B a point.
                payload[f"a{i}"], payload[f"o{i}"] = _ragged(arr)
            else:
                payload[f"a{i}"] = arr
        payload["names"] = np.array(names, dtype=str)
        # Self-describing: a batch copied under another name, or from another study, is
        # told apart, and a lost manifest can be rebuilt.
        payload["items"] = np.array([items.start, items.stop, n_items], dtype=np.int64)
        payload["fingerprint"] = np.array(self.fingerprint)
        path = self._batch_path(items)
        try:
            buffer = io.BytesIO()
            np.savez(buffer, **payload)
            digest = _atomic_write(path, buffer.getvalue())
            # The batch counts once its checksum is in the manifest; a kill in between
            # leaves a file that the next run discards.
            self._checksums[path.name] = digest
            if self._schema is None:
                self._schema = _schema_of({k: np.asarray(v) for k, v in arrays.items()})
            fd = os.open(self.directory / _JOURNAL,
                         os.O_WRONLY | os.O_APPEND | os.O_CREAT
                         | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0), 0o666)
            with os.fdopen(fd, "a") as f:
                f.write(f"{path.name} {digest}\n")
        except OSError as exc:
            raise _store_error(f"cannot save items {items.start}..{items.stop - 1} in "
                               f"{self.directory}", exc) from None

    def record_failure(self, items: range, failure: BatchFailure) -> None:
        """Note a failed batch in ``failed-START-STOP.txt``; the next run retries it."""
        self._require_open()
        path = self.directory / f"failed-{items.start:09d}-{items.stop:09d}.txt"
        text = f"{failure.reason}\n\n{failure.details}"
        with contextlib.suppress(OSError):  # only a note: the batch is retried anyway
            _atomic_write(path, text.encode("utf-8", "replace"))

    def parts(self) -> Iterator[tuple[range, dict[str, np.ndarray]]]:
        """Yield ``(items, arrays)`` of every batch on disk, in item order.

        One batch is read at a time: iterating holds one batch in memory, not the study.
        """
        for items in self.done():
            yield items, self.load(items)

    def load(self, items: range) -> dict[str, np.ndarray]:
        """Return the arrays of the batch of `items` on disk."""
        path = self._batch_path(items)
        try:
            data = _read_no_follow(path)
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                return _variables(npz)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise StoreError(
                f"cannot read {path}: it changed or went away during the run "
                f"({type(exc).__name__}); run again to resume") from None

    def nbytes(self) -> int:
        """Return the bytes of the batch files on disk."""
        return sum(os.lstat(self._batch_path(items)).st_size for items in self.done())

    def finalize(self, write: Callable[[Path], None] | None = None, *,
                 expected_bytes: int | None = None) -> None:
        """Write the final output, then remove the partial directory.

        Parameters
        ----------
        write : callable, optional
            ``write(path)`` writes the final file to `path`, a new temporary file inside
            the partial directory that is then renamed to `output` (a link there is
            replaced, not written through), so a kill never leaves a partial final file
            (nor a stray temporary one: the next run removes it with the directory).
            Without it, `output` must already exist.
        expected_bytes : int, optional
            About how large the final file will be: when the disk has less free space,
            nothing is written and :class:`StoreError` says so.

        Raises
        ------
        StoreError
            The file cannot be written (disk full, permissions, no such folder); the
            partial results stay, and running the study again writes it.
        """
        if write is not None:
            try:
                if expected_bytes is not None:
                    free = shutil.disk_usage(self.directory).free
                    if free < 1.05 * expected_bytes + 2**20:
                        raise StoreError(
                            f"cannot write {self.output}: it needs about "
                            f"{_size(expected_bytes)} and the disk has {_size(free)} free; "
                            f"the results are kept in {self.directory}: free some space "
                            "and run again to write it"
                        )
                with temporary_path(self.output, folder=self.directory) as tmp:
                    write(tmp)
            except OSError as exc:
                raise _store_error(f"cannot write {self.output}", exc,
                                   kept=self.directory) from None
        if not self.output.exists():
            raise FileNotFoundError(
                f"write {self.output} before finalize(): the partial results in "
                f"{self.directory} are the only copy"
            )
        self.close()
        self._remove_directory()

    def _remove_directory(self) -> None:
        """Remove the store's files and its directory; leave what the store did not write."""
        try:
            if stat.S_ISLNK(os.lstat(self.directory).st_mode):
                return  # open() refuses a link; one planted since is not followed
            for name, _ in self._entries():
                if _store_file(name):
                    with contextlib.suppress(IsADirectoryError):
                        remove_file(self.directory / name)
            os.rmdir(self.directory)
        except FileNotFoundError:
            pass
        except OSError as exc:
            if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                warnings.warn(f"{self.directory} is left in place: it holds files this "
                              "tool did not write", stacklevel=3)


def _ragged(strings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the UTF-8 bytes of `strings` end to end, and the offsets (n + 1) into them."""
    encoded = [s.encode("utf-8", "surrogatepass") for s in strings.tolist()]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int64)
    np.cumsum(np.fromiter(map(len, encoded), dtype=np.int64, count=len(encoded)),
              out=offsets[1:])
    return np.frombuffer(b"".join(encoded), dtype=np.uint8), offsets


def _unragged(data: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Return the str array that :func:`_ragged` encoded."""
    n = len(offsets) - 1
    if n <= 0 or offsets[-1] == 0:
        return np.full(max(n, 0), "", dtype="<U1")
    raw = data.tobytes()
    bounds = offsets.tolist()
    return np.array([raw[a:b].decode("utf-8", "surrogatepass")
                     for a, b in zip(bounds[:-1], bounds[1:], strict=True)], dtype=str)


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    raise AssertionError("unreachable")  # pragma: no cover


def _store_error(what: str, exc: OSError, kept: Path | None = None) -> StoreError:
    """Return a one-line :class:`StoreError` for an OSError (disk full, permissions)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.errno == errno.ENOSPC:
        reason = "the disk is full"
    elif exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        reason = f"permission denied ({exc.strerror})"
    advice = (f"; the results are kept in {kept}: fix this and run again to write them"
              if kept is not None else "; fix this and run again to resume")
    error = StoreError(f"{what}: {reason}{advice}")
    error.errno = exc.errno
    return error


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _read_no_follow(path: Path, limit: int | None = None) -> bytes:
    """Return the bytes of the regular file `path`; a link or a special file is refused.

    Raises ``ValueError`` when the file is larger than `limit` bytes.
    """
    fd = _open_no_follow(path)
    with os.fdopen(fd, "rb") as f:
        if limit is not None and os.fstat(f.fileno()).st_size > limit:
            raise ValueError(f"{path} is larger than {limit} bytes")
        return f.read()


def _variables(npz) -> dict[str, np.ndarray]:
    """Return the variables of an opened batch file, by name, in their saved order."""
    names = npz["names"]
    if names.ndim != 1 or names.dtype.kind != "U":
        raise ValueError("the names of the variables are not a list of strings")
    files = set(npz.files)
    return {str(name): _unragged(npz[f"a{i}"], npz[f"o{i}"]) if f"o{i}" in files
            else npz[f"a{i}"] for i, name in enumerate(names.tolist())}


def _schema_of(arrays: Mapping[str, np.ndarray]) -> dict[str, list]:
    """Return the types and trailing shapes of a batch's variables (strings: any width)."""
    return {name: ["U" if arr.dtype.kind == "U" else arr.dtype.str, list(arr.shape[1:])]
            for name, arr in arrays.items()}


def _valid_schema(schema: Any) -> bool:
    """Tell whether a manifest's ``schema`` entry is one that :func:`_schema_of` wrote."""
    return isinstance(schema, dict) and all(
        isinstance(v, list) and len(v) == 2 and isinstance(v[0], str)
        and isinstance(v[1], list) and all(isinstance(n, int) for n in v[1])
        for v in schema.values())


def _unlike(schema: Mapping[str, list], found: Mapping[str, list]) -> str:
    """Return why a batch of schema `found` does not fit `schema` (empty when it does)."""
    if list(found) != list(schema):
        return (f"its variables {sorted(found)[:8]} are not the study's "
                f"{sorted(schema)[:8]}")
    for name, (kind, shape) in schema.items():
        if found[name] != [kind, list(shape)]:
            return (f"its variable {name!r} is {found[name][0]} {tuple(found[name][1])}, "
                    f"the study's is {kind} {tuple(shape)}")
    return ""


def _read_batch(name: str, data: bytes, fingerprint: str, n_items: int
                ) -> tuple[str, range, dict[str, np.ndarray]]:
    """Read and check a batch file's bytes: ``(why it does not fit or "", items, arrays)``.

    Never unpickles: a file holding object arrays is refused unread.
    """
    match = _BATCH.match(name)
    items = range(int(match[1]), int(match[2]))
    if not 0 <= items.start < items.stop <= n_items:
        return (f"its name gives items {items.start}..{items.stop - 1}, outside the "
                f"study's {n_items} items"), items, {}
    try:
        loaded = np.load(io.BytesIO(data), allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            return "it is not an archive of arrays", items, {}
        with loaded as npz:
            if not all(key in npz.files for key in _META_KEYS):
                return "it does not name its items and study (another format)", items, {}
            meta_items, meta_study = npz["items"], npz["fingerprint"]
            arrays = _variables(npz)
    except Exception as exc:  # noqa: BLE001 - whatever a crafted file raises: discard it
        if isinstance(exc, ValueError) and "pickle" in str(exc):
            return "it holds pickled objects (never loaded)", items, {}
        return f"it cannot be read as a batch ({type(exc).__name__})", items, {}
    if meta_study.shape != () or meta_study.dtype.kind != "U" or \
            str(meta_study) != fingerprint:
        return "it is another study's", items, {}
    if meta_items.dtype.kind not in "iu" or meta_items.tolist() != \
            [items.start, items.stop, n_items]:
        return "the items it holds are not those of its name", items, {}
    n = len(items)
    for var, arr in arrays.items():
        if arr.dtype.kind not in "biufcUSMm" or arr.dtype.names is not None:
            return f"its variable {var!r} has the type {arr.dtype}", items, {}
        if arr.ndim == 0 or arr.shape[0] != n:
            return (f"its variable {var!r} has the shape {arr.shape}, not {n} items "
                    "along the first axis"), items, {}
    status, reason = arrays.get("status"), arrays.get("reason")
    if status is None or status.dtype.kind not in "iu" or status.ndim != 1:
        return "it has no integer status per item", items, {}
    if reason is None or reason.dtype.kind != "U":
        return "it has no reason per item", items, {}
    # An item that failed has a status; one that says OK but holds only NaN is not.
    floats = [a.reshape(n, -1) for a in arrays.values()
              if a.dtype.kind in "fc" and a.size]
    if floats:
        empty = np.logical_and.reduce([np.isnan(a).all(axis=1) for a in floats])
        bad = np.flatnonzero(empty & (status == STATUS_OK))
        if bad.size:
            return (f"item {items.start + int(bad[0])} (and {bad.size - 1} more) says OK "
                    "(status 0) and holds only NaN"), items, {}
    return "", items, arrays


def _mismatch_message(directory: Path, found: Mapping, wanted: Mapping) -> str:
    if found.get("format") != _FORMAT:
        what = "an unreadable or foreign manifest"
    elif found.get("version") != wanted["version"]:
        what = (f"a store of format version {found.get('version')} (this version writes "
                f"{wanted['version']})")
    elif found.get("fingerprint") != wanted["fingerprint"]:
        what = (
            f"a study with other inputs (fingerprint {str(found.get('fingerprint'))[:12]}, "
            f"this one {wanted['fingerprint'][:12]})"
        )
    else:
        what = f"a study of {found.get('n_items')} items, not {wanted['n_items']}"
    return (
        f"{directory} holds the partial results of {what}. Run again with the same inputs "
        "to resume it, or restart=True to discard it."
    )


def _normalise(result: Any, items: range) -> dict[str, np.ndarray]:
    """Check a batch function's result and add ``status`` and ``reason`` if absent."""
    if not isinstance(result, Mapping):
        raise TypeError(
            f"the batch function must return a dict of arrays, got {type(result).__qualname__}"
        )
    n = len(items)
    arrays = {}
    for name, value in result.items():
        arr = np.asarray(value)
        if name == "reason":
            arr = arr.astype(str)
        if arr.ndim == 0 or arr.shape[0] != n:
            raise ValueError(
                f"the batch function returned {name!r} with shape {arr.shape} for the "
                f"{n} items {items.start}..{items.stop - 1}: put the items along axis 0"
            )
        if arr.dtype.hasobject:
            raise TypeError(
                f"the batch function returned {name!r} as an object array: return numeric, "
                "boolean or string arrays"
            )
        arrays[str(name)] = arr
    if "status" in arrays:
        if arrays["status"].dtype.kind not in "biu":
            raise TypeError(f"status must hold integer codes, got dtype {arrays['status'].dtype}")
        arrays["status"] = arrays["status"].astype(np.int32)
    else:
        arrays["status"] = np.full(n, STATUS_OK, dtype=np.int32)
    if "reason" not in arrays:
        arrays["reason"] = np.full(n, "", dtype=str)
    return arrays


def _filled(template: Mapping[str, np.ndarray], items: range, status: int, reason: str):
    """Return placeholder results for a failed batch shaped like `template`."""
    out = {}
    for name, arr in template.items():
        shape = (len(items), *arr.shape[1:])
        kind = arr.dtype.kind
        fill = {
            "f": np.nan,
            "c": np.nan,
            "b": False,
            "U": "",
            "S": b"",
            "M": "NaT",
            "m": "NaT",
        }.get(kind, 0)
        out[name] = np.full(shape, fill, dtype=arr.dtype if kind not in "US" else kind)
    out["status"] = np.full(len(items), status, dtype=np.int32)
    out["reason"] = np.full(len(items), reason)  # dtype=str would truncate to one char
    return out


def _check_tiling(ranges: list[range], n_items: int) -> None:
    """Check that `ranges` (in item order) cover every item once."""
    cursor = 0
    for items in ranges:
        if items.start != cursor:
            raise RuntimeError(
                f"batches do not tile the items: expected item {cursor} "
                f"next, got {items.start}..{items.stop - 1}"
            )
        cursor = items.stop
    if cursor != n_items:
        raise RuntimeError(f"batches end at item {cursor}, not {n_items}")


def _check_like(first_items: range, first: Mapping[str, np.ndarray], items: range,
                arrays: Mapping[str, np.ndarray]) -> None:
    """Check that a batch has the variables, dtypes and shapes of the first one."""
    if list(arrays) != list(first):
        raise ValueError(
            f"items {items.start}..{items.stop - 1} have variables {sorted(arrays)}, "
            f"items {first_items.start}..{first_items.stop - 1} have {sorted(first)}: "
            "the batch function must return the same variables for every batch"
        )
    for name, arr in arrays.items():
        ref = first[name]
        same_kind = arr.dtype == ref.dtype or arr.dtype.kind == ref.dtype.kind == "U"
        if not same_kind or arr.shape[1:] != ref.shape[1:]:
            raise ValueError(
                f"{name!r} of items {items.start}..{items.stop - 1} is {arr.dtype} "
                f"{arr.shape[1:]}, of items {first_items.start}..: {ref.dtype} "
                f"{ref.shape[1:]}; did the code change between runs? (restart=True)"
            )


def _assemble(parts: list[tuple[range, Mapping[str, np.ndarray]]], n_items: int):
    """Concatenate batch results in item order, checking they cover every item once."""
    parts = sorted(parts, key=lambda p: p[0].start)
    _check_tiling([items for items, _ in parts], n_items)
    if not parts:
        return {"status": np.zeros(0, np.int32), "reason": np.zeros(0, dtype=str)}
    first_items, first = parts[0]
    for items, arrays in parts[1:]:
        _check_like(first_items, first, items, arrays)
    return {name: np.concatenate([arrays[name] for _, arrays in parts]) for name in first}


class StoredResults:
    """The results of a study left on disk, read one batch at a time (not gathered).

    Returned by :func:`run_batched` with ``gather=False``. Iterating yields
    ``(items, arrays)`` for every batch in item order, covering every item once: the
    stored batches, read from the store as they are reached, and the placeholders of
    failed batches (``on_batch_error="fill"``). Only one batch is in memory at a time,
    so a study of any size can be written out (e.g. to netCDF) in bounded memory. Valid
    until the store is finalized.

    Attributes
    ----------
    store : ResultStore
    n_items : int
    """

    def __init__(self, store: ResultStore, n_items: int,
                 filled: list[tuple[range, int, str]]) -> None:
        self.store = store
        self.n_items = n_items
        self._filled = filled  # (items, status, reason) of failed batches
        ranges = sorted([*store.done(), *(f[0] for f in filled)], key=lambda r: r.start)
        _check_tiling(ranges, n_items)
        self._first: tuple[range, dict[str, np.ndarray]] | None = None

    def __len__(self) -> int:
        """Return the number of batches."""
        return len(self.store.done()) + len(self._filled)

    def first(self) -> tuple[range, dict[str, np.ndarray]]:
        """Return the first stored batch ``(items, arrays)``: the variables' template."""
        if self._first is None:
            done = self.store.done()
            if not done:
                raise RuntimeError("no batch of this study is stored")
            self._first = (done[0], self.store.load(done[0]))
        return self._first

    def nbytes(self) -> int:
        """Return about how many bytes the results take on disk."""
        stored = self.store.nbytes()
        n_stored = sum(len(r) for r in self.store.done())
        return stored + (stored * (self.n_items - n_stored)) // max(n_stored, 1)

    def __iter__(self) -> Iterator[tuple[range, dict[str, np.ndarray]]]:
        if self.n_items == 0:
            return
        first_items, template = self.first()
        filled = {items.start: (items, status, reason) for items, status, reason in
                  self._filled}
        stored = {items.start: items for items in self.store.done()}
        for start in sorted([*stored, *filled]):
            if start in filled:
                items, status, reason = filled[start]
                arrays = _filled(template, items, status, reason)
            else:
                items = stored[start]
                arrays = template if items == first_items else self.store.load(items)
                _check_like(first_items, template, items, arrays)
            yield items, arrays


def run_batched(
    fn: BatchFn,
    n_items: int,
    *,
    executor: Executor | None = None,
    store: ResultStore | None = None,
    batch_size: int | None = None,
    progress: ProgressCallback | bool | None = None,
    desc: str = "",
    unit: str = "item",
    on_batch_error: str = "raise",
    failed_status: int = 5,
    gather: bool = True,
) -> dict[str, np.ndarray] | StoredResults:
    """Compute ``n_items`` independent items in batches; resume from `store` if given.

    Parameters
    ----------
    fn : callable
        ``fn(items: range) -> dict of arrays`` with the batch's items along axis 0,
        optionally with ``status`` (int codes, 0 = OK) and ``reason`` (str) arrays that
        describe each item's outcome: items that fail should be reported there, not
        raised. A module-level function, or a ``functools.partial`` of one (it is
        pickled to the workers); it must compute each item independently of the others
        in its batch, drawing random numbers from
        :func:`tetherdeploy.executors.item_rngs`, for results to be bit-identical
        across executors and batch sizes.
    n_items : int
        Number of items, >= 0.
    executor : Executor, optional
        Where the batches run; default :class:`~tetherdeploy.executors.SerialExecutor`.
        It is not closed here.
    store : ResultStore, optional
        Keep finished batches on disk and resume from them. Left open on success for
        :meth:`ResultStore.finalize`, closed on error.
    batch_size : int, optional
        Items per batch; default :func:`~tetherdeploy.executors.auto_batch_size` for
        the executor's workers. It does not change the results, and may differ between
        an interrupted run and its resumption.
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` (stage `desc`,
        items done of `n_items`) at the start and as each batch finishes; True: the
        command line's :class:`~tetherdeploy.progress.ProgressReporter` on stderr.
        Default none.
    desc : str, optional
        Name of the stage reported to `progress`.
    unit : str, optional
        What an item is, for `progress` (``"point"``, ``"run"``).
    on_batch_error : {"raise", "fill"}, optional
        What to do, once every other batch is finished, about batches that raised:
        raise :class:`BatchFailedError` (finished batches stay in the store and a
        re-run retries only the failed ones), or return them filled with NaN / 0 /
        False / ``""``, status `failed_status` and the error as reason. A batch whose
        worker died or was lost (``BatchFailure.infrastructure``) always raises: it is
        an infrastructure failure, not the items' own.
    failed_status : int, optional
        Status code of the items of a failed batch under ``"fill"``; default 5,
        ``Status.ERROR`` of :mod:`tetherdeploy.errors`.
    gather : bool, optional
        False (with a `store`): leave the results on disk and return a
        :class:`StoredResults` that reads them one batch at a time, so that this
        process's memory does not grow with `n_items` (each finished batch is written
        to the store as it arrives and dropped).

    Returns
    -------
    dict of str to numpy.ndarray, or StoredResults
        Every variable ``fn`` returned, concatenated in item order, plus ``status``
        (int32) and ``reason`` (str); with ``gather=False`` the same, batch by batch.

    Raises
    ------
    BatchFailedError
        Some batches failed and `on_batch_error` is ``"raise"``, or their workers died
        (an :class:`~tetherdeploy.errors.ExecutorError`, exit code 3).
    StoreError
        The store cannot be written (disk full, permissions).
    KeyboardInterrupt
        After stopping the executor's running batches; finished ones are on disk.
    """
    if n_items < 0:
        raise ValueError(f"n_items must be >= 0, got {n_items}")
    if on_batch_error not in ("raise", "fill"):
        raise ValueError(f"on_batch_error must be 'raise' or 'fill', got {on_batch_error!r}")
    if not gather and store is None:
        raise ValueError("gather=False needs a store: the results stay in it")
    executor = SerialExecutor() if executor is None else executor
    size = batch_size or auto_batch_size(n_items, executor.workers)
    parts: list[tuple[range, dict[str, np.ndarray]]] = []
    failures: list[tuple[range, BatchFailure]] = []
    if store is not None:
        store.open(n_items)
        runs = store.missing()
    else:
        runs = [range(n_items)] if n_items else []
    todo = [b for run in runs for b in batches(len(run), size, start=run.start)]
    # Reported at once (0 done, or what a resumed study already has): the first batch
    # may take long (a model compiled in every worker).
    bar = ProgressStage(progress, desc or "batches", n_items, unit,
                        initial=n_items - sum(len(b) for b in todo))
    try:
        with contextlib.closing(executor.map(fn, todo)) as results:
            for index, result in results:
                items = todo[index]
                if isinstance(result, BatchFailure):
                    failures.append((items, result))
                    if store is not None:
                        store.record_failure(items, result)
                else:
                    arrays = _normalise(result, items)
                    if store is not None:
                        store.save(items, arrays)
                    else:
                        parts.append((items, arrays))
                bar.advance(len(items))
        if store is not None and gather:
            # Read back what was written, so a resumed run and a straight one share a path.
            parts = list(store.parts())
    except BaseException:
        if store is not None:
            store.close()
        raise
    if failures:
        failures.sort(key=lambda f: f[0].start)
        lost = any(failure.infrastructure for _, failure in failures)
        nothing = not parts if gather else not store.done()
        if on_batch_error == "raise" or nothing or lost:
            # A batch whose worker died is never stored as failed points: stop, keep
            # the store, and let a re-run complete it.
            if store is not None:
                store.close()
            raise BatchFailedError(failures, _failure_message(failures, len(todo), store))
        if not gather:
            return StoredResults(store, n_items, [(items, failed_status, failure.reason)
                                                  for items, failure in failures])
        template = parts[0][1]
        for items, failure in failures:
            parts.append((items, _filled(template, items, failed_status, failure.reason)))
    if not gather:
        return StoredResults(store, n_items, [])
    return _assemble(parts, n_items)


def _failure_message(failures, n_batches: int, store: ResultStore | None) -> str:
    shown = "; ".join(
        f"items {items.start}..{items.stop - 1}: {failure.reason}"
        for items, failure in failures[:5]
    )
    more = f"; and {len(failures) - 5} more" if len(failures) > 5 else ""
    lost = any(failure.infrastructure for _, failure in failures)
    if store is not None:
        advice = (
            f"The other batches are saved in {store.directory}; run again with the same "
            "inputs to retry only the failed ones (details in its failed-*.txt files)."
        )
    elif lost:
        advice = "Their workers died or were lost: run again."
    else:
        advice = "Pass on_batch_error='fill' to keep their items as failed points."
    return f"{len(failures)} of {n_batches} batches failed ({shown}{more}). {advice}"
