"""Files that are never left half written: write a temporary file in the same folder, fsync it, rename it.

The temporary file is named after the file (``.<name>.<random>.tmp``), so one that a killed writer left behind
is recognised and removed by the next write of that file; one writer per file is assumed (every state file
belongs to one node)."""

from __future__ import annotations

import glob
import os
import tempfile
from collections.abc import Callable


def atomic_write(path: str | os.PathLike, write: Callable[[object], None], binary: bool = False) -> None:
    """Write a file through ``write(file)`` into a temporary file in the same folder, fsync it, then rename it
    over ``path`` (and fsync the folder, so the rename survives a power cut too): a crash at any point leaves
    either the old file or the new one."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    prefix = f".{os.path.basename(path)}."
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_dir(directory)
    for stale in glob.glob(os.path.join(glob.escape(directory), glob.escape(prefix) + "*.tmp")):
        try:  # the temporary file of a write that was killed
            os.unlink(stale)
        except OSError:
            pass


def _fsync_dir(directory: str) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
