"""The maze experiment of §4.1 / Table 2: tasks, learners and one seeded run."""

from __future__ import annotations

import time
import numpy as np

from ..engine.features import FuzzyGrid, OneHotFeatures
from ..engine.loop import IrlLoop, exact_path_match
from ..engine.methods import get_method, uses_fuzzy_features
from ..engine.qlearning import QLearningConfig
from ..engine.readings import Reading
from ..engine.tabular import SoftValueIterationLearner, TabularQLearner, TabularTask
from ..envs.maze import Maze, shortest_path
from .results import RunResult, run_until_done

#: Consecutive iterations in which ω did not move before a run ends as a failure ("stalled"). With Q
#: warm-started the greedy path can still change under a fixed ω (runs on the default map moved again after
#: 17, 33, 51 and 139 such iterations), so this is a choice, not a proof (docs/method.md, "Projection can
#: stop moving").
STALL_PATIENCE = 50


def maze_features(maze: Maze, method: str, reading: Reading, features: str = "auto") -> np.ndarray:
    """Φ for a method: one-hot cells, or triangular memberships of each cell centre when
    :func:`~fuzzy_irl_ros.engine.methods.uses_fuzzy_features` says so (by default: for ``fuzzy`` only)."""
    if not uses_fuzzy_features(method, features):
        return OneHotFeatures(maze.n_cells).matrix()
    h, w = maze.shape
    grid = FuzzyGrid(lows=(0.0, 0.0), highs=(float(h), float(w)), counts=(h, w), width=reading.fuzzy_width)
    return grid.matrix_at(grid.cell_centres())


def maze_task(maze: Maze, features: np.ndarray, absorbing_goal: bool = False) -> TabularTask:
    """The maze as a tabular task; the goal ends a round, and with ``absorbing_goal`` it repeats forever."""
    terminal = np.zeros(maze.n_cells, dtype=bool)
    terminal[maze.index(maze.goal)] = True
    return TabularTask(maze.transition_table(), terminal, maze.index(maze.start), features, absorbing_goal)


def seed_free(method: str) -> bool:
    """Whether a maze run of ``method`` uses no random numbers, so that one seed is every seed: a model-based
    method (MaxEnt: soft value iteration on the known model, ω from zero, Adam) does not; the Q-learning methods
    draw their exploration and ties (and some rules their initial ω) from the seed."""
    return get_method(method).needs_model


def run_maze(
    maze: Maze,
    method: str,
    seed: int,
    reading: Reading,
    q_config: QLearningConfig,
    max_iterations: int = 300,
    epsilon: float = 1e-3,
    keep_detail: bool = False,
    features: str = "auto",
    stall_patience: int = STALL_PATIENCE,
) -> RunResult:
    """One IRL run of ``method`` on ``maze``, deterministic for ``seed``.

    ``features`` picks Φ (engine.methods.FEATURE_MAPS): ``auto`` pairs fuzzy features with the
    ``fuzzy`` method only; ``onehot`` / ``fuzzy`` force one map for any method. The tabular
    learners use Φ only through the reward ω·Φ, so every method works with either map.
    ``reading.absorbing_goal`` makes the goal absorbing for μ_E, μ_i and the learner alike. A run whose ω
    has not moved for ``stall_patience`` iterations ends as a failure (0: never).
    """
    started = time.perf_counter()
    q_config = QLearningConfig(**{**q_config.to_dict(), "warm_start": reading.warm_start})
    task = maze_task(maze, maze_features(maze, method, reading, features), reading.absorbing_goal)
    expert_path = shortest_path(maze)
    mu_expert = task.mu(expert_path, q_config.gamma)
    learner = (
        SoftValueIterationLearner(task, q_config)  # the model-based methods' learner: the maze's model is known
        if get_method(method).needs_model
        else TabularQLearner(task, q_config, seed=seed)
    )
    loop = IrlLoop(
        method, mu_expert, exact_path_match(expert_path),
        rule_options=reading.rule_options(method), max_iterations=max_iterations, epsilon=epsilon, seed=seed,
        stall_patience=stall_patience,
    )
    last = run_until_done(loop, learner)
    return RunResult.from_loop(method, seed, loop, last, started, keep_detail)
