"""One soccer IRL task (:class:`SoccerTask`): the world, the settings and the demonstrations, cut at the episode's end.

* **Episode** (``SoccerSettings.episode``). ``touch``: from a demonstration's start pose until the robot first
  touches the ball (``envs.soccer.rules.ball_touched``: the ball moved more than TOUCH_EPS). ``goal`` (the whole
  kick): on from the touch until the ball is in the goal (``envs.soccer.rules.ball_in_goal``). The end state is
  absorbing: in μ an end at step T adds γ^{T+1}/(1−γ)·φ(x_T) (:func:`absorbing_mu`) and the Q target on entering it
  is R(x')/(1−γ) (``engine.episodes.absorbing_target``); the whole kick's goal is one state
  (``StateSpace.goal_state``).
* **μ_E** from demonstration episodes (:func:`task_from_episodes`): each cut at the episode's end in the expert's
  demonstration (its first touch, T_E = :func:`touch_index_of`; or its goal, T_G = :func:`goal_index_of`);
  episodes that do not get there are skipped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ...engine.episodes import Rollout
from ...engine.expectations import absorbing_feature_expectations
from ...engine.features import FuzzyGrid
from ...envs.soccer.config import SoccerConfig
from ...envs.soccer.rules import ball_in_goal, ball_touched
from .evaluation import SoccerEvaluation, evaluation_of
from .features import active_features, soccer_phi, state_features
from .match import goal_caps, match_caps, matches
from .settings import SoccerSettings
from .starts import exploring_starts_of, training_starts
from .state_space import StateSpace


def touch_index_of(balls) -> int | None:
    """Index of the first ball position of a sequence that the robot has touched (``ball_touched`` against
    the first position) — the state in which the robot first touched the ball; None if it never moved."""
    balls = [tuple(b) for b in np.asarray(balls, dtype=np.float64).reshape(-1, 2)]
    for t, b in enumerate(balls):
        if ball_touched(balls[0], b):
            return t
    return None


def goal_index_of(balls, config: SoccerConfig) -> int | None:
    """Index of the first ball position of a sequence in the goal (``envs.soccer.rules.ball_in_goal``) — the
    expert's steps from the start to the goal, T_G — or None if the ball never went in."""
    for t, b in enumerate(balls):
        if ball_in_goal(b, config):
            return t
    return None


def absorbing_mu(phi, trajectories, touched, gamma: float, absorbing: bool = True) -> np.ndarray:
    """Eq. (3) with the absorbing touch: ``engine.expectations.absorbing_feature_expectations`` (a touch at step T
    adds γ^{T+1}/(1−γ)·φ(x_T)), under the soccer task's name."""
    return absorbing_feature_expectations(phi, trajectories, touched, gamma, absorbing)


@dataclass
class SoccerTask:
    """One soccer IRL task: the world, the settings and the demonstrations (cut at the expert's first touch)."""

    config: SoccerConfig
    settings: SoccerSettings
    starts: list  # ((robot x, y, θ), (ball x, y)) per demonstration
    expert_states: list  # (T + 1, D) continuous learner states (StateSpace) up to and including the episode's end
    expert_touch_steps: list  # T_E per start
    grid: FuzzyGrid
    expert_poses: list = field(default_factory=list)  # robot (x, y, θ) per step, per demonstration
    demos: list = field(default_factory=list)  # the Demonstration objects, when generated in process
    goal_steps: list = field(default_factory=list)  # T_G per demonstration (None: no goal), from recorded episodes
    expert_episodes: list = field(default_factory=list)  # (robot poses, ball positions) of each whole demonstration
    space: StateSpace = field(init=False)
    exploring: list = field(init=False)  # the exploring starts (exploring_starts_of), none a demonstration start

    def __post_init__(self):
        self.space = StateSpace.of_settings(self.config, self.settings)
        self.exploring = exploring_starts_of(self.config, self.settings.exploring_starts, self.starts)

    def training_starts(self, rounds: int, iteration: int) -> list:
        """The start of each Q-learning round of IRL iteration ``iteration`` (1, 2, …): ``starts.training_starts``."""
        return training_starts(self.starts, self.exploring, rounds, iteration)

    @property
    def caps(self) -> list[int]:
        """Greedy rollout length per start: a later touch (a later goal, where the episode ends at the goal) cannot
        match, so it is not simulated."""
        if self.settings.episode == "goal":
            return self.score_caps
        return match_caps(self.expert_touch_steps, self.settings.tolerance)

    @property
    def expert_episode_steps(self) -> list[int]:
        """The expert's steps to the episode's end per demonstration: T_E, or T_G where the episode ends at the
        goal."""
        return [len(states) - 1 for states in self.expert_states]

    @cached_property
    def expert_cells(self) -> list[list[int]]:
        return [[self.cell(x) for x in states] for states in self.expert_states]

    @cached_property
    def kernel_grid(self):
        """The task's grid as compiled code takes it (``StateSpace.kernel_grid``)."""
        return self.space.kernel_grid(grid=self.grid)

    def state_features(self, states: Sequence, fuzzy: bool) -> tuple[np.ndarray, tuple]:
        """The crisp cell (:meth:`cell`) of each state and φ's nonzero entries (:meth:`active`) under the feature
        map ``fuzzy``, for many states in one compiled call (``features.state_features``)."""
        return state_features(states, self.space, self.kernel_grid, self.grid.buffers()[0].shape[0], fuzzy)

    def cell(self, x) -> int:
        return self.space.cell(x)

    def phi(self, x, fuzzy: bool) -> np.ndarray:
        return soccer_phi(x, self.grid, self.space, fuzzy)

    def active(self, x, fuzzy: bool) -> tuple[np.ndarray, np.ndarray]:
        """φ(x)'s nonzero entries as (cells, weights) (``features.active_features``)."""
        return active_features(x, self.grid, self.space, fuzzy)

    def expert_mu(self, gamma: float, fuzzy: bool) -> np.ndarray:
        """μ_E: eq. (3) over the demonstrations up to and including the episode's end (the first touch or the goal),
        plus the absorbing tail."""
        return absorbing_mu(lambda x: self.phi(x, fuzzy), self.expert_states, [True] * len(self.expert_states),
                            gamma, self.settings.absorbing)

    def evaluation(self, rollouts: Sequence[Rollout], gamma: float, fuzzy: bool) -> SoccerEvaluation:
        """μ_i (eq. 3 with the absorbing touch) and what the match tests read, from one greedy rollout per start
        (``evaluation.evaluation_of``)."""
        return evaluation_of(self, rollouts, gamma, fuzzy)

    def matches(self, evaluation: SoccerEvaluation) -> bool:
        """"Matches the expert": the settings' match test on an evaluation (``match.matches``)."""
        return matches(self, evaluation)

    @property
    def expert_goal_steps(self) -> list[int]:
        """T_G per demonstration: the expert's steps from the start to the goal — from the recorded episodes
        (``goal_steps``, :func:`task_from_episodes`) or the in-process demonstrations (``demos``, each ending at
        the goal). ValueError if a demonstration did not score."""
        if self.goal_steps and len(self.goal_steps) == len(self.starts):
            if any(t is None for t in self.goal_steps):
                raise ValueError(f"the scoring match needs every demonstration to score; steps to the goal per "
                                 f"demonstration: {self.goal_steps}")
            return [int(t) for t in self.goal_steps]
        if len(self.demos) != len(self.starts) or not all(d.success for d in self.demos):
            raise ValueError("the scoring match needs the expert's full demonstrations, each ending in a goal")
        return [len(d.actions) for d in self.demos]

    @property
    def score_caps(self) -> list[int]:
        """Steps allowed to score per demonstration start (``match.goal_caps`` with ``settings.score_factor``)."""
        return goal_caps(self.expert_goal_steps, self.settings.score_factor)


