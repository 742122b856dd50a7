"""expert_player: replay a bag (fuzzy_irl_ros.bagio.BagReader) onto ``topic_prefix`` + its topics.

Publishes the recorded CDR bytes as they are (``publisher.publish(bytes)``), in log-time
order. ``/soccer/robot_pose`` in the bag is published on ``/demo/soccer/robot_pose`` with the
default ``topic_prefix: /demo`` (interfaces.DEMO_PREFIX), so demos never collide with a live
simulator.

Timing: ``rate > 0`` keeps the recorded gaps divided by ``rate`` (1 = recorded speed);
``rate: 0`` publishes as fast as possible with reliable QoS: ``burst`` messages, then a
``burst_pause_s`` pause (default 20 per 5 ms, at most ~4k msg/s, which an rclpy subscriber
with a keep_last 100 queue keeps up with). Waiting for acknowledgements between bursts
would be the exact back-pressure, but Fast DDS acknowledges only on its heartbeat (~3 s:
``Publisher.wait_for_all_acked`` measured 3.0 s per burst here), so it is used only at the
end of the bag.
``wait_for_subscribers: N`` (> 0) first waits until every publisher has N matched subscribers
(up to ``wait_timeout_s``, else exit 1). QoS per topic: reliable, the recorded durability
(a latched topic stays transient_local), keep_last ``queue_depth``.

``loop: true`` replays forever; otherwise the node exits 0 when the bag is played (after
waiting up to ``ack_timeout_s`` for the last messages to be acknowledged).

Bad bags -- missing path, empty or truncated beyond recovery (no complete chunk), corrupt
(not MCAP, bad CRC), a topic of ``expect_types`` (entries ``topic=pkg/msg/Type``; bag topic
names, without the prefix) missing or of another type -- end the node with exit code 1 and
ONE error line naming the file. A bag whose writer was killed plays what was recovered
(warning).

Parameters: see ``config/expert_player.yaml``.
"""

from __future__ import annotations

import time

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bagio import BagError, BagReader, message_class
from . import interfaces as ifc
from ._node_main import FinishMixin, NodeStartupError, run_node


def _ro(description, **kw):
    return ParameterDescriptor(description=description, read_only=True, **kw)


def _frange(lo, hi):
    return [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]


