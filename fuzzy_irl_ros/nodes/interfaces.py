"""Topic names, QoS profiles and message conversions shared by the nodes.

Every name is relative (no leading ``/``), so ``--ros-args -r __ns:=/robot1`` moves a node's whole
interface (``/robot1/soccer/robot_pose``, ``/robot1/irl/task``, ...) and two graphs can share a
domain. The exception is ``/clock``, global by ROS convention (remap it per graph with
``-r /clock:=/robot1/clock`` when two graphs run on sim time).

Standard message types wherever they fit, so any ROS tool can listen without our package:
poses are geometry_msgs/PoseStamped in frame ``field``, commands geometry_msgs/Twist,
ω std_msgs/Float64MultiArray. The richer project messages live in fuzzy_irl_ros_msgs.
"""

from __future__ import annotations

import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..envs.soccer import TERMINAL_REASONS  # noqa: F401  (the simulator publishes these on /soccer/event)

FRAME_ID = "field"

# simulator
ROBOT_POSE = "soccer/robot_pose"  # geometry_msgs/PoseStamped
BALL_POSE = "soccer/ball_pose"  # geometry_msgs/PoseStamped
CMD_VEL = "cmd_vel"  # geometry_msgs/Twist: continuous command (real-time mode)
ACTION = "soccer/action"  # std_msgs/UInt8: discrete action 0..3 (lockstep: one control period each)
EPISODE = "soccer/episode"  # std_msgs/UInt32: id of the episode that starts now (published on reset)
MARKERS = "soccer/markers"  # visualization_msgs/MarkerArray
RESET_SERVICE = "soccer/reset"  # fuzzy_irl_ros_msgs/srv/ResetWorld
# added by the simulator (see fuzzy_irl_ros/nodes/simulator.py for the lockstep protocol)
TERMINAL = "soccer/terminal"  # std_msgs/Bool: one per pose pair, after it; True once the episode ended (latched until reset)
EVENT = "soccer/event"  # std_msgs/String: "goal" | "ball_out" | "ball_lodged" | "robot_out", once per episode end
EPISODE_START = "soccer/episode_start"  # std_msgs/Header: stamp = sim time of the episode's first pose pair
CLOCK = "/clock"  # rosgraph_msgs/Clock: simulated time

# demonstrations replayed from a bag land under this prefix (expert_player parameter topic_prefix)
DEMO_PREFIX = "demo"


def demo_topic(name: str) -> str:
    """Where a replayed demonstration topic lands: ``demo/soccer/robot_pose`` for ``soccer/robot_pose``."""
    return f"{DEMO_PREFIX}/{name.lstrip('/')}"

# IRL
REWARD_WEIGHTS = "irl/reward_weights"  # std_msgs/Float64MultiArray, the plain ω
REWARD_WEIGHTS_FULL = "irl/reward_weights_full"  # fuzzy_irl_ros_msgs/RewardWeights
STATUS = "irl/status"  # fuzzy_irl_ros_msgs/IrlStatus
LEARNER_MU = "irl/learner_feature_expectations"  # fuzzy_irl_ros_msgs/FeatureExpectation
EXPERT_MU = "irl/expert_feature_expectations"  # fuzzy_irl_ros_msgs/FeatureExpectation (coordinator's μ_E)
# fuzzy_irl_ros_msgs/IrlTask (LATCHED): the run's task, owned by the coordinator (coordinator → learners)
IRL_TASK = "irl/task"
# fuzzy_irl_ros_msgs/action/RunIrl: start (with options), follow and cancel a run on the coordinator
RUN_ACTION = "irl/run"

