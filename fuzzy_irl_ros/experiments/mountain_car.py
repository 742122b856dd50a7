"""The mountain car experiment of §4.2 / Table 3: task, Q-learner, matcher and one seeded run.

Every decision is documented in docs/method.md ("Mountain car"); in short:

* dynamics: gymnasium's ``MountainCarEnv`` (eq. 13), goal = gymnasium's (position ≥ 0.5 and
  velocity ≥ 0) unless ``goal_position`` is given; every episode is capped at ``max_steps``.
* features: a position × velocity grid; one-hot crisp cells for projection / ensemble /
  dissimilarity, triangular memberships (§3.3) for ``fuzzy`` (``features="onehot"`` / ``"fuzzy"``
  forces one map for every method, see engine.methods.uses_fuzzy_features).
* Q-learner: tabular over the crisp cells or membership-weighted over the memberships; by default
  (``q_learner="auto"``) the one that goes with the feature map, ``"crisp"`` / ``"fuzzy"`` forces one
  (engine.methods.uses_fuzzy_q_learner). The reward R(x') = ω·φ(x') always uses the feature map.
* demonstrations: the energy-pumping expert from ``n_starts`` start states drawn from
  gymnasium's reset distribution with ``start_seed`` (the same for every IRL seed).
* Q-learning (Algorithm 1 step 2): ε-greedy, round r starts at start state r mod n_starts,
  reward R(s') = ω·φ(s') on entering s', no successor value at the goal; with the absorbing goal
  (``Reading.absorbing_goal``, reading ``extended``) the goal repeats forever: target R(s')/(1−γ).
* μ_i: the mean over the start states of Σ_t γ^t φ(s_t) along the greedy rollout, plus, with the
  absorbing goal and a rollout that reached it, γ^{T+1}/(1−γ)·φ(s_T) (engine.expectations.absorbing_tail).
* matched: the greedy policy reaches the goal from every start state, and from each its
  number of steps is within ``step_tolerance`` of the expert's (``match="steps"``), or its
  crisp-cell sequence with repeats collapsed equals the expert's (``match="cells"``).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from ..engine.episodes import absorbing_target
from ..engine.expectations import absorbing_tail
from ..engine.features import linear_reward_active
from ..engine.kernels import QSchedule, flag_kernels
from ..engine.loop import IrlLoop, PolicyEvaluation
from ..engine.methods import get_method, uses_fuzzy_features, uses_fuzzy_q_learner
from ..engine.qlearning import (
    QLearningConfig,
    epsilon_greedy,
    fuzzy_action_values,
    fuzzy_action_values_into,
    fuzzy_q_update,
    fuzzy_q_update_active,
    max_value,
    seed_kernels,
)
from ..engine.readings import Reading
from ..envs.mountain_car import (
    MountainCarDynamics,
    MountainCarGrid,
    expert_rollout,
    feature_scratch,
    gym_step,
    gymnasium_step,
    start_states,
    state_features,
    verify_against_gymnasium,
)
from .fresh_probe import FreshLearnerProbe, fresh_seed
from .results import RunResult, run_until_done

MATCH_MODES = ("steps", "cells")
DYNAMICS = ("compiled", "gymnasium")


@dataclass(frozen=True)
class MountainCarSetup:
    """Everything that defines the task (not the IRL method): see the module docstring."""

    position_cells: int = 12
    velocity_cells: int = 12
    fuzzy_width: float = 1.0
    n_starts: int = 2
    start_seed: int = 0
    goal_position: float | None = None  # None: gymnasium's 0.5
    match: str = "steps"
    step_tolerance: int = 5

    def __post_init__(self):
        if self.match not in MATCH_MODES:
            raise ValueError(f"match must be one of {MATCH_MODES}, got {self.match!r}")
        if self.position_cells < 1 or self.velocity_cells < 1 or self.n_starts < 1 or self.step_tolerance < 0:
            raise ValueError("position_cells, velocity_cells, n_starts must be >= 1 and step_tolerance >= 0")
        if self.fuzzy_width <= 0:
            raise ValueError("fuzzy_width must be > 0")

    def to_dict(self) -> dict:
        return asdict(self)


def collapse_repeats(cells) -> tuple[int, ...]:
    """A cell sequence with consecutive repeats removed (the route through the grid, not the dwell times)."""
    out: list[int] = []
    for c in cells:
        c = int(c)
        if not out or out[-1] != c:
            out.append(c)
    return tuple(out)


class MountainCarTask:
    """Dynamics, grid, start states and the expert's demonstrations for one feature map (``fuzzy``: memberships,
    else one-hot cells); with ``absorbing`` the goal repeats forever in μ (docs/method.md, "The maze's absorbing
    goal", which applies here too)."""

    def __init__(self, setup: MountainCarSetup, fuzzy: bool, max_steps: int, gamma: float, absorbing: bool = False):
        self.setup = setup
        self.fuzzy = bool(fuzzy)
        self.absorbing = bool(absorbing)
        self.max_steps = int(max_steps)
        self.gamma = float(gamma)
        self.dynamics = MountainCarDynamics.from_gymnasium(goal_position=setup.goal_position)
        self.grid = MountainCarGrid(setup.position_cells, setup.velocity_cells, width=setup.fuzzy_width)
        self.starts = start_states(setup.n_starts, setup.start_seed)
        self.expert_states = []
        for p, v in self.starts:
            states, done = expert_rollout(float(p), float(v), self.max_steps, *self.dynamics.as_tuple())
            if not done:
                raise ValueError(f"the expert does not reach the goal from ({p:.4f}, {v}) within {self.max_steps} "
                                 "steps; raise max_steps")
            self.expert_states.append(states)
        self.expert_steps = [len(s) - 1 for s in self.expert_states]
        self.expert_cells = [self.grid.crisp_cells(s) for s in self.expert_states]
        self.mu_expert = np.mean([self.mu_of(s) for s in self.expert_states], axis=0)

    @property
    def n_features(self) -> int:
        return self.grid.n_features

    def mu_of(self, states: np.ndarray, reached_goal: bool = True) -> np.ndarray:
        """Σ_t γ^t φ(s_t) along one trajectory (eq. 3 for one rollout); with the absorbing goal and a trajectory
        that ends in it (``reached_goal``) plus the tail γ^{T+1}/(1−γ)·φ(s_T) (engine.expectations.absorbing_tail)."""
        states = np.ascontiguousarray(states)
        mu = _discounted_features(states, self.gamma, self.n_features, self.grid.kernel_args(self.fuzzy),
                                  self.grid.slots(self.fuzzy))
        if self.absorbing and reached_goal:
            mu = mu + absorbing_tail(self.phi(states[-1]), states.shape[0] - 1, self.gamma)
        return mu

    def phi(self, state) -> np.ndarray:
        """φ(x) of one state (position, velocity) under the task's feature map."""
        return _discounted_features(np.array([state], dtype=np.float64).reshape(1, 2), 1.0, self.n_features,
                                    self.grid.kernel_args(self.fuzzy), self.grid.slots(self.fuzzy))

    def reward_map(self, omega: np.ndarray, n: int = 120) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """R(s) = ω·φ(s) on an n × n lattice of (position, velocity): (positions, velocities, R[v, p])."""
        ps = np.linspace(self.grid.low[0], self.grid.high[0], n)
        vs = np.linspace(self.grid.low[1], self.grid.high[1], n)
        r = _reward_lattice(np.asarray(omega, dtype=np.float64), ps, vs, self.grid.kernel_args(self.fuzzy),
                            self.grid.slots(self.fuzzy))
        return ps, vs, r

    def matcher(self):
        """The "matches the expert" test for PolicyEvaluations of this task (module docstring)."""
        setup = self.setup
        expert_steps = list(self.expert_steps)
        expert_routes = [collapse_repeats(c) for c in self.expert_cells]

        def matched(ev: PolicyEvaluation) -> bool:
            if not ev.goal_reached:
                return False
            if setup.match == "steps":
                return all(abs(a - e) <= setup.step_tolerance for a, e in zip(ev.info["steps"], expert_steps))
            return all(collapse_repeats(c) == e for c, e in zip(ev.info["cells"], expert_routes))

        return matched


# --------------------------------------------------------------------------- kernels
# The per-step arithmetic (memberships, action values, ε-greedy, the membership-weighted update,
# R = ω·φ) is the engine's: compiled, allocation-free functions called from these kernels with
# preallocated buffers (no small-array allocation per step).
@njit(cache=True, inline="always")
def _features(p, v, grid, cells, weights, scratch_cells, scratch_weights):
    return _features_as(p, v, grid, grid[6], cells, weights, scratch_cells, scratch_weights)


@njit(cache=True, inline="always")
def _features_as(p, v, grid, fuzzy, cells, weights, scratch_cells, scratch_weights):
    """φ of (p, v) on ``grid`` (``kernel_args``) as crisp cells or memberships by ``fuzzy`` (which a kernel
    compiled for one feature map passes as a constant instead of the grid's flag)."""
    p_low, p_high, p_n, v_low, v_high, v_n, _, width = grid
    return state_features(p, v, p_low, p_high, p_n, v_low, v_high, v_n, fuzzy, width, cells, weights,
                          scratch_cells, scratch_weights)


@njit(cache=True)
def _discounted_features(states, gamma, n_features, grid, slots):
    cells, weights = np.empty(slots, dtype=np.int64), np.empty(slots)
    m = max(1, int(round(np.sqrt(slots))))
    sc, sw = np.zeros((2, m), dtype=np.int64), np.zeros((2, m))
    mu = np.zeros(n_features)
    discount = 1.0
    for t in range(states.shape[0]):
        n = _features(states[t, 0], states[t, 1], grid, cells, weights, sc, sw)
        for k in range(n):
            mu[cells[k]] += discount * weights[k]
        discount *= gamma
    return mu


@njit(cache=True)
def _reward_lattice(omega, ps, vs, grid, slots):
    cells, weights = np.empty(slots, dtype=np.int64), np.empty(slots)
    m = max(1, int(round(np.sqrt(slots))))
    sc, sw = np.zeros((2, m), dtype=np.int64), np.zeros((2, m))
    out = np.zeros((vs.shape[0], ps.shape[0]))
    for i in range(vs.shape[0]):
        for j in range(ps.shape[0]):
            n = _features(ps[j], vs[i], grid, cells, weights, sc, sw)
            out[i, j] = linear_reward_active(omega, cells, weights, n)
    return out


@njit(cache=True, inline="always")
def _slots(width, fuzzy):
    """Entries per state of φ's (cells, weights): one crisp cell, or (2·ceil(width))² memberships
    (``MountainCarGrid.slots``)."""
    if fuzzy:
        m = 2 * int(np.ceil(width))
        return m * m
    return 1


@njit(cache=True, inline="always")
def mc_rounds(q, omega, starts, dyn, grid, schedule, fuzzy_q, fuzzy_features):
    """ε-greedy Q-learning on gymnasium's mountain car dynamics over the grid (Algorithm 1, step 2), in the shape of
    ``engine.kernels`` (compiled per pair of flags by :data:`MC_KERNELS`).

    Q(x, ·) = Σ_c m_c(x) Q[c, ·] over the Q-learner's cells (``fuzzy_q``: the memberships; else one crisp cell of
    weight 1, i.e. tabular Q-learning); target R(x') + γ max_b Q(x', b), R(x') = Σ_c φ_c(x') ω_c under the feature
    map ``fuzzy_features`` (the Q-learner's own cells in the paper's pairing), no successor value at the goal, and
    with ``schedule.absorbing`` the goal's target R(x')/(1−γ); the membership-weighted update
    Q[c, a] += α m_c(x) (target − Q(x, a)) (engine ``fuzzy_q_update_active``). Round r starts at starts[r mod n].
    ``dyn``: ``MountainCarDynamics.as_tuple()``; ``grid``: ``MountainCarGrid.kernel_args`` (its fuzzy flag unused:
    the flags decide). ``q`` is updated in place; returns the number of steps.
    """
    force, gravity, min_p, max_p, max_v, goal_p, goal_v = dyn
    width = grid[7]
    alpha, gamma, epsilon = schedule.alpha, schedule.gamma, schedule.epsilon
    own_reward = fuzzy_features != fuzzy_q  # the feature map differs from the Q-learner's cells
    slots, reward_slots = _slots(width, fuzzy_q), _slots(width, fuzzy_features)
    cells, weights = np.empty(slots, dtype=np.int64), np.empty(slots)
    cells2, weights2 = np.empty(slots, dtype=np.int64), np.empty(slots)
    cells_r, weights_r = np.empty(reward_slots, dtype=np.int64), np.empty(reward_slots)
    m = max(1, int(round(np.sqrt(max(slots, reward_slots)))))
    sc, sw = np.zeros((2, m), dtype=np.int64), np.zeros((2, m))
    values = np.empty(q.shape[1])
    steps = 0
    for r in range(schedule.rounds):
        p = starts[r % starts.shape[0], 0]
        v = starts[r % starts.shape[0], 1]
        n = _features_as(p, v, grid, fuzzy_q, cells, weights, sc, sw)
        for _t in range(schedule.max_steps):
            fuzzy_action_values_into(q, cells, weights, n, values)
            a = epsilon_greedy(values, epsilon)
            p, v, done = gym_step(p, v, a, force, gravity, min_p, max_p, max_v, goal_p, goal_v)
            n2 = _features_as(p, v, grid, fuzzy_q, cells2, weights2, sc, sw)
            if own_reward:
                n_r = _features_as(p, v, grid, fuzzy_features, cells_r, weights_r, sc, sw)
                target = linear_reward_active(omega, cells_r, weights_r, n_r)
            else:
                target = linear_reward_active(omega, cells2, weights2, n2)
            if done and schedule.absorbing:
                target = target / (1.0 - gamma)  # engine.episodes.absorbing_target, inlined for numba
            if not done:
                fuzzy_action_values_into(q, cells2, weights2, n2, values)
                target += gamma * max_value(values)
            fuzzy_q_update_active(q, cells, weights, n, a, target, alpha)
            steps += 1
            cells, cells2 = cells2, cells
            weights, weights2 = weights2, weights
            n = n2
            if done:
                break
    return steps


#: (fuzzy Q-learner, fuzzy features) → the compiled :func:`mc_rounds`
MC_KERNELS = flag_kernels(mc_rounds)


def mc_q_learning(q, omega, starts, dyn, grid, schedule: QSchedule, fuzzy_q: bool, fuzzy_features: bool) -> int:
    """:func:`mc_rounds` on ``q`` in place by the kernel of the pair of flags; returns the number of steps."""
    return MC_KERNELS[bool(fuzzy_q), bool(fuzzy_features)](q, omega, starts, dyn, grid, schedule)


@njit(cache=True)
def mc_greedy_rollout(q, p, v, max_steps, dyn, grid, slots):
    """States s_0 … s_T of the greedy policy (first maximum on ties); returns (states, goal reached)."""
    force, gravity, min_p, max_p, max_v, goal_p, goal_v = dyn
    cells, weights = np.empty(slots, dtype=np.int64), np.empty(slots)
    m = max(1, int(round(np.sqrt(slots))))
    sc, sw = np.zeros((2, m), dtype=np.int64), np.zeros((2, m))
    values = np.empty(q.shape[1])
    states = np.empty((max_steps + 1, 2))
    states[0, 0], states[0, 1] = p, v
    n = 1
    done = False
    for _ in range(max_steps):
        k = _features(p, v, grid, cells, weights, sc, sw)
        fuzzy_action_values_into(q, cells, weights, k, values)
        p, v, done = gym_step(p, v, np.argmax(values), force, gravity, min_p, max_p, max_v, goal_p, goal_v)
        states[n, 0], states[n, 1] = p, v
        n += 1
        if done:
            break
    return states[:n], done


def python_q_learning(q, omega, starts, env, grid, schedule: QSchedule, fuzzy_q: bool, fuzzy_features: bool) -> int:
    """:func:`mc_q_learning` step for step, but every transition is gymnasium's ``env.unwrapped.step``, and the
    per-step Q arithmetic is engine.qlearning's ``fuzzy_action_values`` / ``epsilon_greedy`` / ``fuzzy_q_update``.
    Same numba RNG stream, so with the same seed it yields the same Q as the kernel.
    """
    width = grid[7]
    slots, reward_slots = _slots(width, fuzzy_q), _slots(width, fuzzy_features)
    cells, weights, _, _ = feature_scratch(slots)
    cells2, weights2, _, _ = feature_scratch(slots)
    cells_r, weights_r, sc, sw = feature_scratch(max(slots, reward_slots))  # scratch for either feature map
    own_reward = bool(fuzzy_features) != bool(fuzzy_q)
    steps = 0
    for r in range(schedule.rounds):
        p, v = float(starts[r % len(starts), 0]), float(starts[r % len(starts), 1])
        n = _features_as(p, v, grid, fuzzy_q, cells, weights, sc, sw)
        for _t in range(schedule.max_steps):
            a = int(epsilon_greedy(fuzzy_action_values(q, cells[:n], weights[:n]), schedule.epsilon))
            p, v, done = gymnasium_step(env, p, v, a)
            n2 = _features_as(p, v, grid, fuzzy_q, cells2, weights2, sc, sw)
            if own_reward:
                n_r = _features_as(p, v, grid, fuzzy_features, cells_r, weights_r, sc, sw)
                target = linear_reward_active(omega, cells_r, weights_r, n_r)
            else:
                target = linear_reward_active(omega, cells2, weights2, n2)
            if done:
                target = absorbing_target(target, schedule.gamma, schedule.absorbing)
            else:
                target += schedule.gamma * float(np.max(fuzzy_action_values(q, cells2[:n2], weights2[:n2])))
            fuzzy_q_update(q, cells[:n], weights[:n], a, target, schedule.alpha)
            steps += 1
            cells, cells2, weights, weights2, n = cells2, cells, weights2, weights, n2
            if done:
                break
    return steps


def python_greedy_rollout(q, p, v, max_steps, env, grid, slots):
    cells, weights, sc, sw = feature_scratch(slots)
    states = [(p, v)]
    done = False
    for _ in range(max_steps):
        n = _features(p, v, grid, cells, weights, sc, sw)
        p, v, done = gymnasium_step(env, p, v, int(np.argmax(fuzzy_action_values(q, cells[:n], weights[:n]))))
        states.append((p, v))
        if done:
            break
    return np.array(states), done


# --------------------------------------------------------------------------- learner
class MountainCarQLearner:
    """ε-greedy Q-learning over the mountain car grid; μ_i from greedy rollouts from every start state.

    ``dynamics="compiled"`` runs :func:`mc_q_learning` (gymnasium's step transcribed, checked bit for
    bit against ``MountainCarEnv.step`` here); ``"gymnasium"`` calls ``env.unwrapped.step`` per step.
    ``fuzzy_q``: the membership-weighted Q-learner (True) or tabular Q over the crisp cells (False); None = the
    task's feature map (the paper's pairing). The reward and μ always use the task's feature map.
    """

    def __init__(self, task: MountainCarTask, config: QLearningConfig, seed: int, dynamics: str = "compiled",
                 fuzzy_q: bool | None = None):
        if dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {dynamics!r}")
        self.task = task
        self.config = config
        self.dynamics = dynamics
        self.rng = np.random.default_rng(seed)
        self.n_features = task.n_features
        self.q = np.zeros((task.n_features, 3))
        self.total_steps = 0
        self.q_seconds = 0.0
        self.fuzzy_q = task.fuzzy if fuzzy_q is None else bool(fuzzy_q)
        self._grid = task.grid.kernel_args(self.fuzzy_q)  # the Q-learner's cells (and the greedy rollouts')
        self._slots = task.grid.slots(self.fuzzy_q)
        self._dyn = task.dynamics.as_tuple()
        if dynamics == "compiled":
            _verify_once(task.dynamics)
            self._env = None
        else:
            self._env = task.dynamics.gymnasium_env()

    def learn(self, omega: np.ndarray) -> PolicyEvaluation:
        c, task = self.config, self.task
        if not c.warm_start:
            self.q[:] = 0.0
        omega = np.ascontiguousarray(omega, dtype=np.float64)
        seed_kernels(int(self.rng.integers(2**31 - 1)))
        started = time.perf_counter()
        schedule = QSchedule.of(c, task.absorbing)
        if self._env is None:
            self.total_steps += mc_q_learning(self.q, omega, task.starts, self._dyn, self._grid, schedule,
                                              self.fuzzy_q, task.fuzzy)
        else:
            self.total_steps += python_q_learning(self.q, omega, task.starts, self._env, self._grid, schedule,
                                                  self.fuzzy_q, task.fuzzy)
        self.q_seconds += time.perf_counter() - started
        return self.evaluate()

    def rollouts(self) -> list[tuple[np.ndarray, bool]]:
        out = []
        for p, v in self.task.starts:
            if self._env is None:
                out.append(mc_greedy_rollout(self.q, float(p), float(v), self.task.max_steps, self._dyn, self._grid,
                                             self._slots))
            else:
                out.append(python_greedy_rollout(self.q, float(p), float(v), self.task.max_steps, self._env,
                                                 self._grid, self._slots))
        return out

    def evaluate(self) -> PolicyEvaluation:
        task = self.task
        rolls = self.rollouts()
        states = [s for s, _ in rolls]
        cells = [task.grid.crisp_cells(s) for s in states]
        steps = [len(s) - 1 for s in states]
        return PolicyEvaluation(
            mu=np.mean([task.mu_of(s, done) for s, done in rolls], axis=0),
            trajectory=np.concatenate(cells).tolist(),
            goal_reached=all(done for _, done in rolls),
            steps=int(sum(steps)),
            info={"steps": steps, "cells": [c.tolist() for c in cells], "states": states},
        )


_VERIFIED: set = set()  # the dynamics (as_tuple) this process has checked against gymnasium


def _verify_once(dynamics) -> None:
    """``verify_against_gymnasium`` of ``dynamics``, once per process (the check is deterministic)."""
    key = dynamics.as_tuple()
    if key not in _VERIFIED:
        verify_against_gymnasium(dynamics, n=16)
        _VERIFIED.add(key)


# --------------------------------------------------------------------------- one run
def run_mountain_car(
    method: str,
    seed: int,
    reading: Reading,
    q_config: QLearningConfig,
    setup: MountainCarSetup = MountainCarSetup(),
    max_iterations: int = 300,
    epsilon: float = 1e-3,
    keep_detail: bool = False,
    dynamics: str = "compiled",
    task: MountainCarTask | None = None,
    features: str = "auto",
    q_learner: str = "auto",
    probe_fresh: bool = False,
) -> RunResult:
    """One IRL run of ``method`` on the mountain car, deterministic for ``seed``.

    ``features`` (engine.methods.FEATURE_MAPS) picks crisp cells or fuzzy memberships for R = ω·φ and μ
    (``auto`` = fuzzy for the ``fuzzy`` method only); ``q_learner`` (engine.methods.Q_LEARNERS) the tabular or the
    membership-weighted Q-learner (``auto`` = the one that goes with the feature map). ``reading.absorbing_goal``
    makes the goal absorbing in μ_E, μ_i and the Q target.

    With ``keep_detail`` the result also carries ``agent_states`` (the greedy trajectories of the
    last iteration, one (T+1, 2) array per start state) as an extra attribute. With ``probe_fresh`` every
    iteration's ω is also learned by a learner from zero (experiments.fresh_probe); the result's ``probe``
    attribute summarises it, and the run itself is unchanged.
    """
    if get_method(method).needs_model:
        raise ValueError(f"{method} needs a known tabular model; not available for the mountain car")
    started = time.perf_counter()
    q_config = QLearningConfig(**{**q_config.to_dict(), "warm_start": reading.warm_start})
    fuzzy = uses_fuzzy_features(method, features)
    fuzzy_q = uses_fuzzy_q_learner(method, q_learner, features)
    if task is None or task.fuzzy != fuzzy or task.absorbing != reading.absorbing_goal:
        task = MountainCarTask(setup, fuzzy, q_config.max_steps, q_config.gamma, reading.absorbing_goal)
    learner = MountainCarQLearner(task, q_config, seed=seed, dynamics=dynamics, fuzzy_q=fuzzy_q)
    loop = IrlLoop(method, task.mu_expert, task.matcher(), rule_options=reading.rule_options(method),
                   max_iterations=max_iterations, epsilon=epsilon, seed=seed)
    probe = None
    if probe_fresh:
        from_zero = QLearningConfig(**{**q_config.to_dict(), "warm_start": False})
        probe = FreshLearnerProbe(
            learner, lambda i: MountainCarQLearner(task, from_zero, seed=fresh_seed(seed, i), dynamics=dynamics,
                                                   fuzzy_q=fuzzy_q),
            task.matcher(), task.mu_expert)
    evaluation = run_until_done(loop, probe or learner)
    result = RunResult.from_loop(method, seed, loop, evaluation, started, keep_detail)
    if probe is not None:
        result.probe = probe.record.summary()
    if keep_detail:
        result.agent_states = evaluation.info["states"]
    result.q_steps = learner.total_steps
    result.q_seconds = learner.q_seconds
    return result


#: The mountain car's Q-learning defaults (docs/method.md, "Mountain car"): Table 1's ε, with
#: α = 0.1 (crisp cells alias many continuous states, so 0.7 makes tabular Q too noisy to ever
#: reach the goal), γ = 0.99 (episodes last ~120 steps), 100 rounds of ≤ 200 steps.
MOUNTAIN_CAR_Q = QLearningConfig(alpha=0.1, gamma=0.99, epsilon=0.05, rounds=100, max_steps=200)
