"""What a player needs to know before it publishes anything: the bag opens, holds the topics it is meant to
replay with the types they must have, every message decodes as MCAP, and what QoS to offer per topic.

    plan = open_playback("bags/demo", required={"/soccer/robot_pose": "geometry_msgs/msg/PoseStamped"},
                         known=SOCCER_TYPES)
    plan.topics, plan.types, plan.counts, plan.durability

Every problem raises one :class:`~fuzzy_irl_ros.bagio.errors.BagError` whose line names the bag and, for a
type problem, each topic concerned with its expected and found type.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import yaml

from .errors import BagEmptyError, BagError, BagFormatError, BagSchemaError, BagTypeNotFoundError
from .qos import load_yaml, replay_durability
from .reader import BagReader
from .schema import message_class, normalize_type_name, type_hash

__all__ = ["Playback", "open_playback"]


def _bare(topic: str) -> str:
    return topic.lstrip("/")


@dataclass
class Playback:
    reader: BagReader
    topics: list  # bag topics to play
    types: dict = field(default_factory=dict)  # topic -> pkg/msg/Type
    counts: dict = field(default_factory=dict)  # topic -> messages
    durability: dict = field(default_factory=dict)  # topic -> "transient_local" | "volatile" (as recorded)


def _type_problems(reader: BagReader, where, topics: dict, spec: Mapping[str, str], required: bool) -> list[str]:
    """One phrase per topic of ``spec`` whose type in the bag differs (or that is missing, if ``required``)."""
    by_bare = {_bare(t): t for t in topics}
    problems = []
    for topic, want in spec.items():
        expected = normalize_type_name(want)
        name = by_bare.get(_bare(topic))
        if name is None:
            if required:
                problems.append(f"{topic}: expected {expected}, found no such topic")
            continue
        found = topics[name][0]
        try:
            same = normalize_type_name(found) == expected
        except BagError:
            same = False
        if not same:
            problems.append(f"{name}: expected {expected}, found {found or '(no schema)'}")
            continue
        have = reader.topic_metadata(name).get("topic_type_hash")
        try:
            installed = type_hash(expected) if have else None
        except BagTypeNotFoundError:
            installed = None
        if installed and installed != have:
            problems.append(f"{name}: {expected} recorded with hash {have}, installed definition has {installed}")
    return problems


def open_playback(path: "str | os.PathLike[str]", *, topics: Iterable[str] = (),
                  required: Mapping[str, str] = {}, known: Mapping[str, str] = {}) -> Playback:
    """Open ``path`` for replay and check it.

    ``topics``: bag topics to play (empty: all). ``required``: topics that must be in the bag, with their type.
    ``known``: types that topics must have if the bag has them and they are played. Names match with or
    without the leading ``/``. Raises BagError (one line) for a bag that cannot be read, a corrupt chunk,
    missing or mistyped topics, a type without an installed message class, or nothing to play.
    """
    reader = BagReader(path)
    where = reader.files[0] if len(reader.files) == 1 else reader.path
    if reader.corrupt_chunks:
        raise BagFormatError(where, f"corrupt bag ({reader.corrupt_chunks} corrupt chunks)")
    in_bag = reader.topics()
    by_bare = {_bare(t): t for t in in_bag}
    wanted = [by_bare.get(_bare(t), t) for t in topics if t]
    missing = [t for t in wanted if t not in in_bag]
    if missing:
        raise BagSchemaError(where, f"topics not in bag: {', '.join(missing)}", topic=missing[0])
    played = wanted or sorted(in_bag)
    problems = _type_problems(reader, where, in_bag, required, True)
    problems += _type_problems(reader, where, {t: in_bag[t] for t in played},
                               {t: ty for t, ty in known.items() if t not in required}, False)
    if problems:
        has = ", ".join(f"{t} [{ty or '?'}]" for t, (ty, _n) in sorted(in_bag.items())) or "no topics"
        raise BagSchemaError(where, f"wrong demonstration topics: {'; '.join(problems)} (the bag has {has})")
    if sum(in_bag[t][1] for t in played) == 0:
        raise BagEmptyError(where, "no messages (empty or truncated beyond recovery)")
    empty = [by_bare[_bare(t)] for t in required if in_bag[by_bare[_bare(t)]][1] == 0]
    if empty:
        raise BagEmptyError(where, f"no messages on {', '.join(empty)} (truncated beyond recovery?)")
    plan = Playback(reader, played)
    for t in played:
        if not in_bag[t][0]:
            raise BagSchemaError(where, f"topic {t} has no message type (no schema)", topic=t)
        try:
            type_name = normalize_type_name(in_bag[t][0])
            message_class(type_name)
        except BagTypeNotFoundError as exc:
            raise BagTypeNotFoundError(exc.type_name, f"topic {t}: {exc.reason}", path=where) from None
        plan.types[t], plan.counts[t] = type_name, in_bag[t][1]
        try:
            profiles = load_yaml(reader.topic_metadata(t).get("offered_qos_profiles") or "[]")
        except yaml.YAMLError:
            profiles = []
        plan.durability[t] = replay_durability(profiles if isinstance(profiles, list) else [])
    for _ in reader.messages(played):  # every chunk decodes before anything is published
        pass
    return plan