def task_from_episodes(config: SoccerConfig, settings: SoccerSettings, episodes: Sequence) -> SoccerTask:
    """The task of the first ``settings.n_demos`` demonstration episodes that reach the episode's end: in which the
    expert touched the ball (or scored, where the episode ends at the goal).

    ``episodes``: per episode the robot poses (x, y, θ) and ball positions (x, y), one per control step,
    from the start on. Each is cut at that end; the other episodes are skipped. Raises ValueError if fewer than
    ``n_demos`` episodes reach it.
    """
    to_goal = settings.episode == "goal"
    usable = []
    for robots, balls in episodes:
        t = touch_index_of(balls)
        end = goal_index_of([tuple(b) for b in np.asarray(balls, dtype=np.float64).reshape(-1, 2)], config) \
            if to_goal else t
        if t is not None and end is not None:
            usable.append((robots, balls, t, end))
    if len(usable) < settings.n_demos:
        raise ValueError(f"{len(usable)} of {len(episodes)} demonstration episodes "
                         f"{'score' if to_goal else 'touch the ball'}, {settings.n_demos} needed")
    space = StateSpace.of_settings(config, settings)
    starts, states, steps, poses, goals, whole = [], [], [], [], [], []
    for robots, balls, t, end in usable[: settings.n_demos]:
        whole.append(([tuple(float(v) for v in p) for p in robots], [tuple(float(v) for v in b) for b in balls]))
        goals.append(goal_index_of(whole[-1][1], config))
        robots, balls = whole[-1][0][: end + 1], whole[-1][1][: end + 1]
        starts.append((robots[0], balls[0]))
        states.append(np.array([space.state(p, b) for p, b in zip(robots, balls)], dtype=np.float64))
        steps.append(int(t))
        poses.append(robots)
    return SoccerTask(config, settings, starts, states, steps, space.grid(settings.fuzzy_width), poses,
                      goal_steps=goals, expert_episodes=whole)


def demonstrations_task(config: SoccerConfig, settings: SoccerSettings) -> SoccerTask:
    """The task of the scripted expert's demonstrations from start seeds ``demo_seed``, ``demo_seed`` + 1, …"""
    from ...envs.soccer.expert import generate_demonstrations

    demos = [d for d in generate_demonstrations(config, settings.n_demos, seed=settings.demo_seed,
                                                only_successful=True)
             if touch_index_of(d.ball) is not None and (settings.episode != "goal"
                                                        or goal_index_of(d.ball, config) is not None)]
    try:
        task = task_from_episodes(config, settings, [(d.robot_pose, d.ball) for d in demos])
    except ValueError:
        raise RuntimeError(f"only {len(demos)} successful expert demonstrations from seed {settings.demo_seed}") from None
    task.demos = demos
    return task
