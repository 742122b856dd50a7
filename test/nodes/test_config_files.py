"""config/<node>.yaml covers exactly the parameters its node declares, for every node executable of setup.py.

Each node is constructed in-process (rclpy, one subprocess for all of them, nothing spun) with its file as
``--params-file``; the parameter names it declares are compared with the file's keys in both directions, so a
parameter added to a node without its line in the file, or a line the node no longer reads, fails here naming
the parameter and the file. New node executables are covered as soon as setup.py lists them.
"""

from __future__ import annotations

import ast
import pty
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros  # constructs ROS 2 nodes (DDS on loopback)

ROOT = Path(__file__).resolve().parents[2]


def node_executables() -> dict[str, str]:
    """Every node executable (executable → "module:main"): the registry setup.py installs them from."""
    from fuzzy_irl_ros.executables import NODE_EXECUTABLES

    return dict(NODE_EXECUTABLES)


# Runs in a subprocess: every node of argv[1] (executable, "module:main", YAML path) built after one rclpy.init
# with all the YAMLs as params files; prints as JSON per executable {"name", "declared" (every parameter it has),
# "specs" (those of nodes.params.declare_params), "outputs" (its Param(output=True): results shown as parameters,
# which no file sets)} or {"error"}, and under "" the parameters rclpy declares on any node (use_sim_time, …).
SCRIPT = textwrap.dedent("""
    import importlib, json, sys
    import rclpy
    from fuzzy_irl_ros.nodes.params import declared_specs

    entries = json.loads(sys.argv[1])
    args = ["config_check", "--ros-args"]
    for _, _, path in entries:
        args += ["--params-file", path]
    rclpy.init(args=args)
    plain = rclpy.create_node("config_check_plain")
    out = {"": {"declared": sorted(plain.list_parameters([], 0).names)}}
    plain.destroy_node()
    for exe, target, _ in entries:
        module = importlib.import_module(target.split(":")[0])
        factories = []
        module.run_node = lambda factory, args=None: factories.append(factory)  # main() hands us its node class
        getattr(module, target.split(":")[1])(["config_check"])
        try:
            node = factories[0]()
        except Exception as exc:
            out[exe] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        specs = declared_specs(node)
        out[exe] = {"name": node.get_name(), "declared": sorted(node.list_parameters([], 0).names),
                    "specs": sorted(specs), "outputs": sorted(n for n, spec in specs.items() if spec.output)}
        node.destroy_node()
    rclpy.shutdown()
    print("RESULT " + json.dumps(out))
""")


@pytest.fixture(scope="module")
def declared(tmp_path_factory) -> dict:
    """Per node executable: the node's name and declared parameters, constructed with its config YAML."""
    entries = [(exe, target, str(ROOT / "config" / f"{exe}.yaml")) for exe, target in node_executables().items()
               if (ROOT / "config" / f"{exe}.yaml").is_file()]
    work = tmp_path_factory.mktemp("config_check")
    (work / "bags").symlink_to(ROOT / "bags")  # relative bag paths in the YAMLs; anything a node writes lands here
    env = {**os.environ, "ROS_HOME": str(work / "ros_home")}  # conftest: loopback, the session's domain
    # stdin a pseudo-terminal: teleop reads keys and refuses to start without one
    leader, follower = pty.openpty()
    try:
        proc = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(entries)], cwd=work, env=env,
                              stdin=follower, capture_output=True, text=True, timeout=180)
    finally:
        os.close(follower)
        os.close(leader)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(lines[-1][len("RESULT "):])


@pytest.mark.parametrize("exe", sorted(node_executables()))
def test_config_yaml_matches_the_declared_parameters(exe, declared):
    path = ROOT / "config" / f"{exe}.yaml"
    rel = path.relative_to(ROOT)
    assert path.is_file(), f"node executable {exe} (fuzzy_irl_ros/executables.py) has no parameter file {rel}"
    doc = yaml.safe_load(path.read_text())
    got = declared[exe]
    assert "error" not in got, f"{exe} could not be constructed with {rel}: {got.get('error')}"
    assert isinstance(doc, dict) and list(doc) == [got["name"]], \
        f"{rel}: expected one top-level key, the node's name {got['name']!r}; got {list(doc or {})}"
    section = doc[got["name"]]
    assert isinstance(section, dict) and list(section) == ["ros__parameters"], f"{rel}: expected ros__parameters"
    in_file = set(section["ros__parameters"] or {})
    builtin = set(declared[""]["declared"])  # rclpy's own (use_sim_time, …): a file may set them, need not
    in_node = set(got["declared"]) - builtin - set(got["outputs"])
    missing, unknown = sorted(in_node - in_file), sorted(in_file - in_node - builtin)
    assert not missing, f"{rel} lacks parameter(s) {', '.join(missing)} that node {exe} declares"
    assert not unknown, f"{rel} sets parameter(s) {', '.join(unknown)} that node {exe} does not declare"
    assert not in_file & set(got["outputs"]), f"{rel} sets the node's output(s) {sorted(in_file & set(got['outputs']))}"


@pytest.mark.parametrize("exe", sorted(node_executables()))
def test_every_parameter_is_declared_from_a_spec(exe, declared):
    """Every node declares its parameters as nodes.params.Param specs (ranges, choices, validation)."""
    got = declared[exe]
    assert "error" not in got, got.get("error")
    raw = sorted(set(got["declared"]) - set(declared[""]["declared"]) - set(got["specs"]))
    assert not raw, f"node {exe} declares {', '.join(raw)} without a nodes.params.Param spec"


@pytest.mark.parametrize("exe", sorted(node_executables()))
def test_every_node_reads_parameters_through_its_specs(exe):
    """A node reads its parameters through the values declare_params returns (``values.name``), never with
    ``get_parameter(...)`` or ``declare_parameter(...)`` of its own."""
    module = node_executables()[exe].split(":")[0]
    path = ROOT / (module.replace(".", "/") + ".py")
    tree = ast.parse(path.read_text())
    calls = sorted({(node.lineno, node.func.attr) for node in ast.walk(tree)
                    if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("get_parameter", "get_parameters", "declare_parameter",
                                           "declare_parameters", "get_parameter_or")})
    assert not calls, (f"{path.relative_to(ROOT)} reads or declares parameters itself: "
                       + ", ".join(f"{attr}() at line {line}" for line, attr in calls))


def test_every_config_yaml_of_a_node_belongs_to_an_executable():
    """A node parameter file (a ``<name>: ros__parameters:`` YAML in config/) is named after its executable."""
    exes = set(node_executables())
    for path in sorted((ROOT / "config").glob("*.yaml")):
        doc = yaml.safe_load(path.read_text())
        if isinstance(doc, dict) and any(isinstance(v, dict) and "ros__parameters" in v for v in doc.values()):
            assert path.stem in exes, f"{path.relative_to(ROOT)} is a node parameter file of no node executable"


def test_node_executables_are_read_from_setup_py():
    exes = node_executables()
    assert {"coordinator", "learner", "simulator", "expert", "expert_player", "recorder"} <= set(exes)
    assert all(":" in target and target.startswith("fuzzy_irl_ros.nodes.") for target in exes.values())
