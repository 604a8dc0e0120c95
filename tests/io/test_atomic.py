"""Atomic replacement: complete new file or untouched old one, never a partial file."""

from __future__ import annotations

import os
import stat

import pytest

from wetgas.io.atomic import atomic_path, atomic_write


def test_write_and_replace(tmp_path):
    p = tmp_path / "f.bin"
    with atomic_write(p) as fh:
        fh.write(b"one")
    assert p.read_bytes() == b"one"
    with atomic_write(p) as fh:
        fh.write(b"two, longer")
    assert p.read_bytes() == b"two, longer"
    assert os.listdir(tmp_path) == ["f.bin"]


def test_failure_keeps_old_file_and_leaves_no_temp(tmp_path):
    p = tmp_path / "f.bin"
    p.write_bytes(b"old content")
    with pytest.raises(RuntimeError, match="disk on fire"):
        with atomic_write(p) as fh:
            fh.write(b"half of the new")
            raise RuntimeError("disk on fire")
    assert p.read_bytes() == b"old content"
    assert os.listdir(tmp_path) == ["f.bin"]
    q = tmp_path / "new.bin"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(q) as tmp:
            tmp.write_bytes(b"partial")
            raise KeyboardInterrupt
    assert not q.exists()
    assert os.listdir(tmp_path) == ["f.bin"]


def test_temp_file_in_same_directory(tmp_path):
    p = tmp_path / "sub" / "x.dat"
    p.parent.mkdir()
    with atomic_path(p) as tmp:
        assert tmp.parent == p.parent and tmp.exists() and tmp != p
        tmp.write_text("hi")
    assert p.read_text() == "hi"


def test_permissions_follow_umask_and_existing_file(tmp_path):
    old = os.umask(0o027)
    try:
        p = tmp_path / "a"
        with atomic_write(p) as fh:
            fh.write(b"x")
        assert stat.S_IMODE(p.stat().st_mode) == 0o640
    finally:
        os.umask(old)
    os.chmod(p, 0o604)
    with atomic_write(p) as fh:
        fh.write(b"y")
    assert stat.S_IMODE(p.stat().st_mode) == 0o604
