"""The mountain car of §4.2 (eq. 13) on gymnasium's ``MountainCar-v0`` dynamics.

The dynamics are gymnasium's :class:`~gymnasium.envs.classic_control.mountain_car.MountainCarEnv`
(its ``step`` *is* eq. 13, plus the velocity clip, the position clip to [−1.2, 0.6] and the
inelastic left wall). Each call of ``MountainCarEnv.step`` makes the action-space assert, two
``np.clip`` on scalars and a float32 observation array, which at Table 3's millions of steps would
take hours (docs/performance.md, mountain car). So the learner's inner loop runs
:func:`gym_step`, a numba transcription of ``MountainCarEnv.step`` line by line, whose
constants (force, gravity, bounds, goal) are read from a gymnasium instance
(:meth:`MountainCarDynamics.from_gymnasium`) and which :func:`verify_against_gymnasium`
checks bit for bit against ``MountainCarEnv.step`` — on random states, both walls and every
action — every time a learner is built. ``dynamics="gymnasium"`` in the learner routes every
step through ``env.unwrapped.step`` itself instead (the reference path, same results).

Also here: the grid over position × velocity (crisp cells for one-hot features, triangular
memberships for fuzzy features, both computed by the engine's compiled
:func:`~fuzzy_irl_ros.engine.features.crisp_cell_of` / ``memberships_into``, as for
:class:`~fuzzy_irl_ros.engine.features.FuzzyGrid`), the scripted energy-pumping expert and
the demonstration start states (gymnasium's reset distribution, seeded).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv
from numba import njit

from ..engine.features import FuzzyGrid, crisp_cell_of, memberships_into

N_ACTIONS = 3  # 0 push left, 1 no push, 2 push right (gymnasium's encoding; eq. 13's a_t = action − 1)


# --------------------------------------------------------------------------- dynamics
@dataclass(frozen=True)
class MountainCarDynamics:
    """The constants of ``MountainCarEnv`` (all read from a gymnasium instance by default)."""

    force: float = 0.001
    gravity: float = 0.0025
    min_position: float = -1.2
    max_position: float = 0.6
    max_speed: float = 0.07
    goal_position: float = 0.5
    goal_velocity: float = 0.0

    @classmethod
    def from_gymnasium(cls, env: MountainCarEnv | None = None, goal_position: float | None = None) -> "MountainCarDynamics":
        """Constants of ``env`` (default a fresh ``MountainCarEnv()``); ``goal_position`` overrides its goal."""
        env = MountainCarEnv() if env is None else env.unwrapped
        return cls(
            force=float(env.force), gravity=float(env.gravity),
            min_position=float(env.min_position), max_position=float(env.max_position),
            max_speed=float(env.max_speed),
            goal_position=float(env.goal_position if goal_position is None else goal_position),
            goal_velocity=float(env.goal_velocity),
        )

    def as_tuple(self) -> tuple[float, ...]:
        """Argument order of :func:`gym_step`."""
        return (self.force, self.gravity, self.min_position, self.max_position, self.max_speed,
                self.goal_position, self.goal_velocity)

    def gymnasium_env(self) -> MountainCarEnv:
        """A gymnasium ``MountainCarEnv`` with these constants (the reference dynamics)."""
        env = MountainCarEnv(goal_velocity=self.goal_velocity)
        env.force, env.gravity = self.force, self.gravity
        env.min_position, env.max_position, env.max_speed = self.min_position, self.max_position, self.max_speed
        env.goal_position = self.goal_position
        return env


@njit(cache=True)
def gym_step(position, velocity, action, force, gravity, min_position, max_position, max_speed,
             goal_position, goal_velocity):
    """``MountainCarEnv.step`` transcribed statement by statement (float64 state).

    Note ``velocity += A + B`` in gymnasium adds (A + B), so the sum is formed first.
    Returns (position, velocity, terminated).
    """
    velocity = velocity + ((action - 1) * force + math.cos(3 * position) * (-gravity))
    velocity = min(max(velocity, -max_speed), max_speed)  # np.clip
    position = position + velocity
    position = min(max(position, min_position), max_position)  # np.clip
    if position == min_position and velocity < 0:
        velocity = 0.0
    terminated = position >= goal_position and velocity >= goal_velocity
    return position, velocity, terminated


def gymnasium_step(env: MountainCarEnv, position: float, velocity: float, action: int) -> tuple[float, float, bool]:
    """One step of gymnasium's own ``MountainCarEnv.step`` from (position, velocity)."""
    env = env.unwrapped
    env.state = np.array([position, velocity], dtype=np.float64)
    _, _, terminated, _, _ = env.step(int(action))
    p, v = env.state
    return float(p), float(v), bool(terminated)


def verify_against_gymnasium(dynamics: MountainCarDynamics, n: int = 64, seed: int = 12345) -> None:
    """Raise ``AssertionError`` unless :func:`gym_step` equals ``MountainCarEnv.step`` bit for bit.

    States: ``n`` uniform over the box plus both walls, the goal line and zero velocity; all actions.
    """
    env = dynamics.gymnasium_env()
    rng = np.random.default_rng(seed)
    d = dynamics
    states = list(zip(rng.uniform(d.min_position, d.max_position, n), rng.uniform(-d.max_speed, d.max_speed, n)))
    states += [(d.min_position, -d.max_speed), (d.min_position + 1e-4, -0.05), (d.max_position, d.max_speed),
               (d.goal_position - 1e-3, 0.01), (d.goal_position, -1e-3), (-0.5, 0.0), (d.max_position - 1e-3, 0.06)]
    args = d.as_tuple()
    for p, v in states:
        for a in range(N_ACTIONS):
            ours = gym_step(float(p), float(v), a, *args)
            ref = gymnasium_step(env, float(p), float(v), a)
            if ours != ref:
                raise AssertionError(f"compiled step differs from gymnasium at ({p!r}, {v!r}), action {a}: {ours} != {ref}")


