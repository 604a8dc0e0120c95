"""Atomic file replacement: write to a temporary file in the target's directory, then rename.

A reader of ``path`` sees either the old file or the complete new one, never a partial
file: the new content goes to a temporary file in the same directory (same file system, so
the rename is atomic), is flushed and ``fsync``-ed, and then ``os.replace``-d onto ``path``;
the directory is ``fsync``-ed afterwards so the rename itself survives a crash.  If the
writer raises, the temporary file is removed and ``path`` is left untouched.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_path", "atomic_write", "fsync_directory"]


def fsync_directory(directory: str | os.PathLike) -> None:
    """``fsync`` a directory so that a rename inside it is durable (no-op where unsupported).

    Parameters
    ----------
    directory : path-like
        The directory whose entries were changed.
    """
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)
    try:
        fd = os.open(os.fspath(directory), flags)
    except OSError:  # e.g. Windows cannot open a directory
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_file(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path`` atomically.

    For libraries that want a file *name* (h5py, gsd, ``numpy.savez``).  The temporary file
    exists (empty) when the block starts; the block may overwrite it.

    Parameters
    ----------
    path : path-like
        Final destination.  Its directory must exist.

    Yields
    ------
    pathlib.Path
        The temporary file to write, in the same directory as ``path``.

    Notes
    -----
    On an exception inside the block the temporary file is deleted and the exception
    propagates; an existing ``path`` keeps its old content.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    os.close(fd)
    # mkstemp makes the file private (0600); give it the mode an ordinary open() would
    # (or the mode of the file it replaces).
    try:
        try:
            mode = os.stat(target).st_mode & 0o7777
        except FileNotFoundError:
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)
        yield Path(tmp)
        _fsync_file(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_directory(directory)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike) -> Iterator[BinaryIO]:
    """Open a binary file object whose content replaces ``path`` atomically on success.

    Parameters
    ----------
    path : path-like
        Final destination.  Its directory must exist.

    Yields
    ------
    file object
        Opened ``"wb"`` on a temporary file in the same directory.  Flushed, ``fsync``-ed and
        renamed onto ``path`` when the block ends normally; deleted if the block raises.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_write(d / "x.bin") as fh:
    ...     _ = fh.write(b"hello")
    >>> (d / "x.bin").read_bytes()
    b'hello'
    """
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())
