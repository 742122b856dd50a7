"""QoS profiles as rosbag2 stores them, and the adaptation rosbag2 makes to the publishers' offers.

A profile is a dict with every field and string policies (``keep_last``, ``reliable``, ``transient_local``,
``automatic``; infinite durations as ``sec: 9223372036, nsec: 854775807``), the form of the
``offered_qos_profiles`` of a bag (a list: one profile per publisher that was recorded).

Recording (:func:`subscription_policies`): reliable unless a publisher is best-effort, transient-local only
if every publisher is, so a subscription matches every publisher and still receives a latched topic's
history. Replaying (:func:`replay_durability`): transient-local only if every recorded publisher was, so
the player offers what the recorded publishers offered and late subscribers of a latched topic still get it.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

__all__ = ["default_qos", "normalize_qos", "subscription_policies", "replay_durability", "load_yaml"]


def load_yaml(text: str):
    """``yaml.safe_load`` with libyaml's parser when PyYAML has it (bag metadata is read often: ~10x faster)."""
    import yaml

    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))

_INFINITE = {"sec": 9223372036, "nsec": 854775807}
_POLICIES = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": ("system_default", "automatic", "manual_by_topic", "unknown", "best_available"),
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
_QOS_KEYS = (
    "history", "depth", "reliability", "durability", "deadline", "lifespan",
    "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
)


def default_qos() -> dict:
    """A fresh QoS dict (every field, string policies): keep_last 10, reliable, volatile."""
    return {
        "history": "keep_last",
        "depth": 10,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": dict(_INFINITE),
        "lifespan": dict(_INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def _duration(value, key: str) -> dict:
    if isinstance(value, Mapping):
        return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
    ns = getattr(value, "nanoseconds", value)  # rclpy Duration or int ns
    if ns is None:
        return dict(_INFINITE)
    ns = int(ns)
    if ns == 0:
        # rclpy uses 0 for "default"/infinite in QoSProfile durations
        return dict(_INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _policy(value, key: str) -> str:
    name = getattr(value, "name", value)  # rclpy enum -> its name
    if isinstance(name, str):
        name = name.lower()
        if name in _POLICIES[key]:
            return name
    raise ValueError(f"invalid QoS {key} {value!r} (one of {', '.join(_POLICIES[key])})")


def normalize_qos(qos: Any = None) -> dict:
    """A complete rosbag2 QoS dict from None, a partial dict, or an rclpy QoSProfile."""
    out = default_qos()
    if qos is None:
        return out
    if isinstance(qos, Mapping):
        items = dict(qos)
        unknown = set(items) - set(_QOS_KEYS)
        if unknown:
            raise ValueError(f"unknown QoS field(s) {sorted(unknown)}")
    else:  # QoSProfile-like object
        items = {k: getattr(qos, k) for k in _QOS_KEYS if hasattr(qos, k)}
        # rclpy names the lease duration this way
        if hasattr(qos, "liveliness_lease_duration"):
            items["liveliness_lease_duration"] = qos.liveliness_lease_duration
    for key, value in items.items():
        if key in _POLICIES:
            out[key] = _policy(value, key)
        elif key in _DURATIONS:
            out[key] = _duration(value, key)
        elif key == "depth":
            out[key] = int(value)
        elif key == "avoid_ros_namespace_conventions":
            out[key] = bool(value)
    return out




def subscription_policies(offered: Iterable[Mapping]) -> tuple[str, str]:
    """``(reliability, durability)`` a recorder subscribes with to match every offered profile
    (normalized dicts); with no publisher known: reliable, volatile."""
    offered = list(offered)
    if not offered:
        return "reliable", "volatile"
    reliable = all(p.get("reliability") != "best_effort" for p in offered)
    latched = all(p.get("durability") == "transient_local" for p in offered)
    return ("reliable" if reliable else "best_effort"), ("transient_local" if latched else "volatile")


def replay_durability(offered: Iterable[Any]) -> str:
    """``transient_local`` if every recorded profile was (entries that are not profiles count as volatile),
    else ``volatile``; no profiles: ``volatile``."""
    offered = list(offered)
    if offered and all(isinstance(p, Mapping) and str(p.get("durability", "")).lower() == "transient_local"
                       for p in offered):
        return "transient_local"
    return "volatile"
