"""The robot-soccer experiment of §4.3–4.4 / Tables 4–5: task, learners and one seeded run.

See :func:`soccer_method_doc` (and docs/method.md, "Soccer") for every choice made here.
In short: the learner state is the ball's (angle, distance) relative to the robot on the
paper's 18 × 10 grid; an episode runs from a demonstration start until the robot first
touches the ball; μ_E comes from the expert's demonstrations up to that touch; the learner
Q-learns on a measured transition model (``--learner model``, default) or directly in
pymunk (``--learner pymunk``); μ_i and the match test always come from greedy rollouts
in the real pymunk world from the demonstration starts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..engine.features import FuzzyGrid, linear_reward_active, membership_buffers, memberships_into
from ..engine.loop import IrlLoop, PolicyEvaluation, uses_fuzzy_features
from ..engine.qlearning import (
    QLearningConfig,
    epsilon_greedy,
    fuzzy_action_values_into,
    fuzzy_q_update_active,
    max_value,
    seed_kernels,
)
from ..engine.readings import Reading
from ..envs.soccer import TWO_PI, SoccerConfig, SoccerWorld, relative_ball_from, state_cell
from ..envs.soccer_expert import Demonstration, generate_demonstrations
from ..envs.soccer_model import REST, TOUCH_EPS, TransitionModel, _model_step, load_or_build_model, polar_cell
from .results import RunResult, run_until_done

N_ACTIONS = 4


@dataclass(frozen=True)
class SoccerSettings:
    """Everything that defines the soccer IRL task besides the method and the seed."""

    n_demos: int = 3  # expert demonstrations (= evaluation starts)
    demo_seed: int = 0  # demonstration i uses start seed demo_seed + i (successful episodes only)
    tolerance: float = 0.25  # match: touch within ceil((1 + tol) × the expert's steps to touch
    front_bins: int = 1  # match: the touch happens with the ball within ± front_bins angle bins of ahead
    fuzzy_width: float = 1.0  # triangle half-width in cells (1 = paper Fig 4: 2 cells per dimension)
    learner: str = "model"  # "model" (measured transition model) or "pymunk" (the literal setting)
    angle_sub: int = 2  # model resolution: fine sub-cells per learner cell
    distance_sub: int = 2
    absorbing: bool = True  # the touch state is absorbing: it repeats forever in μ and in the Q target


def soccer_grid(config: SoccerConfig, width: float = 1.0) -> FuzzyGrid:
    """The paper's 18 × 10 grid over (angle, distance), angle-major like ``state_cell``, angle wrapping."""
    return FuzzyGrid(lows=(0.0, 0.0), highs=(TWO_PI, config.distance_upper),
                     counts=(config.n_angle_bins, config.n_distance_bins), wrap=(True, False), width=width)


def touch_index_of(balls) -> int | None:
    """Index of the first ball position (of a sequence, (T + 1, 2)) more than TOUCH_EPS from the first one
    — the state in which the robot has first touched the ball; None if the ball never moved."""
    balls = np.asarray(balls, dtype=np.float64).reshape(-1, 2)
    moved = np.flatnonzero(np.hypot(*(balls - balls[0]).T) > TOUCH_EPS)
    return int(moved[0]) if moved.size else None


def touch_index(demo: Demonstration) -> int | None:
    """Index of the first recorded state after which the ball has moved (the first touch)."""
    return touch_index_of(demo.ball)


def match_caps(expert_touch_steps, tolerance: float) -> list[int]:
    """Greedy rollout length per start, ceil((1 + tol) × T_E): a later touch cannot match."""
    return [int(math.ceil((1.0 + tolerance) * t)) for t in expert_touch_steps]


def soccer_phi(state, grid: FuzzyGrid, config: SoccerConfig, fuzzy: bool) -> np.ndarray:
    """φ(x) of a learner state (angle, distance): fuzzy memberships over ``grid`` or the one-hot ``state_cell``."""
    if fuzzy:
        return grid.phi(state)
    out = np.zeros(grid.n_features)
    out[state_cell(state[0], state[1], config)] = 1.0
    return out


