"""Recover a bag: copy every message that survives in a bag (a killed recorder's, a disk that filled up, a
damaged file) into a new, closed bag that any reader takes.

    report = recover("bags/killed", "bags/killed_recovered")

The input is scanned record by record (``BagReader(scan=True)``): complete chunks whose CRC holds are kept,
corrupt ones skipped, the chunk a crash cut off is dropped. The output is written by :class:`BagWriter`
(closed: summary, ``metadata.yaml``), so ``rosbags.highlevel.AnyReader`` and the ``mcap`` library read it.
Each topic keeps the definition the input carries, checked by parsing it (``rosbags.typesys``) and stored
with the RIHS01 hash computed from it; a definition that does not parse is replaced by the installed one, and a
topic with neither is left out (named in the report). Offered QoS profiles are kept when they are valid.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BagEmptyError, BagError, BagTypeNotFoundError
from .qos import load_yaml, normalize_qos
from .reader import BagReader
from .schema import definition_hash, normalize_type_name, schema_text, type_hash
from .writer import BagWriter

__all__ = ["RecoverReport", "recover"]


@dataclass
class RecoverReport:
    source: Path
    output: Path
    messages: int = 0
    topics: int = 0
    was_closed: bool = True  # the input had its summary (nothing was cut off)
    unread_bytes: int = 0  # bytes after the input's last complete record (a record cut off by a crash)
    corrupt_chunks: int = 0
    dropped: dict = field(default_factory=dict)  # topic -> why it was left out

    def summary(self) -> str:
        parts = [f"{self.messages} messages on {self.topics} topics from {self.source} -> {self.output}"]
        if not self.was_closed:
            parts.append(f"the input was not closed: {self.unread_bytes} bytes after its last complete record dropped")
        if self.corrupt_chunks:
            parts.append(f"{self.corrupt_chunks} corrupt chunks skipped")
        for topic, why in self.dropped.items():
            parts.append(f"topic {topic} left out ({why})")
        return "; ".join(parts)


def _definition(reader: BagReader, type_name: str) -> tuple[str, str]:
    """``(schema text, RIHS01 hash)`` for ``type_name``: the bag's own definition if it parses, else the
    installed one; BagTypeNotFoundError if neither exists."""
    found = reader.schema_data(type_name)
    if found is not None and found[0] == "ros2msg":
        try:
            text = found[1].decode("utf-8")
            return text, definition_hash(type_name, text)
        except (UnicodeDecodeError, BagTypeNotFoundError):
            pass
    try:
        text = schema_text(type_name)
        return text, type_hash(type_name)
    except BagTypeNotFoundError:
        raise BagTypeNotFoundError(type_name, "no definition that parses in the bag, none installed") from None


def _offered(metadata: dict) -> list:
    """The channel's offered QoS profiles if they are a valid list, else none."""
    try:
        profiles = load_yaml(metadata.get("offered_qos_profiles") or "[]")
        if isinstance(profiles, list) and all(isinstance(p, dict) for p in profiles):
            return [normalize_qos(p) for p in profiles]
    except Exception:  # any malformed profile: the copy has none rather than a wrong one
        pass
    return []


def recover(source: "str | os.PathLike[str]", output: "str | os.PathLike[str]") -> RecoverReport:
    """Write the messages that survive in ``source`` (a bag directory or .mcap file) into the new bag
    directory ``output`` (which must not exist, or be empty). Raises BagError (one line) if ``source``
    cannot be read at all or keeps no complete message, or ``output`` cannot be written."""
    source, output = Path(source), Path(output)
    reader = BagReader(source, scan=True)
    report = RecoverReport(source, output, was_closed=not reader.recovered, unread_bytes=reader.unread_bytes,
                           corrupt_chunks=reader.corrupt_chunks)
    plan = {}
    for topic, (type_name, count) in reader.topics().items():
        try:
            canonical = normalize_type_name(type_name)
            plan[topic] = (canonical, *_definition(reader, canonical), _offered(reader.topic_metadata(topic)))
        except BagError as exc:
            report.dropped[topic] = f"type {type_name or '(none)'}: {exc.reason}"
    if not any(reader.topics()[t][1] for t in plan):
        raise BagEmptyError(source, "no complete message to recover (the file ends before its first complete "
                                    "chunk, or every chunk is corrupt)")
    with BagWriter(output) as bag:
        for topic, (type_name, text, thash, qos) in plan.items():
            bag.add_topic(topic, type_name, qos, definition=text, definition_hash=thash)
        for m in reader.messages(list(plan)):
            bag.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        report.messages, report.topics = bag.message_count, len(plan)
    return report
