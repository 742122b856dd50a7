"""A learned soccer policy against the scripted expert on starts it never saw, and a fresh Q-learner trained on a
reward alone in pymunk: what a learner node or the demo calls once IRL has stopped.

* :func:`train_q_on_pymunk` — a fresh Q-learner (Q from zero) trained on R = ω·φ alone in the compiled pymunk world
  (``learner.learn_policy_on_pymunk``) from the task's training starts (the demonstration and exploring starts:
  ``starts.START_SETS["training"]``), ``iterations`` calls of ``q_config.rounds`` rounds each, as an IRL run's
  learner trains: the reward transfer of the batch experiment.
* :func:`score_against_expert` — the shares of ``n`` starts of an evaluation set (``starts.EVAL_SETS``: the
  validation or the test set; or a start seed of one's own) from which a greedy policy and the scripted expert
  touch the ball and score, each played out alike (``policy.play_out``: up to the world's ``max_steps`` to the
  first touch, then as many more): the batch experiment's held-out evaluation.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...engine.qlearning import QLearningConfig
from .baselines import ExpertPolicy
from .evaluation import Shares, outcome_shares
from .learner import learn_policy_on_pymunk
from .policy import play_out, soccer_agent
from .starts import HeldoutStarts, eval_set_seed, heldout_starts
from .task import SoccerTask
from .worlds import PymunkWorlds


def train_q_on_pymunk(task: SoccerTask, omega, q_config: QLearningConfig, seed: int, fuzzy_q: bool = True,
                      fuzzy_features: bool | None = None, iterations: int = 1):
    """A fresh Q-learner of the task (membership-weighted if ``fuzzy_q``, ``policy.soccer_agent`` seeded ``seed``),
    trained on R = ω·φ (φ the feature map ``fuzzy_features``; None: the Q-learner's own) with ``omega`` alone:
    ``iterations`` × ``q_config.rounds`` ε-greedy rounds of up to ``q_config.max_steps`` steps in pymunk, from the
    training starts of IRL iterations 1 … ``iterations`` (``SoccerTask.training_starts``). Returns the agent (its
    ``q`` is the learned table; ``greedy(x)`` its policy)."""
    omega = np.asarray(omega, dtype=np.float64)
    if omega.shape != (task.grid.n_features,):
        raise ValueError(f"omega has shape {omega.shape}; the task's grid has {task.grid.n_features} features")
    if iterations < 1:
        raise ValueError(f"iterations must be at least 1, got {iterations}")
    agent = soccer_agent(task, q_config, bool(fuzzy_q), seed)
    for iteration in range(1, int(iterations) + 1):
        learn_policy_on_pymunk(agent, task, omega, q_config.rounds, q_config.max_steps, iteration, fuzzy_features)
    return agent


class ScoreReport(NamedTuple):
    """A policy's and the scripted expert's shares of the same evaluation starts."""

    starts: HeldoutStarts  # the starts and the start seed each was drawn from
    policy: Shares
    expert: Shares

    @property
    def of_expert(self) -> float:
        """The policy's scoring share as a fraction of the expert's (NaN where the expert scores from none)."""
        return self.policy.scored / self.expert.scored if self.expert.scored > 0 else float("nan")


def evaluation_starts(task: SoccerTask, n: int, eval_set: str = "test", seed: int | None = None) -> HeldoutStarts:
    """``n`` starts of evaluation set ``eval_set`` (``starts.EVAL_SETS``), or from start seed ``seed`` on (a range of
    one's own), none a demonstration start of the task (``starts.heldout_starts``)."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    first = eval_set_seed(eval_set) if seed is None else int(seed)
    return heldout_starts(task.config, int(n), task.starts, first)


def policy_shares(agent, task: SoccerTask, starts) -> Shares:
    """The touched and scored shares of a greedy policy (anything with ``greedy(x)`` on the task's state, e.g. a
    ``GridQAgent``) from ``starts``: ``policy.play_out`` for the world's ``max_steps`` to the first touch, then as
    many more, in worlds that absorb at the touch (every policy is played out alike, whatever its episode)."""
    worlds = PymunkWorlds(task.config, space=task.space)
    return outcome_shares(play_out(agent, worlds, task, list(starts), task.config.max_steps))


def expert_shares(task: SoccerTask, starts) -> Shares:
    """The scripted expert's :func:`policy_shares` from ``starts``."""
    worlds = PymunkWorlds(task.config, space=task.space)
    return outcome_shares(play_out(ExpertPolicy(worlds), worlds, task, list(starts), task.config.max_steps))


def score_against_expert(agent, task: SoccerTask, n: int = 20, eval_set: str = "test", seed: int | None = None
                         ) -> ScoreReport:
    """The greedy policy of ``agent`` and the scripted expert played out from the same ``n`` starts of
    ``eval_set`` (:func:`evaluation_starts`); their shares (:class:`ScoreReport`)."""
    starts = evaluation_starts(task, n, eval_set, seed)
    return ScoreReport(starts, policy_shares(agent, task, starts.starts), expert_shares(task, starts.starts))
