"""expert_player with its default parameters refuses a bag that is not a demonstration: a bag of another
package's topics, or one whose soccer topics have other types, ends it with one error line naming the topics,
their expected and found types and the bag, exit 2 (it used to exit 0, or wait up to wait_timeout_s for a
subscriber that could never match). The checks themselves (bagio.playback) are tested without ROS."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from fuzzy_irl_ros.bagio import BagSchemaError, BagWriter
from fuzzy_irl_ros.bagio.playback import open_playback

REPO = Path(__file__).resolve().parents[2]
FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")
DEMO = REPO / "bags" / "soccer_expert_demo"


def _bag(path: Path, topics: dict[str, tuple]) -> Path:
    """A bag with ``{topic: (type, [messages])}``, messages interleaved by index."""
    with BagWriter(path) as bag:
        t = 1_000
        for topic, (type_name, msgs) in topics.items():
            bag.add_topic(topic, type_name)
            for m in msgs:
                t += 10
                bag.write_message(topic, m, t)
    return path


def _foreign(tmp_path) -> Path:
    from geometry_msgs.msg import Twist
    from std_msgs.msg import String

    return _bag(tmp_path / "turtle", {"/turtle1/cmd_vel": ("geometry_msgs/msg/Twist", [Twist()] * 5),
                                     "/chatter": ("std_msgs/msg/String", [String(data="hi")] * 5)})


def _string_pose(tmp_path) -> Path:
    """/soccer/robot_pose stored as std_msgs/String; the other demonstration topics fine."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String, UInt32

    return _bag(tmp_path / "string_pose", {"/soccer/episode": ("std_msgs/msg/UInt32", [UInt32(data=1)]),
                                          "/soccer/robot_pose": ("std_msgs/msg/String", [String(data="x")] * 5),
                                          "/soccer/ball_pose": ("geometry_msgs/msg/PoseStamped", [PoseStamped()] * 5)})


# ----------------------------------------------------------------- the checks, without ROS
def test_open_playback_accepts_the_demo_bags():
    from fuzzy_irl_ros.nodes.expert_player import REQUIRED_TYPES, SOCCER_TYPES

    for name in ("soccer_expert_demo", "soccer_expert_realtime"):
        plan = open_playback(REPO / "bags" / name, required=REQUIRED_TYPES, known=SOCCER_TYPES)
        assert set(REQUIRED_TYPES) <= set(plan.topics)
        assert plan.durability["/soccer/episode"] == "transient_local"
        assert plan.durability["/soccer/robot_pose"] == "volatile"


def test_open_playback_names_topic_expected_and_found_type_and_bag(tmp_path):
    from fuzzy_irl_ros.nodes.expert_player import REQUIRED_TYPES, SOCCER_TYPES

    bag = _string_pose(tmp_path)
    for required in (REQUIRED_TYPES, {}):  # the soccer names are checked even with nothing required
        with pytest.raises(BagSchemaError) as ei:
            open_playback(bag, required=required, known=SOCCER_TYPES)
        text = str(ei.value)
        assert "\n" not in text and str(bag) in text
        assert "/soccer/robot_pose: expected geometry_msgs/msg/PoseStamped, found std_msgs/msg/String" in text
    with pytest.raises(BagSchemaError) as ei:
        open_playback(_foreign(tmp_path), required=REQUIRED_TYPES, known=SOCCER_TYPES)
    text = str(ei.value)
    for topic, type_name in REQUIRED_TYPES.items():
        assert f"{topic}: expected {type_name}, found no such topic" in text
    assert "/chatter [std_msgs/msg/String]" in text  # what the bag has instead
    # a foreign bag plays when nothing is required: its topics are not soccer topics
    plan = open_playback(tmp_path / "turtle", required={}, known=SOCCER_TYPES)
    assert plan.topics == ["/chatter", "/turtle1/cmd_vel"]


def test_expert_player_yaml_lists_every_parameter():
    from fuzzy_irl_ros.nodes.expert_player import PARAMS, parse_expect_types
    from fuzzy_irl_ros.nodes.params import check_value

    values = yaml.safe_load((REPO / "config" / "expert_player.yaml").read_text())["expert_player"]["ros__parameters"]
    assert set(values) == {p.name for p in PARAMS}, "config/expert_player.yaml: missing or unknown parameters"
    for p in PARAMS:
        assert check_value(p, values[p.name]) is None, p.name
    assert parse_expect_types(values["expect_types"]) == {
        t.split("=")[0]: t.split("=")[1] for t in next(p for p in PARAMS if p.name == "expect_types").default}
    with pytest.raises(ValueError, match="'nonsense'"):
        parse_expect_types(["nonsense"])
    with pytest.raises(ValueError, match="/x=Foo"):
        parse_expect_types(["/x=Foo"])


# ----------------------------------------------------------------- the node
def _player(env, bag, *extra, timeout=60.0):
    t0 = time.monotonic()
    args = ["-p", f"bag:={bag}"] if bag else []
    proc = subprocess.run([FUZZY_IRL, "expert_player", "--ros-args", *args, *extra], env=env, cwd=REPO,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)
    return proc.returncode, proc.stdout, time.monotonic() - t0


def _one_error(out: str) -> str:
    assert "Traceback" not in out, out
    errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
    assert len(errors) == 1, out
    return errors[0]


@pytest.mark.ros
def test_player_refuses_a_bag_of_another_package(tmp_path, fresh_ros_env):
    bag = _foreign(tmp_path)
    rc, out, took = _player(fresh_ros_env, bag)
    assert rc == 2, out
    line = _one_error(out)
    assert str(bag) in line and "/soccer/robot_pose: expected geometry_msgs/msg/PoseStamped" in line
    assert "playing" not in out


@pytest.mark.ros
@pytest.mark.parametrize("extra", [(), ("-p", "expect_types:=['']")], ids=["defaults", "nothing-required"])
def test_player_refuses_a_soccer_topic_of_another_type(tmp_path, fresh_ros_env, extra):
    bag = _string_pose(tmp_path)
    try:
        rc, out, took = _player(fresh_ros_env, bag, *extra, timeout=45)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"expert_player still running after {exc.timeout} s (waiting for a subscriber that cannot "
                    f"match): {exc.output}")
    assert rc == 2, out
    line = _one_error(out)
    assert str(bag) in line
    assert "/soccer/robot_pose: expected geometry_msgs/msg/PoseStamped, found std_msgs/msg/String" in line


@pytest.mark.ros
def test_player_runs_from_its_yaml(fresh_ros_env):
    """config/expert_player.yaml as is (the demo bag), told not to wait: plays and exits 0."""
    rc, out, _ = _player(fresh_ros_env, None, "--params-file", str(REPO / "config" / "expert_player.yaml"),
                         "-p", "wait_for_subscribers:=0", "-p", "rate:=0.0", "-p", "ack_timeout_s:=1.0", timeout=90)
    assert rc == 0 and "played 2506 messages" in out, out
