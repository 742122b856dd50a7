"""ament_python package fuzzy_irl_ros (ROS 2 Jazzy).

Works both with colcon (which honours setup.cfg's script dirs, giving
install/fuzzy_irl_ros/lib/fuzzy_irl_ros/<exe>) and with pip into a venv
(scripts/setup_env.sh adds lib/fuzzy_irl_ros/<exe> links there).

Dependencies: pinned in requirements.txt (installed by scripts/setup_env.sh);
in a ROS workspace they come from apt via package.xml.  install_requires is
empty on purpose so pip never tries to pull ROS wheels into an apt install.
"""
import os
import runpy
from glob import glob

from setuptools import find_packages, setup

package_name = "fuzzy_irl_ros"
HERE = os.path.dirname(os.path.abspath(__file__))

# ROS executables (installed as console scripts; lib/<pkg>/ for ros2 run): fuzzy_irl_ros/executables.py, read
# from its path (it imports nothing) so that setup.py needs no installed package.
NODE_EXECUTABLES = runpy.run_path(os.path.join(HERE, "fuzzy_irl_ros", "executables.py"))["NODE_EXECUTABLES"]


def tree_data_files(top, share_prefix):
    """data_files entries for every file under `top`, keeping sub-folders.

    config/mazes/a.txt -> share/fuzzy_irl_ros/config/mazes/a.txt
    Missing or empty folders give no entries (git does not keep empty dirs).
    """
    entries = {}
    for path in sorted(glob(os.path.join(top, "**", "*"), recursive=True)):
        if not os.path.isfile(path):
            continue
        base = os.path.basename(path)
        if base.startswith(".") or base.endswith((".pyc", "~")) or "__pycache__" in path:
            continue
        rel_dir = os.path.relpath(os.path.dirname(path), ".")
        entries.setdefault(os.path.join(share_prefix, rel_dir), []).append(path)
    return sorted(entries.items())


# Relative paths (setuptools wants them relative to setup.py).
os.chdir(HERE)

data_files = [
    ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
    ("share/" + package_name, ["package.xml"]),
]
data_files += tree_data_files("config", "share/" + package_name)
data_files += tree_data_files("bags", "share/" + package_name)

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "tests", "tests.*"]),
    data_files=data_files,
    install_requires=[],
    zip_safe=True,
    maintainer="fuzzy_irl_ros developers",
    maintainer_email="dev@fuzzy-irl-ros.invalid",
    description="Ensemble-fuzzy inverse reinforcement learning on ROS 2 Jazzy (rclpy).",
    license="Apache-2.0",
    python_requires=">=3.10",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": ["fuzzy-irl = fuzzy_irl_ros.cli:main"]
        + [f"{name} = {target}" for name, target in NODE_EXECUTABLES.items()],
    },
)
