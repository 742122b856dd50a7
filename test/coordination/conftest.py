"""Fixtures of the run-logic tests: a small soccer task from made-up demonstration episodes, run settings, and
evaluations that match it or not. Nothing here starts ROS."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.evaluation import SoccerEvaluation

#: the coordinator's defaults of the run settings (config/coordinator.yaml)
SETTINGS = {"method": "fuzzy", "reading": "ours", "fuzzy_features": True, "gamma": 0.9, "tolerance": 0.25,
            "front_bins": 1, "demo_episodes": 2, "max_iterations": 5, "epsilon": 1e-3, "seed": 0, "match": "touch",
            "score_factor": 1.5, "state": "paper", "bearing_bins": 12, "exploring_starts": -1}
TOUCH = 10  # the ball starts moving at this step of each made-up episode


@dataclass
class Episode:
    robots: list
    balls: list


def episodes(n: int = 2, steps: int = 15) -> list[Episode]:
    """``n`` episodes of ``steps`` control steps: the robot drives at the ball and pushes it from step TOUCH."""
    return [Episode([(-0.6 + 0.03 * t, 0.1 * e, 0.0) for t in range(steps)],
                    [(0.02 * max(0, t - TOUCH + 1), 0.0) for t in range(steps)]) for e in range(n)]


@pytest.fixture
def config() -> SoccerConfig:
    return SoccerConfig()


@pytest.fixture
def settings() -> dict:
    return dict(SETTINGS)


@pytest.fixture
def task(config, settings):
    from fuzzy_irl_ros.coordination.run import task_of

    return task_of(config, episodes(), settings)


def evaluation(task, mu, *, matched: bool, learner: str = "/learner") -> SoccerEvaluation:
    """A learner's answer: every rollout touches frontally within the caps (matched) or too late (not)."""
    k = len(task.starts)
    steps = [1 if matched else c + 5 for c in task.caps]
    front = task.cell((0.0, 0.3))  # straight ahead, near
    return SoccerEvaluation(mu=np.asarray(mu, dtype=np.float64), trajectory=[], goal_reached=True, steps=sum(steps),
                            touched=[True] * k, touch_steps=steps, touch_cells=[front] * k, cell_paths=[[front]],
                            learner_matched=matched, learner=learner)
