"""A policy's evaluation on the soccer task (:class:`SoccerEvaluation`): μ_i and what the match tests read.

Made in process from greedy rollouts (:func:`evaluation_of`, then :func:`with_play_outs` where the task's match test
plays on past the touch), for the expert from its demonstrations (:func:`expert_evaluation`), or by the coordinator
from a learner's answer (``nodes.task_msgs.evaluation_from_message``, the one conversion to and from
``fuzzy_irl_ros_msgs/FeatureExpectation``). Also the outcome shares of played-out rollouts (:func:`outcome_shares`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ...engine.episodes import Rollout
from ...engine.expectations import sparse_absorbing_feature_expectations
from ...engine.loop import PolicyEvaluation
from .match import scored, steps_to_goal

if TYPE_CHECKING:
    from .task import SoccerTask


@dataclass
class SoccerEvaluation(PolicyEvaluation):
    """μ_i (``mu``) and, per demonstration start, the greedy rollout's outcome.

    ``trajectory`` is the cells of every start's rollout, one after the other (from a message: the first start's),
    ``goal_reached`` whether every rollout touched the ball, ``steps`` their steps in all.
    """

    touched: list = field(default_factory=list)  # the rollout touched the ball
    touch_steps: list = field(default_factory=list)  # its control steps (to the touch or the cap)
    touch_cells: list = field(default_factory=list)  # the cell of its last state (the touch state, if touched)
    cell_paths: list = field(default_factory=list)  # the cells of its states (from a message: the first start's)
    cell_agreement: list = field(default_factory=list)  # share of the expert's cells reproduced from the start
    rollouts: list = field(default_factory=list)  # the Rollouts themselves (in process only)
    goal_steps: list | None = None  # steps to the goal played on past the touch (None: no goal); None: not played on
    played: list = field(default_factory=list)  # the played-on Rollouts (in process only)
    shown: tuple | None = None  # (robot (x, y)s, ball (x, y)s) of the run shown, where not a rollout here (shown_paths)
    learner_matched: bool | None = None  # the answering learner's own verdict (from a message)
    learner: str = ""  # the answering learner's name (from a message)

    def shown_paths(self) -> tuple[list, list]:
        """The robot's and the ball's (x, y) along the first start's run as shown: the play-out where there is one,
        else the rollout (or what the expert's or a message's evaluation was given)."""
        if self.shown is not None:
            return self.shown
        roll = self.played[0] if self.played else self.rollouts[0] if self.rollouts else None
        if roll is None:
            return [], []
        frames = list(roll.infos) + list(roll.after or [])
        return [tuple(f.robot[:2]) for f in frames], [tuple(f.ball[:2]) for f in frames]


def prefix_agreement(cells, expert_cells) -> float:
    """Share of the expert's cell sequence reproduced step by step from the start."""
    n = 0
    for x, y in zip(cells, expert_cells):
        if x != y:
            break
        n += 1
    return n / len(expert_cells)


def evaluation_of(task: SoccerTask, rollouts: Sequence[Rollout], gamma: float, fuzzy: bool) -> SoccerEvaluation:
    """μ_i (eq. 3 with the absorbing touch, under the feature map ``fuzzy``) and the rollout outcomes, from one
    greedy rollout per demonstration start."""
    lengths = [len(r.states) for r in rollouts]
    crisp, active = task.state_features([x for r in rollouts for x in r.states], fuzzy)
    mu = sparse_absorbing_feature_expectations(active, lengths, [r.absorbed for r in rollouts], gamma,
                                               task.settings.absorbing, task.grid.n_features)
    ends = np.cumsum(lengths).tolist()
    flat = crisp.tolist()
    cells = [flat[end - n:end] for n, end in zip(lengths, ends)]
    return SoccerEvaluation(
        mu=mu, trajectory=[c for path in cells for c in path], goal_reached=all(r.absorbed for r in rollouts),
        steps=int(sum(r.steps for r in rollouts)), touched=[r.absorbed for r in rollouts],
        touch_steps=[r.steps for r in rollouts], touch_cells=[path[-1] for path in cells], cell_paths=cells,
        cell_agreement=[prefix_agreement(c, e) for c, e in zip(cells, task.expert_cells)], rollouts=list(rollouts))


def with_play_outs(evaluation: SoccerEvaluation, played: Sequence[Rollout]) -> SoccerEvaluation:
    """The evaluation with the steps to the goal of rollouts played on past the touch from the same starts (the
    scoring match's input); the first of them is the one shown."""
    return dataclasses.replace(evaluation, goal_steps=[steps_to_goal(r) for r in played], played=list(played))


def expert_evaluation(task: SoccerTask, mu) -> SoccerEvaluation:
    """The expert's demonstrations as an evaluation: μ_E (``mu``), the touch at T_E from every start, the steps to
    the goal where the demonstrations were recorded whole, and the first demonstration shown."""
    if task.expert_episodes:
        robots, balls = task.expert_episodes[0]
    else:
        robots, balls = (task.expert_poses[0] if task.expert_poses else []), []
    cells = task.expert_cells
    return SoccerEvaluation(
        mu=np.asarray(mu, dtype=np.float64), trajectory=list(cells[0]) if cells else [], goal_reached=True,
        steps=int(sum(task.expert_touch_steps)), touched=[True] * len(task.starts),
        touch_steps=[int(t) for t in task.expert_touch_steps], touch_cells=[int(c[-1]) for c in cells],
        cell_paths=[list(c) for c in cells], goal_steps=list(task.goal_steps) if task.goal_steps else None,
        shown=([tuple(p[:2]) for p in robots], [tuple(b[:2]) for b in balls]))


class Shares(NamedTuple):
    """Shares (0–1) of the starts from which a policy touched the ball and from which it scored."""

    touched: float
    scored: float


def outcome_shares(rollouts: Sequence[Rollout]) -> Shares:
    """:class:`Shares` of played-out rollouts (``policy.play_out``, one per start)."""
    n = len(rollouts)
    if not n:
        raise ValueError("no rollouts")
    return Shares(sum(bool(r.absorbed) for r in rollouts) / n, sum(scored(r) for r in rollouts) / n)