# --------------------------------------------------------------------------- expert and start states
@njit(cache=True)
def expert_rollout(position, velocity, max_steps, force, gravity, min_position, max_position, max_speed,
                   goal_position, goal_velocity):
    """States s_0 … s_T of the scripted energy-pumping expert from (position, velocity): push in the direction of
    the velocity (right at v = 0); returns (states (T+1, 2), goal reached)."""
    states = np.empty((max_steps + 1, 2))
    states[0, 0], states[0, 1] = position, velocity
    done = False
    n = 1
    for _ in range(max_steps):
        a = 2 if velocity >= 0.0 else 0
        position, velocity, done = gym_step(position, velocity, a, force, gravity, min_position, max_position,
                                            max_speed, goal_position, goal_velocity)
        states[n, 0], states[n, 1] = position, velocity
        n += 1
        if done:
            break
    return states[:n], done


def start_states(n: int, seed: int = 0) -> np.ndarray:
    """``n`` start states from gymnasium's reset distribution: position U(−0.6, −0.4), velocity 0.

    ``MountainCarEnv.reset(seed=seed)`` then ``n − 1`` further ``reset()`` calls; (n, 2) float64.
    """
    env = MountainCarEnv()
    out = np.empty((n, 2))
    for i in range(n):
        env.reset(seed=seed if i == 0 else None)
        out[i] = np.asarray(env.state, dtype=np.float64)
    return out


# --------------------------------------------------------------------------- grid features
@dataclass(frozen=True)
class MountainCarGrid:
    """Position × velocity grid: crisp cells (one-hot features) or triangular memberships (fuzzy).

    Cells are numbered as in :class:`FuzzyGrid` (C order, velocity fastest). ``width`` is the
    triangle half-width in cells (1.0 = Fig. 4: 2 × 2 active cells).
    """

    position_cells: int = 12
    velocity_cells: int = 12
    low: tuple[float, float] = (-1.2, -0.07)
    high: tuple[float, float] = (0.6, 0.07)
    width: float = 1.0

    @property
    def n_features(self) -> int:
        return self.position_cells * self.velocity_cells

    @functools.lru_cache(maxsize=None)  # noqa: B019 -- frozen and hashable; built once per grid, not per rollout
    def fuzzy_grid(self) -> FuzzyGrid:
        """The engine's grid of these cells (one per grid: do not modify it)."""
        return FuzzyGrid(lows=self.low, highs=self.high, counts=(self.position_cells, self.velocity_cells),
                         width=self.width)

    def kernel_args(self, fuzzy: bool) -> tuple:
        """Arguments of :func:`state_features` after the state."""
        return (self.low[0], self.high[0], self.position_cells, self.low[1], self.high[1], self.velocity_cells,
                bool(fuzzy), float(self.width))

    def slots(self, fuzzy: bool) -> int:
        """Entries per state in the padded (cells, weights) arrays."""
        return (2 * int(math.ceil(self.width))) ** 2 if fuzzy else 1

    def crisp_cells(self, states: np.ndarray) -> np.ndarray:
        """Crisp cell index of every state (N, 2) — the one-hot counterpart."""
        return self.fuzzy_grid().crisp_cells(states)


def feature_scratch(slots: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Output and scratch arrays for :func:`state_features`: (cells, weights, 1-D cells, 1-D weights)."""
    m = max(1, int(round(math.sqrt(slots))))
    return np.zeros(slots, dtype=np.int64), np.zeros(slots), np.zeros((2, m), dtype=np.int64), np.zeros((2, m))


@njit(cache=True, inline='always')
def state_features(p, v, p_low, p_high, p_n, v_low, v_high, v_n, fuzzy, width, out_cells, out_weights,
                   scratch_cells, scratch_weights):
    """φ(s) of a state as (cells, weights) slots: one crisp cell with weight 1, or fuzzy memberships.

    Both come from the engine (:func:`~fuzzy_irl_ros.engine.features.crisp_cell_of`,
    :func:`~fuzzy_irl_ros.engine.features.memberships_into`), so they equal :class:`FuzzyGrid`'s
    (cells clipped at the grid edge are merged). Returns the number of active slots n; the slots
    from n on are padding (cell 0, weight 0). ``scratch_*`` are (2, 2·ceil(width)) work arrays (see
    :func:`feature_scratch`), so nothing is allocated per call.
    """
    x = (p, v)
    lows = (p_low, v_low)
    highs = (p_high, v_high)
    counts = (p_n, v_n)
    wrap = (False, False)
    if not fuzzy:
        out_cells[0] = crisp_cell_of(x, lows, highs, counts, wrap)
        out_weights[0] = 1.0
        n = 1
    else:
        n = memberships_into(x, lows, highs, counts, wrap, width, out_cells, out_weights, scratch_cells,
                             scratch_weights)
    for k in range(n, out_cells.shape[0]):
        out_cells[k] = 0
        out_weights[k] = 0.0
    return n
