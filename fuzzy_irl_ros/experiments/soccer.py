"""The robot-soccer experiment of §4.3–4.4 / Tables 4–5: one seeded IRL run.

The task (state, features, μ_E, the match test) is :mod:`fuzzy_irl_ros.tasks.soccer`; the
in-process learner is :class:`fuzzy_irl_ros.tasks.soccer_learner.SoccerLearner`. In short: the
learner state is the ball's (angle, distance) relative to the robot on the paper's 18 × 10
grid; an episode runs from a demonstration start until the robot first touches the ball; μ_E
comes from the expert's demonstrations up to that touch; the learner Q-learns on a measured
transition model (``--learner model``, default) or directly in pymunk (``--learner pymunk``);
μ_i and the match test always come from greedy rollouts in the real pymunk world from the
demonstration starts (docs/method.md, "Soccer").
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..engine.loop import IrlLoop
from ..engine.qlearning import QLearningConfig
from ..engine.readings import Reading
from ..envs.soccer import SoccerConfig
from ..envs.soccer_model import TransitionModel, load_or_build_model
from ..tasks.soccer import SoccerSettings, SoccerTask, demonstrations_task, play_out, scored
from ..tasks.soccer_learner import SoccerLearner
from .results import RunResult, run_until_done


# ------------------------------------------------------------------ one run
_TASKS: dict = {}
_MODELS: dict = {}


def cached_task(config: SoccerConfig, settings: SoccerSettings) -> SoccerTask:
    key = (repr(config), settings)
    if key not in _TASKS:
        _TASKS[key] = demonstrations_task(config, settings)
    return _TASKS[key]


def cached_model(config: SoccerConfig, settings: SoccerSettings, cache_dir=None) -> TransitionModel:
    key = (repr(config), settings.angle_sub, settings.distance_sub, str(cache_dir))
    if key not in _MODELS:
        _MODELS[key] = load_or_build_model(config, settings.angle_sub, settings.distance_sub, cache_dir)
    return _MODELS[key]


@dataclass
class SoccerRunResult(RunResult):
    """A maze :class:`RunResult` plus the soccer task outcome of the final greedy policy."""

    touched: int = 0  # evaluation starts where the final greedy policy touched the ball
    goals: int = 0  # … and went on to score (rolled out to the world's max_steps)
    cell_agreement: float = 0.0  # mean share of the expert's cell sequence reproduced from the start
    q_learning_s: float = 0.0
    rollout_s: float = 0.0
    rounds: int = 0  # Q-learning rounds per IRL iteration
    q: list | None = None


def run_soccer(
    config: SoccerConfig,
    settings: SoccerSettings,
    method: str,
    seed: int,
    reading: Reading,
    q_config: QLearningConfig,
    max_iterations: int = 300,
    epsilon: float = 1e-3,
    keep_detail: bool = False,
    outcome: bool = True,
    cache_dir=None,
    features: str = "auto",
) -> SoccerRunResult:
    """One IRL run of ``method`` on the soccer task, deterministic for ``seed``.

    ``features`` (engine.loop.FEATURE_MAPS): crisp or fuzzy features and Q; ``auto`` = fuzzy for ``fuzzy`` only.
    """
    started = time.perf_counter()
    q_config = QLearningConfig(**{**q_config.to_dict(), "warm_start": reading.warm_start})
    task = cached_task(config, settings)
    model = cached_model(config, settings, cache_dir) if settings.learner == "model" else None
    learner = SoccerLearner(task, method, q_config, seed, model, features=features)
    mu_expert = task.expert_mu(q_config.gamma, learner.fuzzy)
    loop = IrlLoop(method, mu_expert, task.matches, rule_options=reading.rule_options(method),
                   max_iterations=max_iterations, epsilon=epsilon, seed=seed)
    ev = run_until_done(loop, learner)
    touched = goals = 0
    if outcome:
        outcomes = play_out(learner.agent, learner.worlds, task, task.starts, config.max_steps)
        touched = sum(r.absorbed for r in outcomes)
        goals = sum(scored(r) for r in outcomes)
    return SoccerRunResult.from_loop(
        method, seed, loop, ev, started, keep_detail, agent_path=ev.info["cell_paths"][0],  # start 0
        touched=touched, goals=goals, cell_agreement=float(np.mean(ev.info["cell_agreement"])),
        q_learning_s=learner.timing["q_learning"], rollout_s=learner.timing["rollouts"], rounds=q_config.rounds,
        q=learner.q.tolist() if keep_detail else None,
    )
