"""recorder: record topics into a rosbag2-format MCAP bag (fuzzy_irl_ros.bagio.BagWriter).

Subscribes with ``raw=True`` and writes the CDR bytes as received, so any message type whose
definition is installed can be recorded. Types come from the ``types`` parameter (same order
as ``topics``) or are discovered from the graph (``get_topic_names_and_types``, polled every
``discovery_period_s``); a topic is subscribed as soon as its type is known. The
subscription QoS follows the publishers (reliable unless one is best-effort;
transient_local if they all are, so a latched ``/soccer/episode`` is recorded too), keep_last
``queue_depth``, and the publishers' offered QoS goes into the bag.

Times: ``log_time`` = the publisher's send time (DDS source timestamp; receive time when the
middleware gives none), ``publish_time`` = the same. Using the send time makes the bag order
the publication order across topics (robot pose, ball pose, terminal and episode messages
of one simulator step stay in the order they were published), which receive times do not
guarantee.

Ends on SIGINT/SIGTERM, or after ``max_duration_s`` (> 0): the bag is closed (summary,
``metadata.yaml``). Chunks are flushed at ``chunk_size`` bytes or every ``flush_interval_s``
so a SIGKILL loses at most the open chunk (BagReader recovers the rest).

Parameters: see ``config/recorder.yaml``.
"""

from __future__ import annotations

import datetime
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bagio import BagError, BagWriter, message_class, normalize_qos, normalize_type_name
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params


PARAMS = (
    Param("output", "", "bag directory to create (empty: rosbag2_<date>_<time>)", read_only=True),
    Param("topics", [], "topics to record", array_of=str, read_only=True),
    Param("types", [], "message types for topics, same order (pkg/msg/Type); empty entries or list: discover",
          array_of=str, read_only=True),
    Param("max_duration_s", 0.0, "stop after this many seconds (0 = until SIGINT/SIGTERM)", low=0.0, high=1e9,
          read_only=True),
    Param("chunk_size", 65536, "MCAP chunk size in bytes", low=512, high=64 << 20, read_only=True),
    Param("flush_interval_s", 0.5, "close and flush the open chunk at least this often (bounds SIGKILL loss)",
          low=0.01, high=3600.0, read_only=True),
    Param("compression", "zstd", "chunk compression", choices=("zstd", "lz4", "none", ""), read_only=True),
    Param("queue_depth", 1000, "subscription keep_last depth", low=1, high=100000, read_only=True),
    Param("discovery_period_s", 0.2, "graph polling period for topic types", low=0.01, high=60.0, read_only=True),
    Param("overwrite", False, "replace an existing bag directory's files", read_only=True),
)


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
        self.wanted = {}
        for topic, tname in zip(topics, types):
            if tname:
                try:
                    tname = normalize_type_name(tname)
                    message_class(tname)
                except BagError as exc:
                    raise NodeStartupError(f"recorder: topic {topic}: {exc}") from None
            self.wanted[self.resolve_topic_name(topic)] = tname or None
        output = self.get_parameter("output").value or datetime.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        try:
            self.bag = BagWriter(
                output,
                chunk_size=self.get_parameter("chunk_size").value,
                compression=self.get_parameter("compression").value,
                flush_interval_s=self.get_parameter("flush_interval_s").value,
                overwrite=self.get_parameter("overwrite").value,
            )
        except BagError as exc:
            raise NodeStartupError(f"recorder: {exc}") from None
        self.output = output
        self.depth = self.get_parameter("queue_depth").value
        self.subs = {}
        self.t_start = time.monotonic()
        self.max_duration = self.get_parameter("max_duration_s").value
        self._discover()
        wall_timer(self, self.get_parameter("discovery_period_s").value, self._on_timer)
        wall_timer(self, self.get_parameter("flush_interval_s").value, self._on_flush)
        self.get_logger().info(f"recording {', '.join(self.wanted)} to {output}")

    # ------------------------------------------------------------ discovery
    def _on_timer(self) -> None:
        if self.max_duration > 0 and time.monotonic() - self.t_start >= self.max_duration:
            self.get_logger().info(f"max_duration_s {self.max_duration} reached")
            self.finish(0)
            return
        if len(self.subs) < len(self.wanted):
            self._discover()

    def _on_flush(self) -> None:
        # a quiet topic still gets its last messages onto disk within flush_interval_s
        if not self.bag.closed:
            self.bag.flush()

    def _discover(self) -> None:
        graph = None
        for topic, tname in self.wanted.items():
            if topic in self.subs:
                continue
            if tname is None:
                if graph is None:
                    graph = dict(self.get_topic_names_and_types())
                found = graph.get(topic)
                if not found:
                    continue
                if len(found) > 1:
                    self.get_logger().warning(f"{topic} has several types {found}; recording {found[0]}")
                tname = normalize_type_name(found[0])
            self._subscribe(topic, tname)

    def _subscribe(self, topic: str, tname: str) -> None:
        infos = self.get_publishers_info_by_topic(topic)
        reliable = all(i.qos_profile.reliability != ReliabilityPolicy.BEST_EFFORT for i in infos)
        latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        qos = QoSProfile(
            depth=self.depth, history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        offered = normalize_qos(infos[0].qos_profile) if infos else normalize_qos(qos)
        offered["depth"] = max(int(offered["depth"]), 1) if infos else self.depth
        if offered["history"] not in ("keep_last", "keep_all"):
            offered["history"] = "keep_last"
        try:
            cls = message_class(tname)
            self.bag.add_topic(topic, tname, offered)
        except BagError as exc:
            self.get_logger().error(f"cannot record {topic}: {exc}")
            self.subs[topic] = None
            return
        bag = self.bag

        def on_message(data, info, _topic=topic):
            now = time.time_ns()
            src = info.get("source_timestamp") or now
            if not bag.closed:
                bag.write(_topic, data, src, src)

        self.subs[topic] = self.create_subscription(cls, topic, on_message, qos, raw=True)
        self.get_logger().info(f"subscribed {topic} [{tname}]"
                               f"{' transient_local' if latched else ''}{'' if reliable else ' best_effort'}")

    # ------------------------------------------------------------ closing
    def close(self) -> None:
        if not self.bag.closed:
            self.bag.close()
            counts = ", ".join(f"{t} {c}" for t, (_ty, c) in self.bag.topics().items())
            self.get_logger().info(f"closed {self.output}: {self.bag.message_count} messages ({counts})")


def main(args=None):
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
