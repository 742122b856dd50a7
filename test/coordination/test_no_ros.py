"""The run logic is testable without DDS: no module of ``fuzzy_irl_ros.coordination`` imports rclpy, a message
package or anything else of ROS, directly or through what it imports."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "fuzzy_irl_ros" / "coordination"
MODULES = sorted(p for p in PACKAGE.glob("*.py"))
ROS = ("rclpy", "rcl_interfaces", "rosidl", "builtin_interfaces", "action_msgs", "unique_identifier_msgs")


def _is_ros(name: str) -> bool:
    top = name.split(".")[0]
    return top in ROS or top.endswith("_msgs") or top.endswith("_srvs")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_no_ros_import_in_the_source(path):
    tree = ast.parse(path.read_text())
    found = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names if _is_ros(a.name)]
    found += [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module and not n.level
              and _is_ros(n.module)]
    assert not found, f"{path.name} imports {found}"


def test_importing_every_module_loads_no_ros():
    names = [f"fuzzy_irl_ros.coordination.{p.stem}" for p in MODULES if p.stem != "__init__"]
    code = ("import importlib, sys\n"
            f"for n in {names!r}: importlib.import_module(n)\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in {ROS!r} or m.split('.')[0].endswith('_msgs')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def test_the_checker_sees_a_ros_import():
    assert _is_ros("rclpy.node") and _is_ros("fuzzy_irl_ros_msgs.msg") and not _is_ros("numpy")