class ExpertPlayerNode(FinishMixin, Node):
    NODE_NAME = "expert_player"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.declare_parameter("bag", "", _ro("bag directory or .mcap file"))
        self.declare_parameter("topic_prefix", ifc.DEMO_PREFIX, _ro("prepended to every bag topic ('' = none)"))
        self.declare_parameter("rate", 1.0, _ro("speed factor of the recorded timing; 0 = as fast as acknowledged",
                                                floating_point_range=_frange(0.0, 1000.0)))
        self.declare_parameter("loop", False, _ro("replay forever"))
        self.declare_parameter("topics", [""], _ro("bag topics to play (empty = all)"))
        self.declare_parameter("expect_types", [""], _ro("required bag topics and types: topic=pkg/msg/Type"))
        self.declare_parameter("wait_for_subscribers", 0, _ro(
            "before playing, wait until every publisher has this many matched subscribers",
            integer_range=[IntegerRange(from_value=0, to_value=1000, step=1)]))
        self.declare_parameter("wait_timeout_s", 30.0, _ro("give up waiting for subscribers (exit 1)",
                                                           floating_point_range=_frange(0.0, 3600.0)))
        self.declare_parameter("start_delay_s", 0.5, _ro("pause after creating the publishers, and again once subscribers matched (discovery)",
                                                         floating_point_range=_frange(0.0, 3600.0)))
        self.declare_parameter("burst_pause_s", 0.005, _ro("rate 0: pause after each burst",
                                                           floating_point_range=_frange(0.0, 10.0)))
        self.declare_parameter("burst", 20, _ro("rate 0: messages published back to back",
                                                integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter("queue_depth", 1000, _ro("publisher keep_last depth",
                                                        integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter("ack_timeout_s", 5.0, _ro("at the end, wait this long for acknowledgements",
                                                         floating_point_range=_frange(0.0, 3600.0)))

        g = lambda n: self.get_parameter(n).value  # noqa: E731
        path = g("bag")
        if not path:
            raise NodeStartupError("expert_player: parameter 'bag' is empty", code=1)
        self.prefix = g("topic_prefix").rstrip("/")
        self.rate, self.loop, self.burst = g("rate"), g("loop"), g("burst")
        self.burst_pause = g("burst_pause_s")
        self.wait_subs, self.wait_timeout = g("wait_for_subscribers"), g("wait_timeout_s")
        self.start_delay, self.ack_timeout = g("start_delay_s"), g("ack_timeout_s")
        wanted = [t for t in g("topics") if t]
        expect = {}
        for entry in (e for e in g("expect_types") if e):
            topic, sep, tname = entry.partition("=")
            if not sep or not topic or not tname:
                raise NodeStartupError(f"expert_player: expect_types entry {entry!r} is not topic=pkg/msg/Type")
            expect[topic.strip()] = tname.strip()
        try:
            self.reader = BagReader(path)
            if expect:
                self.reader.require(expect)
            topics = self.reader.topics()
            if self.reader.corrupt_chunks:
                raise NodeStartupError(f"{self.reader.files[0]}: corrupt bag ({self.reader.corrupt_chunks} corrupt chunks)", 1)
            missing = [t for t in wanted if t not in topics]
            if missing:
                raise NodeStartupError(f"{path}: topics not in bag: {', '.join(missing)}", 1)
            self.topics = wanted or sorted(topics)
            if sum(topics[t][1] for t in self.topics) == 0:
                raise NodeStartupError(f"{path}: no messages (empty or truncated beyond recovery)", 1)
            empty = [t for t in expect if topics[t][1] == 0]
            if empty:
                raise NodeStartupError(
                    f"{self.reader.files[0]}: no messages on {', '.join(empty)} (truncated beyond recovery?)", 1)
            # read every chunk once before publishing anything: a corrupt bag fails here
            for _ in self.reader.messages(self.topics):
                pass
            self.pubs = {}
            for t in self.topics:
                cls = message_class(topics[t][0])
                self.pubs[t] = self.create_publisher(cls, self.prefix + t, self._qos(t))
        except BagError as exc:
            raise NodeStartupError(str(exc), code=1) from None
        if self.reader.recovered:
            self.get_logger().warning(f"{path}: bag was not closed; playing the {self.reader.message_count} recovered messages")
        self.path = path
        self.played = 0
        self.get_logger().info(
            f"playing {path} ({', '.join(f'{t} {topics[t][1]}' for t in self.topics)}) "
            f"onto prefix {self.prefix or '(none)'} at rate {self.rate}{' (loop)' if self.loop else ''}")
        self._timer = self.create_timer(0.01, self._play_once_timer)

    def _on_set_parameters(self, params):
        for p in params:
            if p.name == "topic_prefix" and p.value and not str(p.value).startswith("/"):
                return SetParametersResult(successful=False, reason=f"topic_prefix must start with '/', got {p.value!r}")
        return SetParametersResult(successful=True)

    def _qos(self, topic: str) -> QoSProfile:
        durability = DurabilityPolicy.VOLATILE
        try:
            profiles = yaml.safe_load(self.reader.topic_metadata(topic).get("offered_qos_profiles", "") or "[]")
            if profiles and str(profiles[0].get("durability", "")).lower() == "transient_local":
                durability = DurabilityPolicy.TRANSIENT_LOCAL
        except (yaml.YAMLError, AttributeError, BagError, IndexError, TypeError):
            pass
        return QoSProfile(depth=self.get_parameter("queue_depth").value, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE, durability=durability)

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

    def _wait_acked(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        for pub in self.pubs.values():
            while self._ok():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                if pub.wait_for_all_acked(Duration(seconds=min(left, 0.1))):
                    break
        return self._ok()

    def _play_once_timer(self) -> None:
        self.destroy_timer(self._timer)  # one shot: playback runs in this callback
        if not self._sleep_until(time.monotonic() + self.start_delay):
            return
        if self.wait_subs > 0:
            deadline = time.monotonic() + self.wait_timeout
            while self._ok() and any(p.get_subscription_count() < self.wait_subs for p in self.pubs.values()):
                if time.monotonic() > deadline:
                    short = [self.prefix + t for t, p in self.pubs.items() if p.get_subscription_count() < self.wait_subs]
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
        except BagError as exc:
            self.get_logger().error(str(exc))
            self.finish(1)
            return
        if self._ok():
            self._wait_acked(self.ack_timeout)
            self.get_logger().info(f"played {self.played} messages from {self.path}")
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
