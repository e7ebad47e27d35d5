"""Write every output file whole or not at all, and never through a planted link.

Every file the package writes (CSV, TOML, JSON, Markdown, HTML, PNG/PDF figures,
netCDF, the batches and manifest of a partial store) goes through this module:

* the data go to a new temporary file in the target's own folder, created with
  ``O_CREAT | O_EXCL | O_NOFOLLOW`` (a name planted there, link or file, is never
  opened), flushed and ``fsync``-ed, then renamed over the target with
  :func:`os.replace`. A rename replaces a symbolic link at the target itself: the file
  it pointed to is left untouched;
* the temporary file is created with mode ``0o666`` and the process's umask applies,
  as for any file a program creates: 0644 under the usual umask 022, the same for
  every output (a temporary file from :mod:`tempfile` would be 0600);
* any failure (a full disk, a quota, permissions, an exception of the caller's
  writer) removes the temporary file and raises an :class:`OSError` whose
  ``filename`` is the target: the error line names the file the user asked for,
  never a temporary one, and the target is either the whole new file or the old one.

:func:`remove_file` deletes a file without following a link (the link goes, not
what it points to), and refuses a folder.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "TEMPORARY_SUFFIX",
    "make_folder",
    "open_for_writing",
    "remove_file",
    "save_figure",
    "temporary_path",
    "write_bytes",
    "write_text",
    "write_with",
]

#: Suffix of the temporary files (``.NAME.PID.RANDOM.writing``) that a killed process
#: may leave beside its target.
TEMPORARY_SUFFIX = ".writing"

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_BINARY = getattr(os, "O_BINARY", 0)


def _temporary_name(target: Path) -> str:
    # Short enough for any target name (NAME_MAX is 255 bytes).
    stem = target.name[:96]
    return f".{stem}.{os.getpid()}.{secrets.token_hex(4)}{TEMPORARY_SUFFIX}"


def _create_temporary(target: Path, folder: Path | None = None, mode: str = "wb",
                      encoding: str | None = None,
                      newline: str | None = None) -> tuple[IO[Any], Path]:
    """Create and open a new empty file for `target` in `folder` (default: its own).

    The file object owns its descriptor from the moment it exists: a Ctrl-C that lands
    right after ``open`` returns drops the object, which closes its own descriptor once.
    (Opening a bare descriptor first and closing it by hand on failure closed it twice
    then: the second close failed with "Bad file descriptor", which replaced the
    KeyboardInterrupt, or closed a descriptor another thread had just been given.)
    """
    folder = target.parent if folder is None else folder
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC | _BINARY

    def opener(name: str, _flags: int) -> int:
        return os.open(name, flags, 0o666)

    text = {} if mode == "wb" else {"encoding": encoding or "utf-8", "newline": newline}
    for _ in range(100):
        tmp = folder / _temporary_name(target)
        try:
            return open(tmp, mode, opener=opener, **text), tmp  # noqa: SIM115
        except FileExistsError:
            continue
        except BaseException:
            _discard(tmp)
            raise
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(target))


def _named(exc: OSError, target: Path) -> OSError:
    """Return `exc` as an OSError of the same errno that names `target`."""
    return OSError(exc.errno, exc.strerror or str(exc), str(target))


def _discard(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _sync_folder(folder: Path) -> None:
    """Make a rename in `folder` durable (best effort: not every system allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _CLOEXEC)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def _renamed_into_place(tmp: Path, target: Path) -> Iterator[None]:
    """Rename the temporary file `tmp` over `target` when the block succeeds.

    On any failure, in the block or in the rename, `tmp` is removed; an
    :class:`OSError` is raised again naming `target`. The folder is synced after the
    rename, so that the new name survives a crash.
    """
    try:
        yield
        os.replace(tmp, target)
    except OSError as exc:
        _discard(tmp)
        raise _named(exc, target) from None
    except BaseException:
        _discard(tmp)
        raise
    _sync_folder(target.parent)


