"""expert_player: replay a bag (fuzzy_irl_ros.bagio) onto ``topic_prefix`` + its topics.

Publishes the recorded CDR bytes as they are (``publisher.publish(bytes)``), in log-time
order. ``/soccer/robot_pose`` in the bag is published on ``demo/soccer/robot_pose`` (relative: under
the node's namespace) with the default ``topic_prefix: demo`` (interfaces.DEMO_PREFIX), so demos never
collide with a live simulator.

Timing: ``rate > 0`` keeps the recorded gaps divided by ``rate`` (1 = recorded speed);
``rate: 0`` publishes as fast as possible with reliable QoS: ``burst`` messages, then a
``burst_pause_s`` pause (default 20 per 5 ms, at most ~4k msg/s, which an rclpy subscriber
with a keep_last 100 queue keeps up with). Waiting for acknowledgements between bursts
would be the exact back-pressure, but Fast DDS acknowledges only on its heartbeat (seconds apart), so
``Publisher.wait_for_all_acked`` is used only at the end of the bag.
``wait_for_subscribers: N`` (> 0) first waits until every publisher has N matched subscribers
(up to ``wait_timeout_s``, else exit 1). QoS per topic: reliable, the recorded durability
(transient_local if every recorded publisher offered it, so a latched topic stays latched), keep_last
``queue_depth`` — for a volatile topic at least the topic's message count in the bag, so any message a
subscriber missed can still be re-sent.

``loop: true`` replays forever; otherwise the node exits 0 when the bag is played and every matched
subscriber acknowledged every message, or exits 1 naming the topics if that took longer than
``ack_timeout_s`` (those messages may be lost).

Checks before anything is published (``bagio.playback.open_playback``), each failure ONE error line naming
the bag and exit code 2: the bag opens (missing path, empty, truncated beyond recovery, not MCAP, bad
CRC); the topics of ``expect_types`` are in it with those types (default: the demonstration topics a
coordinator needs, :data:`REQUIRED_TYPES`; entries ``topic=pkg/msg/Type``, bag names without the prefix;
``-p "expect_types:=['']"`` requires none, to replay any bag); every played topic that the soccer
interface defines has its type (:data:`SOCCER_TYPES`: a ``/soccer/robot_pose`` of another type is refused,
naming topic, expected and found type); every played type has an installed message class. A bag whose
writer was killed plays what was recovered (warning).

Parameters: see ``config/expert_player.yaml``.
"""

from __future__ import annotations

import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bagio import BagError, message_class, normalize_type_name
from ..bagio.playback import open_playback
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node, wall_timer
from .params import Param, declare_params


def _bare(topic: str) -> str:
    return topic.lstrip("/")


#: what a coordinator subscribes to: by default the player waits for it, so it may be started before it
DEMONSTRATION_TOPICS = (ifc.ROBOT_POSE, ifc.BALL_POSE, ifc.EPISODE, ifc.EPISODE_START)
#: the demonstration topics a coordinator cannot do without, and their types (default ``expect_types``)
REQUIRED_TYPES = {
    "/" + ifc.ROBOT_POSE: "geometry_msgs/msg/PoseStamped",
    "/" + ifc.BALL_POSE: "geometry_msgs/msg/PoseStamped",
    "/" + ifc.EPISODE: "std_msgs/msg/UInt32",
}
#: the type of every soccer topic a recording holds: a played topic of that name must have it
SOCCER_TYPES = {
    **REQUIRED_TYPES,
    "/" + ifc.EPISODE_START: "std_msgs/msg/Header",
    "/" + ifc.TERMINAL: "std_msgs/msg/Bool",
    "/" + ifc.EVENT: "std_msgs/msg/String",
    "/" + ifc.ACTION: "std_msgs/msg/UInt8",
    "/" + ifc.CMD_VEL: "geometry_msgs/msg/Twist",
}
PARAMS = (
    Param("bag", "", "bag directory or .mcap file", read_only=True),
    Param("topic_prefix", ifc.DEMO_PREFIX, "prepended to every bag topic: relative (default: under the node's "
          "namespace), absolute ('/demo'), or '' (the bag's own names, made relative)", read_only=True),
    Param("rate", 1.0, "speed factor of the recorded timing; 0 = as fast as acknowledged", low=0.0, high=1000.0,
          read_only=True),
    Param("loop", False, "replay forever", read_only=True),
    Param("topics", [], "bag topics to play (empty = all)", array_of=str, read_only=True),
    Param("expect_types", [f"{t}={ty}" for t, ty in REQUIRED_TYPES.items()],
          "bag topics that must be there, with their types: topic=pkg/msg/Type ([''] = none)", array_of=str,
          read_only=True),
    Param("wait_for_subscribers", 1, "before playing, wait until each publisher of wait_topics has this many matched "
          "subscribers (0 = play at once)", low=0, high=1000, read_only=True),
    Param("wait_topics", list(DEMONSTRATION_TOPICS), "bag topics whose subscribers to wait for, among those played "
          "(a bag without any of them plays at once); empty = every played topic", array_of=str, read_only=True),
    Param("wait_timeout_s", 300.0, "give up waiting for subscribers (exit 1)", low=0.0, high=1e6, read_only=True),
    Param("start_delay_s", 0.5, "pause after creating the publishers, and again once subscribers matched (discovery)",
          low=0.0, high=3600.0, read_only=True),
    Param("burst_pause_s", 0.005, "rate 0: pause after each burst", low=0.0, high=10.0, read_only=True),
    Param("burst", 20, "rate 0: messages published back to back", low=1, high=100000, read_only=True),
    Param("queue_depth", 1000, "publisher keep_last depth", low=1, high=100000, read_only=True),
    Param("ack_timeout_s", 60.0, "at the end, wait this long for every subscriber to acknowledge every message "
          "(a loaded subscriber can be many seconds behind; unacknowledged messages are lost when the player "
          "exits)", low=0.0, high=3600.0, read_only=True),
)


