"""The robot-soccer IRL task of §4.3–4.4 (Tables 4–5): one home for its definitions.

The batch experiment (``fuzzy-irl experiment soccer``) and the ROS node graph (coordinator and
learner) both use exactly these functions; docs/method.md, "Soccer", states every choice.

* **State and features.** The learner's state x is the ball's (angle ∈ [0, 2π), distance) seen
  from the robot (``envs.soccer.relative_ball_from``), on the paper's 18 × 10 grid (Fig. 8;
  :func:`soccer_grid`, cells numbered by ``envs.soccer.state_cell``, angle-major). φ(x) is the
  one-hot cell or, for the fuzzy feature map, the triangular memberships of Fig. 4
  (:func:`soccer_phi`).
* **Episode.** From a demonstration's start pose until the robot first touches the ball
  (``envs.soccer.ball_touched``: the ball moved more than TOUCH_EPS). The touch state is
  absorbing: in μ a touch at step T adds γ^{T+1}/(1−γ)·φ(x_T) (:func:`absorbing_mu`) and the
  Q target on touching is R(x')/(1−γ) (``engine.episodes.absorbing_target``).
* **μ_E** from demonstration episodes (:func:`task_from_episodes`): each cut at the expert's
  first touch (T_E = :func:`touch_index_of`); episodes without a touch are skipped.
* **Matches the expert** (:func:`frontal_touch_match`): from every demonstration start the
  greedy policy touches the ball within ceil((1 + tol)·T_E) steps (:func:`match_caps`), with the
  ball within ± ``front_bins`` angle bins of straight ahead. The stricter **scoring match**
  (:func:`scoring_match`, ``SoccerSettings.match = "score"``): from every demonstration start the
  greedy policy puts the ball into the goal within ceil(score_factor · T_G) steps, T_G the expert's
  steps to the goal in that demonstration (:func:`goal_caps`).
* **Held-out starts** (:func:`heldout_starts`): seeded random starts, none a demonstration start, on
  which a final policy is played out (:func:`play_out`) to measure what it does away from the
  demonstrations (:func:`outcome_shares`).
* **Worlds** for the engine's loops (``engine.episodes``): :class:`PymunkWorlds` (the real
  physics, in process) and :class:`ModelWorlds` (the measured transition model).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit

from ..engine.episodes import Rollout, Step, greedy_rollouts, train_rounds
from ..engine.expectations import absorbing_feature_expectations, sparse_absorbing_feature_expectations
from ..engine.features import FuzzyGrid, memberships_into
from ..engine.fuzzy_q import GridQAgent
from ..engine.loop import PolicyEvaluation
from ..engine.qlearning import QLearningConfig
from ..envs.soccer import (
    TERMINAL_REASONS,
    TWO_PI,
    RawSpace,
    SoccerConfig,
    SoccerWorld,
    ball_in_goal,
    ball_touched,
    body_poses,
    goal_bearing,
    learner_state,
    mod_two_pi,
    observe_bodies,
    relative_ball_from,
    wrap_angle,
)
from ..envs.soccer_model import REST, TransitionModel, polar_cell

N_ACTIONS = 4
#: the match tests a run can stop on (``SoccerSettings.match``): frontal_touch_match, scoring_match
MATCH_TESTS = ("touch", "score")
#: the learner's state spaces (``SoccerSettings.state``): the paper's (angle, distance), and the goal-aware
#: (angle, distance, bearing) of :class:`StateSpace`
STATE_SPACES = ("paper", "goal")
#: exploring starts per state space when not given (``SoccerSettings.exploring_starts``): none for the paper's
#: task (Tables 4–5 as published); the goal-aware task needs them (docs/method.md, "The goal-aware soccer task")
DEFAULT_EXPLORING_STARTS = {"paper": 0, "goal": 1000}
#: labels of the feature grid's dimensions per state space, row-major (the last fastest): ω and μ are laid out
#: this way on every topic
DIMENSION_NAMES = {"paper": ("angle", "distance"), "goal": ("angle", "distance", "bearing")}


@dataclass(frozen=True)
class SoccerSettings:
    """Everything that defines the soccer IRL task besides the world, the method and the seed."""

    n_demos: int = 3  # expert demonstrations (= evaluation starts)
    demo_seed: int = 0  # demonstration i uses start seed demo_seed + i (successful episodes only)
    tolerance: float = 0.25  # match: touch within ceil((1 + tol) × the expert's steps to touch
    front_bins: int = 1  # match: the touch happens with the ball within ± front_bins angle bins of ahead
    fuzzy_width: float = 1.0  # triangle half-width in cells (1 = paper Fig 4: 2 cells per dimension)
    learner: str = "model"  # "model" (measured transition model) or "pymunk" (the literal setting)
    angle_sub: int = 2  # model resolution: fine sub-cells per learner cell
    distance_sub: int = 2
    absorbing: bool = True  # the touch state is absorbing: it repeats forever in μ and in the Q target
    match: str = "touch"  # which match test stops a run: "touch" (frontal_touch_match) or "score" (scoring_match)
    score_factor: float = 1.5  # scoring match: a goal within ceil(score_factor × the expert's steps to the goal)
    state: str = "paper"  # the learner's state space (STATE_SPACES): "paper" (angle, distance) or "goal" (+ bearing)
    bearing_bins: int = 12  # state "goal": bins of the goal's bearing, 30° each, bin 0 centred on "lined up"
    exploring_starts: int = 0  # Q-learning also starts from this many seeded random starts (training_starts)

    def __post_init__(self):
        if self.state not in STATE_SPACES:
            raise ValueError(f"unknown soccer state {self.state!r}; choose from {', '.join(STATE_SPACES)}")
        if self.match not in MATCH_TESTS:
            raise ValueError(f"unknown match test {self.match!r}; choose from {', '.join(MATCH_TESTS)}")
        if self.bearing_bins < 1:
            raise ValueError(f"bearing_bins must be at least 1, got {self.bearing_bins}")
        if self.exploring_starts < 0:
            raise ValueError(f"exploring_starts must be >= 0, got {self.exploring_starts}")


# ------------------------------------------------------------------ state and features
def soccer_grid(config: SoccerConfig, width: float = 1.0, bearing_bins: int = 0) -> FuzzyGrid:
    """The paper's 18 × 10 grid over (angle, distance), angle-major like ``state_cell``, angle wrapping; with
    ``bearing_bins`` > 0 a third, wrapping dimension over the goal's bearing whose bin 0 is centred on 0
    (:func:`bearing_bin`): the grid of state ``goal``."""
    if bearing_bins <= 0:
        return FuzzyGrid(lows=(0.0, 0.0), highs=(TWO_PI, config.distance_upper),
                         counts=(config.n_angle_bins, config.n_distance_bins), wrap=(True, False), width=width)
    half = math.pi / bearing_bins
    return FuzzyGrid(lows=(0.0, 0.0, -half), highs=(TWO_PI, config.distance_upper, TWO_PI - half),
                     counts=(config.n_angle_bins, config.n_distance_bins, bearing_bins),
                     wrap=(True, False, True), width=width)


def goal_bearing_from(robot_pose, ball_xy, goal_xy) -> float:
    """β ∈ [0, 2π): the direction ball → goal minus the direction robot → ball (anticlockwise positive, wrapped).

    β = 0 when robot, ball and goal are lined up with the robot behind the ball, so that driving at the ball
    pushes it at the goal; β = π when the robot is between the ball and the goal. With the ball at rest, β
    changes by −Δψ when the robot→ball direction ψ turns by Δψ (``TransitionModel.bearing``).
    (``envs.soccer.goal_bearing``.)"""
    return goal_bearing(float(robot_pose[0]), float(robot_pose[1]), float(ball_xy[0]), float(ball_xy[1]),
                        float(goal_xy[0]), float(goal_xy[1]))


@njit(cache=True, inline='always')
def bearing_bin(bearing, n_bins):
    """Bin of a bearing (any real) among ``n_bins`` equal bins, bin 0 centred on 0, wrapping: the crisp
    counterpart of the bearing dimension of :func:`soccer_grid`."""
    x = mod_two_pi(bearing + math.pi / n_bins)
    i = int(x * n_bins / TWO_PI)
    return i if i < n_bins else n_bins - 1


@njit(cache=True, inline='always')
def turned_bearing(bearing, turn):
    """β after the robot→ball direction turned by ``turn`` with the ball at rest: β − turn, wrapped to [0, 2π)."""
    b = mod_two_pi(bearing - turn)
    return 0.0 if b >= TWO_PI else b


@njit(cache=True, inline='always')
def learner_cell(a, d, b, n_angle, n_distance, distance_upper, bearing_bins):
    """Crisp cell of a learner state (α, d[, β]) (compiled): ``envs.soccer.state_cell`` of (α, d) — the angle wrapped
    first, the distance clipped to the bins — times ``bearing_bins``, plus :func:`bearing_bin` of β if
    ``bearing_bins`` > 0 (state ``goal``). :meth:`StateSpace.cell` and :func:`learner_features`
    call it."""
    if not 0.0 <= a < TWO_PI:
        a = wrap_angle(a)
    cell = polar_cell(a, d, n_angle, n_distance, distance_upper)
    if bearing_bins > 0:
        cell = cell * bearing_bins + bearing_bin(b, bearing_bins)
    return cell


@dataclass(frozen=True)
class StateSpace:
    """The learner's state of a soccer task (``SoccerSettings.state``), its cells and its feature grid.

    * ``paper`` (§4.3, Fig. 8): x = (angle, distance) of the ball seen from the robot
      (``envs.soccer.relative_ball_from``); cells of ``envs.soccer.state_cell``.
    * ``goal``: x = (angle, distance, β), β the goal's bearing relative to the robot–ball line
      (:func:`goal_bearing_from`, goal = the centre of the goal mouth); cell = paper cell × bearing_bins +
      :func:`bearing_bin` (the C order of the grid's dimensions, bearing fastest). What the expert does — go
      round the ball to the approach point behind it, then push — is a function of this state (the approach
      point is fixed by the ball's position and the goal's direction seen from the robot), not of the paper's.
    """

    config: SoccerConfig
    name: str = "paper"
    bearing_bins: int = 12

    @classmethod
    def of_settings(cls, config: SoccerConfig, settings: "SoccerSettings") -> "StateSpace":
        return cls(config, settings.state, settings.bearing_bins)

    @property
    def goal_aware(self) -> bool:
        return self.name == "goal"

    @property
    def dimension_names(self) -> tuple:
        return DIMENSION_NAMES[self.name]

    @property
    def shape(self) -> tuple:
        c = self.config
        base = (c.n_angle_bins, c.n_distance_bins)
        return base + (self.bearing_bins,) if self.goal_aware else base

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape))

    def grid(self, width: float = 1.0) -> FuzzyGrid:
        return soccer_grid(self.config, width, self.bearing_bins if self.goal_aware else 0)

    @cached_property
    def _numbers(self) -> tuple:
        """(goal-aware, goal x, goal y, n_angle_bins, n_distance_bins, distance_upper, bearing bins or 0): the
        arguments of ``envs.soccer.learner_state`` and :func:`learner_cell` that come from the space and its config."""
        c = self.config
        gx, gy = c.goal_center
        return (self.goal_aware, float(gx), float(gy), int(c.n_angle_bins), int(c.n_distance_bins),
                float(c.distance_upper), int(self.bearing_bins) if self.goal_aware else 0)

    def state(self, robot_pose, ball_xy) -> tuple:
        """x of a robot pose (x, y, θ) and a ball position (x, y) (``envs.soccer.learner_state``)."""
        goal, gx, gy = self._numbers[:3]
        a, d, b = learner_state(float(robot_pose[0]), float(robot_pose[1]), float(robot_pose[2]), float(ball_xy[0]),
                                float(ball_xy[1]), goal, gx, gy)
        return (a, d, b) if goal else (a, d)

    def cell(self, x) -> int:
        """The crisp cell of a state (the class docstring's numbering; :func:`learner_cell`)."""
        goal, _, _, n_angle, n_distance, upper, bearing_bins = self._numbers
        return int(learner_cell(float(x[0]), float(x[1]), float(x[2]) if goal else 0.0, n_angle, n_distance, upper,
                                bearing_bins))

    @property
    def cells_per_angle(self) -> int:
        """Cells per ball-angle bin (the cell numbering is angle-major)."""
        return self.n_cells // self.config.n_angle_bins


def soccer_phi(state, grid: FuzzyGrid, space: StateSpace, fuzzy: bool) -> np.ndarray:
    """φ(x) of a learner state: fuzzy memberships over ``grid`` or the one-hot cell of ``space``."""
    if fuzzy:
        return grid.phi(state)
    out = np.zeros(grid.n_features)
    out[space.cell(state)] = 1.0
    return out


def soccer_agent(task: "SoccerTask", q_config: QLearningConfig, fuzzy: bool, seed: int) -> GridQAgent:
    """The task's Q-learner: membership-weighted over the task's grid if ``fuzzy``, else tabular over its cells
    (``fuzzy`` is the Q-learner's choice, engine.loop.uses_fuzzy_q_learner; the feature map is the caller's)."""
    return GridQAgent(task.grid, N_ACTIONS, q_config, fuzzy, seed, cell_of=task.space.cell)


def linear_reward_of(agent: GridQAgent, omega: np.ndarray, task: "SoccerTask | None" = None,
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


# ------------------------------------------------------------------ episodes and μ
def touch_index_of(balls) -> int | None:
    """Index of the first ball position of a sequence that the robot has touched (``ball_touched`` against
    the first position) — the state in which the robot first touched the ball; None if it never moved."""
    balls = [tuple(b) for b in np.asarray(balls, dtype=np.float64).reshape(-1, 2)]
    for t, b in enumerate(balls):
        if ball_touched(balls[0], b):
            return t
    return None


def absorbing_mu(phi, trajectories, touched, gamma: float, absorbing: bool = True) -> np.ndarray:
    """Eq. (3) with the absorbing touch: ``engine.expectations.absorbing_feature_expectations`` (a touch at step T
    adds γ^{T+1}/(1−γ)·φ(x_T)), under the soccer task's name."""
    return absorbing_feature_expectations(phi, trajectories, touched, gamma, absorbing)


# ------------------------------------------------------------------ the match test
def match_caps(expert_touch_steps, tolerance: float) -> list[int]:
    """Greedy rollout length per start, ceil((1 + tol) × T_E): a later touch cannot match."""
    return [int(math.ceil((1.0 + tolerance) * t)) for t in expert_touch_steps]


def front_angle_bins(n_angle: int, front_bins: int) -> set:
    """Angle bins within ± front_bins of straight ahead (bin 0 and its wrapped neighbours); all if negative."""
    return {i % n_angle for i in range(-front_bins, front_bins + 1)} if front_bins >= 0 else set(range(n_angle))


def frontal_touch_match(touched, touch_steps, touch_cells, caps, n_angle: int, cells_per_angle: int,
                        front_bins: int) -> bool:
    """The soccer match test: from every start the greedy rollout touched the ball within its cap, with the
    touch state's cell (angle-major numbering, ``cells_per_angle`` cells per angle bin: n_distance for the
    paper's state, n_distance × bearing_bins for the goal-aware one) within ± front_bins angle bins of ahead."""
    front = front_angle_bins(n_angle, front_bins)
    if not len(touched):
        return False
    for hit, steps, cell, cap in zip(touched, touch_steps, touch_cells, caps, strict=True):
        if not hit or steps > cap or (cell // cells_per_angle) not in front:
            return False
    return True


def goal_caps(expert_goal_steps, factor: float) -> list[int]:
    """Steps allowed to score per start for the scoring match, ceil(factor × T_G), T_G the expert's steps from
    the start to the goal (e.g. 46 steps, factor 1.5 → 69)."""
    return [int(math.ceil(factor * t)) for t in expert_goal_steps]


def steps_to_goal(rollout: Rollout) -> int | None:
    """Control steps from the start until the ball went into the goal (touch phase and play-on together), or
    None if the rollout did not score (:func:`scored`). The goal ends the episode, so it is the last step."""
    return len(rollout.actions) if scored(rollout) else None


def scoring_match(goal_steps, caps) -> bool:
    """The scoring match: from every start the greedy policy scored (``goal_steps[j]`` not None, from
    :func:`steps_to_goal`) within ``caps[j]`` steps (:func:`goal_caps`); a start without a goal, or with a goal
    after its cap, fails. No starts: False."""
    if not len(goal_steps):
        return False
    return all(g is not None and g <= cap for g, cap in zip(goal_steps, caps, strict=True))


def prefix_agreement(cells, expert_cells) -> float:
    """Share of the expert's cell sequence reproduced step by step from the start."""
    n = 0
    for x, y in zip(cells, expert_cells):
        if x != y:
            break
        n += 1
    return n / len(expert_cells)


@njit(cache=True, inline="always")
def learner_features(a, d, b, fuzzy, lows, highs, counts, wrap, width, cells, weights, scratch_cells,
                     scratch_weights):
    """Active cells of the learner state into the buffers; returns their number (allocation-free).

    The state is (a, d) on a 2-D grid (the paper's) or (a, d, b) on a 3-D one (goal-aware; ``b`` is ignored on
    a 2-D grid). Crisp: the one cell of ``StateSpace.cell`` (:func:`~fuzzy_irl_ros.tasks.soccer.learner_cell`).
    Fuzzy: the engine's triangular memberships over the grid given by ``lows`` … ``width``
    (``task.grid.kernel_args()``), i.e. exactly :meth:`FuzzyGrid.memberships`. Buffers: ``task.grid.buffers()``.
    """
    goal = counts.shape[0] == 3
    if not fuzzy:
        cells[0] = learner_cell(a, d, b, counts[0], counts[1], highs[1], counts[2] if goal else 0)
        weights[0] = 1.0
        return 1
    if goal:
        return memberships_into((a, d, b), lows, highs, counts, wrap, width, cells, weights, scratch_cells,
                                scratch_weights)
    return memberships_into((a, d), lows, highs, counts, wrap, width, cells, weights, scratch_cells, scratch_weights)


@njit(cache=True)
def _state_features(xs, fuzzy, goal, lows, highs, counts, wrap, width, n_angle, n_distance, distance_upper,
                    bearing_bins, crisp, cells, weights, n_active):
    """Per row of ``xs`` (α, d, β; β = 0 in the paper's state): its :func:`learner_cell` into ``crisp`` and φ's
    nonzero entries (:func:`learner_features` under the feature map ``fuzzy``) into ``cells`` / ``weights`` /
    ``n_active``: ``SoccerTask.state_features``."""
    d = counts.shape[0]
    scratch_cells = np.zeros((d, 2 * int(np.ceil(width))), dtype=np.int64)
    scratch_weights = np.zeros((d, 2 * int(np.ceil(width))))
    for i in range(xs.shape[0]):
        a, dist, b = xs[i, 0], xs[i, 1], xs[i, 2] if goal else 0.0
        crisp[i] = learner_cell(a, dist, b, n_angle, n_distance, distance_upper, bearing_bins)
        n_active[i] = learner_features(a, dist, b, fuzzy, lows, highs, counts, wrap, width, cells[i], weights[i],
                                       scratch_cells, scratch_weights)


# ------------------------------------------------------------------ the task
@dataclass
class SoccerTask:
    """One soccer IRL task: the world, the settings and the demonstrations (cut at the expert's first touch)."""

    config: SoccerConfig
    settings: SoccerSettings
    starts: list  # ((robot x, y, θ), (ball x, y)) per demonstration
    expert_states: list  # (T_E + 1, D) continuous learner states (StateSpace) up to and including the first touch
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
        """The start of each Q-learning round of IRL iteration ``iteration`` (1, 2, …): :func:`training_starts`."""
        return training_starts(self.starts, self.exploring, rounds, iteration)

    @property
    def caps(self) -> list[int]:
        """Greedy rollout length per start: a later touch cannot match, so it is not simulated."""
        return match_caps(self.expert_touch_steps, self.settings.tolerance)

    @cached_property
    def expert_cells(self) -> list[list[int]]:
        return [[self.cell(x) for x in states] for states in self.expert_states]

    def state_features(self, states: Sequence, fuzzy: bool) -> tuple[np.ndarray, tuple]:
        """The crisp cell (:meth:`cell`) of each state and φ's nonzero entries (:meth:`active`) under the feature
        map ``fuzzy``, for many states in one compiled call: (cells (N,), (cells (N, S), weights (N, S), n (N,)))."""
        goal, _, _, n_angle, n_distance, upper, bearing_bins = self.space._numbers
        xs = np.zeros((len(states), 3))
        if len(states):
            xs[:, :3 if goal else 2] = np.asarray(states, dtype=np.float64)
        lows, highs, counts, wrap, width = self.grid.kernel_args()
        slots = self.grid.buffers()[0].shape[0]
        crisp = np.empty(len(states), dtype=np.int64)
        cells, weights = np.zeros((len(states), slots), dtype=np.int64), np.zeros((len(states), slots))
        n_active = np.empty(len(states), dtype=np.int64)
        _state_features(xs, fuzzy, goal, lows, highs, counts, wrap, width, n_angle, n_distance, upper, bearing_bins,
                        crisp, cells, weights, n_active)
        return crisp, (cells, weights, n_active)

    def cell(self, x) -> int:
        return self.space.cell(x)

    def phi(self, x, fuzzy: bool) -> np.ndarray:
        return soccer_phi(x, self.grid, self.space, fuzzy)

    def active(self, x, fuzzy: bool) -> tuple[np.ndarray, np.ndarray]:
        """φ(x)'s nonzero entries as (cells, weights): the memberships over the grid, or the crisp cell with weight 1
        (what ``GridQAgent.active`` gives for the same choice)."""
        if fuzzy:
            return self.grid.memberships(tuple(float(v) for v in x))
        return np.array([self.space.cell(x)]), np.ones(1)

    def expert_mu(self, gamma: float, fuzzy: bool) -> np.ndarray:
        """μ_E: eq. (3) over the demonstrations up to and including the first touch, plus the absorbing tail."""
        return absorbing_mu(lambda x: self.phi(x, fuzzy), self.expert_states, [True] * len(self.expert_states),
                            gamma, self.settings.absorbing)

    def evaluation(self, rollouts: Sequence[Rollout], gamma: float, fuzzy: bool) -> PolicyEvaluation:
        """μ_i (eq. 3 with the absorbing touch) and what the match test needs, from one greedy rollout per start."""
        lengths = [len(r.states) for r in rollouts]
        crisp, active = self.state_features([x for r in rollouts for x in r.states], fuzzy)
        mu = sparse_absorbing_feature_expectations(active, lengths, [r.absorbed for r in rollouts], gamma,
                                                   self.settings.absorbing, self.grid.n_features)
        ends = np.cumsum(lengths).tolist()
        flat = crisp.tolist()
        cells = [flat[end - n:end] for n, end in zip(lengths, ends)]
        return PolicyEvaluation(
            mu=mu,
            trajectory=[c for path in cells for c in path],
            goal_reached=all(r.absorbed for r in rollouts),
            steps=int(sum(r.steps for r in rollouts)),
            info={"touched": [r.absorbed for r in rollouts], "touch_steps": [r.steps for r in rollouts],
                  "touch_cells": [path[-1] for path in cells],
                  "cell_agreement": [prefix_agreement(c, e) for c, e in zip(cells, self.expert_cells)],
                  "cell_paths": cells, "rollouts": list(rollouts)},
        )

    def matches(self, evaluation: PolicyEvaluation) -> bool:
        """"Matches the expert" (:func:`frontal_touch_match`) for an evaluation from :meth:`evaluation`."""
        info = evaluation.info
        return frontal_touch_match(info["touched"], info["touch_steps"], info["touch_cells"], self.caps,
                                   self.config.n_angle_bins, self.space.cells_per_angle, self.settings.front_bins)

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
        """Steps allowed to score per demonstration start (:func:`goal_caps` with ``settings.score_factor``)."""
        return goal_caps(self.expert_goal_steps, self.settings.score_factor)

    def scores(self, rollouts: Sequence[Rollout]) -> bool:
        """The scoring match (:func:`scoring_match`) for rollouts played on from the demonstration starts."""
        return scoring_match([steps_to_goal(r) for r in rollouts], self.score_caps)

    def passes(self, evaluation: PolicyEvaluation) -> bool:
        """The task's match test (``settings.match``) on an evaluation: :meth:`matches` (touch), or
        :func:`scoring_match` of ``evaluation.info["goal_steps"]`` (score: steps to the goal per start, None
        for none, from rollouts played on — e.g. a learner node's answer)."""
        if self.settings.match == "touch":
            return self.matches(evaluation)
        return scoring_match(evaluation.info["goal_steps"], self.score_caps)


def task_from_episodes(config: SoccerConfig, settings: SoccerSettings, episodes: Sequence) -> SoccerTask:
    """The task of the first ``settings.n_demos`` demonstration episodes in which the expert touched the ball.

    ``episodes``: per episode the robot poses (x, y, θ) and ball positions (x, y), one per control step,
    from the start on. Each is cut at the expert's first touch; episodes without a touch are skipped.
    Raises ValueError if fewer than ``n_demos`` episodes touched the ball.
    """
    usable = []
    for robots, balls in episodes:
        t = touch_index_of(balls)
        if t is not None:
            usable.append((robots, balls, t))
    if len(usable) < settings.n_demos:
        raise ValueError(f"{len(usable)} of {len(episodes)} demonstration episodes touch the ball, "
                         f"{settings.n_demos} needed")
    space = StateSpace.of_settings(config, settings)
    starts, states, steps, poses, goals, whole = [], [], [], [], [], []
    for robots, balls, t in usable[: settings.n_demos]:
        whole.append(([tuple(float(v) for v in p) for p in robots], [tuple(float(v) for v in b) for b in balls]))
        goals.append(goal_index_of(whole[-1][1], config))
        robots, balls = whole[-1][0][: t + 1], whole[-1][1][: t + 1]
        starts.append((robots[0], balls[0]))
        states.append(np.array([space.state(p, b) for p, b in zip(robots, balls)], dtype=np.float64))
        steps.append(int(t))
        poses.append(robots)
    return SoccerTask(config, settings, starts, states, steps, space.grid(settings.fuzzy_width), poses,
                      goal_steps=goals, expert_episodes=whole)


def goal_index_of(balls, config: SoccerConfig) -> int | None:
    """Index of the first ball position of a sequence in the goal (``envs.soccer.ball_in_goal``) — the expert's
    steps from the start to the goal, T_G — or None if the ball never went in."""
    for t, b in enumerate(balls):
        if ball_in_goal(b, config):
            return t
    return None


def demonstrations_task(config: SoccerConfig, settings: SoccerSettings) -> SoccerTask:
    """The task of the scripted expert's demonstrations from start seeds ``demo_seed``, ``demo_seed`` + 1, …"""
    from ..envs.soccer_expert import generate_demonstrations

    demos = [d for d in generate_demonstrations(config, settings.n_demos, seed=settings.demo_seed,
                                                only_successful=True) if touch_index_of(d.ball) is not None]
    try:
        task = task_from_episodes(config, settings, [(d.robot_pose, d.ball) for d in demos])
    except ValueError:
        raise RuntimeError(f"only {len(demos)} successful expert demonstrations from seed {settings.demo_seed}") from None
    task.demos = demos
    return task


# ------------------------------------------------------------------ worlds for engine.episodes
_new_tuple = tuple.__new__


class Frame(NamedTuple):
    """``Step.info`` of the soccer worlds: where the robot and the ball are, and why the episode ended."""

    robot: tuple  # (x, y, θ)
    ball: tuple  # (x, y)
    reason: str | None = None  # envs.soccer.TERMINAL_REASONS or None


class PymunkWorlds:
    """``n_worlds`` in-process pymunk worlds (:class:`~fuzzy_irl_ros.envs.soccer.SoccerWorld`) for the engine's
    loops; a start is ((robot x, y, θ), (ball x, y)); the state is ``space.state`` (default the paper's).
    absorbed = ``ball_touched`` since the reset; ended = the world's ``terminal_reason``.

    A step and its frame (the state, the flags and ``Step.info``) are one compiled call
    (``SoccerWorld.step_discrete_observe``: the same functions as ``space.state``, ``ball_touched`` and
    ``terminal_reason``)."""

    def __init__(self, config: SoccerConfig, n_worlds: int = 1, space: StateSpace | None = None):
        self.space = StateSpace(config) if space is None else space
        self.n_worlds = int(n_worlds)
        self.worlds = [SoccerWorld(config) for _ in range(self.n_worlds)]
        self.ball0 = [None] * self.n_worlds
        self._params = [None] * self.n_worlds  # per world: SoccerWorld.observation_params of its episode
        self._goal = self.space.goal_aware
        self.steps = 0
        self._raw: RawSpace | None = None  # compiled_greedy_rollouts' space
        self._raw_starts: dict = {}  # start → (observation params, first Step) in a freshly built RawSpace

    def _frame(self, observation, started: bool) -> Step:
        """The Step of an observation (``envs.soccer.observe``); its touched flag and terminal code may be numbers.
        (The named tuples are made with ``tuple.__new__``: their generated ``__new__`` is a Python call, and this
        runs once per world step.)"""
        x, y, th, bx, by, a, d, b, moved, code = observation
        code = int(code)
        frame = _new_tuple(Frame, ((x, y, th), (bx, by), TERMINAL_REASONS[code - 1] if code else None))
        return _new_tuple(Step, ((a, d, b) if self._goal else (a, d), bool(moved) and not started, code != 0, frame))

    def reset(self, starts: Mapping[int, object]) -> dict[int, Step]:
        out = {}
        for i, (robot, ball) in starts.items():
            w = self.worlds[i]
            w.reset(robot, ball)
            self.ball0[i] = w.ball_position
            goal = self.space._numbers[1:3] if self._goal else None  # the state space's goal (space.state)
            self._params[i] = w.observation_params(self.ball0[i], goal)
            out[i] = self._frame(w.observe(self._params[i]), True)
        return out

    def step(self, actions: Mapping[int, int]) -> dict[int, Step]:
        out = {}
        worlds, params = self.worlds, self._params
        for i, a in actions.items():
            out[i] = self._frame(worlds[i].step_discrete_observe(a, params[i]), False)
        self.steps += len(actions)
        return out

    def compiled_greedy_rollouts(self, agent, starts: Sequence, caps: Sequence[int], play_on: int = 0,
                                 check=None) -> list[Rollout] | None:
        """``engine.episodes.greedy_rollouts`` of a :class:`GridQAgent` with each rollout in compiled code
        (``tasks.soccer_rollouts``) in a space built by chipmunk's C API (``envs.soccer.RawSpace``, the same
        calls as a reset of world 0), one start after another: the same rollouts. None where that cannot run
        (another kind of agent, a crisp agent whose cells are not this state space's, no compiled physics)."""
        if type(agent) is not GridQAgent or (not agent.fuzzy and agent.cell_of != self.space.cell):
            return None
        world = self.worlds[0]
        if world.compiled_pointers() is None:
            return None
        if self._raw is None:
            self._raw = RawSpace(world.config)
        goal = self.space._numbers[1:3] if self._goal else None
        kernel = self._rollout_kernel_args(world, max([0, *caps]) + int(play_on) + 1)
        out = []
        try:
            for j, (robot, ball) in enumerate(starts):
                if check is not None:
                    check()
                pointers = self._raw.build(robot, ball)
                params, first = self._raw_start(robot, ball, pointers, world, goal)
                roll = Rollout([first.state], ended=first.ended, infos=[first.info])
                if not first.ended and caps[j] > 0:
                    self._compiled_rollout(kernel, pointers, params, agent, roll, int(caps[j]), int(play_on))
                out.append(roll)
        finally:
            self._raw.free()
        return out

    def _raw_start(self, robot, ball, pointers, world, goal) -> tuple:
        """The observation params and the first Step of a start in a space just built for it (the same for every
        build of that start: the build is deterministic), read once per start."""
        key = (tuple(map(float, robot)), tuple(map(float, ball)))
        hit = self._raw_starts.get(key)
        if hit is None:
            params = world.observation_params(body_poses(*pointers[1:])[3:], goal)
            hit = self._raw_starts[key] = (params, self._frame(observe_bodies(*pointers[1:], params), True))
        return hit

    def _rollout_kernel_args(self, world, max_rows: int) -> tuple:
        """What every rollout of one ``compiled_greedy_rollouts`` call passes to the kernel: the world's physics
        (substeps, dt, traction limits, action twists), the state space's cell numbers, and row buffers."""
        from .soccer_rollouts import OBSERVATION_COLUMNS

        _, _, _, n_angle, n_distance, upper, bearing_bins = self.space._numbers
        substeps, dt = world.traction_args()
        return (substeps, dt, np.array(world.traction_limits(), dtype=np.float64), world.discrete_twists(),
                np.array((n_angle, n_distance, upper, bearing_bins), dtype=np.float64),
                np.empty((max_rows, OBSERVATION_COLUMNS)), np.empty(max_rows, dtype=np.int64))

    def _compiled_rollout(self, kernel: tuple, pointers, params, agent: GridQAgent, roll: Rollout, cap: int,
                          play_on: int) -> None:
        """Run one greedy rollout from its start to its end (``soccer_rollouts.greedy_control_steps``, with NumPy
        deciding near ties) and record its steps (:meth:`_record_rows`); ``kernel``: :meth:`_rollout_kernel_args`."""
        from .soccer_rollouts import NEEDS_ACTION, greedy_control_steps

        substeps, dt, limits, twists, cell_numbers, rows, acts = kernel
        goal = self._goal
        x = roll.states[-1]
        action, phase, steps, after = -1, 0, 0, 0
        while True:
            state = np.array((x[0], x[1], x[2] if goal else 0.0))
            before = steps
            n, status, phase, steps, after = greedy_control_steps(
                *pointers, substeps, dt, limits, twists, params, agent.q, agent.fuzzy, goal, agent._grid_floats,
                agent._grid_ints, cell_numbers, state, action, phase, steps, after, cap, play_on, rows, acts)
            if n >= rows.shape[0]:  # sized for cap + play_on steps: a full buffer would have cut the rollout
                raise AssertionError("compiled greedy rollout filled its row buffer")
            if n:
                x = self._record_rows(roll, rows[:n].tolist(), acts[:n].tolist(), steps - before)
            self.steps += n
            if status != NEEDS_ACTION:
                break
            action = int(np.argmax(agent.values(x)))
        if roll.steps != steps or len(roll.after) != after:
            raise AssertionError("compiled greedy rollout disagrees with its recording")

    def _record_rows(self, roll: Rollout, rows: list, actions: list, before_touch: int):
        """Record a run of the kernel's steps in ``roll`` as ``record_greedy_step`` would one by one (each row an
        ``envs.soccer.observe`` observation, its Step that of :meth:`_frame`): the first ``before_touch`` rows up
        to the touch (states and infos; the touch or an end of the episode there ends that phase, so only their
        last can be one), the rest played on after it (``after``). In bulk: one Python call per step was most of
        a rollout's time. Returns the state the rollout is in (``rows`` is not empty)."""
        new = _new_tuple
        goal = self._goal
        frames = [new(Frame, ((r[0], r[1], r[2]), (r[3], r[4]), TERMINAL_REASONS[int(r[9]) - 1] if r[9] else None))
                  for r in rows]
        states = [(r[5], r[6], r[7]) if goal else (r[5], r[6]) for r in rows]
        roll.actions += actions
        if before_touch:
            roll.states += states[:before_touch]
            roll.infos += frames[:before_touch]
            last = rows[before_touch - 1]
            if last[8]:  # the touch: absorbed, played on from here if at all
                roll.absorbed = True
                roll.after_state = states[before_touch - 1]
                roll.ended_after = bool(last[9])
            elif last[9]:
                roll.ended = True
        if len(rows) > before_touch:
            roll.after += frames[before_touch:]
            roll.after_state = states[-1]
            if rows[-1][9]:
                roll.ended_after = True
        return states[-1]


class ModelWorlds:
    """``n_worlds`` copies of the measured transition model (``envs.soccer_model``) for the engine's loops;
    a start is a pose pair as for :class:`PymunkWorlds` (only the learner state ``space.state`` matters).
    absorbed = the model's touch flag; the model has no other end. In the goal-aware state the bearing
    turns by −Δψ (``TransitionModel.bearing_turn``): the ball is at rest until the touch ends the episode."""

    def __init__(self, model: TransitionModel, n_worlds: int = 1, space: StateSpace | None = None):
        self.model = model
        self.space = space
        self.n_worlds = int(n_worlds)
        self.x = [None] * self.n_worlds
        self.prev = [REST] * self.n_worlds

    def reset(self, starts: Mapping[int, object]) -> dict[int, Step]:
        out = {}
        for i, (robot, ball) in starts.items():
            self.x[i] = relative_ball_from(robot, ball) if self.space is None else self.space.state(robot, ball)
            self.prev[i] = REST
            out[i] = Step(self.x[i])
        return out

    def step(self, actions: Mapping[int, int]) -> dict[int, Step]:
        out = {}
        for i, act in actions.items():
            x, prev = self.x[i], self.prev[i]
            a, d, touched = self.model.step(x[0], x[1], prev, int(act))
            if len(x) == 3:
                x = (a, d, float(turned_bearing(x[2], self.model.bearing_turn(x[0], x[1], prev, int(act)))))
            else:
                x = (a, d)
            self.x[i], self.prev[i] = x, int(act)
            out[i] = Step(x, absorbed=touched)
        return out


# ------------------------------------------------------------------ one IRL iteration's policy
def learn_policy(agent: GridQAgent, worlds, task: SoccerTask, omega: np.ndarray, rounds: int, max_steps: int,
                 check=None, iteration: int = 1, fuzzy_features: bool | None = None):
    """Algorithm 1 step 2 on this task: ``rounds`` ε-greedy Q-learning rounds under R = ω·φ from the
    task's training starts of IRL iteration ``iteration`` (:meth:`SoccerTask.training_starts`: without exploring
    starts, round r from demonstration start r mod k), each until the touch or ``max_steps``. φ is the feature
    map ``fuzzy_features`` (None: the agent's own, the paper's pairing)."""
    return train_rounds(agent, worlds, linear_reward_of(agent, omega, task, fuzzy_features),
                        task.training_starts(rounds, iteration), rounds, max_steps, agent.config.gamma,
                        task.settings.absorbing, check)


def evaluate_policy(agent: GridQAgent, worlds, task: SoccerTask, check=None,
                    fuzzy_features: bool | None = None) -> PolicyEvaluation:
    """Algorithm 1 step 3 on this task: greedy rollouts from every demonstration start (each to the touch or
    its match cap) → μ_i (under the feature map ``fuzzy_features``; None: the agent's own) and the match inputs."""
    rolls = greedy_rollouts(agent, worlds, task.starts, task.caps, check=check)
    return task.evaluation(rolls, agent.config.gamma, agent.fuzzy if fuzzy_features is None else fuzzy_features)


def play_out(agent: GridQAgent, worlds, task: SoccerTask, starts: Sequence, steps: int) -> list[Rollout]:
    """The task outcome of the greedy policy from ``starts``: up to ``steps`` steps to the first touch, then up
    to ``steps`` more or until the episode ends (``Rollout.ended_after`` with ``after[-1].reason``)."""
    return greedy_rollouts(agent, worlds, starts, [steps] * len(starts), play_on=steps)


def scored(rollout: Rollout) -> bool:
    """The rollout put the ball into the goal (during or after the touch)."""
    last = rollout.after[-1] if rollout.after else rollout.infos[-1]
    return last is not None and last.reason == "goal"


def evaluate_scoring(agent, worlds, task: SoccerTask) -> bool:
    """The scoring match of the greedy policy (:meth:`SoccerTask.scores`): played out (:func:`play_out`) from every
    demonstration start for up to the largest goal cap to the touch and as many more; a later goal cannot match."""
    return task.scores(play_out(agent, worlds, task, task.starts, max(task.score_caps)))


# ------------------------------------------------------------------ held-out evaluation
#: Start seed of held-out start 0: start k is drawn by ``SoccerWorld.sample_start`` from
#: ``np.random.default_rng(HELDOUT_SEED + k)`` — the seeding a demonstration from start seed s uses, but a million
#: seeds away from the demonstrations' start seeds (demo_seed, demo_seed + 1, …).
HELDOUT_SEED = 1_000_000


class HeldoutStarts(NamedTuple):
    """Held-out starts and the start seed each was drawn from."""

    seeds: list
    starts: list  # ((robot x, y, θ), (ball x, y)) per start


def heldout_starts(config: SoccerConfig, n: int, exclude: Sequence = (), seed: int = HELDOUT_SEED) -> HeldoutStarts:
    """``n`` random starts for held-out evaluation, deterministic for ``seed``: start seeds ``seed``, ``seed`` + 1, …
    (``SoccerWorld.sample_start`` with ``np.random.default_rng(start seed)``), skipping a start equal to one in
    ``exclude`` (the demonstration starts) or to one already drawn (:func:`same_start`), so that none is a
    demonstration start."""
    world = SoccerWorld(config)
    exclude = list(exclude)
    drawn = set()  # exact coordinates: two draws from different seeds agree exactly or not at all
    seeds, starts = [], []
    s = int(seed)
    while len(starts) < n:
        start = world.sample_start(np.random.default_rng(s))
        key = start[0] + start[1]
        if key not in drawn and not any(same_start(start, t) for t in exclude):
            drawn.add(key)
            seeds.append(s)
            starts.append(start)
        s += 1
    return HeldoutStarts(seeds, starts)


def same_start(a, b, tol: float = 1e-9) -> bool:
    """Two starts ((robot x, y, θ), (ball x, y)) are the same: every coordinate within ``tol`` (θ modulo 2π), so a
    start read back from a world or a recording (θ wrapped, rounded) still equals the one it was drawn as."""
    (ra, ba), (rb, bb) = a, b
    dtheta = (float(ra[2]) - float(rb[2]) + math.pi) % TWO_PI - math.pi
    return (abs(dtheta) <= tol and all(abs(float(u) - float(v)) <= tol for u, v in zip(ra[:2], rb[:2]))
            and all(abs(float(u) - float(v)) <= tol for u, v in zip(ba, bb)))


#: Start seed of exploring start 0 (:func:`exploring_starts_of`): two million seeds away from the demonstrations'
#: and a million from the held-out starts', so that the learner never trains on a start it is evaluated on.
EXPLORING_SEED = 2_000_000


def exploring_starts_of(config: SoccerConfig, n: int, exclude: Sequence = ()) -> list:
    """``n`` seeded random starts (start seeds EXPLORING_SEED, EXPLORING_SEED + 1, …, drawn like
    :func:`heldout_starts`, none equal to one in ``exclude``) from which Q-learning also starts its rounds."""
    if n <= 0:
        return []
    key = (repr(config), int(n), tuple(exclude))
    if key not in _EXPLORING:  # a task is rebuilt for every transfer and task message; 1000 draws cost ~1 s
        if len(_EXPLORING) > 16:
            _EXPLORING.clear()
        _EXPLORING[key] = heldout_starts(config, n, exclude, EXPLORING_SEED).starts
    return list(_EXPLORING[key])


_EXPLORING: dict = {}


def training_starts(demo_starts: Sequence, exploring: Sequence, rounds: int, iteration: int) -> list:
    """The start of each of the ``rounds`` Q-learning rounds of IRL iteration ``iteration`` (1, 2, …).

    Without exploring starts: round r from demonstration start r mod k (the paper's setting, every iteration
    alike). With them, rounds alternate: even rounds go through the demonstration starts in turn, odd rounds
    through the exploring starts, continuing where the previous iteration stopped, so that over the iterations
    every exploring start is used (exploring starts, Sutton & Barto §5.3: the learner sees states the
    demonstrations never reach; docs/method.md, "The goal-aware soccer task").
    """
    demo_starts = list(demo_starts)
    if not exploring:
        return demo_starts
    n_exploring = rounds // 2  # the odd rounds
    offset = (int(iteration) - 1) * n_exploring
    out = []
    for r in range(rounds):
        if r % 2 == 0:
            out.append(demo_starts[(r // 2) % len(demo_starts)])
        else:
            out.append(exploring[(offset + r // 2) % len(exploring)])
    return out


class Shares(NamedTuple):
    """Shares (0–1) of the starts from which a policy touched the ball and from which it scored."""

    touched: float
    scored: float


def outcome_shares(rollouts: Sequence[Rollout]) -> Shares:
    """:class:`Shares` of :func:`play_out` rollouts (one per start)."""
    n = len(rollouts)
    if not n:
        raise ValueError("no rollouts")
    return Shares(sum(bool(r.absorbed) for r in rollouts) / n, sum(scored(r) for r in rollouts) / n)
