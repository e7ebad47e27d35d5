"""Write a dataset to a netCDF file so that a failed write leaves nothing behind.

HDF5 keeps a file it failed to write open, and flushing it again at interpreter exit
can crash the process (a full disk ended ``simulate --out`` in a segmentation fault).
So a dataset of modest size is encoded in memory first, and only plain bytes go to
disk, through :mod:`tetherdeploy.output_files`: to a new temporary file beside the
target, renamed into place once complete (a link at the target is replaced, never
written through; the file gets the permissions of any new file, 0644 under umask
022). A full disk or a refused write is then an ordinary ``OSError`` naming the
target, and the temporary file is removed; the target is either the whole new file or
untouched.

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
from collections.abc import Iterator
from pathlib import Path

from tetherdeploy.output_files import write_bytes

__all__ = ["encode_netcdf", "write_netcdf"]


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


def write_netcdf(ds, path: str | os.PathLike) -> Path:
    """Write the dataset ``ds`` to ``path`` (netCDF-4 via h5netcdf), all or nothing."""
    return write_bytes(path, encode_netcdf(ds))
