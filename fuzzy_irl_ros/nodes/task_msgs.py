"""The run's task and its evaluations on the wire: fuzzy_irl_ros_msgs/IrlTask ⇄
:class:`~fuzzy_irl_ros.coordination.run.RunTask` and fuzzy_irl_ros_msgs/FeatureExpectation ⇄
:class:`~fuzzy_irl_ros.tasks.soccer.evaluation.SoccerEvaluation`, each converted here and nowhere else; and an
irl/run goal's fields over the coordinator's parameters (:func:`goal_settings`).

The coordinator owns the task (γ, the feature map, the grid, the match test, the demonstration
starts) and publishes it on ``/irl/task``; a learner builds its task from that message only, so
the two cannot disagree (docs/method.md, "The node graph"). A learner answers with its policy's
evaluation, the coordinator publishes the expert's the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from ..coordination.run import RunTask
from ..coordination.vectors import vector_check
from ..engine.methods import GRAPH_METHODS
from ..tasks.soccer.evaluation import SoccerEvaluation
from ..tasks.soccer.match import MATCH_TESTS
from ..tasks.soccer.settings import SoccerSettings
from ..tasks.soccer.state_space import StateSpace
from ..tasks.soccer.task import SoccerTask
from . import interfaces as ifc

#: bounds of an IrlTask a learner accepts (a coordinator's parameters stay far inside them): a grid a learner can
#: hold Q for, rollouts that end, caps that are finite integers
MAX_TASK_CELLS = 10**6
MAX_TASK_STEPS = 10**6  # T_E and T_G, control steps
MAX_TASK_FACTOR = 1000.0  # tolerance and score_factor (the coordinator's parameter ranges)
MAX_EXPLORING_STARTS = 100_000  # (the coordinator's parameter range; each is drawn when the task is built)

__all__ = ["Malformed", "RunTask", "evaluation_from_message", "evaluation_message", "goal_settings", "task_from_message",
           "task_message"]


class Malformed(ValueError):
    """A message that does not fit the run; ``kind``: which check it failed (rejections are warned about once per
    kind and period)."""

    def __init__(self, kind: str, text: str):
        super().__init__(text)
        self.kind = kind


def task_message(msg_cls, pose_cls, point_cls, run: RunTask, stamp=None):
    """The IrlTask message of a run."""
    task, cfg = run.task, run.task.config
    msg = msg_cls()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.run_id, msg.method, msg.gamma, msg.fuzzy_features = run.run_id, run.method, float(run.gamma), bool(run.fuzzy)
    msg.warm_start = bool(run.warm_start)
    msg.fuzzy_width = float(task.settings.fuzzy_width)
    msg.absorbing = bool(task.settings.absorbing)
    space = task.space
    msg.dimension_names = list(space.dimension_names)
    msg.grid_shape = [int(k) for k in space.shape]
    msg.grid_upper = space.grid_upper()
    msg.goal = point_cls(x=space.field_goal[0], y=space.field_goal[1], z=0.0)  # the field goal's centre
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
    if msg.method not in GRAPH_METHODS:
        raise ValueError(f"method {msg.method!r} is not one of {', '.join(GRAPH_METHODS)}")
    shape = [int(k) for k in msg.grid_shape]
    if math.prod(shape) > MAX_TASK_CELLS:
        raise ValueError(f"grid shape {shape[:8]} has more than {MAX_TASK_CELLS} cells")
    if not all(math.isfinite(u) and u > 0 for u in msg.grid_upper):
        raise ValueError(f"grid upper edges {list(msg.grid_upper)} are not all positive numbers")
    if not (math.isfinite(msg.control_period_s) and msg.control_period_s > 0):
        raise ValueError(f"control_period_s {msg.control_period_s!r} is not positive")
    space = StateSpace.from_grid(msg.dimension_names, list(msg.grid_shape), list(msg.grid_upper),
                                 (msg.goal.x, msg.goal.y), SoccerSettings.bearing_bins)
    if not (math.isfinite(msg.fuzzy_width) and msg.fuzzy_width > 0):
        raise ValueError(f"fuzzy_width {msg.fuzzy_width!r} is not positive")
    if not (math.isfinite(msg.tolerance) and 0 <= msg.tolerance <= MAX_TASK_FACTOR):
        raise ValueError(f"tolerance {msg.tolerance!r} is not in [0, {MAX_TASK_FACTOR:g}]")
    if msg.exploring_starts > MAX_EXPLORING_STARTS:
        raise ValueError(f"exploring_starts {msg.exploring_starts} is more than {MAX_EXPLORING_STARTS}")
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
    if any(not 1 <= int(t) <= MAX_TASK_STEPS for t in msg.expert_steps):
        raise ValueError(f"expert steps {list(msg.expert_steps)} must all be in 1..{MAX_TASK_STEPS}")
    if msg.match not in MATCH_TESTS:
        raise ValueError(f"match {msg.match!r} is not one of {', '.join(MATCH_TESTS)}")
    if not (math.isfinite(msg.score_factor) and 0 < msg.score_factor <= MAX_TASK_FACTOR):
        raise ValueError(f"score_factor {msg.score_factor!r} is not in (0, {MAX_TASK_FACTOR:g}]")
    if any(int(t) < -1 or int(t) == 0 or int(t) > MAX_TASK_STEPS for t in msg.expert_goal_steps):
        raise ValueError(f"expert goal steps {list(msg.expert_goal_steps)} must each be -1 (no goal) or in "
                         f"1..{MAX_TASK_STEPS}")
    goal_steps = [None if int(t) < 0 else int(t) for t in msg.expert_goal_steps]
    if goal_steps and len(goal_steps) != k:
        raise ValueError(f"{len(goal_steps)} expert goal step counts for {k} starts")
    if MATCH_TESTS[msg.match].plays_out and (not goal_steps or None in goal_steps):
        raise ValueError(f"the scoring match needs the expert's steps to the goal from every start, got "
                         f"{list(msg.expert_goal_steps)}")
    settings = SoccerSettings(n_demos=k, tolerance=float(msg.tolerance), front_bins=int(msg.front_bins),
                              fuzzy_width=float(msg.fuzzy_width), absorbing=bool(msg.absorbing), state=space.name,
                              bearing_bins=space.bearing_bins, match=str(msg.match),
                              score_factor=float(msg.score_factor), exploring_starts=int(msg.exploring_starts))
    task = SoccerTask(space.config, settings, starts, [], [int(t) for t in msg.expert_steps],
                      space.grid(settings.fuzzy_width), goal_steps=goal_steps)
    return RunTask(str(msg.run_id), str(msg.method), float(msg.gamma), bool(msg.fuzzy_features), task,
                   warm_start=bool(msg.warm_start))


def evaluation_message(msg_cls, evaluation: SoccerEvaluation, *, source: str, run_id: str, iteration: int = 0,
                       matched: bool = False, learner: str = "", stamp=None, steps_per_s: float = 0.0):
    """The FeatureExpectation message of an evaluation (a learner's answer with its own verdict ``matched`` and its
    lockstep speed ``steps_per_s``, or the expert's, ``iteration`` 0): μ, per start the rollout's steps, touch and
    last cell, the steps to the goal where it was played on (else empty), and the first start's path shown (cells,
    robot and ball positions)."""
    ev = evaluation
    msg = msg_cls()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = ifc.FRAME_ID
    msg.source, msg.run_id, msg.iteration, msg.learner = source, run_id, int(iteration), learner
    msg.mu = [float(v) for v in ev.mu]
    msg.episodes = len(ev.touched)
    msg.matched = bool(matched)
    msg.lockstep_steps_per_s = float(steps_per_s)
    msg.rollout_steps = [int(s) for s in ev.touch_steps]
    msg.rollout_touched = [bool(t) for t in ev.touched]
    msg.rollout_final_cells = [int(c) for c in ev.touch_cells]
    robots, balls = ev.shown_paths()
    msg.trajectory_xy = [float(v) for xy in robots for v in xy[:2]]
    msg.ball_xy = [float(v) for xy in balls for v in xy[:2]]
    if ev.goal_steps is not None:
        msg.rollout_goal_steps = [-1 if g is None else int(g) for g in ev.goal_steps]
    msg.trajectory_cells = [int(c) for c in ev.cell_paths[0]] if ev.cell_paths else []
    return msg


def evaluation_from_message(msg, task: SoccerTask, gamma: float | None = None) -> SoccerEvaluation:
    """A learner's answer as an evaluation of ``task``'s policy; :class:`Malformed` (a ValueError) naming what does not fit the task: μ's
    length or values (finite; with the run's ``gamma``, each in [0, 1/(1 − γ)], as every φ is a membership in
    [0, 1] that sums to 1 over the features), the number of rollout outcomes, a cell that is not one of the grid's,
    the steps to the goal its match test needs, a path that is not finite (x, y) pairs."""
    problem = vector_check(list(msg.mu), task.grid.n_features)
    if problem is not None:
        raise Malformed(f"mu {problem.kind}", problem.text)
    if gamma is not None:
        top = 1.0 / (1.0 - float(gamma)) * (1.0 + 1e-9)
        if min(msg.mu) < -1e-12 or max(msg.mu) > top:
            raise Malformed("mu range", f"μ values in [{min(msg.mu):.6g}, {max(msg.mu):.6g}], outside [0, 1/(1 − γ) = "
                             f"{1.0 / (1.0 - float(gamma)):.6g}]")
    k = len(task.starts)
    if not len(msg.rollout_steps) == len(msg.rollout_touched) == len(msg.rollout_final_cells) == k:
        raise Malformed("rollout outcomes", f"rollout outcomes for {len(msg.rollout_steps)} starts, expected {k}")
    n_cells = task.space.n_cells
    for name in ("rollout_final_cells", "trajectory_cells"):
        cells = getattr(msg, name)
        if len(cells) and max(cells) >= n_cells:
            raise Malformed("cells", f"{name} holds cell {max(cells)}, the grid has {n_cells} cells")
    if MATCH_TESTS[task.settings.match].plays_out and len(msg.rollout_goal_steps) != k:
        raise Malformed("goal steps", f"steps to the goal for {len(msg.rollout_goal_steps)} starts, expected {k} (scoring match)")
    if len(msg.rollout_goal_steps) not in (0, k) or any(int(g) < -1 for g in msg.rollout_goal_steps):
        raise Malformed("goal steps", f"steps to the goal {list(msg.rollout_goal_steps)[:8]} for {k} starts: each -1 (no goal) or "
                         ">= 0")
    for name in ("trajectory_xy", "ball_xy"):
        xy = getattr(msg, name)
        if len(xy) % 2 or not all(math.isfinite(v) for v in xy):
            raise Malformed("path", f"{name} is not finite (x, y) pairs ({len(xy)} values)")
    touched = [bool(t) for t in msg.rollout_touched]
    cells = [int(c) for c in msg.trajectory_cells]
    xy, ball = list(msg.trajectory_xy), list(msg.ball_xy)
    return SoccerEvaluation(
        mu=np.asarray(msg.mu, dtype=np.float64), trajectory=cells, goal_reached=all(touched),
        steps=int(sum(msg.rollout_steps)), touched=touched, touch_steps=[int(s) for s in msg.rollout_steps],
        touch_cells=[int(c) for c in msg.rollout_final_cells], cell_paths=[cells],
        goal_steps=[None if int(g) < 0 else int(g) for g in msg.rollout_goal_steps] if len(msg.rollout_goal_steps)
        else None, shown=(list(zip(xy[0::2], xy[1::2])), list(zip(ball[0::2], ball[1::2]))),
        learner_matched=bool(msg.matched), learner=str(msg.learner))


#: the irl/run goal's fields (fuzzy_irl_ros_msgs/action/RunIrl), each a run setting of the same name
GOAL_FIELDS = ("method", "reading", "fuzzy_features", "gamma", "max_iterations", "seed")


def goal_settings(goal, settings: Mapping, check: Callable[[str, object], str | None]) -> dict:
    """The run settings of an irl/run goal: its fields where set, ``settings`` (the parameters') where left at
    their defaults ("" for a name, -1 for fuzzy_features, a negative γ or seed, 0 iterations). ValueError naming
    the first invalid field: a value no default stands for (NaN γ, negative iterations, fuzzy_features other than
    -1, 0, 1), or one ``check(name, value)`` refuses (the parameter's range or choices)."""
    st = dict(settings)
    if goal.method:
        st["method"] = str(goal.method)
    if goal.reading:
        st["reading"] = str(goal.reading)
    if goal.fuzzy_features not in (-1, 0, 1):
        raise ValueError(f"fuzzy_features must be 1 (fuzzy), 0 (one-hot) or -1 (the parameter), got "
                         f"{goal.fuzzy_features}")
    if goal.fuzzy_features >= 0:
        st["fuzzy_features"] = bool(goal.fuzzy_features)
    if math.isnan(goal.gamma):
        raise ValueError("gamma must be a finite number, got nan")
    if goal.gamma >= 0:
        st["gamma"] = float(goal.gamma)
    if goal.max_iterations < 0:
        raise ValueError(f"max_iterations must be > 0 (0: the parameter), got {goal.max_iterations}")
    if goal.max_iterations > 0:
        st["max_iterations"] = int(goal.max_iterations)
    if goal.seed >= 0:
        st["seed"] = int(goal.seed)
    for name in GOAL_FIELDS:
        problem = check(name, st[name])
        if problem is not None:
            raise ValueError(problem)
    return st
