"""Policies the soccer IRL policies are compared with, evaluated by the same loops (``engine.episodes``).

Each is an agent for ``greedy_rollouts`` / ``policy.play_out`` (it has ``greedy(x)``):

* :class:`ExpertPolicy` — the scripted :class:`~fuzzy_irl_ros.envs.soccer.expert.SoccerExpert` that made the
  demonstrations, on a :class:`~fuzzy_irl_ros.tasks.soccer.worlds.PymunkWorlds` with one world (it acts on the
  robot's pose and the ball's position, which the learner's state does not hold).
* :class:`RandomPolicy` — uniformly random actions, seeded.
* :class:`CloningPolicy` — tabular behaviour cloning (:func:`cloning_table`): the expert's most frequent
  action per crisp cell of the learner's state (the task's ``StateSpace``), from the demonstrations up to the expert's first
  touch (the data the IRL methods' μ_E is made of: :func:`cloning_from_task`).
* :class:`NeighboursPolicy` — behaviour cloning that generalises: scikit-learn's k-nearest-neighbours classifier
  on the continuous learner state (:func:`state_embedding`), from the same (x_t, a_t) pairs
  (:func:`neighbours_from_task`).

:data:`CLONERS` names the cloning baselines (the experiments' ``--methods``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...engine.qlearning import QLearningConfig
from ...envs.soccer.actions import FORWARD, N_ACTIONS
from ...envs.soccer.expert import SoccerExpert
from .state_space import StateSpace
from .task import SoccerTask
from .worlds import PymunkWorlds

#: Cloning's action in a cell the demonstrations never visit: forward (action 0) — also what a greedy Q-policy
#: does in a cell it never learned (Q = 0 for every action, first maximum).
CLONING_DEFAULT_ACTION = FORWARD


class ExpertPolicy:
    """The scripted expert as an agent for the greedy loops on ``worlds`` (a one-world :class:`PymunkWorlds`).

    ``greedy`` ignores the learner state and reads the pose and ball from the world; the expert's memory
    (push hysteresis, stuck detection) is reset at the start of each episode (the world's step 0), so an
    episode is exactly ``envs.soccer.expert.run_expert`` from the same start.
    """

    def __init__(self, worlds: PymunkWorlds):
        if worlds.n_worlds != 1:
            raise ValueError("ExpertPolicy acts in a one-world PymunkWorlds")
        self.world = worlds.worlds[0]
        self.expert = SoccerExpert(self.world.config)

    def greedy(self, x) -> int:
        if self.world.steps == 0:
            self.expert.reset()
        return int(self.expert.act(self.world.robot_pose, self.world.ball_position))


class RandomPolicy:
    """Uniformly random actions from ``np.random.default_rng(seed)``, drawn in the order ``greedy`` is called."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def greedy(self, x) -> int:
        return int(self.rng.integers(N_ACTIONS))


def cloning_table(cells: Sequence[Sequence[int]], actions: Sequence[Sequence[int]], n_cells: int,
                  default: int = CLONING_DEFAULT_ACTION) -> np.ndarray:
    """Tabular behaviour cloning: per cell, the action the expert took most often in it.

    ``cells[i][t]`` is the cell of demonstration i's state before ``actions[i][t]`` (pairs beyond the shorter
    of the two are ignored). Ties go to the lowest action number (0 forward, 1 backward, 2 clockwise,
    3 anticlockwise — the first maximum, as the greedy Q-policies break ties); a cell never visited gets
    ``default``. Returns the action per cell (int array of ``n_cells``).
    """
    counts = np.zeros((n_cells, N_ACTIONS), dtype=np.int64)
    for path, acts in zip(cells, actions, strict=True):
        for c, a in zip(path, acts):
            counts[int(c), int(a)] += 1
    table = np.argmax(counts, axis=1)  # first maximum on ties
    table[counts.sum(axis=1) == 0] = int(default)
    return table


class CloningPolicy:
    """The cloned table as an agent: ``greedy(x)`` = ``table[space.cell(x)]``.

    ``config`` (a :class:`QLearningConfig`, only its γ is used) and ``fuzzy`` = False let
    ``policy.evaluate_policy`` evaluate it exactly as it evaluates a Q-learner.
    """

    fuzzy = False

    def __init__(self, table: np.ndarray, space: StateSpace, q_config: QLearningConfig | None = None):
        self.table = np.asarray(table, dtype=np.int64)
        self.space = space
        self.config = q_config if q_config is not None else QLearningConfig()

    def greedy(self, x) -> int:
        return int(self.table[self.space.cell(x)])


def cloning_from_task(task: SoccerTask, q_config: QLearningConfig | None = None) -> CloningPolicy:
    """Behaviour cloning from the task's demonstrations up to the expert's first touch: the pairs (x_t, a_t),
    t < T_E, of each demonstration (the action at the touch state is not part of the task's episode). Needs
    the in-process demonstrations (``task.demos``) for the actions."""
    if len(task.demos) != len(task.expert_states):
        raise ValueError("behaviour cloning needs the demonstrations' actions (task.demos)")
    cells = [[task.cell(x) for x in states[:-1]] for states in task.expert_states]
    actions = [list(d.actions[:t]) for d, t in zip(task.demos, task.expert_episode_steps)]
    return CloningPolicy(cloning_table(cells, actions, task.grid.n_features), task.space, q_config)


def _demonstration_pairs(task: SoccerTask) -> tuple[list, list]:
    """The (x_t, a_t) pairs, t < T, of each demonstration to the end of the task's episode (the touch, or the goal):
    the data the IRL methods' μ_E is made of. Needs the in-process demonstrations (``task.demos``)."""
    if len(task.demos) != len(task.expert_states):
        raise ValueError("behaviour cloning needs the demonstrations' actions (task.demos)")
    states = [list(x[:-1]) for x in task.expert_states]
    actions = [list(d.actions[:t]) for d, t in zip(task.demos, task.expert_episode_steps)]
    return states, actions


def state_embedding(states, space: StateSpace) -> np.ndarray:
    """The learner states as points of a space where the Euclidean distance means something: each angle (α, β) as
    its cosine and sine, each distance (d, g) divided by its grid's upper edge (``StateSpace.grid_upper``), so that
    every coordinate spans about [−1, 1] and an angle near 0 is near one near 2π."""
    xs = np.asarray(states, dtype=np.float64).reshape(len(states), space.n_dims)
    upper = space.grid_upper()
    columns = []
    for i, name in enumerate(space.dimension_names):
        if name in ("angle", "bearing"):
            columns += [np.cos(xs[:, i]), np.sin(xs[:, i])]
        else:
            columns.append(xs[:, i] / upper[i])
    return np.column_stack(columns)


#: Neighbours of the kNN cloning policy (``NeighboursPolicy``) when not given.
DEFAULT_NEIGHBOURS = 5


class NeighboursPolicy:
    """Behaviour cloning by k nearest neighbours: ``greedy(x)`` = the majority action of the ``k`` demonstration
    states nearest to x (:func:`state_embedding`; ``sklearn.neighbors.KNeighborsClassifier``, distance-weighted so
    that a state the expert visited gets the expert's action there). ``config`` and ``fuzzy`` = False as
    :class:`CloningPolicy`'s."""

    fuzzy = False

    def __init__(self, states, actions, space: StateSpace, k: int = DEFAULT_NEIGHBOURS,
                 q_config: QLearningConfig | None = None):
        from sklearn.neighbors import KNeighborsClassifier  # the one baseline that needs it: imported where used

        if len(states) == 0:
            raise ValueError("kNN cloning needs at least one demonstrated state")
        self.space = space
        self.config = q_config if q_config is not None else QLearningConfig()
        self.k = min(int(k), len(states))
        self.classifier = KNeighborsClassifier(n_neighbors=self.k, weights="distance")
        self.classifier.fit(state_embedding(states, space), np.asarray(actions, dtype=np.int64))
        self._cache: dict = {}

    def greedy(self, x) -> int:
        key = tuple(x)
        hit = self._cache.get(key)
        if hit is None:
            hit = int(self.classifier.predict(state_embedding([key], self.space))[0])
            if len(self._cache) > 100_000:
                self._cache.clear()
            self._cache[key] = hit
        return hit


def neighbours_from_task(task: SoccerTask, q_config: QLearningConfig | None = None,
                         k: int = DEFAULT_NEIGHBOURS) -> NeighboursPolicy:
    """kNN behaviour cloning from the task's demonstrations to the end of its episode (:func:`_demonstration_pairs`)."""
    states, actions = _demonstration_pairs(task)
    return NeighboursPolicy([x for path in states for x in path], [a for acts in actions for a in acts], task.space,
                            k, q_config)


#: The cloning baselines by method name: the policy of a task (and a QLearningConfig for γ), and one line of help.
CLONERS = {
    "cloning": (cloning_from_task, "tabular behaviour cloning of the demonstrations, no IRL"),
    "knn": (neighbours_from_task, f"k-nearest-neighbours behaviour cloning on the continuous state (k = "
                                  f"{DEFAULT_NEIGHBOURS}, scikit-learn), no IRL"),
}
