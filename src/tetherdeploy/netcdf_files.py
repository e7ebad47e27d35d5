"""Write a dataset to a netCDF file so that a failed write leaves nothing behind.

HDF5 keeps a file it failed to write open, and flushing it again at interpreter exit
can crash the process (a full disk ended ``simulate --out`` in a segmentation fault).
So a dataset of modest size is encoded in memory first, and only plain bytes go to
disk: to a temporary file beside the target, renamed into place once complete. A full
disk or a refused write is then an ordinary ``OSError`` and the temporary file is
removed; the target is either the whole new file or untouched.

The encoding never takes a Dask lock: xarray picks its write lock by the active Dask
scheduler, and under a ``distributed`` client (a study on ``--scheduler`` or
``--dask-workers`` encodes while its client is open) that is a cluster-wide
``distributed.Lock`` named after the target, which for an in-memory buffer the
scheduler cannot hold ("Semaphore or Lock '<_io.BytesIO ...>' not known"). The datasets
written here hold NumPy arrays, encoded by this process alone, so a local lock is the
right one.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["encode_netcdf", "write_bytes_atomically", "write_netcdf"]


def encode_netcdf(ds) -> bytes:
    """Return ``ds`` (an xarray Dataset) encoded as a netCDF-4 (HDF5) file, in memory."""
    buffer = io.BytesIO()
    with _local_scheduler():
        ds.to_netcdf(buffer, engine="h5netcdf")
    return buffer.getvalue()


@contextlib.contextmanager
def _local_scheduler() -> Iterator[None]:
    """Make Dask's synchronous scheduler the active one (xarray then locks in-process)."""
    try:
        import dask
    except ImportError:  # pragma: no cover - no Dask, no distributed lock either
        yield
        return
    with dask.config.set(scheduler="synchronous"):
        yield


def write_bytes_atomically(data: bytes, path: str | os.PathLike) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder.

    Raises
    ------
    OSError
        When the folder cannot be written or the disk is full; nothing is left behind.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".writing", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # name the file the user asked for, not the temporary one
        Path(tmp).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_netcdf(ds, path: str | os.PathLike) -> Path:
    """Write the dataset ``ds`` to ``path`` (netCDF-4 via h5netcdf), all or nothing."""
    return write_bytes_atomically(encode_netcdf(ds), path)
