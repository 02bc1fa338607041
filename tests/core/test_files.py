"""Atomic output files: nothing half-written, ordinary permissions."""

import os
import stat

import numpy as np
import pytest

from polywheel._files import atomic_output
from polywheel.io import Recording, write_recording


def test_written_file_has_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        out = atomic_output(tmp_path / "a.txt", lambda p: p.write_text("x"))
    finally:
        os.umask(old)
    # 0o666 less umask 0o022, as open() would give; a bare mkstemp file would be 0o600.
    assert stat.S_IMODE(out.stat().st_mode) == 0o644
    assert out.read_text() == "x"


def test_failed_write_leaves_nothing(tmp_path):
    def broken(path):
        path.write_text("partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_output(tmp_path / "b.txt", broken)
    assert list(tmp_path.iterdir()) == []


def test_missing_folder_and_directory_target(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        atomic_output(tmp_path / "nope" / "c.txt", lambda p: None)
    with pytest.raises(IsADirectoryError, match="is a directory"):
        atomic_output(tmp_path, lambda p: None)


def test_recording_writer_uses_ordinary_permissions(tmp_path):
    rec = Recording(channels={"axlebox_1L": np.zeros(8)}, fs=8.0, speed=10.0)
    old = os.umask(0o022)
    try:
        path = write_recording(rec, tmp_path / "r.csv")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_symlink_target_is_replaced_and_the_link_kept(tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "t.txt"
    target.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    written = atomic_output(link, lambda p: p.write_text("new"))
    assert written == target.resolve()
    assert link.is_symlink() and target.read_text() == "new"
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["t.txt"]


def test_stale_file_temporaries_only_of_dead_processes_are_removed(tmp_path):
    import subprocess
    import sys

    from polywheel._files import remove_stale_temporaries

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    dead = tmp_path / f".out.json.pw{child.pid}-x1.tmp"
    alive = tmp_path / f".out.json.pw{os.getpid()}-x2.tmp"  # this very process: still writing
    other_target = tmp_path / f".other.json.pw{child.pid}-x3.tmp"
    user = tmp_path / ".out.json.backup.tmp"
    for p in (dead, alive, other_target, user):
        p.write_text("x")
        os.utime(p, (1.0, 1.0))  # long before this run
    assert remove_stale_temporaries(tmp_path / "out.json") == [dead]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in (alive, other_target, user))


def test_folder_replaceable_rules(tmp_path, monkeypatch):
    from polywheel._files import OutputRefusedError, atomic_folder, check_folder_replaceable

    check_folder_replaceable(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    check_folder_replaceable(tmp_path / "empty")
    out = atomic_folder(tmp_path / "rep", lambda d: (d / "a.txt").write_text("a"))
    check_folder_replaceable(out)  # only what polywheel wrote
    (out / "sub").mkdir()
    (out / "sub" / "mine.txt").write_text("m")
    with pytest.raises(OutputRefusedError, match=r"did not write \(sub/mine.txt\)"):
        check_folder_replaceable(out)
    monkeypatch.chdir(tmp_path / "empty")
    with pytest.raises(OutputRefusedError, match="current folder"):
        check_folder_replaceable(".")
    with pytest.raises(OutputRefusedError, match="current folder"):
        check_folder_replaceable(tmp_path)  # holds the current folder
    with pytest.raises(OutputRefusedError, match="mount point"):
        monkeypatch.chdir(tmp_path)
        check_folder_replaceable("/proc" if os.path.ismount("/proc") else "/dev")


def test_same_file_through_links_is_an_input(tmp_path):
    from polywheel._files import OutputRefusedError, check_not_an_input

    src = tmp_path / "run.csv"
    src.write_text("data")
    os.link(src, tmp_path / "hard.csv")
    with pytest.raises(OutputRefusedError, match="is the input"):
        check_not_an_input(tmp_path / "hard.csv", [src], "--json")
    check_not_an_input(tmp_path / "new.json", [src], "--json")
