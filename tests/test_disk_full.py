"""A real full disk: a 2-MB tmpfs (where the test may mount one) under sweep and simulate.

Skipped where mounting is not allowed (not root, or no CAP_SYS_ADMIN); the simulated
ENOSPC cases of tests/test_result_store.py and tests/test_cli_contract.py run anyway.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest


@pytest.fixture
def small_disk(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)],
                          capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here: " + done.stderr.decode().strip())
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


def _run(*args, timeout=120):
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "tetherdeploy", *args], capture_output=True,
                          text=True, timeout=timeout)
    return done, time.perf_counter() - start


def test_sweep_into_a_full_disk_ends_with_one_line_and_exit_3(small_disk: Path):
    # 46 x 11 points with programs at 201 samples: about 8 MB, four times the disk.
    done, _ = _run("sweep", "--param", "deployment.turns=45:90:46",
                   "--param", "deployment.duration=30:80:11", "--serial", "--quiet",
                   "--out", str(small_disk / "big.nc"))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 3, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert "disk" in lines[0] or "space" in lines[0]
    assert not (small_disk / "big.nc").exists()
    assert not list(small_disk.rglob("*.writing"))


def test_simulate_into_a_full_disk_ends_with_one_line_and_exit_3(small_disk: Path):
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * (2 * 1024 * 1024 - 64 * 1024))  # leave 64 kB
    done, _ = _run("simulate", "--out", str(small_disk / "run.nc"))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 3, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr


def test_a_failed_write_names_the_target_and_leaves_nothing(tmp_path, monkeypatch):
    import errno
    import os

    from tetherdeploy import netcdf_files

    real = os.fdopen

    class Full:
        def __init__(self, fd, mode):
            self.fh = real(fd, mode)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def write(self, data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "a temporary file")

    monkeypatch.setattr(netcdf_files.os, "fdopen", Full)
    target = tmp_path / "out.nc"
    with pytest.raises(OSError, match="No space left on device") as info:
        netcdf_files.write_bytes_atomically(b"netCDF", target)
    assert info.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []
