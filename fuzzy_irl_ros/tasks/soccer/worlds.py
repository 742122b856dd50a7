"""Soccer worlds for the engine's loops (``engine.episodes.EpisodicWorlds``): the real physics in process
(:class:`PymunkWorlds`) and the measured transition model (:class:`ModelWorlds`).

A start is ((robot x, y, θ), (ball x, y)); the state is the task's :class:`StateSpace`'s. (The simulator's batched
lockstep over ROS is the third kind, ``nodes.lockstep.LockstepWorlds``.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

from ...engine.episodes import Rollout, Step
from ...envs.soccer.config import SoccerConfig
from ...envs.soccer.model import REST, TransitionModel
from ...envs.soccer.rules import GOAL_CODE, TERMINAL_REASONS
from ...envs.soccer.world import SoccerWorld
from .state_space import EPISODES, StateSpace

_new_tuple = tuple.__new__


class Frame(NamedTuple):
    """``Step.info`` of the soccer worlds: where the robot and the ball are, and why the episode ended."""

    robot: tuple  # (x, y, θ)
    ball: tuple  # (x, y)
    reason: str | None = None  # envs.soccer.rules.TERMINAL_REASONS or None


class PymunkWorlds:
    """``n_worlds`` in-process pymunk worlds (``envs.soccer.world.SoccerWorld``); the state is ``space.state``
    (default the paper's). ended = the world's ``terminal_reason``; absorbed, by ``episode``
    (``state_space.EPISODES``): ``"touch"`` (default) ``ball_touched`` since the reset, ``"goal"`` the goal (the
    episode runs on from the touch: the whole kick).

    A step and its Step (the state, the flags and the :class:`Frame`) are one compiled call
    (``SoccerWorld.step_discrete_observe``: the same functions as ``space.state``, ``ball_touched`` and
    ``terminal_reason``). A Q-learner's greedy rollouts of the touch episode run whole in compiled code
    (:meth:`compiled_greedy_rollouts`, ``rollouts.CompiledRollouts``)."""

    def __init__(self, config: SoccerConfig, n_worlds: int = 1, space: StateSpace | None = None,
                 episode: str = "touch"):
        if episode not in EPISODES:
            raise ValueError(f"unknown soccer episode {episode!r}; choose from {', '.join(EPISODES)}")
        self.space = StateSpace(config) if space is None else space
        self.episode = episode
        self._to_goal = episode == "goal"
        self.n_worlds = int(n_worlds)
        self.worlds = [SoccerWorld(config) for _ in range(self.n_worlds)]
        self.ball0 = [None] * self.n_worlds
        self._params = [None] * self.n_worlds  # per world: SoccerWorld.observation_params of its episode
        self._state_of = self.space.of_observation
        self.steps = 0
        self._compiled = None  # rollouts.CompiledRollouts, made on first use

    def step_of(self, observation, started: bool) -> Step:
        """The Step of an observation (``envs.soccer.observation.observe``); its touched flag and terminal code may
        be numbers. (The named tuples are made with ``tuple.__new__``: their generated ``__new__`` is a Python call,
        and this runs once per world step.)"""
        x, y, th, bx, by, _a, _d, _b, _g, moved, code = observation
        code = int(code)
        frame = _new_tuple(Frame, ((x, y, th), (bx, by), TERMINAL_REASONS[code - 1] if code else None))
        absorbed = code == GOAL_CODE if self._to_goal else bool(moved) and not started
        return _new_tuple(Step, (self._state_of(observation), absorbed, code != 0, frame))

    def reset(self, starts: Mapping[int, object]) -> dict[int, Step]:
        out = {}
        for i, (robot, ball) in starts.items():
            w = self.worlds[i]
            w.reset(robot, ball)
            self.ball0[i] = w.ball_position
            self._params[i] = w.observation_params(self.ball0[i])
            out[i] = self.step_of(w.observe(self._params[i]), True)
        return out

    def step(self, actions: Mapping[int, int]) -> dict[int, Step]:
        out = {}
        worlds, params = self.worlds, self._params
        for i, a in actions.items():
            out[i] = self.step_of(worlds[i].step_discrete_observe(a, params[i]), False)
        self.steps += len(actions)
        return out

    def compiled_greedy_rollouts(self, agent, starts: Sequence, caps: Sequence[int], play_on: int = 0,
                                 check=None) -> list[Rollout] | None:
        """``engine.episodes.greedy_rollouts`` of a ``GridQAgent`` with each rollout in compiled code
        (``rollouts.CompiledRollouts``, the touch episode's phases): the same rollouts, or None where that cannot
        run."""
        if self._to_goal:
            return None  # a whole kick's rollouts are few and short next to its training: the generic loop
        if self._compiled is None:
            from .rollouts import CompiledRollouts

            self._compiled = CompiledRollouts(self)
        return self._compiled(agent, starts, caps, play_on, check)


class ModelWorlds:
    """``n_worlds`` copies of the measured transition model (``envs.soccer.model``); a start is a pose pair as
    for :class:`PymunkWorlds` (only the learner state ``space.state`` matters). absorbed = the model's touch flag;
    the model has no other end. The state moves as ``space.model_step`` says (in the goal-aware state the bearing
    turns by −Δψ: the ball is at rest until the touch ends the episode)."""

    def __init__(self, model: TransitionModel, n_worlds: int = 1, *, space: StateSpace):
        self.model = model
        self.space = space
        self.n_worlds = int(n_worlds)
        self.x = [None] * self.n_worlds
        self.prev = [REST] * self.n_worlds

    def reset(self, starts: Mapping[int, object]) -> dict[int, Step]:
        out = {}
        for i, (robot, ball) in starts.items():
            self.x[i] = self.space.state(robot, ball)
            self.prev[i] = REST
            out[i] = Step(self.x[i])
        return out

    def step(self, actions: Mapping[int, int]) -> dict[int, Step]:
        out = {}
        for i, act in actions.items():
            x, touched = self.space.model_step(self.model, self.x[i], self.prev[i], int(act))
            self.x[i], self.prev[i] = x, int(act)
            out[i] = Step(x, absorbed=touched)
        return out
