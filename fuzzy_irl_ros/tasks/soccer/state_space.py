"""The learner's state space: what the state x is, how it is cut into cells, and its fuzzy grid.

The one home of the learner's discretisation. The world observes numbers (the ball's angle α and distance d from
the robot, the field goal's bearing β from the robot–ball line: ``envs.soccer.geometry.ball_geometry``); a state
space says which of them make the state, and cuts the state into the cells of φ and of the tabular Q-learner.
Each kind of state space is an entry of :data:`STATE_SPACES`:

* ``paper`` (§4.3, Fig. 8): x = (α, d) on the paper's 18 × 10 grid, cell = angle bin × n_distance + distance bin
  (angle-major; distance bins equal over [0, distance_upper], the last also catching everything beyond);
* ``goal`` (goal-aware): x = (α, d, β); cell = paper cell × bearing_bins + bearing bin (the C order of the grid's
  dimensions, bearing fastest), bearing bin 0 centred on β = 0 (robot, ball and field goal lined up). What the
  expert does — go round the ball to the approach point behind it, then push — is a function of this state (the
  approach point is fixed by the ball's position and the goal's direction seen from the robot), not of the
  paper's.

:class:`StateSpace` is the Python side (states, cells, the grid, the model step, the grid on the wire);
:meth:`StateSpace.kernel_grid` hands compiled code one typed argument, :class:`StateGrid`, which the compiled
functions below read (:func:`observed_state`, :func:`learner_cell`, :func:`model_state_step`). A compiled kernel
holds a state as three numbers, (α, d, β), β = 0 where the space has no bearing; its memberships are those of the
first as many of them as the grid has dimensions (``features.learner_features``).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from ...engine.features import FuzzyGrid
from ...envs.soccer.config import SoccerConfig
from ...envs.soccer.geometry import TWO_PI, ball_geometry, mod_two_pi, wrap_angle
from ...envs.soccer.model import TransitionModel, model_step, polar_cell
from ...envs.soccer.observation import OBSERVATION_FIELDS


@dataclass(frozen=True)
class StateSpaceKind:
    """A kind of learner state (``SoccerSettings.state``) and the defaults that go with it."""

    name: str
    help: str  # one line, for the CLI's and the coordinator's help
    dimension_names: tuple  # the grid's dimensions, row-major (the last fastest), as ω and μ are laid out on topics
    exploring_starts: int  # exploring starts when not given (SoccerSettings.exploring_starts)
    rounds: int  # Q-learning rounds per IRL iteration when not given (the experiments)

    @property
    def goal_aware(self) -> bool:
        """The state holds the field goal's bearing β."""
        return "bearing" in self.dimension_names


#: the learner's state spaces by name. Exploring starts: none for the paper's task (Tables 4–5 as published); the
#: goal-aware task needs them, and has 12× the cells with half its rounds from exploring starts, so more rounds
#: (docs/method.md, "The goal-aware soccer task").
STATE_SPACES = {k.name: k for k in (
    StateSpaceKind("paper", "the ball's angle and distance from the robot, the paper's 18 × 10 grid (Fig. 8)",
                   ("angle", "distance"), exploring_starts=0, rounds=100),
    StateSpaceKind("goal", "goal-aware: also the field goal's bearing from the robot-ball line, bearing_bins more "
                   "cells per paper cell (docs/method.md)", ("angle", "distance", "bearing"), exploring_starts=1000,
                   rounds=300),
)}


class StateGrid(NamedTuple):
    """A state space's grid as compiled code takes it (:meth:`StateSpace.kernel_grid`): the fuzzy grid (one number
    per dimension in lows, highs, counts and wrap, and the width, as ``memberships_into`` takes them) and the crisp
    cells' numbers (:func:`learner_cell`). ``bearing_bins`` is 0 where the state has no bearing. Numbers and tuples
    only, so that a kernel can read it in its loops at no cost."""

    lows: tuple
    highs: tuple
    counts: tuple
    wrap: tuple
    width: float
    n_angle: int
    n_distance: int
    distance_upper: float
    bearing_bins: int