# A late joiner still gets the latest ω.
LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Boundaries of a stream that a late joiner still needs (episode markers): transient local, and a reader queue
# deep enough that two markers in quick succession (a replay at full speed) are both kept.
LATCHED_STREAM = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# A replayed recording, read by the coordinator: reliable, with a reader queue deep enough for a whole
# recording, so a reader whose callbacks fall behind (a loaded machine, a player at rate 0) takes every
# sample later instead of having its queue overwritten — with depth 100 an episode lost poses silently.
# Keep-last, not keep-all: a full keep-all queue makes Fast DDS throttle the writer to its heartbeat.
DEMONSTRATION_DEPTH = 100_000
DEMONSTRATION_STREAM = QoSProfile(
    depth=DEMONSTRATION_DEPTH,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Streams where every message matters (lockstep actions/poses).
RELIABLE_STREAM = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_stamped(msg_cls, stamp, x: float, y: float, yaw: float = 0.0):
    """A geometry_msgs/PoseStamped in the field frame."""
    msg = msg_cls()
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    qx, qy, qz, qw = yaw_to_quaternion(yaw)
    msg.pose.orientation.x, msg.pose.orientation.y = qx, qy
    msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
    return msg


def pose_xy_yaw(msg) -> tuple[float, float, float]:
    o = msg.pose.orientation
    return msg.pose.position.x, msg.pose.position.y, quaternion_to_yaw(o.x, o.y, o.z, o.w)


def reward_weights_array(msg_cls, dim_cls, weights, dims: tuple[tuple[str, int], ...]):
    """ω as std_msgs/Float64MultiArray with a layout naming each grid dimension (e.g. angle 18, distance 10)."""
    msg = msg_cls()
    stride = len(weights)
    for label, size in dims:
        d = dim_cls()
        d.label, d.size, d.stride = label, int(size), int(stride)
        msg.layout.dim.append(d)
        stride //= max(int(size), 1)
    msg.data = [float(w) for w in weights]
    return msg


def time_msg(msg_cls, ns: int):
    """builtin_interfaces/Time from integer nanoseconds."""
    t = msg_cls()
    t.sec, t.nanosec = divmod(int(ns), 1_000_000_000)
    return t


def stamp_ns(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)

# batched lockstep: N independent soccer worlds in one simulator, served to one session at a time (protocol:
# fuzzy_irl_ros/nodes/simulator.py; client: fuzzy_irl_ros/nodes/batch_client.py).
# fuzzy_irl_ros_msgs/srv/ConfigureBatch: worlds (1..BATCH_MAX_WORLDS) -> success, message, worlds, session. The
# simulator re-creates that many worlds and draws a new random nonzero 64-bit session; from then on only requests
# carrying that session are served (any other session: rejected, one warning per distinct value, no answer).
BATCH_CONFIGURE = "soccer/batch/configure"
# fuzzy_irl_ros_msgs/msg/BatchAction: session, request, codes = exactly N codes (index = world): 0..3 step that
# world one control period with that action, BATCH_HOLD leave it as it is, BATCH_RESET_CODE reset it to a random
# start drawn from the world's own RNG stream. Answered by exactly one BATCH_STATE message.
BATCH_ACTION = "soccer/batch/action"
# fuzzy_irl_ros_msgs/msg/BatchReset: session, request, rows = M rows of len(BATCH_RESET_FIELDS) values, row-major:
# reset the listed worlds (seed >= 0: random start of np.random.default_rng(seed), as ResetWorld randomize;
# seed -1: the given poses). Answered by exactly one BATCH_STATE message.
BATCH_RESET = "soccer/batch/reset"
# fuzzy_irl_ros_msgs/msg/BatchState: session and request of the request it answers, worlds = N, rows = N rows of
# len(BATCH_STATE_FIELDS) values, row-major: exactly one message answering each accepted request, all N worlds.
BATCH_STATE = "soccer/batch/state"
BATCH_HOLD = 254  # batch action code: world not stepped (its row is reported unchanged)
BATCH_RESET_CODE = 255  # batch action code: reset this world (random start from its RNG), not stepped
BATCH_MAX_WORLDS = 256
BATCH_RESET_FIELDS = ("world", "robot_x", "robot_y", "robot_theta", "ball_x", "ball_y", "seed")
#: robot_theta in [0, 2π); terminal 0/1 (latched until the world's reset); event 0 = none, else
#: 1 + index into TERMINAL_REASONS (latched too); touched 0/1 = envs.soccer.ball_touched since
#: its position at the reset (latched); step = control steps since the world's reset; episode = resets of that
#: world (0 = its reset at configure); seq = accepted requests of the session so far, this one included (1, 2, ...,
#: batch actions and batch resets together; equals the request number of a client that numbers from 1 and whose
#: requests are all accepted). Pair answers with requests by BatchState.session and .request, not by seq.
BATCH_STATE_FIELDS = ("robot_x", "robot_y", "robot_theta", "ball_x", "ball_y",
                      "terminal", "event", "touched", "step", "episode", "seq")
(B_ROBOT_X, B_ROBOT_Y, B_ROBOT_THETA, B_BALL_X, B_BALL_Y,
 B_TERMINAL, B_EVENT, B_TOUCHED, B_STEP, B_EPISODE, B_SEQ) = range(len(BATCH_STATE_FIELDS))
