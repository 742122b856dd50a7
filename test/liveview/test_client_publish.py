"""The Teleop panel's messages → velocity commands; channel acceptance."""

from __future__ import annotations

import json
import math

import pytest

from fuzzy_irl_ros.liveview.client_publish import MAX_MESSAGE_BYTES, channel_problem, parse_twist


def test_accepted_channels():
    assert channel_problem("/cmd_vel", "json", "geometry_msgs/msg/Twist", "/cmd_vel") is None
    assert channel_problem("/cmd_vel", "json", "geometry_msgs/Twist", "/cmd_vel") is None
    assert "only on '/cmd_vel'" in channel_problem("/other", "json", "geometry_msgs/msg/Twist", "/cmd_vel")
    assert "encoding 'cdr'" in channel_problem("/cmd_vel", "cdr", "geometry_msgs/msg/Twist", "/cmd_vel")
    assert "schema 'std_msgs/msg/String'" in channel_problem("/cmd_vel", "json", "std_msgs/msg/String", "/cmd_vel")


def test_teleop_panel_message():
    msg = {"linear": {"x": 0.4, "y": 0, "z": 0}, "angular": {"x": 0, "y": 0, "z": -1.5}}
    assert parse_twist(json.dumps(msg).encode()) == (0.4, 0.0, 0.0, 0.0, 0.0, -1.5)
    assert parse_twist(b'{"angular": {"z": 1}}') == (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # missing fields are 0


def test_nan_and_infinity_pass_to_the_guard():
    v = parse_twist(b'{"linear": {"x": NaN}, "angular": {"z": Infinity}}')
    assert math.isnan(v[0]) and v[5] == math.inf
    assert parse_twist(b'{"linear": {"x": 1e400}, "angular": {}}')[0] == math.inf


@pytest.mark.parametrize("payload, match", [
    (b"\xff\xfe", "not JSON"),
    (b"{", "not JSON"),
    (b"[1, 2]", "not a Twist"),
    (b'{"speed": 3}', "not a Twist"),
    (b'{"linear": 3, "angular": {}}', "linear is 3, not an object"),
    (b'{"linear": {"x": "fast"}, "angular": {}}', "linear.x is 'fast', not a number"),
    (b'{"linear": {"x": true}, "angular": {}}', "linear.x is True, not a number"),
    (b'{"linear": {"x": null}, "angular": {}}', "linear.x is None"),
    (b"[" * 100000 + b"]" * 100000, "message of 200000 bytes"),
    (b'{"linear": ' * 5000 + b"{}" + b"}" * 5000, "not JSON|not a Twist|not an object"),
])
def test_malformed_messages_name_the_problem(payload, match):
    with pytest.raises(ValueError, match=match):
        parse_twist(payload)
    assert MAX_MESSAGE_BYTES < 200000
