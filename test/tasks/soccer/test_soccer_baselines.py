"""tasks.soccer.baselines: behaviour cloning and the scripted expert as policies for the same loops."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.tasks.soccer.baselines import (
    CLONING_DEFAULT_ACTION,
    CloningPolicy,
    ExpertPolicy,
    cloning_from_task,
    cloning_table,
)
from fuzzy_irl_ros.tasks.soccer.match import steps_to_goal
from fuzzy_irl_ros.tasks.soccer.policy import play_out
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.state_space import StateSpace
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task
from fuzzy_irl_ros.tasks.soccer.worlds import PymunkWorlds

CONFIG = SoccerConfig()


@pytest.fixture(scope="module")
def task():
    return demonstrations_task(CONFIG, SoccerSettings())


def test_cloning_table_hand_made():
    """Cell 5: forward twice, clockwise twice (a tie → the lower action, forward); cell 7: backward once,
    anticlockwise once (tie → backward); cell 2: clockwise twice, forward once → clockwise; the rest unseen →
    the default (forward). The last state of each demonstration (no action after it) is ignored."""
    cells = [[5, 5, 5, 7, 2, 9], [5, 7, 2, 2]]
    actions = [[0, 2, 2, 1, 2], [0, 3, 0, 2]]
    table = cloning_table(cells, actions, 12)
    assert table.tolist() == [0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0]
    assert CLONING_DEFAULT_ACTION == 0
    assert cloning_table(cells, actions, 12, default=3).tolist() == [3, 3, 2, 3, 3, 0, 3, 1, 3, 3, 3, 3]
    space = StateSpace(CONFIG)
    policy = CloningPolicy(table, space)
    angle, distance = 0.01, 0.2  # angle bin 0, distance bin 1: cell 1 (unseen) → forward
    assert space.cell((angle, distance)) == 1 and policy.greedy((angle, distance)) == 0
    assert policy.greedy((0.01, 2 * 0.15 + 0.01)) == 2  # cell 2


def test_cloning_from_task_uses_the_demonstrations_up_to_the_touch(task):
    policy = cloning_from_task(task)
    counts = np.zeros((180, 4), dtype=int)
    for demo, t in zip(task.demos, task.expert_touch_steps):
        for x, a in zip(demo.states[:t], demo.actions[:t]):
            counts[task.space.cell(x), a] += 1
    assert counts.sum() == sum(task.expert_touch_steps) == 28 + 20 + 45
    seen = counts.sum(axis=1) > 0
    assert np.array_equal(policy.table[seen], np.argmax(counts[seen], axis=1))
    assert (policy.table[~seen] == CLONING_DEFAULT_ACTION).all()


def test_expert_policy_is_the_demonstrating_expert(task):
    worlds = PymunkWorlds(CONFIG)
    rolls = play_out(ExpertPolicy(worlds), worlds, task, task.starts, CONFIG.max_steps)
    for roll, demo in zip(rolls, task.demos):
        assert steps_to_goal(roll) == len(demo.actions)
        assert roll.actions == demo.actions.tolist()
        poses = [f.robot for f in roll.infos + roll.after]
        assert np.allclose(poses, demo.robot_pose, rtol=0, atol=0)


# ------------------------------------------------------------------ kNN cloning on the continuous state
def test_state_embedding_puts_angles_on_the_circle():
    from fuzzy_irl_ros.tasks.soccer.baselines import state_embedding

    space = StateSpace(CONFIG, "kick")
    e = state_embedding([(0.01, 0.2, 6.27, 1.0), (6.27, 0.2, 0.01, 1.0)], space)
    assert e.shape == (2, 6)
    assert np.linalg.norm(e[0] - e[1]) < 0.05  # α and β near 0 and near 2π are near each other
    upper = space.grid_upper()
    assert e[0, 2] == pytest.approx(0.2 / upper[1]) and e[0, 5] == pytest.approx(1.0 / upper[3])


@pytest.mark.parametrize("state", ["goal", "kick"])
def test_knn_cloning_gives_the_experts_action_on_its_own_states(state):
    """Distance-weighted neighbours: on a demonstrated state the expert's own action there (a state visited twice
    with two actions aside), and an action for any state, including ones far from every demonstration."""
    from fuzzy_irl_ros.tasks.soccer.baselines import CLONERS, NeighboursPolicy, neighbours_from_task

    settings = SoccerSettings(state=state, match="score", learner="pymunk" if state == "kick" else "model")
    task = demonstrations_task(CONFIG, settings)
    policy = neighbours_from_task(task)
    assert isinstance(policy, NeighboursPolicy) and CLONERS["knn"][0] is neighbours_from_task
    pairs = {}
    for states, demo, t in zip(task.expert_states, task.demos, task.expert_episode_steps):
        for x, a in zip(states[:t], demo.actions[:t]):
            pairs.setdefault(tuple(x), set()).add(int(a))
    assert len(pairs) > 20
    for x, actions in pairs.items():
        if len(actions) == 1:
            assert policy.greedy(x) in actions
    far = (3.0, CONFIG.distance_upper, 3.0, 2.0)[:task.space.n_dims]
    assert 0 <= policy.greedy(far) < 4
    with pytest.raises(ValueError, match="at least one demonstrated state"):
        NeighboursPolicy([], [], task.space)