def parse_expect_types(entries) -> dict[str, str]:
    """``["topic=pkg/msg/Type", ...]`` (empty entries ignored) -> ``{topic: pkg/msg/Type}``; ValueError naming a
    bad entry."""
    expect = {}
    for entry in (e for e in entries if e):
        topic, sep, tname = entry.partition("=")
        topic, tname = topic.strip(), tname.strip()
        if not sep or not topic or not tname:
            raise ValueError(f"expect_types entry {entry!r} is not topic=pkg/msg/Type")
        try:
            expect[topic] = normalize_type_name(tname)
        except BagError as exc:
            raise ValueError(f"expect_types entry {entry!r}: {exc.reason}") from None
    return expect


class ExpertPlayerNode(FinishMixin, Node):
    NODE_NAME = "expert_player"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        params = declare_params(self, PARAMS, self._check_prefix)
        path = params.bag
        if not path:
            raise NodeStartupError("expert_player: parameter 'bag' is empty")
        self.prefix = params.topic_prefix.rstrip("/")
        self.rate, self.loop, self.burst = params.rate, params.loop, params.burst
        self.burst_pause = params.burst_pause_s
        self.wait_subs, self.wait_timeout = params.wait_for_subscribers, params.wait_timeout_s
        self.wait_topics = {_bare(t) for t in params.wait_topics if t}
        self.start_delay, self.ack_timeout = params.start_delay_s, params.ack_timeout_s
        self.queue_depth = params.queue_depth
        try:
            expect = parse_expect_types(params.expect_types)
        except ValueError as exc:
            raise NodeStartupError(f"expert_player: {exc}") from None
        try:
            self.plan = open_playback(path, topics=params.topics, required=expect, known=SOCCER_TYPES)
        except BagError as exc:
            raise NodeStartupError(str(exc)) from None
        self.reader, self.topics = self.plan.reader, self.plan.topics
        self.pubs = {t: self.create_publisher(message_class(self.plan.types[t]), self._out(t), self._qos(t))
                     for t in self.topics}
        if self.reader.recovered:
            self.get_logger().warning(f"{path}: bag was not closed; playing the {self.reader.message_count} recovered messages")
        self.path = path
        self.played = 0
        self.get_logger().info(
            f"playing {path} ({', '.join(f'{t} {self.plan.counts[t]}' for t in self.topics)}) "
            f"onto {self.resolve_topic_name(self._out('x'))[:-2] or '(no prefix)'} at rate {self.rate}{' (loop)' if self.loop else ''}")
        self._timer = wall_timer(self, 0.01, self._play_once_timer)

    @staticmethod
    def _check_prefix(name, value):
        if name == "topic_prefix" and value and (value.strip("/") == "" or "//" in value or " " in value):
            return f"topic_prefix must be a topic name prefix such as 'demo' or '/demo', got {value!r}"
        return None

    def _out(self, bag_topic: str) -> str:
        """The name a bag topic is played on: the prefix, then the bag's name (relative without a prefix)."""
        return f"{self.prefix}/{_bare(bag_topic)}" if self.prefix else _bare(bag_topic)

    def _qos(self, topic: str) -> QoSProfile:
        depth = self.queue_depth
        if self.plan.durability[topic] == "transient_local":
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        else:
            durability = DurabilityPolicy.VOLATILE
            # the writer keeps every message of the topic, so it can still re-send one a subscriber missed
            # (a dropped packet on a loaded machine) however far the playback has gone on
            depth = max(depth, min(self.plan.counts[topic], ifc.DEMONSTRATION_DEPTH))
        return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                          durability=durability)

    # ------------------------------------------------------------ playback
    def _ok(self) -> bool:
        return self.context.ok() and self.exit_code is None

    def _sleep_until(self, t: float) -> bool:
        while self._ok():
            left = t - time.monotonic()
            if left <= 0:
                return True
            time.sleep(min(left, 0.05))
        return False

    def _unacknowledged(self, timeout_s: float) -> list[str]:
        """Wait up to ``timeout_s`` for every matched subscriber to acknowledge every message; the topics whose
        messages are still not all acknowledged then (empty: all delivered, or the node is closing)."""
        deadline = time.monotonic() + timeout_s
        pending = list(self.pubs.items())
        while pending and self._ok():
            topic, pub = pending[0]
            left = deadline - time.monotonic()
            if left <= 0:
                return [self.resolve_topic_name(self._out(t)) for t, _ in pending]
            if pub.wait_for_all_acked(Duration(seconds=min(left, 0.1))):
                pending.pop(0)
        return []

    def _play_once_timer(self) -> None:
        self.destroy_timer(self._timer)  # one shot: playback runs in this callback
        if not self._sleep_until(time.monotonic() + self.start_delay):
            return
        if self.wait_subs > 0:
            deadline = time.monotonic() + self.wait_timeout
            waited = {t: p for t, p in self.pubs.items() if not self.wait_topics or _bare(t) in self.wait_topics}
            if any(p.get_subscription_count() < self.wait_subs for p in waited.values()):
                self.get_logger().info(f"waiting for {self.wait_subs} subscriber(s) on "
                                       f"{', '.join(self.resolve_topic_name(self._out(t)) for t in waited)} before playing")
            while self._ok() and any(p.get_subscription_count() < self.wait_subs for p in waited.values()):
                if time.monotonic() > deadline:
                    short = [self.resolve_topic_name(self._out(t)) for t, p in waited.items()
                             if p.get_subscription_count() < self.wait_subs]
                    self.get_logger().error(
                        f"{self.path}: fewer than {self.wait_subs} subscribers on {', '.join(short)} after {self.wait_timeout} s")
                    self.finish(1)
                    return
                time.sleep(0.02)
            # A writer sees the reader before the reader has matched the writer; messages sent in
            # between are dropped by the reader (seen under load: a lost first episode). Settle.
            if not self._sleep_until(time.monotonic() + self.start_delay):
                return
        try:
            while self._ok():
                self._play_pass()
                if not self.loop:
                    break
        except BagError as exc:  # the bag changed under the player (every chunk decoded at start-up)
            self.get_logger().error(str(exc))
            self.finish(2)
            return
        if self._ok():
            late = self._unacknowledged(self.ack_timeout)
            if late:
                self.get_logger().error(f"played {self.played} messages from {self.path}, but after "
                                        f"{self.ack_timeout:g} s (ack_timeout_s) a subscriber still had not "
                                        f"acknowledged all of them on {', '.join(late)}: they may be lost")
                self.finish(1)
                return
            self.get_logger().info(f"played {self.played} messages from {self.path}; every subscriber "
                                   "acknowledged them")
            self.finish(0)

    def _play_pass(self) -> None:
        t_bag0 = None
        t_wall0 = time.monotonic()
        pubs, rate, burst = self.pubs, self.rate, self.burst
        n = 0
        for m in self.reader.messages(self.topics):
            if rate > 0:
                if t_bag0 is None:
                    t_bag0 = m.log_time_ns
                due = t_wall0 + (m.log_time_ns - t_bag0) * 1e-9 / rate
                if due > time.monotonic() and not self._sleep_until(due):
                    return
            elif not self._ok():
                return
            pubs[m.topic].publish(m.data)
            self.played += 1
            n += 1
            if rate == 0 and n % burst == 0 and self.burst_pause > 0:
                time.sleep(self.burst_pause)


def main(args=None):
    return run_node(ExpertPlayerNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