# ------------------------------------------------------------------ compiled cells and steps
@njit(cache=True, inline='always')
def bearing_bin(bearing, n_bins):
    """Bin of a bearing (any real) among ``n_bins`` equal bins, bin 0 centred on 0, wrapping: the crisp counterpart
    of the bearing dimension of the goal-aware grid."""
    x = mod_two_pi(bearing + math.pi / n_bins)
    i = int(x * n_bins / TWO_PI)
    return i if i < n_bins else n_bins - 1


@njit(cache=True, inline='always')
def turned_bearing(bearing, turn):
    """β after the robot→ball direction turned by ``turn`` with the ball at rest: β − turn, wrapped to [0, 2π)."""
    b = mod_two_pi(bearing - turn)
    return 0.0 if b >= TWO_PI else b


@njit(cache=True, inline='always')
def cell_of(a, d, b, n_angle, n_distance, distance_upper, bearing_bins):
    """Crisp cell of a learner state (α, d[, β]) on numbers: the (angle, distance) cell — the angle wrapped first,
    the distance clipped to the bins — times ``bearing_bins``, plus :func:`bearing_bin` of β if ``bearing_bins``
    > 0. :meth:`StateSpace.cell` calls it; compiled code calls :func:`learner_cell`."""
    if not 0.0 <= a < TWO_PI:
        a = wrap_angle(a)
    cell = polar_cell(a, d, n_angle, n_distance, distance_upper)
    if bearing_bins > 0:
        cell = cell * bearing_bins + bearing_bin(b, bearing_bins)
    return cell


@njit(cache=True, inline='always')
def learner_cell(a, d, b, grid):
    """:func:`cell_of` of the state (α, d, β) on a :class:`StateGrid`."""
    return cell_of(a, d, b, grid.n_angle, grid.n_distance, grid.distance_upper, grid.bearing_bins)


@njit(cache=True, inline='always')
def observed_state(a, d, b, grid):
    """The state, as compiled code holds it, of the world's observed (α, d, β) (``envs.soccer.observation``): the
    three numbers as they are (where the state has no bearing, β is never read)."""
    return a, d, b


@njit(cache=True, inline='always')
def model_state_step(a, d, b, prev, action, delta, touch, bearing, fine, grid):
    """One step of the measured transition model from the learner state (α, d, β), the robot moving as after
    action ``prev``: (α', d', β', touched). α and d move by the model's sample of their fine cell
    (``envs.soccer.model.model_step``); β, with the ball at rest, turns by −Δψ of the same sample
    (:func:`turned_bearing`), and stays 0 where the state has no bearing. ``delta`` … ``fine``: the fields of
    ``TransitionModel.tables()``."""
    f = polar_cell(a, d, fine.n_angle, fine.n_distance, fine.distance_max)  # the fine cell model_step reads too
    a2, d2, touched = model_step(a, d, prev, action, delta, touch, fine)
    # one expression, not an assignment in a branch: numba then lowers it to a select, measurably faster here
    b2 = turned_bearing(b, bearing[f, prev, action]) if grid.bearing_bins > 0 else 0.0
    return a2, d2, b2, touched


# ------------------------------------------------------------------ the state space
def _picker(columns: list):
    """A function of a sequence that gives the tuple of its entries at ``columns`` (a C call)."""
    # one index would give a number, not a tuple: a one-dimensional state is a slice
    return operator.itemgetter(*columns) if len(columns) > 1 else operator.itemgetter(slice(columns[0], columns[0] + 1))


def soccer_grid(config: SoccerConfig, width: float = 1.0, bearing_bins: int = 0) -> FuzzyGrid:
    """The paper's 18 × 10 grid over (angle, distance), angle-major like the cells, angle wrapping; with
    ``bearing_bins`` > 0 a third, wrapping dimension over the bearing whose bin 0 is centred on 0
    (:func:`bearing_bin`): the goal-aware grid."""
    if bearing_bins <= 0:
        return FuzzyGrid(lows=(0.0, 0.0), highs=(TWO_PI, config.distance_upper),
                         counts=(config.n_angle_bins, config.n_distance_bins), wrap=(True, False), width=width)
    half = math.pi / bearing_bins
    return FuzzyGrid(lows=(0.0, 0.0, -half), highs=(TWO_PI, config.distance_upper, TWO_PI - half),
                     counts=(config.n_angle_bins, config.n_distance_bins, bearing_bins),
                     wrap=(True, False, True), width=width)


