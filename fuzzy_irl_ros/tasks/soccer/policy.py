"""One IRL iteration's policy on the soccer task: the Q-learner, its training (Algorithm 1 step 2) and its
evaluation (step 3), on any worlds of ``engine.episodes`` (in-process pymunk, the model, the simulator's lockstep).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...engine.episodes import Rollout, greedy_rollouts, train_rounds
from ...engine.fuzzy_q import GridQAgent
from ...engine.qlearning import QLearningConfig
from ...envs.soccer.actions import N_ACTIONS
from .evaluation import SoccerEvaluation, with_play_outs
from .match import MATCH_TESTS, scoring_match, steps_to_goal
from .task import SoccerTask


def soccer_agent(task: SoccerTask, q_config: QLearningConfig, fuzzy: bool, seed: int) -> GridQAgent:
    """The task's Q-learner: membership-weighted over the task's grid if ``fuzzy``, else tabular over its cells
    (``fuzzy`` is the Q-learner's choice, engine.methods.uses_fuzzy_q_learner; the feature map is the caller's)."""
    return GridQAgent(task.grid, N_ACTIONS, q_config, fuzzy, seed, cell_of=task.space.cell)


def linear_reward_of(agent: GridQAgent, omega: np.ndarray, task: SoccerTask | None = None,
                     fuzzy_features: bool | None = None):
    """R(x) = ω·φ(x) (eq. 1): φ the agent's own active cells (the paper's pairing, feature map = Q-learner's
    cells) unless ``fuzzy_features`` names another feature map of ``task`` (:meth:`SoccerTask.active`)."""
    omega = np.asarray(omega, dtype=np.float64)
    if fuzzy_features is None or bool(fuzzy_features) == agent.fuzzy:
        active = agent.active
    else:
        active = lambda x: task.active(x, bool(fuzzy_features))  # noqa: E731

    def reward(x) -> float:
        cells, weights = active(x)
        return float(weights @ omega[cells])

    return reward


def learn_policy(agent: GridQAgent, worlds, task: SoccerTask, omega: np.ndarray, rounds: int, max_steps: int,
                 check=None, iteration: int = 1, fuzzy_features: bool | None = None):
    """Algorithm 1 step 2 on this task: ``rounds`` ε-greedy Q-learning rounds under R = ω·φ from the
    task's training starts of IRL iteration ``iteration`` (:meth:`SoccerTask.training_starts`: without exploring
    starts, round r from demonstration start r mod k), each until the touch or ``max_steps``. φ is the feature
    map ``fuzzy_features`` (None: the agent's own, the paper's pairing)."""
    return train_rounds(agent, worlds, linear_reward_of(agent, omega, task, fuzzy_features),
                        task.training_starts(rounds, iteration), rounds, max_steps, agent.config.gamma,
                        task.settings.absorbing, check)


def evaluate_policy(agent, worlds, task: SoccerTask, check=None, fuzzy_features: bool | None = None
                    ) -> SoccerEvaluation:
    """Algorithm 1 step 3 on this task: greedy rollouts from every demonstration start (each to the episode's end —
    the touch, or the goal — or its cap) → μ_i (under the feature map ``fuzzy_features``; None: the agent's own) and
    the rollout outcomes; where the task's match test plays on past the touch, also the play-outs from the same
    starts for up to the largest goal cap to the touch and as many more (:func:`play_out`; a later goal cannot
    match). Where the episode ends at the goal (``worlds`` of that episode), the rollouts are their own
    play-outs."""
    rolls = greedy_rollouts(agent, worlds, task.starts, task.caps, check=check)
    ev = task.evaluation(rolls, agent.config.gamma, agent.fuzzy if fuzzy_features is None else fuzzy_features)
    if task.settings.episode == "goal":
        return with_play_outs(ev, rolls)
    if MATCH_TESTS[task.settings.match].plays_out:
        ev = with_play_outs(ev, play_out(agent, worlds, task, task.starts, max(task.score_caps), check))
    return ev


def play_out(agent, worlds, task: SoccerTask, starts: Sequence, steps: int, check=None) -> list[Rollout]:
    """The task outcome of the greedy policy from ``starts``: up to ``steps`` steps to the first touch, then up
    to ``steps`` more or until the episode ends (``Rollout.ended_after`` with ``after[-1].reason``). ``worlds``
    absorb at the touch (``PymunkWorlds`` of the touch episode), whatever episode the policy was learned on: every
    policy is played out alike."""
    return greedy_rollouts(agent, worlds, starts, [steps] * len(starts), play_on=steps, check=check)


def evaluate_scoring(agent, worlds, task: SoccerTask) -> bool:
    """The scoring match of the greedy policy (``match.scoring_match``): played out (:func:`play_out`) from every
    demonstration start for up to the largest goal cap to the touch and as many more; a later goal cannot match."""
    played = play_out(agent, worlds, task, task.starts, max(task.score_caps))
    return scoring_match([steps_to_goal(r) for r in played], task.score_caps)
