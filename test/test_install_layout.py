"""The venv is a usable ROS 2 install prefix for fuzzy_irl_ros (ament index,
share/, lib/<pkg>/<exe> for `ros2 run`), as scripts/setup_env.sh leaves it."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

pytestmark = pytest.mark.ros  # starts ROS 2 nodes or processes (DDS on loopback)

PREFIX = sys.prefix
PKG = "fuzzy_irl_ros"
MSGS = "fuzzy_irl_ros_msgs"
from fuzzy_irl_ros.executables import NODE_EXECUTABLES as _ENTRY_POINTS  # noqa: E402

NODE_EXECUTABLES = {name: target.split(":")[0] for name, target in _ENTRY_POINTS.items()}
ALL_EXECUTABLES = {**NODE_EXECUTABLES, "fuzzy-irl": "fuzzy_irl_ros.cli"}
HINT = "run `bash scripts/setup_env.sh` (or `make venv`)"


def _p(*parts):
    return os.path.join(PREFIX, *parts)


def test_running_inside_the_project_venv():
    assert sys.prefix != sys.base_prefix, f"tests must run with the venv's python ({HINT})"


def test_ament_index_markers():
    assert os.path.isfile(_p("share", "ament_index", "resource_index", "packages", PKG)), HINT
    assert os.path.isfile(_p("share", "ament_index", "resource_index", "packages", MSGS)), HINT
    assert os.path.isfile(_p("share", "ament_index", "resource_index", "rosidl_interfaces", MSGS)), HINT


def test_package_xml_installed():
    path = _p("share", PKG, "package.xml")
    assert os.path.isfile(path), HINT
    root = ET.parse(path).getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == PKG
    exec_deps = {e.text for e in root.findall("exec_depend")}
    for dep in ("rclpy", "std_msgs", "geometry_msgs", MSGS, "python3-numpy"):
        assert dep in exec_deps, dep
    assert root.find("export/build_type").text == "ament_python"


def test_ament_index_python_finds_packages():
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    assert os.path.samefile(get_package_prefix(PKG), PREFIX)
    assert os.path.samefile(get_package_share_directory(PKG), _p("share", PKG))
    assert os.path.samefile(get_package_share_directory(MSGS), _p("share", MSGS))


def test_msgs_share_files_and_type_hashes():
    share = _p("share", MSGS)
    assert os.path.isfile(os.path.join(share, "package.xml"))
    for kind, name in [("msg", "RewardWeights"), ("msg", "IrlStatus"), ("msg", "FeatureExpectation"), ("srv", "ResetWorld")]:
        for ext in (".idl", ".json", f".{kind}"):
            assert os.path.isfile(os.path.join(share, kind, name + ext)), f"{kind}/{name}{ext}"
        with open(os.path.join(share, kind, name + ".json")) as fh:
            hashes = json.load(fh)["type_hashes"]
        assert hashes[0]["type_name"] == f"{MSGS}/{kind}/{name}"
        assert hashes[0]["hash_string"].startswith("RIHS01_")


def test_config_data_files_installed():
    src_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    src_cfg = os.path.join(src_root, "config")
    if not os.path.isdir(src_cfg):
        pytest.skip("no config/ in the work tree")
    for dirpath, _dirs, files in os.walk(src_cfg):
        for f in files:
            if f.startswith(".") or f.endswith(".pyc"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, f), src_root)
            assert os.path.isfile(_p("share", PKG, rel)), f"share/{PKG}/{rel} missing ({HINT})"


@pytest.mark.parametrize("exe", sorted(ALL_EXECUTABLES))
def test_lib_executables_link_to_bin(exe):
    link = _p("lib", PKG, exe)
    assert os.path.lexists(link), f"{link} missing ({HINT})"
    assert os.path.islink(link)
    assert os.readlink(link) == f"../../bin/{exe}"
    target = os.path.realpath(link)
    assert os.path.samefile(target, _p("bin", exe))
    assert os.access(target, os.X_OK)
    with open(target) as fh:
        assert fh.readline().startswith("#!"), "console script without shebang"


def test_console_scripts_declared():
    from importlib.metadata import distribution

    eps = {ep.name: ep.value for ep in distribution(PKG).entry_points if ep.group == "console_scripts"}
    for exe, module in ALL_EXECUTABLES.items():
        assert eps.get(exe) == f"{module}:main", exe


def test_fuzzy_irl_help_runs(ros_env):
    out = subprocess.run(
        [_p("bin", "fuzzy-irl"), "--help"], env=ros_env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "usage" in out.stdout.lower()


def test_node_executable_runs_from_lib(ros_env):
    """`ros2 run fuzzy_irl_ros coordinator --help` equivalent: run it from lib/<pkg>/."""
    out = subprocess.run(
        [_p("lib", PKG, "coordinator"), "--help"], env=ros_env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "usage" in (out.stdout + out.stderr).lower()
