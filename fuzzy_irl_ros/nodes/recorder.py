"""recorder: record topics into a rosbag2-format MCAP bag (fuzzy_irl_ros.bagio.BagWriter).

Subscribes with ``raw=True`` and writes the CDR bytes as received, so any message type whose
definition is installed can be recorded. Types come from the ``types`` parameter (same order
as ``topics``) or are discovered from the graph (``get_topic_names_and_types``, polled every
``discovery_period_s``); a topic is subscribed as soon as its type is known, before any publisher
may exist (reliable, volatile, keep_last ``queue_depth``).

QoS follows the publishers, as rosbag2's recorder does: once publishers of a topic are discovered
(``get_publishers_info_by_topic``) the subscription is re-created with the policies that match all
of them (reliable unless one is best-effort; transient_local if they all are, so a latched
``/soccer/episode_start`` is recorded latched even when the recorder started first), and the
profiles they offer are stored in the bag (``offered_qos_profiles``, one per publisher), which is
what ``expert_player`` offers again on replay. A message that reaches the recorder twice while it
changes subscriptions (a latched history re-sent to the new one) is written once. A publisher that
appears later with other policies gets a matching subscription too; the bag keeps the first
publishers' profiles (a warning names the topic).

Times: ``log_time`` = the publisher's send time (DDS source timestamp; receive time when the
middleware gives none), ``publish_time`` = the same. Using the send time makes the bag order
the publication order across topics (robot pose, ball pose, terminal and episode messages
of one simulator step stay in the order they were published), which receive times do not
guarantee.

Ends on SIGINT/SIGTERM, or after ``max_duration_s`` (> 0): the bag is closed (summary,
``metadata.yaml``). Chunks are handed to the OS at ``chunk_size`` bytes or every ``flush_interval_s``,
so a SIGKILL loses at most the open chunk (BagReader recovers the rest, ``fuzzy-irl bag recover``
writes a closed copy). When the disk refuses a write (full, file size limit, read-only, I/O error)
the recorder logs one error line naming the bag, what it keeps and why, and exits 1; the file is
cut back to its last complete chunk, so everything recorded before stays readable. A bag it cannot
create at all (read-only directory, a file in the way) is a start-up error (exit 2).

Parameters: see ``config/recorder.yaml``.
"""

from __future__ import annotations

import datetime
import time
from collections import deque

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rclpy.node import Node

from ..bagio import BagError, BagWriteError, BagWriter, message_class, normalize_qos, normalize_type_name
from ..bagio.qos import subscription_policies
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params

PARAMS = (
    Param("output", "", "bag directory to create (empty: rosbag2_<date>_<time>)", read_only=True),
    Param("topics", [], "topics to record", array_of=str, read_only=True),
    Param("types", [], "message types for topics, same order (pkg/msg/Type); empty entries or list: discover",
          array_of=str, read_only=True),
    Param("max_duration_s", 0.0, "stop after this many seconds (0 = until SIGINT/SIGTERM)", low=0.0, high=1e9,
          read_only=True),
    Param("chunk_size", 65536, "MCAP chunk size in bytes (uncompressed): a SIGKILL loses at most the open chunk",
          low=512, high=64 << 20, read_only=True),
    Param("flush_interval_s", 0.25, "close and write the open chunk at least this often (bounds SIGKILL loss)",
          low=0.01, high=3600.0, read_only=True),
    Param("compression", "zstd", "chunk compression", choices=("zstd", "lz4", "none", ""), read_only=True),
    Param("queue_depth", 1000, "subscription keep_last depth", low=1, high=100000, read_only=True),
    Param("discovery_period_s", 0.2, "graph polling period for topic types and publishers' QoS", low=0.01,
          high=60.0, read_only=True),
    Param("overwrite", False, "replace an existing bag directory's files", read_only=True),
)

_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}
#: how long an old subscription outlives its replacement at most (until the new one matched every publisher)
HANDOVER_S = 2.0


