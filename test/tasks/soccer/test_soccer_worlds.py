"""tasks.soccer.worlds: the in-process pymunk worlds and the model worlds for the engine's loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.model import REST, load_or_build_model
from fuzzy_irl_ros.tasks.soccer.policy import learn_policy, soccer_agent
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.state_space import turned_bearing
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task
from fuzzy_irl_ros.tasks.soccer.worlds import ModelWorlds, PymunkWorlds

CONFIG = SoccerConfig()


@pytest.fixture(scope="module")
def task():
    return demonstrations_task(CONFIG, SoccerSettings())


def test_pymunk_worlds_touch_and_end():
    worlds = PymunkWorlds(CONFIG, n_worlds=2)
    first = worlds.reset({0: ((-0.3, 0.0, 0.0), (0.0, 0.0)), 1: ((-0.3, 0.5, math.pi), (0.0, 0.5))})
    assert first[0].state[1] == pytest.approx(0.3) and not first[0].absorbed and first[0].info.reason is None
    touched = None
    for t in range(30):
        out = worlds.step({0: 0, 1: 0})  # both forward: world 0 drives into its ball, world 1 away from it
        assert not out[1].absorbed
        if out[0].absorbed:
            touched = t
            break
    assert touched is not None and touched < 30
    assert worlds.steps == 2 * (touched + 1)


def test_pymunk_worlds_report_the_demonstrations_touch(task):
    """Replaying the expert's actions from its start, the world reports absorbed (the touch) first at step T_E."""
    worlds = PymunkWorlds(CONFIG)
    for demo, start, t_e in zip(task.demos, task.starts, task.expert_touch_steps):
        worlds.reset({0: start})
        flags = [worlds.step({0: int(a)})[0].absorbed for a in demo.actions[:t_e]]
        assert flags.index(True) == t_e - 1 and not any(flags[: t_e - 1])  # step t_e enters x_{T_E}


def test_pymunk_worlds_states_are_the_state_spaces():
    """Each Step's state is ``space.state`` of its frame's pose and ball, in the paper's and the goal-aware space."""
    for state in ("paper", "goal"):
        space = demonstrations_task(CONFIG, SoccerSettings(state=state)).space
        worlds = PymunkWorlds(CONFIG, space=space)
        steps = [worlds.reset({0: ((-0.4, 0.2, 0.5), (0.3, -0.1))})[0]]
        steps += [worlds.step({0: a})[0] for a in (3, 3, 0, 0, 2, 0, 0, 0, 1)]
        for s in steps:
            assert s.state == space.state(s.info.robot, s.info.ball) and len(s.state) == space.n_dims


def test_model_worlds_move_the_state_as_the_state_space_says(task):
    model = load_or_build_model(CONFIG, 2, 2, None)
    goal = demonstrations_task(CONFIG, SoccerSettings(state="goal")).space
    worlds = ModelWorlds(model, space=goal)
    x = worlds.reset({0: task.starts[0]})[0].state
    assert x == goal.state(*task.starts[0])
    step = worlds.step({0: 2})[0]
    a, d, touched = model.step(x[0], x[1], REST, 2)
    assert step.state == (a, d, float(turned_bearing(x[2], model.bearing_turn(x[0], x[1], REST, 2))))
    assert step.absorbed == touched


def test_batched_worlds_are_deterministic_and_one_world_is_sequential(task):
    """The same seed and world count give the same Q; with one world the loop is the sequential one (round r from
    start r mod k, in order), whatever transport implements the worlds (see test_nodes_irl for the ROS one)."""
    cfg = QLearningConfig(alpha=0.7, gamma=0.9, epsilon=0.05)
    omega = np.random.default_rng(1).normal(size=180)

    def q_after(n_worlds):
        agent = soccer_agent(task, cfg, True, seed=3)
        learn_policy(agent, PymunkWorlds(CONFIG, n_worlds), task, omega, rounds=6, max_steps=30)
        return agent.q.copy()

    one, again, four = q_after(1), q_after(1), q_after(4)
    assert np.array_equal(one, again) and np.count_nonzero(one) > 0
    assert np.array_equal(q_after(4), four)
    assert not np.array_equal(one, four)  # N rounds at once is another schedule (documented), not the same Q
