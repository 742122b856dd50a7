"""Client publish: the Foxglove Teleop panel's messages → a velocity command.

The server advertises the ``clientPublish`` capability with ``json`` as its only supported encoding, so
the Teleop panel advertises its topic (``/cmd_vel`` in the shipped layout) with encoding ``json`` and the
schema name ``geometry_msgs/msg/Twist`` (ROS 2 naming) or ``geometry_msgs/Twist`` (ROS 1), and sends
``{"linear": {"x": …, "y": …, "z": …}, "angular": {"x": …, "y": …, "z": …}}``.

:func:`channel_problem` decides whether a client channel is accepted (that topic, that encoding, a Twist
schema); :func:`parse_twist` reads one message into the six components (missing ones are 0, as in a ROS
message; anything that is not a number is an error naming the field). The values are then the
:class:`~fuzzy_irl_ros.teleop.guard.CommandGuard`'s to judge (NaN/inf rejected, too large clamped).
"""

from __future__ import annotations

import json

__all__ = ["TWIST_SCHEMAS", "ENCODING", "MAX_MESSAGE_BYTES", "channel_problem", "parse_twist"]

TWIST_SCHEMAS = ("geometry_msgs/msg/Twist", "geometry_msgs/Twist")
ENCODING = "json"
MAX_MESSAGE_BYTES = 65536  # a Twist in JSON is ~100 bytes; anything this large is not one


def channel_problem(topic: str, encoding: str, schema_name: str, teleop_topic: str) -> str | None:
    """None if a client channel is one this server turns into velocity commands, else why not."""
    if topic != teleop_topic:
        return f"topic {topic!r}: this server takes client messages only on {teleop_topic!r}"
    if encoding != ENCODING:
        return f"topic {topic!r}: encoding {encoding!r}, expected {ENCODING!r}"
    if schema_name not in TWIST_SCHEMAS:
        return f"topic {topic!r}: schema {schema_name!r}, expected one of {', '.join(TWIST_SCHEMAS)}"
    return None


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} is {value!r}, not a number")
    return float(value)  # NaN and ±inf pass here: the guard rejects them


def parse_twist(data: bytes) -> tuple[float, float, float, float, float, float]:
    """(linear x, y, z, angular x, y, z) of one JSON Twist; ValueError saying what is wrong."""
    if len(data) > MAX_MESSAGE_BYTES:
        raise ValueError(f"message of {len(data)} bytes (a Twist is about 100)")
    try:
        msg = json.loads(bytes(data).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"not JSON: {' '.join(str(exc).split())[:120]}") from None
    if not isinstance(msg, dict) or not ({"linear", "angular"} & set(msg)):
        raise ValueError(f"not a Twist (an object with 'linear' and 'angular'): {str(msg)[:80]}")
    out = []
    for part in ("linear", "angular"):
        vec = msg.get(part, {})
        if not isinstance(vec, dict):
            raise ValueError(f"{part} is {vec!r}, not an object with x, y, z")
        out += [_number(vec.get(axis, 0.0), f"{part}.{axis}") for axis in ("x", "y", "z")]
    return tuple(out)