class _Recent:
    """Keys of a topic's last messages (publisher send time, sequence number): a message that arrives again
    (on the replacing subscription, or as a latched history re-sent) is recognised and written once."""

    def __init__(self, size: int):
        self._order: deque = deque()
        self._keys: set = set()
        self._size = size

    def seen(self, key) -> bool:
        if key in self._keys:
            return True
        self._keys.add(key)
        self._order.append(key)
        if len(self._order) > self._size:
            self._keys.discard(self._order.popleft())
        return False


class _Topic:
    """One recorded topic: its type, current subscription (and the one it replaces), what the bag stores."""

    def __init__(self, name: str, type_name: "str | None", depth: int):
        self.name = name
        self.type_name = type_name
        self.sub = None
        self.policies: "tuple[str, str] | None" = None  # (reliability, durability) of self.sub
        self.retiring: list = []  # (old subscription, destroy at monotonic time)
        self.in_bag = False  # channel registered (with the publishers' offered profiles)
        self.stored: list = []  # the offered profiles in the bag
        self.warned: set = set()  # sets of offered profiles that differ from the stored ones, reported
        self.recent = _Recent(depth)


class RecorderNode(FinishMixin, Node):
    NODE_NAME = "recorder"

    def __init__(self):
        # no /rosout: the closing summary is logged after the context is shut down by a signal
        super().__init__(self.NODE_NAME, enable_rosout=False)
        params = declare_params(self, PARAMS)
        topics = [t for t in params.topics if t]
        if not topics:
            raise NodeStartupError("recorder: parameter 'topics' is empty (e.g. -p topics:='[/soccer/robot_pose]')")
        types = list(params.types)
        if types == [""] or not types:
            types = [""] * len(topics)
        if len(types) != len(topics):
            raise NodeStartupError(f"recorder: 'types' has {len(types)} entries for {len(topics)} topics")
        self.depth = params.queue_depth
        self.recorded: dict[str, _Topic] = {}
        for topic, tname in zip(topics, types):
            if tname:
                try:
                    tname = normalize_type_name(tname)
                    message_class(tname)
                except BagError as exc:
                    raise NodeStartupError(f"recorder: topic {topic}: {exc}") from None
            name = self.resolve_topic_name(topic)
            self.recorded[name] = _Topic(name, tname or None, self.depth)
        output = params.output or datetime.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        try:
            self.bag = BagWriter(output, chunk_size=params.chunk_size, compression=params.compression,
                                 flush_interval_s=params.flush_interval_s, overwrite=params.overwrite)
        except BagError as exc:
            raise NodeStartupError(f"recorder: {exc}") from None
        self.output = output
        self.t_start = time.monotonic()
        self.max_duration = params.max_duration_s
        self._discover()
        wall_timer(self, params.discovery_period_s, self._on_timer)
        wall_timer(self, params.flush_interval_s, self._on_flush)
        self.get_logger().info(f"recording {', '.join(self.recorded)} to {output}")

    # ------------------------------------------------------------ discovery
    def _on_timer(self) -> None:
        if self.max_duration > 0 and time.monotonic() - self.t_start >= self.max_duration:
            self.get_logger().info(f"max_duration_s {self.max_duration} reached")
            self.finish(0)
            return
        self._discover()

    def _on_flush(self) -> None:
        # a quiet topic still gets its last messages onto disk within flush_interval_s
        if not self.bag.closed:
            try:
                self.bag.flush()
            except BagWriteError as exc:
                self._write_failed(exc)

    def _discover(self) -> None:
        if self.bag.closed:
            return
        graph = None
        now = time.monotonic()
        for t in self.recorded.values():
            if t.type_name is None:
                if graph is None:
                    graph = dict(self.get_topic_names_and_types())
                found = graph.get(t.name)
                if not found:
                    continue
                if len(found) > 1:
                    self.get_logger().warning(f"{t.name} has several types {found}; recording {found[0]}")
                try:
                    t.type_name = normalize_type_name(found[0])
                    message_class(t.type_name)
                except BagError as exc:
                    self.get_logger().error(f"cannot record {t.name}: {exc}")
                    t.type_name = ""
            if not t.type_name:
                continue
            offered = [normalize_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(t.name)]
            if offered and not t.in_bag and not self._register(t, offered):
                continue
            self._follow_publishers(t, offered)
            self._retire(t, len(offered), now)

    def _register(self, t: _Topic, offered: list) -> bool:
        """Add the topic to the bag with the profiles its publishers offer (before its first message)."""
        try:
            self.bag.add_topic(t.name, t.type_name, offered)
        except BagError as exc:
            self.get_logger().error(f"cannot record {t.name}: {exc}")
            t.type_name = ""
            return False
        t.in_bag, t.stored = True, offered
        return True

    def _follow_publishers(self, t: _Topic, offered: list) -> None:
        """Subscribe, or re-subscribe with the policies that match every publisher now offering."""
        want = subscription_policies(offered)
        if t.sub is None:
            t.sub, t.policies = self._subscribe(t, want), want
            how = f"{want[0]} {want[1]}" if offered else "reliable volatile until a publisher appears"
            self.get_logger().info(f"subscribed {t.name} [{t.type_name}] {how}")
        elif t.policies != want:
            t.retiring.append((t.sub, time.monotonic() + HANDOVER_S))
            self.get_logger().info(f"{t.name}: its publishers offer {want[0]} {want[1]}, the subscription follows "
                                   f"(was {t.policies[0]} {t.policies[1]})")
            t.sub, t.policies = self._subscribe(t, want), want
        new = [p for p in offered if p not in t.stored]
        key = tuple(sorted(str(p) for p in new))
        if t.stored and new and key not in t.warned:
            t.warned.add(key)
            self.get_logger().warning(f"{t.name}: a publisher that appeared later offers other QoS than the bag "
                                      "stores (the first publishers' profiles)")

    def _retire(self, t: _Topic, publishers: int, now: float) -> None:
        """Destroy replaced subscriptions once the new one matched every publisher (or after HANDOVER_S)."""
        if not t.retiring:
            return
        matched = t.sub.get_publisher_count() >= publishers
        keep = []
        for sub, deadline in t.retiring:
            if matched or now >= deadline:
                self.destroy_subscription(sub)
            else:
                keep.append((sub, deadline))
        t.retiring = keep

    def _subscribe(self, t: _Topic, policies: tuple[str, str]):
        qos = QoSProfile(depth=self.depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=_RELIABILITY[policies[0]], durability=_DURABILITY[policies[1]])
        bag, recent = self.bag, t.recent

        def on_message(data, info, _t=t):
            src = info.get("source_timestamp") or time.time_ns()
            seq = info.get("publication_sequence_number")
            if recent.seen((src, seq) if seq is not None else (src, bytes(data))) or bag.closed:
                return
            if not _t.in_bag and not self._register(
                    _t, [normalize_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(_t.name)]):
                return
            try:
                bag.write(_t.name, data, src, src)
            except BagWriteError as exc:
                self._write_failed(exc)

        return self.create_subscription(message_class(t.type_name), t.name, on_message, qos, raw=True)

    def _write_failed(self, exc: BagWriteError) -> None:
        if self.exit_code is None:
            self.get_logger().error(f"recording stopped: {exc}")
            self.finish(1)

    # ------------------------------------------------------------ closing
    def close(self) -> None:
        if self.bag.failed is None and not self.bag.closed:
            self.bag.close()
            counts = ", ".join(f"{t} {c}" for t, (_ty, c) in self.bag.topics().items())
            self.get_logger().info(f"closed {self.output}: {self.bag.message_count} messages ({counts})")


def main(args=None):
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