@dataclass(frozen=True)
class StateSpace:
    """The learner's state of a soccer task (``SoccerSettings.state``, one of :data:`STATE_SPACES`), its cells and
    its grid. The angle and distance bins come from the world's config (``n_angle_bins``, ``n_distance_bins``,
    ``distance_upper``), the bearing bins from the settings."""

    config: SoccerConfig
    name: str = "paper"
    bearing_bins: int = 12

    def __post_init__(self):
        if self.name not in STATE_SPACES:
            raise ValueError(f"unknown soccer state {self.name!r}; choose from {', '.join(STATE_SPACES)}")
        # what the per-step methods read, worked out once (plain attributes: the fastest to read in Python)
        kind, c = STATE_SPACES[self.name], self.config
        gx, gy = c.goal_center
        columns = [OBSERVATION_FIELDS.index(d) for d in kind.dimension_names]
        alpha = OBSERVATION_FIELDS.index("angle")  # ball_geometry's (α, d, β) are the observation's from here
        fixed = {
            "_goal_aware": kind.goal_aware,
            "_cell_args": (int(c.n_angle_bins), int(c.n_distance_bins), float(c.distance_upper),
                           int(self.bearing_bins) if kind.goal_aware else 0),
            "_field_goal": (float(gx), float(gy)),
            "of_observation": _picker(columns),
            "_of_geometry": _picker([i - alpha for i in columns]),
        }
        for name, value in fixed.items():
            object.__setattr__(self, name, value)

    @classmethod
    def of_settings(cls, config: SoccerConfig, settings) -> "StateSpace":
        return cls(config, settings.state, settings.bearing_bins)

    @property
    def kind(self) -> StateSpaceKind:
        return STATE_SPACES[self.name]

    @property
    def goal_aware(self) -> bool:
        """The state holds the field goal's bearing β (the goal-aware state)."""
        return self._goal_aware

    @property
    def dimension_names(self) -> tuple:
        """The state's dimensions, each an observed number (``envs.soccer.observation.OBSERVATION_FIELDS``); the
        state of an observation (its tuple, or a row of them) is ``of_observation(observation)``, its numbers
        named by these, picked in one C call (it runs once per world step)."""
        return self.kind.dimension_names

    @property
    def n_dims(self) -> int:
        return len(self.dimension_names)

    @property
    def shape(self) -> tuple:
        c = self.config
        base = (c.n_angle_bins, c.n_distance_bins)
        return base + (self.bearing_bins,) if self.goal_aware else base

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape))

    @property
    def angle_bins(self) -> int:
        """The ball-angle bins (the first dimension)."""
        return int(self.config.n_angle_bins)

    @property
    def cells_per_angle(self) -> int:
        """Cells per ball-angle bin (the numbering is angle-major)."""
        return self.n_cells // self.config.n_angle_bins

    def angle_distance_bins(self, cells) -> tuple[np.ndarray, np.ndarray]:
        """(angle bins, distance bins) of cells: the (angle, distance) cell of the paper's grid each lies in."""
        per = self.cells_per_angle // self.config.n_distance_bins  # cells per (angle, distance) cell
        return np.divmod(np.asarray(cells, dtype=np.int64) // per, self.config.n_distance_bins)

    def angle_distance_slice(self, values) -> np.ndarray:
        """Values per cell as an (n_angle_bins, n_distance_bins) map: the slice at bin 0 of every further
        dimension (the goal-aware state: robot, ball and field goal lined up)."""
        return np.asarray(values).reshape(self.shape)[(slice(None), slice(None)) + (0,) * (self.n_dims - 2)]

    @property
    def field_goal(self) -> tuple:
        """The centre of the field goal the bearing is measured to."""
        return self._field_goal

    def grid(self, width: float = 1.0) -> FuzzyGrid:
        """The fuzzy grid of φ and of the membership-weighted Q-learner (triangle half-width ``width`` cells)."""
        return soccer_grid(self.config, width, self.bearing_bins if self.goal_aware else 0)

    def kernel_grid(self, width: float = 1.0, grid: FuzzyGrid | None = None) -> StateGrid:
        """The grid (:meth:`grid` of ``width``, or ``grid`` itself: a task's) and the cells as compiled code takes
        them."""
        lows, highs, counts, wrap, width = (self.grid(width) if grid is None else grid).kernel_args()
        return StateGrid(tuple(float(v) for v in lows), tuple(float(v) for v in highs), tuple(int(v) for v in counts),
                         tuple(bool(v) for v in wrap), float(width), *self._cell_args)

    # ---------------------------------------------------------------- states
    def state(self, robot_pose, ball_xy) -> tuple:
        """x of a robot pose (x, y, θ) and a ball position (x, y): the state of what the world would observe there
        (``envs.soccer.geometry.ball_geometry``: α, d, β)."""
        gx, gy = self._field_goal
        return self._of_geometry(ball_geometry(float(robot_pose[0]), float(robot_pose[1]), float(robot_pose[2]),
                                               float(ball_xy[0]), float(ball_xy[1]), gx, gy))

    def padded(self, states) -> np.ndarray:
        """States as compiled code holds them: an (N, 3) array of (α, d, β), β = 0 where the space has none."""
        xs = np.zeros((len(states), 3))
        if len(states):
            xs[:, :self.n_dims] = np.asarray(states, dtype=np.float64)
        return xs

    def kernel_state(self, x) -> np.ndarray:
        """One state as compiled code holds it: (α, d, β), β = 0 where the space has none."""
        return np.array((*x, 0.0, 0.0)[:3], dtype=np.float64)

    def cell(self, x) -> int:
        """The crisp cell of a state (the module docstring's numbering; :func:`cell_of`)."""
        n_angle, n_distance, upper, bearing_bins = self._cell_args
        return int(cell_of(float(x[0]), float(x[1]), float(x[2]) if self._goal_aware else 0.0, n_angle, n_distance,
                           upper, bearing_bins))

    def model_step(self, model: TransitionModel, x, prev: int, action: int) -> tuple:
        """(x', touched): one step of the measured model from x (:func:`model_state_step`, in Python)."""
        a, d, touched = model.step(x[0], x[1], prev, action)
        if self.goal_aware:
            return (a, d, float(turned_bearing(x[2], model.bearing_turn(x[0], x[1], prev, action)))), touched
        return (a, d), touched

    # ---------------------------------------------------------------- the grid on the wire
    def grid_upper(self) -> list:
        """The upper edge of each grid dimension (``IrlTask.grid_upper``)."""
        return [TWO_PI, float(self.config.distance_upper)] + ([TWO_PI] if self.goal_aware else [])

    @classmethod
    def from_grid(cls, dimension_names, shape, upper, field_goal, default_bearing_bins: int) -> "StateSpace":
        """The state space of a grid described by its dimension names, shape and upper edges (an ``IrlTask``), on a
        field whose goal's centre is ``field_goal``; ValueError naming what does not fit. The config holds only the
        numbers the state needs (the bins, the distance edge, the goal's position)."""
        names = tuple(dimension_names)
        kind = next((k for k in STATE_SPACES.values() if k.dimension_names == names), None)
        if kind is None or len(shape) != len(names) or len(upper) != len(names):
            raise ValueError(f"grid {list(names)} {list(shape)} is not one of "
                             f"{', '.join(str(list(k.dimension_names)) for k in STATE_SPACES.values())} with a size "
                             "and an upper edge per dimension")
        n_angle, n_distance = (int(v) for v in shape[:2])
        bearing_bins = int(shape[2]) if kind.goal_aware else int(default_bearing_bins)
        if bearing_bins < 1:
            raise ValueError(f"grid shape {list(shape)}: no bearing bins")
        if n_angle < 1 or n_distance < 1 or not (math.isfinite(upper[1]) and upper[1] > 0):
            raise ValueError(f"grid shape {list(shape)} / upper {list(upper)} out of range")
        gx, gy = float(field_goal[0]), float(field_goal[1])
        if not (math.isfinite(gx) and gx > 0 and gy == 0.0):
            raise ValueError(f"goal ({field_goal[0]!r}, {field_goal[1]!r}) is not on the +x end line (x > 0, y = 0)")
        config = SoccerConfig(n_angle_bins=n_angle, n_distance_bins=n_distance, distance_max=float(upper[1]),
                              field_length=2.0 * gx)
        return cls(config, kind.name, bearing_bins)
