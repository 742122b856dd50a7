"""The coordinator's ``method`` parameter and its irl/run goal check take exactly the node graph's methods of the
registry (engine.methods), and refuse every other name (maxent, which needs a tabular model; unknown ones) with
one reason that lists the choices. The node is built in-process (nothing spun)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from fuzzy_irl_ros.engine.methods import METHODS

pytestmark = pytest.mark.ros  # constructs a ROS 2 node

ON_GRAPH = tuple(name for name, m in METHODS.items() if m.on_graph)
REASON = "method must be one of projection, ensemble, dissimilarity, fuzzy, got {!r}"

SCRIPT = textwrap.dedent("""
    import json, sys
    import rclpy
    from rclpy.parameter import Parameter
    from fuzzy_irl_ros_msgs.action import RunIrl
    from fuzzy_irl_ros.nodes.coordinator import PARAMS, CoordinatorNode
    from fuzzy_irl_ros.nodes.task_msgs import goal_settings

    rclpy.init(args=["coordinator", "--ros-args", "-p", "autostart:=false"])
    node = CoordinatorNode()
    out = {"choices": list(next(p for p in PARAMS if p.name == "method").choices), "goal": {}, "param": {}}
    for name in json.loads(sys.argv[1]):
        try:
            settings = goal_settings(RunIrl.Goal(method=name), node._run_settings(), node._check_setting)
            out["goal"][name] = [True, settings["method"]]
        except ValueError as exc:
            out["goal"][name] = [False, str(exc)]
        result = node.set_parameters([Parameter("method", value=name)])[0]
        out["param"][name] = [result.successful, result.reason]
    node.destroy_node()
    rclpy.shutdown()
    print("RESULT " + json.dumps(out))
""")


@pytest.fixture(scope="module")
def answers(tmp_path_factory) -> dict:
    names = [*METHODS, "nonsense"]
    env = {**os.environ, "ROS_HOME": str(tmp_path_factory.mktemp("ros_home"))}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(names)], env=env, capture_output=True,
                          text=True, timeout=120)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-2000:] + proc.stderr[-2000:]
    return json.loads(lines[-1][len("RESULT "):])


def test_the_method_parameter_offers_the_graphs_methods(answers):
    assert tuple(answers["choices"]) == ON_GRAPH == ("projection", "ensemble", "dissimilarity", "fuzzy")


@pytest.mark.parametrize("name", [*METHODS, "nonsense"])
def test_the_goal_check_and_the_parameter_take_exactly_those(answers, name):
    goal_ok, goal = answers["goal"][name]
    param_ok, reason = answers["param"][name]
    if name in ON_GRAPH:
        assert goal_ok and goal == name
        assert param_ok, reason
    else:
        assert not goal_ok and goal == REASON.format(name)
        assert not param_ok and reason == REASON.format(name)
