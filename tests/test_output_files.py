"""Output files: written whole through a new file and a rename, never through a link.

The unit tests cover :mod:`tetherdeploy.output_files`; the command-line tests check
what users see: under umask 022 every output of ``run``, ``simulate``, ``sweep``,
``montecarlo`` and ``pareto`` is a regular file of mode 0644, and a link planted in
the output folder is replaced while the file it pointed to is left as it was.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import pytest

from tetherdeploy import output_files
from tetherdeploy.cli import main


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def mode_of(path: Path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


def test_a_link_at_the_target_is_replaced_and_its_file_left_alone(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "precious.txt"
    victim.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    for name, write in [("a.csv", lambda p: output_files.write_text(p, "new")),
                        ("b.png", lambda p: output_files.write_bytes(p, b"new")),
                        ("c.nc", lambda p: output_files.write_with(
                            p, lambda tmp: Path(tmp).write_bytes(b"new")))]:
        (out / name).symlink_to(victim)
        write(out / name)
        assert not (out / name).is_symlink() and (out / name).read_bytes() == b"new"
        assert victim.read_text() == "keep me"
    assert sorted(p.name for p in out.iterdir()) == ["a.csv", "b.png", "c.nc"]


def test_a_dangling_link_is_replaced_not_followed(tmp_path):
    link = tmp_path / "law.csv"
    link.symlink_to(tmp_path / "elsewhere.csv")
    output_files.write_text(link, "t\n")
    assert not (tmp_path / "elsewhere.csv").exists() and link.read_text() == "t\n"


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_the_mode_is_that_of_a_new_file_under_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        output_files.write_bytes(tmp_path / "a.nc", b"x")
        output_files.write_with(tmp_path / "b.nc", lambda tmp: Path(tmp).write_bytes(b"x"))
        with output_files.open_for_writing(tmp_path / "c.csv", "w") as fh:
            fh.write("x")
    finally:
        os.umask(old)
    for name in ("a.nc", "b.nc", "c.csv"):
        assert mode_of(tmp_path / name) == mode, name


def test_a_failed_writer_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "report.md"
    target.write_text("old")

    class Boom(Exception):
        pass

    with pytest.raises(Boom), output_files.open_for_writing(target, "w") as fh:
        fh.write("half")
        raise Boom
    with pytest.raises(OSError) as info:
        output_files.write_with(target, lambda tmp: (_ for _ in ()).throw(
            OSError(errno.EDQUOT, os.strerror(errno.EDQUOT), str(tmp))))
    assert info.value.filename == str(target) and info.value.errno == errno.EDQUOT
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == [
        "report.md"]


@pytest.mark.parametrize("mode", ["wb", "w"])
def test_ctrl_c_right_after_the_temporary_opens_stays_a_ctrl_c(tmp_path, monkeypatch, mode):
    """A KeyboardInterrupt the moment ``open`` returns (as a signal can land there):
    the Ctrl-C escapes, the old file stays, no temporary is left, and the descriptor is
    closed once, by the dropped file object (closing it again by hand raised "Bad file
    descriptor" in place of the KeyboardInterrupt: a study's Ctrl-C then ended in a
    StoreError)."""
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    real_open = open
    opened = []

    def interrupted_open(*args, **kwargs):
        fh = real_open(*args, **kwargs)
        opened.append(fh.fileno())
        del fh  # dropped as the interpreter drops it: its descriptor is closed now
        raise KeyboardInterrupt

    monkeypatch.setattr(output_files, "open", interrupted_open, raising=False)
    with pytest.raises(KeyboardInterrupt):
        with output_files.open_for_writing(target, mode) as fh:
            fh.write(b"new" if mode == "wb" else "new")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]
    assert len(opened) == 1


def test_a_target_name_of_255_bytes_is_written(tmp_path):
    target = tmp_path / ("x" * 251 + ".csv")
    output_files.write_text(target, "ok")
    assert target.read_text() == "ok"


def test_make_folder_replaces_a_planted_link(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    link = tmp_path / "report_figures"
    link.symlink_to(outside, target_is_directory=True)
    folder = output_files.make_folder(link)
    output_files.write_bytes(folder / "law.png", b"png")
    assert not link.is_symlink() and (link / "law.png").read_bytes() == b"png"
    assert list(outside.iterdir()) == []
    assert output_files.make_folder(link) == link  # exists: fine
    (tmp_path / "file").write_text("x")
    with pytest.raises(FileExistsError):
        output_files.make_folder(tmp_path / "file")


def test_remove_file_removes_a_link_not_its_target(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("keep")
    link = tmp_path / "link"
    link.symlink_to(victim)
    output_files.remove_file(link)
    assert not link.is_symlink() and victim.read_text() == "keep"
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "f").write_text("keep")
    dir_link = tmp_path / "dir_link"
    dir_link.symlink_to(folder)
    output_files.remove_file(dir_link)
    assert not dir_link.exists() and (folder / "f").read_text() == "keep"
    with pytest.raises(IsADirectoryError):
        output_files.remove_file(folder)
    output_files.remove_file(tmp_path / "missing")  # missing_ok
    with pytest.raises(FileNotFoundError):
        output_files.remove_file(tmp_path / "missing", missing_ok=False)


# --- the commands ------------------------------------------------------------------
def outputs_of(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if not p.is_dir() or p.is_symlink())


def assert_plain_0644(paths: list[Path]) -> None:
    assert paths
    for path in paths:
        info = os.lstat(path)
        assert stat.S_ISREG(info.st_mode), f"{path} is not a regular file"
        assert stat.S_IMODE(info.st_mode) == 0o644, f"{path}: {oct(info.st_mode)}"


@pytest.mark.slow
def test_run_writes_every_file_0644_and_never_through_a_planted_link(
        tmp_path, capsys, umask_022):
    outside = tmp_path / "outside"
    outside.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    planted = ["law.csv", "scenario.toml", "law.png", "law.nc", "report.html", "report.md",
               "simulation.nc"]
    for name in planted:
        (outside / name).write_text(f"outside {name}")
        (out / name).symlink_to(outside / name)
    (out / "report_figures").symlink_to(outside, target_is_directory=True)
    code = main(["run", "--out", str(out)])
    capsys.readouterr()
    assert code == 0
    for name in planted:
        assert (outside / name).read_text() == f"outside {name}", name
    assert sorted(p.name for p in outside.iterdir()) == sorted(planted)
    written = outputs_of(out)
    assert {p.name for p in written} >= {*planted, "fig12_spin_ripple.png",
                                         "fig13_trajectory_3d.png"}
    assert any(p.parent.name == "report_figures" for p in written)
    assert_plain_0644(written)
    assert not [p for p in written if p.name.endswith(".writing")]


@pytest.mark.slow
def test_the_studies_write_their_files_0644(tmp_path, capsys, umask_022):
    runs = [
        ["simulate", "--out", str(tmp_path / "sim" / "sim.nc")],
        ["sweep", "--param", "deployment.turns=60,70", "--serial", "--quiet", "--out",
         str(tmp_path / "sweep" / "s.nc")],
        ["montecarlo", "--runs", "2", "--seed", "1", "--serial", "--quiet", "--out",
         str(tmp_path / "mc" / "mc.nc"), "--figures", str(tmp_path / "mc" / "figs")],
        ["pareto", "--objectives", "max_reel_speed,-deployment.turns", "--vary",
         "deployment.turns=45:90", "--points", "8", "--out", str(tmp_path / "p" / "f.nc"),
         "--figure", str(tmp_path / "p" / "f.png")],
    ]
    for argv in runs:
        folder = Path(argv[argv.index("--out") + 1]).parent
        folder.mkdir()
        code = main(argv)
        capsys.readouterr()
        assert code in (0, 1), argv
        written = outputs_of(folder)
        assert_plain_0644(written)
        assert not [p for p in written if ".partial" in str(p)], written
