"""A real full disk: a 2-MB tmpfs (where the test may mount one) under sweep and simulate.

Skipped where mounting is not allowed (not root, or no CAP_SYS_ADMIN); the simulated
ENOSPC cases of tests/test_result_store.py and tests/test_cli_contract.py run anyway.
"""

from __future__ import annotations

import errno
import os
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
    lines = [ln for ln in done.stderr.strip().splitlines() if ": compiling " not in ln]
    assert done.returncode == 3, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert "disk" in lines[0] or "space" in lines[0]
    assert not (small_disk / "big.nc").exists()
    assert not list(small_disk.rglob("*.writing"))


def test_simulate_into_a_full_disk_ends_with_one_line_and_exit_3(small_disk: Path):
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * (2 * 1024 * 1024 - 64 * 1024))  # leave 64 kB
    done, _ = _run("simulate", "--quiet", "--out", str(small_disk / "run.nc"))
    lines = [ln for ln in done.stderr.strip().splitlines() if ": compiling " not in ln]
    assert done.returncode == 3, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr


class HalfWritten:
    """A file whose disk fills up halfway through the first write."""

    def __init__(self, fh):
        self.fh = fh

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def write(self, data):
        self.fh.write(data[: len(data) // 2])
        self.fh.flush()
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def fill_the_disk_at(monkeypatch, victim: str) -> None:
    """Make the disk full while the file named `victim` is written (any folder).

    The writers' low-level writes: Python's (through ``open`` in output_files) stop
    halfway with ENOSPC; a writer that takes a path (HDF5) fails at ``fsync``.
    """
    from tetherdeploy import output_files

    if not os.path.isdir("/proc/self/fd"):
        pytest.skip("needs /proc/self/fd to tell the files apart")

    def is_victim(fd: int) -> bool:
        name = os.path.basename(os.readlink(f"/proc/self/fd/{fd}"))
        return name.startswith(f".{victim}.") and name.endswith(".writing")

    real_open, real_fsync = open, os.fsync

    def fake_open(file, mode="r", *args, **kwargs):
        fh = real_open(file, mode, *args, **kwargs)
        return HalfWritten(fh) if is_victim(fh.fileno()) else fh

    def fake_fsync(fd):
        if is_victim(fd):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_fsync(fd)

    monkeypatch.setattr(output_files, "open", fake_open, raising=False)
    monkeypatch.setattr(os, "fsync", fake_fsync)


def no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if p.name.endswith((".writing", ".tmp"))]


def test_a_failed_write_names_the_target_and_leaves_nothing(tmp_path, monkeypatch):
    from tetherdeploy.output_files import write_bytes

    fill_the_disk_at(monkeypatch, "out.nc")
    target = tmp_path / "out.nc"
    with pytest.raises(OSError, match="No space left on device") as info:
        write_bytes(target, b"netCDF" * 100)
    assert info.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("victim", ["scenario.toml", "law.csv", "law.nc", "law.png"])
def test_run_into_a_full_disk_keeps_the_old_file_whole_and_names_it(
        tmp_path, monkeypatch, capsys, victim):
    from tetherdeploy.cli import main

    out = tmp_path / "out"
    out.mkdir()
    old = out / victim
    old.write_bytes(b"the previous run's file")
    fill_the_disk_at(monkeypatch, victim)
    code = main(["run", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    assert code == 3 and len(lines) == 1 and "Traceback" not in err, err
    assert f"I/O error: {old}: No space left on device" in lines[0]
    assert old.read_bytes() == b"the previous run's file"
    assert no_temporaries(out)


@pytest.mark.parametrize("victim", ["report.html", "report.md", "design_law.png"])
def test_the_report_into_a_full_disk_is_whole_or_absent(tmp_path, monkeypatch, victim):
    from types import SimpleNamespace

    from tetherdeploy import report

    figs = [SimpleNamespace(name="design_law", png=b"\x89PNG" + b"x" * 1000)]
    monkeypatch.setattr(report, "report_data", lambda *a, **k: None)
    monkeypatch.setattr(report, "render_figures", lambda data: figs)
    monkeypatch.setattr(report, "render_html",
                        lambda data, figs: "<html>" + "x" * 10_000 + "</html>")
    monkeypatch.setattr(report, "render_markdown", lambda data, figs, d: "# report\n")
    fill_the_disk_at(monkeypatch, victim)
    with pytest.raises(OSError, match="No space left on device") as info:
        report.write_report(None, tmp_path)
    assert Path(info.value.filename).name == victim
    page = tmp_path / "report.html"
    assert not page.exists() or page.read_text().endswith("</html>")
    assert not (tmp_path / victim).exists() and not list(tmp_path.rglob(victim))
    assert no_temporaries(tmp_path)


def test_a_sweep_into_a_full_disk_names_its_file_and_keeps_the_results(
        tmp_path, monkeypatch, capsys):
    from tetherdeploy.cli import main

    out = tmp_path / "s.nc"
    fill_the_disk_at(monkeypatch, "s.nc")
    argv = ["sweep", "--param", "deployment.turns=60,70", "--serial", "--quiet",
            "--out", str(out)]
    code = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ": compiling " not in ln]
    assert code == 3 and len(lines) == 1 and "Traceback" not in err, err
    assert str(out) in lines[0] and "disk is full" in lines[0]
    assert not out.exists() and no_temporaries(tmp_path)
    monkeypatch.undo()
    assert main(argv) == 0 and out.exists()
    assert not out.with_name("s.nc.partial").exists()
