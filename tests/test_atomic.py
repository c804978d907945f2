"""Atomic writes: the whole file or the old one, with the usual file mode."""

from __future__ import annotations


def test_atomic_write_gives_umask_mode_and_leaves_no_temp(tmp_path) -> None:
    import os

    from mavsurv import atomic

    old = os.umask(0o022)
    try:
        atomic.write_text(tmp_path / "a.txt", "hello")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").read_text() == "hello"
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_atomic_write_failure_keeps_old_content(tmp_path) -> None:
    import pytest

    from mavsurv import atomic

    target = tmp_path / "b.txt"
    atomic.write_text(target, "old")

    def boom(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic.write_with(target, boom)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["b.txt"]
