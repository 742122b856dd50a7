"""Benchmark the ROS graph: lockstep steps/s, real-time period jitter, bag write/read rates.

    .venv/bin/python bench/bench_ros_graph.py [--steps 1000] [--seconds 10]

* lockstep: the simulator node (subprocess, ``fuzzy-irl simulator``) against an in-process
  rclpy client following the lockstep protocol (action -> robot pose, ball pose, terminal),
  for each physics preset; with the in-process physics rate for reference;
* batched lockstep: the simulator with N (1, 8, 32) worlds on ``/soccer/batch/*``, negotiated with
  ``/soccer/batch/configure`` (a session of N worlds): one BatchAction of N random actions -> one
  BatchState of N state rows per round trip (finished worlds, terminal or 200 steps, get code
  255 = reset instead); steps/s = N x round trips/s. Two clients: ``callback`` sends the next
  batch from the state callback (the DDS bound), ``BatchClient`` steps synchronously from a
  worker thread while an executor spins in another (what a learner node does);
* realtime: the simulator at ``rate_hz`` 50; period error of the robot-pose arrival times
  at the client (p50/p99 of |dt - 20 ms|, so it includes DDS delivery jitter), beside two ceilings
  in the same run: a bare rclpy node that only publishes from a 50 Hz steady timer, and one that
  only publishes from a ticker thread sleeping to absolute monotonic deadlines while its executor
  spins (the simulator's own mechanism); runs alternate (simulator, timer, thread) ``--rt-rounds``
  times and the errors of all rounds are pooled, so slow drifts of the machine's load hit all three;
  with each publisher's CPU time per tick (all its threads, /proc), which the load barely moves;
* bag: BagWriter raw writes and BagReader reads (PoseStamped), and the same bag through
  the recorder node is not measured here (see docs in recorder.py).

Runs loopback-only in a domain of its own (fuzzy_irl_ros.rosenv).
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from fuzzy_irl_ros import rosenv  # noqa: E402

os.environ.update(rosenv.loopback_env(rosenv.unique_domain_id()))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_msgs.msg import Bool, UInt8  # noqa: E402

from fuzzy_irl_ros.nodes import interfaces as ifc  # noqa: E402
from fuzzy_irl_ros_msgs.msg import BatchAction, BatchState  # noqa: E402
from fuzzy_irl_ros_msgs.srv import ConfigureBatch, ResetWorld  # noqa: E402

FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")


def start_sim(*args):
    return subprocess.Popen([FUZZY_IRL, "simulator", "--ros-args", "-p", "marker_rate_hz:=0.0", *args],
                            env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class LockstepClient:
    def __init__(self, node):
        self.node = node
        self.n = [0, 0, 0]
        self.pub = node.create_publisher(UInt8, ifc.ACTION, ifc.RELIABLE_STREAM)
        for i, (cls, topic) in enumerate(((PoseStamped, ifc.ROBOT_POSE), (PoseStamped, ifc.BALL_POSE),
                                          (Bool, ifc.TERMINAL))):
            node.create_subscription(cls, topic, self._cb(i), ifc.RELIABLE_STREAM)
        self.cli = node.create_client(ResetWorld, ifc.RESET_SERVICE)
        self.sent = 0
        self.target = 0
        self.base = 0
        self.rng = np.random.default_rng(0)

    def _cb(self, i):
        def cb(_msg):
            self.n[i] += 1
            self._maybe_send()
        return cb

    def _maybe_send(self):
        # next action once the previous step's three messages are in
        if self.sent < self.target and self.n[0] == self.n[1] == self.n[2] == self.sent + self.base:
            self.sent += 1
            self.pub.publish(UInt8(data=int(self.rng.integers(0, 4))))


def bench_lockstep(preset: str, steps: int) -> tuple[float, float]:
    sim = start_sim("-p", "mode:=lockstep", "-p", f"physics_preset:={preset}")
    node = rclpy.create_node("bench_lockstep")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    c = LockstepClient(node)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (c.cli.service_is_ready() and c.pub.get_subscription_count()
                                                   and node.count_publishers(ifc.TERMINAL)):
            ex.spin_once(timeout_sec=0.05)
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        fut = c.cli.call_async(ResetWorld.Request(randomize=True, seed=1))
        while not (fut.done() and c.n[2] >= 1):
            ex.spin_once(timeout_sec=0.05)
        c.base = 1
        c.target = steps
        t0 = time.perf_counter()
        c._maybe_send()
        deadline = time.monotonic() + 120
        while c.n[2] < steps + 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.5)
        dt = time.perf_counter() - t0
        done = c.n[2] - 1
    finally:
        ex.shutdown()
        node.destroy_node()
        stop(sim)
    from dataclasses import replace

    from fuzzy_irl_ros.envs.soccer import SoccerConfig, SoccerWorld
    from fuzzy_irl_ros.nodes.simulator import PHYSICS_PRESETS

    world = SoccerWorld(replace(SoccerConfig.from_yaml(), **PHYSICS_PRESETS[preset]))
    t = time.perf_counter()
    for i in range(2000):
        world.step_discrete(i % 4)
        if i % 200 == 199:
            world.reset()
    physics = 2000 / (time.perf_counter() - t)
    return done / dt, physics


def _batch_codes(rows, rng, cap=200):
    codes = rng.integers(0, 4, size=len(rows))
    done = (rows[:, ifc.B_TERMINAL] > 0) | (rows[:, ifc.B_STEP] >= cap)
    codes[done] = ifc.BATCH_RESET_CODE
    return bytes(codes.astype(np.uint8))


def bench_batch(preset: str, worlds: int, rounds: int, client: str = "callback") -> float:
    """Batched lockstep steps/s (worlds x round trips/s) for ``rounds`` round trips."""
    import threading

    from fuzzy_irl_ros.nodes.batch_client import BatchClient

    sim = start_sim("-p", "mode:=lockstep", "-p", f"physics_preset:={preset}")  # worlds: the client configures
    node = rclpy.create_node("bench_batch")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    rng = np.random.default_rng(0)
    K = len(ifc.BATCH_STATE_FIELDS)
    try:
        if client == "callback":
            pub = node.create_publisher(BatchAction, ifc.BATCH_ACTION, ifc.RELIABLE_STREAM)
            cli = node.create_client(ConfigureBatch, ifc.BATCH_CONFIGURE)
            st = {"n": 0, "target": 0, "session": None}
            msg = BatchAction()

            def on_state(m):
                if (m.session, m.request) != (st["session"], st["n"] + 1):
                    return  # not the answer to our latest request
                st["n"] += 1
                if st["n"] <= st["target"]:
                    msg.request = st["n"] + 1
                    msg.codes = _batch_codes(np.frombuffer(m.rows, dtype=np.float64).reshape(worlds, K), rng)
                    pub.publish(msg)

            node.create_subscription(BatchState, ifc.BATCH_STATE, on_state, ifc.RELIABLE_STREAM)
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and not (pub.get_subscription_count() and cli.service_is_ready()
                                                       and node.count_publishers(ifc.BATCH_STATE)):
                ex.spin_once(timeout_sec=0.05)
            t_end = time.monotonic() + 1.0
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
            fut = cli.call_async(ConfigureBatch.Request(worlds=worlds))
            ex.spin_until_future_complete(fut, timeout_sec=30.0)
            res = fut.result()
            if res is None or not res.success:
                raise RuntimeError(f"configure {worlds} worlds failed: {res}")
            st["session"] = msg.session = res.session
            st["target"] = rounds
            t0 = time.perf_counter()
            msg.request, msg.codes = 1, bytes([ifc.BATCH_HOLD] * worlds)
            pub.publish(msg)  # answer 1 starts the chain; rounds more follow
            deadline = time.monotonic() + 300
            while st["n"] < rounds + 1 and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.5)
            dt = time.perf_counter() - t0
            done = st["n"] - 1
        else:
            bc = BatchClient(node, worlds, timeout=30.0)
            spinner = threading.Thread(target=ex.spin, daemon=True)
            spinner.start()
            bc.wait_for_simulator(timeout=30.0)
            time.sleep(0.7)
            bc.configure()
            rows = bc.hold()
            t0 = time.perf_counter()
            for _ in range(rounds):
                rows = bc.step(list(_batch_codes(rows, rng)))
            dt = time.perf_counter() - t0
            done = rounds
    finally:
        ex.shutdown()
        node.destroy_node()
        stop(sim)
    return worlds * done / dt


def bench_batch_inprocess(preset: str, worlds: int, steps: int = 4000) -> float:
    """The node's batch bookkeeping + physics without DDS (the ceiling of the batched lockstep)."""
    from dataclasses import replace

    from fuzzy_irl_ros.envs.soccer import SoccerConfig
    from fuzzy_irl_ros.nodes.simulator import PHYSICS_PRESETS, _BatchWorlds

    b = _BatchWorlds(replace(SoccerConfig.from_yaml(), **PHYSICS_PRESETS[preset]), worlds, 0)
    rng = np.random.default_rng(0)
    rounds = max(20, steps // worlds)
    t = time.perf_counter()
    for _ in range(rounds):
        b.step(_batch_codes(b.array(), rng))
        b.next_rows()
    return worlds * rounds / (time.perf_counter() - t)


BARE_TIMER = """
import sys, rclpy
from rclpy.clock import Clock, ClockType
from geometry_msgs.msg import PoseStamped
from fuzzy_irl_ros.nodes import interfaces as ifc
rclpy.init()
node = rclpy.create_node("bare_timer")
pub = node.create_publisher(PoseStamped, sys.argv[1], ifc.RELIABLE_STREAM)
msg = PoseStamped()
node.create_timer(1.0 / float(sys.argv[2]), lambda: pub.publish(msg), clock=Clock(clock_type=ClockType.STEADY_TIME))
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
"""


BARE_THREAD = """
import sys, threading, time, rclpy
from geometry_msgs.msg import PoseStamped
from fuzzy_irl_ros.nodes import interfaces as ifc
rclpy.init()
node = rclpy.create_node("bare_thread")
pub = node.create_publisher(PoseStamped, sys.argv[1], ifc.RELIABLE_STREAM)
msg = PoseStamped()
period = round(1e9 / float(sys.argv[2]))
stop = threading.Event()
def tick():
    deadline = time.monotonic_ns() + period
    while not stop.wait(max(0, deadline - time.monotonic_ns()) * 1e-9):
        pub.publish(msg)
        deadline += period
        now = time.monotonic_ns()
        if deadline < now:  # missed ticks skipped, as the simulator's ticker (and an rcl timer) does
            deadline += (1 + (now - deadline - 1) // period) * period
ticker = threading.Thread(target=tick, daemon=True)
ticker.start()
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
stop.set()
ticker.join()
"""


def _start_ceiling(code: str, topic: str, rate_hz: float):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [os.path.dirname(os.path.dirname(
        os.path.abspath(__file__))), os.environ.get("PYTHONPATH")])))
    return subprocess.Popen([sys.executable, "-c", code, topic, str(rate_hz)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def start_bare_timer(topic: str, rate_hz: float):
    """The ceiling of the real-time simulator: a bare rclpy node whose steady-clock timer publishes an empty
    PoseStamped at ``rate_hz`` and does nothing else (same QoS, same executor kind as the simulator)."""
    return _start_ceiling(BARE_TIMER, topic, rate_hz)


def start_bare_thread(topic: str, rate_hz: float):
    """The like-for-like ceiling: a bare rclpy node whose ticker thread sleeps to absolute monotonic deadlines
    and publishes an empty PoseStamped at ``rate_hz`` while the main thread spins the node (the simulator's
    mechanism, without world, lock or the other three messages of a tick)."""
    return _start_ceiling(BARE_THREAD, topic, rate_hz)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far (all its threads; NaN without /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


def period_errors(proc, topic: str, seconds: float, rate_hz: float) -> dict:
    """|Δt − 1/rate| of the arrival times of ``topic`` at an in-process subscriber (ms), over ``seconds``
    (``err``); the time from the first arrival to the last (``span``, s); the publisher's CPU time per
    period over the same window (``cpu_ms``); the load average at the end (``load``)."""
    node = rclpy.create_node("bench_rt")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    arrivals = []
    node.create_subscription(PoseStamped, topic, lambda m: arrivals.append(time.perf_counter()),
                             ifc.RELIABLE_STREAM)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len(arrivals) < 10:
            ex.spin_once(timeout_sec=0.05)
        arrivals.clear()
        t0, c0 = time.monotonic(), _cpu_seconds(proc.pid)
        t_end = t0 + seconds
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        cpu_ms = (_cpu_seconds(proc.pid) - c0) / ((time.monotonic() - t0) * rate_hz) * 1e3
    finally:
        ex.shutdown()
        node.destroy_node()
        stop(proc)
    a = np.array(arrivals)
    return {"err": np.abs(np.diff(a) - 1.0 / rate_hz) * 1e3, "span": float(a[-1] - a[0]), "cpu_ms": cpu_ms,
            "load": os.getloadavg()[0]}


def _error_stats(runs: list) -> dict:
    """Pooled statistics of several :func:`period_errors` runs (p99s, cpus, loads: each run's own)."""
    err = np.concatenate([r["err"] for r in runs])
    return {"rate": len(err) / sum(r["span"] for r in runs), "p50": float(np.percentile(err, 50)),
            "p99": float(np.percentile(err, 99)), "max": float(err.max()), "n": len(err) + len(runs),
            "p99s": [float(np.percentile(r["err"], 99)) for r in runs],
            "cpu_ms": float(np.median([r["cpu_ms"] for r in runs])), "loads": [r["load"] for r in runs]}


def bench_realtime(seconds: float, rate_hz: float = 50.0, rounds: int = 1) -> tuple[dict, dict, dict]:
    """Period errors of the real-time simulator's robot pose and of its two ceilings (:func:`start_bare_timer`,
    :func:`start_bare_thread`), ``rounds`` alternating runs of ``seconds`` each, pooled."""
    runs = {"sim": [], "timer": [], "thread": []}
    for _ in range(rounds):
        runs["sim"].append(period_errors(start_sim("-p", "mode:=realtime", "-p", f"rate_hz:={rate_hz}"),
                                         ifc.ROBOT_POSE, seconds, rate_hz))
        runs["timer"].append(period_errors(start_bare_timer("/bench/bare_timer", rate_hz), "/bench/bare_timer",
                                           seconds, rate_hz))
        runs["thread"].append(period_errors(start_bare_thread("/bench/bare_thread", rate_hz), "/bench/bare_thread",
                                            seconds, rate_hz))
    return tuple(_error_stats(runs[k]) for k in ("sim", "timer", "thread"))


def bench_bag(n: int) -> tuple[float, float, float]:
    from rclpy.serialization import serialize_message

    from builtin_interfaces.msg import Time
    from fuzzy_irl_ros.bagio import BagReader, BagWriter

    msgs = [serialize_message(ifc.pose_stamped(PoseStamped, ifc.time_msg(Time, i * 20_000_000), i * 1e-3, 0.0, 0.1))
            for i in range(n)]
    tmp = tempfile.mkdtemp(prefix="bench_ros_graph_")
    try:
        t = time.perf_counter()
        with BagWriter(os.path.join(tmp, "b")) as w:
            w.add_topic("/p", "geometry_msgs/msg/PoseStamped")
            for i, data in enumerate(msgs):
                w.write("/p", data, 1_000_000_000 + i * 20_000_000)
        wr = n / (time.perf_counter() - t)
        t = time.perf_counter()
        k = sum(1 for _ in BagReader(os.path.join(tmp, "b")).messages())
        rd = k / (time.perf_counter() - t)
        t = time.perf_counter()
        k2 = sum(1 for _ in BagReader(os.path.join(tmp, "b")).read_messages())
        rd2 = k2 / (time.perf_counter() - t)
        assert k == k2 == n
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return wr, rd, rd2


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--batch-steps", type=int, default=8000, help="world steps per batched measurement")
    ap.add_argument("--worlds", type=int, nargs="+", default=[1, 8, 32])
    ap.add_argument("--only-batch", action="store_true", help="skip realtime and bag")
    ap.add_argument("--only-realtime", action="store_true", help="skip lockstep, batched lockstep and bag")
    ap.add_argument("--rt-rounds", type=int, default=3,
                    help="realtime: alternating rounds (simulator, timer ceiling, thread ceiling) of --seconds each")
    ap.add_argument("--bag-messages", type=int, default=50_000)
    args = ap.parse_args()
    rclpy.init()
    try:
        load = os.getloadavg()[0]
        print(f"== ROS graph bench (domain {os.environ['ROS_DOMAIN_ID']}, LOCALHOST, {os.cpu_count()} cpus, "
              f"load {load:.1f})")
        for preset in () if args.only_realtime else ("config", "fast"):
            sps, phys = bench_lockstep(preset, args.steps)
            print(f"lockstep  preset={preset:<7} {sps:8,.0f} steps/s over DDS   (physics alone {phys:7,.0f} steps/s)",
                  flush=True)
            for n in args.worlds:
                rounds = max(200, args.batch_steps // n)
                cb = bench_batch(preset, n, rounds, "callback")
                bc = bench_batch(preset, n, rounds, "BatchClient")
                ip = bench_batch_inprocess(preset, n)
                print(f"batched   preset={preset:<7} N={n:<3} {cb:8,.0f} steps/s callback client, {bc:8,.0f} steps/s "
                      f"BatchClient ({cb / n:6,.0f} / {bc / n:6,.0f} round trips/s; in-process worlds alone "
                      f"{ip:7,.0f} steps/s)", flush=True)
        if args.only_batch:
            return 0
        rt, bare, thread = bench_realtime(args.seconds, rounds=args.rt_rounds)
        for label, r in (("simulator", rt), ("bare rclpy timer (ceiling)", bare),
                         ("bare ticker thread (ceiling, same mechanism)", thread)):
            print(f"realtime  50 Hz, {label}: {r['rate']:.2f} Hz, period error p50 {r['p50']:.2f} ms, "
                  f"p99 {r['p99']:.2f} ms, max {r['max']:.2f} ms ({r['n']} poses; p99 per round "
                  f"{' '.join(f'{v:.2f}' for v in r['p99s'])}; publisher CPU {r['cpu_ms']:.2f} ms/tick; load "
                  f"{min(r['loads']):.1f}-{max(r['loads']):.1f})", flush=True)
        print(f"realtime  p99 ratio simulator / ceiling: {rt['p99'] / bare['p99']:.2f} (timer), "
              f"{rt['p99'] / thread['p99']:.2f} (thread)")
        if args.only_realtime:
            return 0
        wr, rd, rd2 = bench_bag(args.bag_messages)
        print(f"bag       PoseStamped x{args.bag_messages}: write {wr:,.0f} msg/s, read raw {rd:,.0f} msg/s, "
              f"read+deserialize {rd2:,.0f} msg/s")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
