"""The run's task on the wire: fuzzy_irl_ros_msgs/IrlTask ⇄ :class:`~fuzzy_irl_ros.tasks.soccer.SoccerTask`.

The coordinator owns the task (γ, the feature map, the grid, the match test, the demonstration
starts) and publishes it on ``/irl/task``; a learner builds its task from that message only, so
the two cannot disagree (docs/method.md, "The node graph").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..envs.soccer import TWO_PI, SoccerConfig
from ..tasks.soccer import DIMENSION_NAMES, MATCH_TESTS, SoccerSettings, SoccerTask, StateSpace


@dataclass(frozen=True)
class RunTask:
    """A run as a learner sees it: its identity, the update rule's name, γ, the feature map and the task."""

    run_id: str
    method: str
    gamma: float
    fuzzy: bool
    task: SoccerTask

    @property
    def n_features(self) -> int:
        return self.task.grid.n_features


def task_message(msg_cls, pose_cls, point_cls, run: RunTask, stamp=None):
    """The IrlTask message of a run."""
    task, cfg = run.task, run.task.config
    msg = msg_cls()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.run_id, msg.method, msg.gamma, msg.fuzzy_features = run.run_id, run.method, float(run.gamma), bool(run.fuzzy)
    msg.fuzzy_width = float(task.settings.fuzzy_width)
    msg.absorbing = bool(task.settings.absorbing)
    space = task.space
    msg.dimension_names = list(space.dimension_names)
    msg.grid_shape = [int(k) for k in space.shape]
    msg.grid_upper = [TWO_PI, float(cfg.distance_upper)] + ([TWO_PI] if space.goal_aware else [])
    msg.goal = point_cls(x=float(cfg.goal_center[0]), y=float(cfg.goal_center[1]), z=0.0)
    msg.match = task.settings.match
    msg.score_factor = float(task.settings.score_factor)
    msg.expert_goal_steps = [-1 if t is None else int(t) for t in task.goal_steps] if task.goal_steps else []
    msg.exploring_starts = int(task.settings.exploring_starts)
    msg.tolerance = float(task.settings.tolerance)
    msg.front_bins = int(task.settings.front_bins)
    msg.robot_starts = [pose_cls(x=float(r[0]), y=float(r[1]), theta=float(r[2])) for r, _b in task.starts]
    msg.ball_starts = [point_cls(x=float(b[0]), y=float(b[1]), z=0.0) for _r, b in task.starts]
    msg.expert_steps = [int(t) for t in task.expert_touch_steps]
    msg.control_period_s = float(cfg.control_period)
    return msg


def task_from_message(msg) -> RunTask:
    """The run described by an IrlTask message; ValueError naming the bad field."""
    if not msg.run_id:
        raise ValueError("run_id is empty")
    if not (math.isfinite(msg.gamma) and 0.0 <= msg.gamma < 1.0):
        raise ValueError(f"gamma {msg.gamma!r} is not in [0, 1)")
    names = tuple(msg.dimension_names)
    state = next((k for k, v in DIMENSION_NAMES.items() if v == names), None)
    if state is None or len(msg.grid_shape) != len(names) or len(msg.grid_upper) != len(names):
        raise ValueError(f"grid {list(names)} {list(msg.grid_shape)} is not one of "
                         f"{', '.join(str(list(v)) for v in DIMENSION_NAMES.values())} with a size and an upper edge "
                         "per dimension")
    n_angle, n_distance = (int(v) for v in msg.grid_shape[:2])
    bearing_bins = int(msg.grid_shape[2]) if state == "goal" else SoccerSettings.bearing_bins
    if bearing_bins < 1:
        raise ValueError(f"grid shape {list(msg.grid_shape)}: no bearing bins")
    if n_angle < 1 or n_distance < 1 or not (math.isfinite(msg.grid_upper[1]) and msg.grid_upper[1] > 0):
        raise ValueError(f"grid shape {list(msg.grid_shape)} / upper {list(msg.grid_upper)} out of range")
    if not (math.isfinite(msg.fuzzy_width) and msg.fuzzy_width > 0):
        raise ValueError(f"fuzzy_width {msg.fuzzy_width!r} is not positive")
    if not (math.isfinite(msg.tolerance) and msg.tolerance >= 0):
        raise ValueError(f"tolerance {msg.tolerance!r} is not >= 0")
    k = len(msg.expert_steps)
    if k == 0 or len(msg.robot_starts) != k or len(msg.ball_starts) != k:
        raise ValueError(f"{len(msg.robot_starts)} robot starts, {len(msg.ball_starts)} ball starts and {k} expert "
                         "step counts: need the same positive number of each")
    starts = []
    for r, b in zip(msg.robot_starts, msg.ball_starts):
        values = (r.x, r.y, r.theta, b.x, b.y)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("a start pose contains NaN or inf")
        starts.append(((float(r.x), float(r.y), float(r.theta)), (float(b.x), float(b.y))))
    if any(int(t) < 1 for t in msg.expert_steps):
        raise ValueError(f"expert steps {list(msg.expert_steps)} must all be >= 1")
    if not (math.isfinite(msg.goal.x) and msg.goal.x > 0 and msg.goal.y == 0.0):
        raise ValueError(f"goal ({msg.goal.x!r}, {msg.goal.y!r}) is not on the +x end line (x > 0, y = 0)")
    if msg.match not in MATCH_TESTS:
        raise ValueError(f"match {msg.match!r} is not one of {', '.join(MATCH_TESTS)}")
    if not (math.isfinite(msg.score_factor) and msg.score_factor > 0):
        raise ValueError(f"score_factor {msg.score_factor!r} is not positive")
    goal_steps = [None if int(t) < 0 else int(t) for t in msg.expert_goal_steps]
    if goal_steps and len(goal_steps) != k:
        raise ValueError(f"{len(goal_steps)} expert goal step counts for {k} starts")
    if msg.match == "score" and (not goal_steps or None in goal_steps):
        raise ValueError(f"the scoring match needs the expert's steps to the goal from every start, got "
                         f"{list(msg.expert_goal_steps)}")
    config = SoccerConfig(n_angle_bins=n_angle, n_distance_bins=n_distance, distance_max=float(msg.grid_upper[1]),
                          field_length=2.0 * float(msg.goal.x))  # the goal-aware state needs only the goal centre
    settings = SoccerSettings(n_demos=k, tolerance=float(msg.tolerance), front_bins=int(msg.front_bins),
                              fuzzy_width=float(msg.fuzzy_width), absorbing=bool(msg.absorbing), state=state,
                              bearing_bins=bearing_bins, match=str(msg.match), score_factor=float(msg.score_factor),
                              exploring_starts=int(msg.exploring_starts))
    task = SoccerTask(config, settings, starts, [], [int(t) for t in msg.expert_steps],
                      StateSpace.of_settings(config, settings).grid(settings.fuzzy_width), goal_steps=goal_steps)
    return RunTask(str(msg.run_id), str(msg.method), float(msg.gamma), bool(msg.fuzzy_features), task)