def absorbing_mu(phi, trajectories, touched, gamma: float, absorbing: bool = True) -> np.ndarray:
    """Mean over trajectories of Σ_t γ^t φ(x_t) (eq. 3); with ``absorbing``, a trajectory that ends
    in a touch at step T adds Σ_{t>T} γ^t φ(x_T) = γ^{T+1}/(1−γ) φ(x_T). ``phi``: state → feature vector."""
    total = None
    for states, hit in zip(trajectories, touched):
        for t, x in enumerate(states):
            f = gamma**t * phi(x)
            total = f if total is None else total + f
        if hit and absorbing:
            total = total + gamma ** len(states) / (1.0 - gamma) * phi(states[-1])
    return total / len(trajectories)


def front_angle_bins(n_angle: int, front_bins: int) -> set:
    """Angle bins within ± front_bins of straight ahead (bin 0 and its wrapped neighbours); all if negative."""
    return {i % n_angle for i in range(-front_bins, front_bins + 1)} if front_bins >= 0 else set(range(n_angle))


def frontal_touch_match(touched, touch_steps, touch_cells, caps, n_angle: int, n_distance: int,
                        front_bins: int) -> bool:
    """The soccer match test: from every start the greedy rollout touched the ball within its cap, with the
    touch state's cell (``state_cell`` numbering) within ± front_bins angle bins of straight ahead."""
    front = front_angle_bins(n_angle, front_bins)
    for hit, steps, cell, cap in zip(touched, touch_steps, touch_cells, caps):
        if not hit or steps > cap or (cell // n_distance) not in front:
            return False
    return True


@dataclass
class SoccerTask:
    config: SoccerConfig
    settings: SoccerSettings
    demos: list  # the Demonstration objects
    starts: list  # (robot_pose, ball_xy) per demonstration
    expert_states: list  # (T_E + 1, 2) continuous states up to and including the first touch
    expert_cells: list  # crisp cell sequences of the same
    expert_touch_steps: list  # T_E per start
    grid: FuzzyGrid

    @property
    def caps(self) -> list[int]:
        """Greedy rollout length per start: a later touch cannot match, so it is not simulated."""
        return match_caps(self.expert_touch_steps, self.settings.tolerance)


def make_task(config: SoccerConfig, settings: SoccerSettings) -> SoccerTask:
    demos = [d for d in generate_demonstrations(config, settings.n_demos, seed=settings.demo_seed,
                                                only_successful=True) if touch_index(d) is not None]
    if len(demos) < settings.n_demos:
        raise RuntimeError(f"only {len(demos)} successful expert demonstrations from seed {settings.demo_seed}")
    states, cells, steps, starts = [], [], [], []
    for d in demos:
        t = touch_index(d)
        states.append(np.asarray(d.states[: t + 1], dtype=np.float64))
        cells.append([int(c) for c in d.cells[: t + 1]])
        steps.append(t)
        starts.append((tuple(float(v) for v in d.robot_pose[0]), tuple(float(v) for v in d.ball[0])))
    return SoccerTask(config, settings, demos, starts, states, cells, steps, soccer_grid(config, settings.fuzzy_width))


# ------------------------------------------------------------------ Q-learning on the model (numba)
@njit(cache=True)
def learner_features(a, d, fuzzy, lows, highs, counts, wrap, width, cells, weights, scratch_cells, scratch_weights):
    """Active cells of the learner state (a, d) into the buffers; returns their number (allocation-free).

    Crisp: the one cell of ``state_cell`` (:func:`~fuzzy_irl_ros.envs.soccer_model.polar_cell`).
    Fuzzy: the engine's triangular memberships over the grid given by ``lows`` … ``width``
    (``soccer_grid(...).kernel_args()``), i.e. exactly :meth:`FuzzyGrid.memberships`.
    Buffers: ``soccer_grid(...).buffers()``.
    """
    if not fuzzy:
        cells[0] = polar_cell(a, d, counts[0], counts[1], highs[1])
        weights[0] = 1.0
        return 1
    return memberships_into((a, d), lows, highs, counts, wrap, width, cells, weights, scratch_cells, scratch_weights)


@njit(cache=True)
def q_learning_model(q, omega, starts, delta, touch, fine_a, fine_d, lows, highs, counts, wrap, width, fuzzy,
                     rounds, max_steps, alpha, gamma, epsilon, absorbing):
    """ε-greedy (membership-weighted if fuzzy) Q-learning on the measured model.

    ``lows`` … ``width`` are the learner grid (``soccer_grid(...).kernel_args()``). Round r starts at
    ``starts[r % len(starts)]`` with the robot at rest; the reward on entering x' is ω·φ(x');
    touching the ball ends the round (no successor value). Returns the number of steps taken.
    """
    dmax = highs[1]
    c0, w0, sc, sw = membership_buffers(counts.shape[0], width)
    c1, w1, _, _ = membership_buffers(counts.shape[0], width)
    v = np.zeros(q.shape[1])
    steps = 0
    for r in range(rounds):
        a = starts[r % starts.shape[0], 0]
        d = starts[r % starts.shape[0], 1]
        prev = REST
        n0 = learner_features(a, d, fuzzy, lows, highs, counts, wrap, width, c0, w0, sc, sw)
        for _t in range(max_steps):
            fuzzy_action_values_into(q, c0, w0, n0, v)
            act = epsilon_greedy(v, epsilon)
            a2, d2, done = _model_step(a, d, prev, act, delta, touch, fine_a, fine_d, dmax)
            n1 = learner_features(a2, d2, fuzzy, lows, highs, counts, wrap, width, c1, w1, sc, sw)
            reward = linear_reward_active(omega, c1, w1, n1)
            target = reward
            if done and absorbing:
                target = reward / (1.0 - gamma)  # R(x') + γ R(x') + … in the absorbing touch state
            if not done:
                fuzzy_action_values_into(q, c1, w1, n1, v)
                target += gamma * max_value(v)
            fuzzy_q_update_active(q, c0, w0, n0, act, target, alpha)
            steps += 1
            if done:
                break
            a, d, prev = a2, d2, act
            for i in range(n1):  # x ← x' (copied: swapping array variables costs reference-count updates)
                c0[i] = c1[i]
                w0[i] = w1[i]
            n0 = n1
    return steps


# ------------------------------------------------------------------ pymunk rollouts
def _touched(world: SoccerWorld, ball0) -> bool:
    b = world.ball_position
    return math.hypot(b[0] - ball0[0], b[1] - ball0[1]) > TOUCH_EPS


def greedy_action(q: np.ndarray, grid: FuzzyGrid, fuzzy: bool, config: SoccerConfig, a: float, d: float) -> int:
    """Greedy action (first maximum on ties) at a continuous state."""
    if fuzzy:
        cells, weights = grid.memberships((a, d))
        return int(np.argmax(weights @ q[cells]))
    return int(np.argmax(q[state_cell(a, d, config)]))


@dataclass
class Rollout:
    states: list  # continuous (angle, distance), s_0 … s_T
    cells: list
    poses: list  # robot (x, y, θ)
    balls: list
    touched: bool
    goal: bool = False
    actions: list = field(default_factory=list)


def greedy_rollout(world: SoccerWorld, q, grid, fuzzy, start, cap: int, after_touch: int = 0) -> Rollout:
    """Greedy policy in the real pymunk world from ``start`` until the first touch or ``cap`` steps;
    with ``after_touch`` > 0 it keeps going that many more steps (or to a goal) for the task outcome."""
    c = world.config
    world.reset(*start)
    ball0 = world.ball_position
    pose = world.robot_pose
    a, d = relative_ball_from(pose, ball0)
    out = Rollout([(a, d)], [state_cell(a, d, c)], [pose], [ball0], False)
    extra = 0
    for _ in range(cap + after_touch):
        act = greedy_action(q, grid, fuzzy, c, a, d)
        world.step_discrete(act)
        pose, ball = world.robot_pose, world.ball_position
        a, d = relative_ball_from(pose, ball)
        out.actions.append(act)
        out.poses.append(pose)
        out.balls.append(ball)
        if not out.touched:
            out.states.append((a, d))
            out.cells.append(state_cell(a, d, c))
            if _touched(world, ball0):
                out.touched = True
                if not after_touch:
                    break
            elif len(out.states) > cap:
                if not after_touch:
                    break
        else:
            extra += 1
        if world.goal_scored:
            out.goal = True
            break
        if after_touch and (extra >= after_touch or world.ball_lodged or world.ball_out):
            break
    return out


class PymunkQWorld:
    """:class:`EpisodicWorld`-like adapter for Q-learning directly in pymunk (``--learner pymunk``)."""

    def __init__(self, task: SoccerTask):
        self.task = task
        self.world = SoccerWorld(task.config)
        self.ball0 = None

    def start(self, index: int):
        self.world.reset(*self.task.starts[index % len(self.task.starts)])
        self.ball0 = self.world.ball_position
        return self.world.relative_ball()

    def step(self, action: int):
        self.world.step_discrete(int(action))
        return self.world.relative_ball(), _touched(self.world, self.ball0)


# ------------------------------------------------------------------ learner
class SoccerLearner:
    """Q-learning on the (angle, distance) state; μ_i from greedy pymunk rollouts (eq. 3).

    Crisp (one-hot) Q for projection/ensemble/dissimilarity, membership-weighted Q for fuzzy;
    ``features`` ("onehot" / "fuzzy", engine.loop.FEATURE_MAPS) forces one for any method.
    The rollouts are deterministic given the greedy policy, so they are cached on the
    greedy action table (the policy often does not change between IRL iterations).
    """

    def __init__(self, task: SoccerTask, method: str, q_config: QLearningConfig, seed: int,
                 model: TransitionModel | None = None, features: str = "auto"):
        self.task = task
        self.fuzzy = uses_fuzzy_features(method, features)
        self.config = q_config
        self.rng = np.random.default_rng(seed)
        self.grid = task.grid
        self.n_features = self.grid.n_features
        self.q = np.zeros((self.n_features, N_ACTIONS))
        self.model = model
        self.world = SoccerWorld(task.config)
        self.starts_rel = np.array([relative_ball_from(p, b) for p, b in task.starts], dtype=np.float64)
        self._cache: dict = {}
        self.timing = {"q_learning": 0.0, "rollouts": 0.0}
        self.total_steps = 0
        self.rollout_steps = 0
        self.last_rollouts: list[Rollout] = []
        if task.settings.learner == "pymunk":
            from ..engine.fuzzy_q import GridQAgent

            self._agent = GridQAgent(self.grid, N_ACTIONS, q_config, self.fuzzy, seed)
            self._agent.q = self.q
            self._pworld = PymunkQWorld(task)
        elif model is None:
            raise ValueError("the model learner needs a TransitionModel")

    def phi(self, state) -> np.ndarray:
        return soccer_phi(state, self.grid, self.task.config, self.fuzzy)

    def mu(self, trajectories, touched=None) -> np.ndarray:
        """Mean over starts of Σ_t γ^t φ(x_t) (eq. 3); with ``absorbing``, a trajectory that ends
        in a touch at step T adds Σ_{t>T} γ^t φ(x_T) = γ^{T+1}/(1−γ) φ(x_T)."""
        touched = [True] * len(trajectories) if touched is None else touched
        return absorbing_mu(self.phi, trajectories, touched, self.config.gamma, self.task.settings.absorbing)

    def _learn_q(self, omega: np.ndarray) -> None:
        c = self.config
        if self.task.settings.learner == "pymunk":
            from ..engine.fuzzy_q import run_rounds

            grid, fuzzy, cfg = self.grid, self.fuzzy, self.task.config

            def reward(x):
                if fuzzy:
                    cells, w = grid.memberships(x)
                    return float(w @ omega[cells])
                return float(omega[state_cell(x[0], x[1], cfg)])

            self.total_steps += run_rounds(self._agent, self._pworld, reward, c.rounds, c.max_steps,
                                           n_starts=len(self.task.starts))
            return
        m = self.model
        seed_kernels(int(self.rng.integers(2**31 - 1)))
        self.total_steps += q_learning_model(
            self.q, np.ascontiguousarray(omega, dtype=np.float64), self.starts_rel, m.delta, m.touch,
            m.n_angle, m.n_distance, *self.grid.kernel_args(), self.fuzzy, c.rounds, c.max_steps, c.alpha,
            c.gamma, c.epsilon, bool(self.task.settings.absorbing))

    def policy_key(self) -> bytes:
        if not self.fuzzy:
            return np.argmax(self.q, axis=1).astype(np.int8).tobytes()
        return self.q.tobytes()  # fuzzy: greedy depends on Q values between cell centres

    def rollouts(self) -> list[Rollout]:
        key = self.policy_key()
        hit = self._cache.get(key)
        if hit is None:
            hit = [greedy_rollout(self.world, self.q, self.grid, self.fuzzy, s, cap)
                   for s, cap in zip(self.task.starts, self.task.caps)]
            self.rollout_steps += sum(len(r.states) - 1 for r in hit)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def learn(self, omega: np.ndarray) -> PolicyEvaluation:
        if not self.config.warm_start:
            self.q[:] = 0.0
        t0 = time.perf_counter()
        self._learn_q(np.asarray(omega, dtype=np.float64))
        t1 = time.perf_counter()
        rolls = self.rollouts()
        self.timing["q_learning"] += t1 - t0
        self.timing["rollouts"] += time.perf_counter() - t1
        self.last_rollouts = rolls
        return evaluation_from(self.task, rolls, self.mu([r.states for r in rolls], [r.touched for r in rolls]))


def evaluation_from(task: SoccerTask, rolls: list[Rollout], mu: np.ndarray) -> PolicyEvaluation:
    steps = [len(r.states) - 1 for r in rolls]
    agree = [_prefix_agreement(r.cells, e) for r, e in zip(rolls, task.expert_cells)]
    return PolicyEvaluation(
        mu=mu,
        trajectory=[c for r in rolls for c in r.cells],
        goal_reached=all(r.touched for r in rolls),
        steps=int(sum(steps)),
        info={"touched": [r.touched for r in rolls], "touch_steps": steps,
              "touch_cells": [r.cells[-1] for r in rolls], "cell_agreement": agree,
              "cell_paths": [list(r.cells) for r in rolls]},
    )


def _prefix_agreement(a, b) -> float:
    """Share of the expert's cell sequence reproduced step by step from the start."""
    n = 0
    for x, y in zip(a, b):
        if x != y:
            break
        n += 1
    return n / len(b)


def soccer_matcher(task: SoccerTask):
    """"Matches the expert": from every demonstration start the greedy policy touches the ball
    with its front (the ball within ± front_bins angle cells of straight ahead) within
    ceil((1 + tol) × the expert's steps to its first touch)."""
    n_a, nd, front = task.config.n_angle_bins, task.config.n_distance_bins, task.settings.front_bins

    def matched(ev: PolicyEvaluation) -> bool:
        info = ev.info
        return frontal_touch_match(info["touched"], info["touch_steps"], info["touch_cells"], task.caps, n_a, nd, front)

    return matched


# ------------------------------------------------------------------ one run
_TASKS: dict = {}
_MODELS: dict = {}


def cached_task(config: SoccerConfig, settings: SoccerSettings) -> SoccerTask:
    key = (repr(config), settings)
    if key not in _TASKS:
        _TASKS[key] = make_task(config, settings)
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
    mu_expert = learner.mu(task.expert_states)
    loop = IrlLoop(method, mu_expert, soccer_matcher(task), rule_options=reading.rule_options(method),
                   max_iterations=max_iterations, epsilon=epsilon, seed=seed)
    ev = run_until_done(loop, learner)
    touched = goals = 0
    if outcome:
        for s in task.starts:
            r = greedy_rollout(learner.world, learner.q, learner.grid, learner.fuzzy, s,
                               cap=config.max_steps, after_touch=config.max_steps)
            touched += r.touched
            goals += r.goal
    return SoccerRunResult.from_loop(
        method, seed, loop, ev, started, keep_detail, agent_path=ev.info["cell_paths"][0],  # start 0
        touched=touched, goals=goals, cell_agreement=float(np.mean(ev.info["cell_agreement"])),
        q_learning_s=learner.timing["q_learning"], rollout_s=learner.timing["rollouts"], rounds=q_config.rounds,
        q=learner.q.tolist() if keep_detail else None,
    )