@contextlib.contextmanager
def open_for_writing(path: str | os.PathLike, mode: str = "wb", *,
                     encoding: str | None = None, newline: str | None = None,
                     folder: str | os.PathLike | None = None) -> Iterator[IO[Any]]:
    """Open a new file that replaces `path` when the ``with`` block ends without error.

    Parameters
    ----------
    path : str or path-like
        The file to write. A symbolic link there is replaced, never written through.
    mode : {"wb", "w"}
        Binary or text.
    encoding, newline : str, optional
        As for :func:`open` in text mode (default encoding UTF-8).
    folder : str or path-like, optional
        Where the temporary file goes; default the folder of `path`. It must be on the
        same file system.

    Raises
    ------
    OSError
        With ``filename`` the target, when the file cannot be written or renamed; the
        temporary file is removed and the target is unchanged.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    target = Path(path)
    try:
        fh, tmp = _create_temporary(target, None if folder is None else Path(folder),
                                    mode, encoding, newline)
    except OSError as exc:
        raise _named(exc, target) from None
    with _renamed_into_place(tmp, target), fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())


def write_bytes(path: str | os.PathLike, data: bytes, *,
                folder: str | os.PathLike | None = None) -> Path:
    """Write `data` to `path`, whole or not at all (see :func:`open_for_writing`)."""
    with open_for_writing(path, "wb", folder=folder) as fh:
        fh.write(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str, *, encoding: str = "utf-8") -> Path:
    """Write `text` to `path`, whole or not at all (see :func:`open_for_writing`)."""
    with open_for_writing(path, "w", encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def save_figure(fig, path: str | os.PathLike, **savefig_kwargs: Any) -> Path:
    """Render a Matplotlib figure in memory and write it to `path` whole.

    The format follows the suffix of `path` unless ``format=`` is given; other keyword
    arguments go to ``fig.savefig`` (``dpi=...``). The figure is not closed.
    """
    path = Path(path)
    savefig_kwargs.setdefault("format", path.suffix.lstrip(".").lower() or "png")
    buffer = io.BytesIO()
    fig.savefig(buffer, **savefig_kwargs)
    return write_bytes(path, buffer.getvalue())


@contextlib.contextmanager
def temporary_path(path: str | os.PathLike, *,
                   folder: str | os.PathLike | None = None) -> Iterator[Path]:
    """Yield the name of a new empty file to write, renamed over `path` on success.

    For writers that need a file name rather than an open file (HDF5, netCDF). The
    file is created here (``O_EXCL``, never following a link) before the writer opens
    it, synced and renamed when the block ends; on any failure it is removed and an
    :class:`OSError` names `path`.
    """
    target = Path(path)
    try:
        fh, tmp = _create_temporary(target, None if folder is None else Path(folder))
    except OSError as exc:
        raise _named(exc, target) from None
    fh.close()
    with _renamed_into_place(tmp, target):
        yield tmp
        fd = os.open(tmp, os.O_RDONLY | _NOFOLLOW | _CLOEXEC)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_with(path: str | os.PathLike, write: Callable[[Path], object], *,
               folder: str | os.PathLike | None = None) -> Path:
    """Call ``write(tmp)`` on a new temporary file, then rename it over `path`."""
    with temporary_path(path, folder=folder) as tmp:
        write(tmp)
    return Path(path)


def make_folder(path: str | os.PathLike) -> Path:
    """Create the folder `path` (its parent must exist); a link there is replaced.

    For a folder the package names inside an output folder (``report_figures``): a
    symbolic link planted at that name is removed and a real folder made, so the files
    never land where the link pointed. A file there raises ``FileExistsError``.
    """
    path = Path(path)
    if path.is_symlink():
        os.unlink(path)
    try:
        path.mkdir()
    except FileExistsError:
        if not path.is_dir() or path.is_symlink():
            raise
    return path


def remove_file(path: str | os.PathLike, *, missing_ok: bool = True) -> None:
    """Delete the file or link `path`; a link goes, the file it points to stays.

    Raises
    ------
    IsADirectoryError
        `path` is a folder (a real one, not a link to one): it is left alone.
    """
    path = Path(path)
    try:
        os.unlink(path)  # unlink never follows a final symbolic link
    except FileNotFoundError:
        if not missing_ok:
            raise
    except (IsADirectoryError, PermissionError) as exc:
        # Linux says EISDIR, macOS EPERM for a folder.
        if exc.errno == errno.EPERM and not path.is_dir():
            raise
        raise IsADirectoryError(errno.EISDIR, "is a folder, not removed", str(path)) from None
