"""Where nodes keep state across restarts, and how they write it without ever leaving half a file.

Default folder: ``$ROS_HOME/fuzzy_irl_ros/<node's fully qualified name>/`` (``ROS_HOME`` defaults
to ``~/.ros``, as for ROS logs), so two nodes, or the same node under two namespaces, never share
a file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def ros_home() -> Path:
    return Path(os.environ.get("ROS_HOME") or Path.home() / ".ros")


def node_state_path(node, filename: str) -> Path:
    """``$ROS_HOME/fuzzy_irl_ros/<namespace>/<node name>/<filename>``."""
    fqn = node.get_fully_qualified_name().strip("/")
    return ros_home() / "fuzzy_irl_ros" / fqn / filename


def atomic_write(path: str | os.PathLike, write: Callable[[object], None], binary: bool = False) -> None:
    """Write a file through ``write(file)`` into a temporary file in the same folder, fsync it, then rename it
    over ``path``: a crash at any point leaves either the old file or the new one."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".", suffix=".tmp", dir=directory)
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
