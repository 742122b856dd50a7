"""engine.episodes: the one Q-learning round loop and greedy rollout, with hand-worked numbers."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_irl_ros.engine.episodes import Step, absorbing_target, greedy_rollouts, train_rounds
from fuzzy_irl_ros.engine.features import FuzzyGrid
from fuzzy_irl_ros.engine.fuzzy_q import GridQAgent
from fuzzy_irl_ros.engine.qlearning import QLearningConfig


class LineWorlds:
    """Integer positions on a line; action 0 = +1, 1 = −1 (floor at 0). Position ``goal`` is absorbing,
    position ``pit`` ends the episode (not absorbing). Records every call."""

    def __init__(self, n_worlds=1, goal=2, pit=-99):
        self.n_worlds, self.goal, self.pit = n_worlds, goal, pit
        self.pos = [0] * n_worlds
        self.calls = []

    def reset(self, starts):
        self.calls.append(("reset", dict(starts)))
        for i, s in starts.items():
            self.pos[i] = s
        return {i: Step(self.pos[i], ended=self.pos[i] == self.pit, info=("at", self.pos[i])) for i in starts}

    def step(self, actions):
        self.calls.append(("step", dict(actions)))
        for i, a in actions.items():
            self.pos[i] = self.pos[i] + 1 if a == 0 else max(self.pos[i] - 1, 0)
        return {i: Step(self.pos[i], absorbed=self.pos[i] == self.goal, ended=self.pos[i] == self.pit,
                        info=("at", self.pos[i])) for i in actions}


class ScriptedAgent:
    """Acts from a script (one list per start value) and records every Q update."""

    def __init__(self, action=0):
        self.action = action
        self.updates = []
        self.acted = []

    def act(self, x):
        self.acted.append(x)
        return self.action

    greedy = act

    def update(self, x, a, target, x2, terminal):
        self.updates.append((x, a, target, x2, terminal))
        return 0.0


def reward(x):
    return 1.0 if x == 2 else 0.0


def test_absorbing_target():
    assert absorbing_target(1.0, 0.9, True) == pytest.approx(10.0)
    assert absorbing_target(1.0, 0.9, False) == 1.0
    assert absorbing_target(-0.5, 0.5, True) == pytest.approx(-1.0)


@pytest.mark.parametrize("absorbing, target", [(True, 10.0), (False, 1.0)])
def test_touch_step_target_is_r_over_one_minus_gamma(absorbing, target):
    """0 → 1 → 2 (absorbing): the first step bootstraps with R(1) = 0, the absorbing one has target R(2)/(1−γ)."""
    agent, worlds = ScriptedAgent(), LineWorlds()
    stats = train_rounds(agent, worlds, reward, starts=[0], rounds=1, max_steps=10, gamma=0.9, absorbing=absorbing)
    assert agent.updates[0] == (0, 0, 0.0, 1, False)
    x, a, t, x2, terminal = agent.updates[1]
    assert (x, a, x2, terminal) == (1, 0, 2, True) and t == pytest.approx(target)
    assert (stats.rounds, stats.steps, stats.absorbed) == (1, 2, 1)


def test_cap_and_end_bootstrap_and_the_next_round():
    """max_steps 1: each round takes one step, bootstraps from x' and is over; an ended state too."""
    agent, worlds = ScriptedAgent(), LineWorlds(pit=1)
    train_rounds(agent, worlds, reward, starts=[0, 5], rounds=3, max_steps=1, gamma=0.9)
    assert agent.updates == [(0, 0, 0.0, 1, False), (5, 0, 0.0, 6, False), (0, 0, 0.0, 1, False)]
    assert [c for c in worlds.calls if c[0] == "reset"] == [("reset", {0: 0}), ("reset", {0: 5}), ("reset", {0: 0})]


def test_a_round_that_starts_ended_takes_no_step():
    agent, worlds = ScriptedAgent(), LineWorlds(pit=0)
    stats = train_rounds(agent, worlds, reward, starts=[0], rounds=2, max_steps=5, gamma=0.9)
    assert agent.updates == [] and (stats.rounds, stats.steps) == (2, 0)


def test_batched_schedule_world_order_and_refill():
    """Two worlds, three rounds from starts [0, 1]: rounds 0 and 1 run at once; world 1 (start 1) reaches the goal
    first and takes round 2 (start 0); actions are drawn and updates applied in world order."""
    agent, worlds = ScriptedAgent(), LineWorlds(n_worlds=2)
    stats = train_rounds(agent, worlds, reward, starts=[0, 1], rounds=3, max_steps=10, gamma=0.5)
    assert worlds.calls[0] == ("reset", {0: 0, 1: 1})
    assert worlds.calls[1] == ("step", {0: 0, 1: 0})
    assert worlds.calls[2] == ("reset", {1: 0})  # world 1 reached 2 and takes round 2
    assert agent.updates[:2] == [(0, 0, 0.0, 1, False), (1, 0, 2.0, 2, True)]  # world order; R/(1−γ) = 2
    assert (stats.rounds, stats.absorbed) == (3, 3)


def test_greedy_rollouts_cap_absorbed_ended_and_play_on():
    worlds = LineWorlds(n_worlds=2, goal=2, pit=3)
    agent = ScriptedAgent()
    rolls = greedy_rollouts(agent, worlds, starts=[0, 0, 5], caps=[1, 5, 5])
    assert [r.states for r in rolls] == [[0, 1], [0, 1, 2], [5, 6, 7, 8, 9, 10]]
    assert [r.absorbed for r in rolls] == [False, True, False] and [r.steps for r in rolls] == [1, 2, 5]
    assert worlds.calls[0] == ("reset", {0: 0, 1: 0}) and ("reset", {0: 5}) in worlds.calls  # chunks of 2
    played = greedy_rollouts(agent, LineWorlds(goal=2, pit=4), starts=[0], caps=[5], play_on=10)[0]
    assert played.absorbed and played.states == [0, 1, 2]
    assert [i[1] for i in played.after] == [3, 4] and played.ended_after  # played on until the pit ended it


def test_grid_agent_update_hand_worked():
    """Fuzzy Q update: Q[c, a] += α m_c (target − Σ m Q[c, a]) over the two active cells of a 1-D grid."""
    grid = FuzzyGrid(lows=(0.0,), highs=(4.0,), counts=(4,), wrap=(False,), width=1.0)
    agent = GridQAgent(grid, 2, QLearningConfig(alpha=0.5, gamma=0.9, epsilon=0.0), fuzzy=True, seed=0)
    cells, weights = agent.active((1.25,))  # cell centres 0.5, 1.5: memberships 0.25 / 0.75
    assert sorted(zip(cells.tolist(), np.round(weights, 12).tolist())) == [(0, 0.25), (1, 0.75)]
    agent.q[:, 1] = [2.0, 4.0, 0.0, 0.0]
    td = agent.update((1.25,), 1, 10.0, (1.25,), True)  # terminal: target = 10
    assert td == pytest.approx(10.0 - (0.25 * 2.0 + 0.75 * 4.0))
    assert agent.q[0, 1] == pytest.approx(2.0 + 0.5 * 0.25 * 6.5)
    assert agent.q[1, 1] == pytest.approx(4.0 + 0.5 * 0.75 * 6.5)
    assert agent.q[:, 0].tolist() == [0.0] * 4
