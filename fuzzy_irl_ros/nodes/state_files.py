"""Where nodes keep state across restarts (written with ``coordination.files.atomic_write``, never half a file).

Default folder: ``$ROS_HOME/fuzzy_irl_ros/<node's fully qualified name>/`` (``ROS_HOME`` defaults
to ``~/.ros``, as for ROS logs), so two nodes, or the same node under two namespaces, never share
a file.
"""

from __future__ import annotations

import os
from pathlib import Path


def ros_home() -> Path:
    return Path(os.environ.get("ROS_HOME") or Path.home() / ".ros")


def node_state_path(node, filename: str) -> Path:
    """``$ROS_HOME/fuzzy_irl_ros/<namespace>/<node name>/<filename>``."""
    fqn = node.get_fully_qualified_name().strip("/")
    return ros_home() / "fuzzy_irl_ros" / fqn / filename
