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
* ``kick`` (the whole kick, to the goal): x = (α, d, β, g), g the ball's distance D to the field goal's centre on a
  dimension of its own, ``goal_bins`` bins of D over [0, goal_distance_upper) (the last catching everything
  beyond) after a bin 0 that holds one state only: the ball in the goal (:func:`observed_state`). That state is
  the episode's absorbing end, and all its numbers are fixed (:meth:`StateSpace.goal_state`), so that the goal is
  one cell of φ whatever the robot's position when the ball went in; D never goes below the first D bin's centre,
  so that no other state has a membership in bin 0. cell = goal-aware cell × (goal_bins + 1) + g's bin.

:class:`StateSpace` is the Python side (states, cells, the grid, the model step, the grid on the wire);
:meth:`StateSpace.kernel_grid` hands compiled code one typed argument, :class:`StateGrid`, which the compiled
functions below read (:func:`observed_state`, :func:`learner_cell`, :func:`model_state_step`). A compiled kernel
holds a state as four numbers, (α, d, β, g), zeros for the dimensions the space does not have; its memberships are
those of the first as many of them as the grid has dimensions (``features.learner_features``).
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
from ...envs.soccer.geometry import TWO_PI, ball_geometry, goal_distance, mod_two_pi, wrap_angle
from ...envs.soccer.model import TransitionModel, model_step, polar_cell
from ...envs.soccer.observation import OBSERVATION_FIELDS, TERMINAL_COLUMN
from ...envs.soccer.rules import GOAL_CODE, ball_in_goal_at


@dataclass(frozen=True)
class StateSpaceKind:
    """A kind of learner state (``SoccerSettings.state``) and the defaults that go with it."""

    name: str
    help: str  # one line, for the CLI's and the coordinator's help
    dimension_names: tuple  # the grid's dimensions, row-major (the last fastest), as ω and μ are laid out on topics
    exploring_starts: int  # exploring starts when not given (SoccerSettings.exploring_starts)
    rounds: int  # Q-learning rounds per IRL iteration when not given (the experiments)
    #: what ends an episode (SoccerSettings.episode when not given): "touch" (the first touch, absorbing) or "goal"
    #: (the goal, absorbing; the episode runs on from the touch)
    episode: str = "touch"
    #: where the batch experiment Q-learns when not given (SoccerSettings.learner): the model covers play up to the
    #: touch only
    learner: str = "model"

    @property
    def goal_aware(self) -> bool:
        """The state holds the field goal's bearing β."""
        return "bearing" in self.dimension_names

    @property
    def whole_kick(self) -> bool:
        """The state holds the ball's distance to the goal, with the goal as a state of its own."""
        return "goal_distance" in self.dimension_names


#: the learner's state spaces by name. Exploring starts: none for the paper's task (Tables 4–5 as published); the
#: goal-aware task needs them, and has 12× the cells with half its rounds from exploring starts, so more rounds
#: (docs/method.md, "The goal-aware soccer task"). The whole kick is learned to the goal, which the transition
#: model does not reach: in pymunk (docs/method.md, "The whole kick").
STATE_SPACES = {k.name: k for k in (
    StateSpaceKind("paper", "the ball's angle and distance from the robot, the paper's 18 × 10 grid (Fig. 8)",
                   ("angle", "distance"), exploring_starts=0, rounds=100),
    StateSpaceKind("goal", "goal-aware: also the field goal's bearing from the robot-ball line, bearing_bins more "
                   "cells per paper cell (docs/method.md)", ("angle", "distance", "bearing"), exploring_starts=1000,
                   rounds=300),
    StateSpaceKind("kick", "the whole kick: goal-aware, also the ball's distance to the goal (goal_bins bins and one "
                   "for the ball in the goal); episodes end at the goal, learned in pymunk (docs/method.md)",
                   ("angle", "distance", "bearing", "goal_distance"), exploring_starts=1000, rounds=300,
                   episode="goal", learner="pymunk"),
)}

#: the ends of an episode (SoccerSettings.episode)
EPISODES = ("touch", "goal")


class StateGrid(NamedTuple):
    """A state space's grid as compiled code takes it (:meth:`StateSpace.kernel_grid`): the fuzzy grid (one number
    per dimension in lows, highs, counts and wrap, and the width, as ``memberships_into`` takes them) and the crisp
    cells' numbers (:func:`learner_cell`). ``bearing_bins`` is 0 where the state has no bearing, ``goal_bins`` 0
    where it has no goal distance; then ``goal_floor`` and ``goal_state`` (the goal distance's floor for a ball
    not in the goal, and the state of the ball in the goal: :meth:`StateSpace.goal_state`) are not read. Numbers
    and tuples only, so that a kernel can read it in its loops at no cost."""

    lows: tuple
    highs: tuple
    counts: tuple
    wrap: tuple
    width: float
    n_angle: int
    n_distance: int
    distance_upper: float
    bearing_bins: int
    goal_bins: int = 0
    goal_upper: float = 0.0
    goal_floor: float = 0.0
    goal_state: tuple = (0.0, 0.0, 0.0, 0.0)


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
def goal_bin(g, goal_bins, goal_upper):
    """Bin of the goal coordinate g among the ``goal_bins`` + 1 bins of width goal_upper / goal_bins over
    [−width, goal_upper): bin 0 the ball in the goal (g = −width), then the distances, the last catching everything
    beyond."""
    step = goal_upper / goal_bins
    i = int(np.floor((g + step) / step))
    return min(max(i, 0), goal_bins)


@njit(cache=True, inline='always')
def cell_of(a, d, b, g, n_angle, n_distance, distance_upper, bearing_bins, goal_bins, goal_upper):
    """Crisp cell of a learner state (α, d[, β[, g]]) on numbers: the (angle, distance) cell — the angle wrapped
    first, the distance clipped to the bins — times ``bearing_bins``, plus :func:`bearing_bin` of β if
    ``bearing_bins`` > 0, then times ``goal_bins`` + 1, plus :func:`goal_bin` of g if ``goal_bins`` > 0.
    :meth:`StateSpace.cell` calls it; compiled code calls :func:`learner_cell`."""
    if not 0.0 <= a < TWO_PI:
        a = wrap_angle(a)
    cell = polar_cell(a, d, n_angle, n_distance, distance_upper)
    if bearing_bins > 0:
        cell = cell * bearing_bins + bearing_bin(b, bearing_bins)
    if goal_bins > 0:
        cell = cell * (goal_bins + 1) + goal_bin(g, goal_bins, goal_upper)
    return cell


@njit(cache=True, inline='always')
def learner_cell(a, d, b, g, grid):
    """:func:`cell_of` of the state (α, d, β, g) on a :class:`StateGrid`."""
    return cell_of(a, d, b, g, grid.n_angle, grid.n_distance, grid.distance_upper, grid.bearing_bins, grid.goal_bins,
                   grid.goal_upper)


@njit(cache=True, inline='always')
def observed_state(a, d, b, distance_to_goal, code, grid):
    """The state, as compiled code holds it, of the world's observed α, d, β, D and terminal code
    (``envs.soccer.observation``): (α, d, β, g). Without a goal distance, g = 0 (and β is never read where the state
    has no bearing). With one: the ball in the goal (``code`` a goal) is the state ``grid.goal_state``; else
    g = max(D, ``grid.goal_floor``)."""
    if grid.goal_bins > 0:
        if code == GOAL_CODE:
            return grid.goal_state[0], grid.goal_state[1], grid.goal_state[2], grid.goal_state[3]
        return a, d, b, max(distance_to_goal, grid.goal_floor)
    return a, d, b, 0.0


@njit(cache=True, inline='always')
def model_state_step(a, d, b, g, prev, action, delta, touch, bearing, fine, grid):
    """One step of the measured transition model from the learner state (α, d, β, g), the robot moving as after
    action ``prev``: (α', d', β', g', touched). α and d move by the model's sample of their fine cell
    (``envs.soccer.model.model_step``); β, with the ball at rest, turns by −Δψ of the same sample
    (:func:`turned_bearing`), and stays 0 where the state has no bearing; the ball at rest, g stays as it is.
    ``delta`` … ``fine``: the fields of ``TransitionModel.tables()``."""
    f = polar_cell(a, d, fine.n_angle, fine.n_distance, fine.distance_max)  # the fine cell model_step reads too
    a2, d2, touched = model_step(a, d, prev, action, delta, touch, fine)
    # one expression, not an assignment in a branch: numba then lowers it to a select, measurably faster here
    b2 = turned_bearing(b, bearing[f, prev, action]) if grid.bearing_bins > 0 else 0.0
    return a2, d2, b2, g, touched


# ------------------------------------------------------------------ the state space
def _picker(columns: list):
    """A function of a sequence that gives the tuple of its entries at ``columns`` (a C call)."""
    # one index would give a number, not a tuple: a one-dimensional state is a slice
    return operator.itemgetter(*columns) if len(columns) > 1 else operator.itemgetter(slice(columns[0], columns[0] + 1))


def goal_distance_upper(config: SoccerConfig) -> float:
    """The upper edge of the goal-distance bins: the farthest a ball can start from the field goal's centre (the
    corner of the ball's start box on the own half), so that the bins cut the starts' distances evenly."""
    gx, gy = config.goal_center
    far_x = min(config.ball_start_x)
    far_y = max(config.ball_start_y, key=lambda v: abs(v - gy))
    return float(math.hypot(gx - far_x, gy - far_y))


def soccer_grid(config: SoccerConfig, width: float = 1.0, bearing_bins: int = 0, goal_bins: int = 0
                ) -> FuzzyGrid:
    """The paper's 18 × 10 grid over (angle, distance), angle-major like the cells, angle wrapping; with
    ``bearing_bins`` > 0 a third, wrapping dimension over the bearing whose bin 0 is centred on 0
    (:func:`bearing_bin`): the goal-aware grid; with ``goal_bins`` > 0 also a fourth, over the goal coordinate g,
    ``goal_bins`` + 1 bins over [−w, :func:`goal_distance_upper`), w the width of a bin (:func:`goal_bin`): the
    whole kick's grid."""
    if bearing_bins <= 0:
        return FuzzyGrid(lows=(0.0, 0.0), highs=(TWO_PI, config.distance_upper),
                         counts=(config.n_angle_bins, config.n_distance_bins), wrap=(True, False), width=width)
    half = math.pi / bearing_bins
    if goal_bins <= 0:
        return FuzzyGrid(lows=(0.0, 0.0, -half), highs=(TWO_PI, config.distance_upper, TWO_PI - half),
                         counts=(config.n_angle_bins, config.n_distance_bins, bearing_bins),
                         wrap=(True, False, True), width=width)
    upper = goal_distance_upper(config)
    return FuzzyGrid(lows=(0.0, 0.0, -half, -upper / goal_bins), highs=(TWO_PI, config.distance_upper, TWO_PI - half,
                                                                         upper),
                     counts=(config.n_angle_bins, config.n_distance_bins, bearing_bins, goal_bins + 1),
                     wrap=(True, False, True, False), width=width)


@dataclass(frozen=True)
class StateSpace:
    """The learner's state of a soccer task (``SoccerSettings.state``, one of :data:`STATE_SPACES`), its cells and
    its grid. The angle and distance bins come from the world's config (``n_angle_bins``, ``n_distance_bins``,
    ``distance_upper``), the bearing and goal-distance bins from the settings."""

    config: SoccerConfig
    name: str = "paper"
    bearing_bins: int = 12
    goal_bins: int = 4

    def __post_init__(self):
        if self.name not in STATE_SPACES:
            raise ValueError(f"unknown soccer state {self.name!r}; choose from {', '.join(STATE_SPACES)}")
        # what the per-step methods read, worked out once (plain attributes: the fastest to read in Python)
        kind, c = STATE_SPACES[self.name], self.config
        if kind.whole_kick and self.goal_bins < 1:
            raise ValueError(f"goal_bins must be at least 1, got {self.goal_bins}")
        gx, gy = c.goal_center
        columns = [OBSERVATION_FIELDS.index(d) for d in kind.dimension_names]
        alpha = OBSERVATION_FIELDS.index("angle")  # ball_geometry's (α, d, β) are the observation's from here
        upper = goal_distance_upper(c)
        fixed = {
            "_goal_aware": kind.goal_aware,
            "_whole_kick": kind.whole_kick,
            "_cell_args": (int(c.n_angle_bins), int(c.n_distance_bins), float(c.distance_upper),
                           int(self.bearing_bins) if kind.goal_aware else 0,
                           int(self.goal_bins) if kind.whole_kick else 0, upper if kind.whole_kick else 0.0),
            "_field_goal": (float(gx), float(gy)),
            "_goal_lines": (float(c.field_length), float(c.goal_width), float(c.ball_radius)),
            "of_observation": self._kick_of_observation if kind.whole_kick else _picker(columns),
            "_of_geometry": _picker([i - alpha for i in columns[:3]]),
            # the first distance bin's centre, a hair above it: there the triangles give bin 0 no membership even
            # after rounding
            "_goal_floor": upper / self.goal_bins / 2.0 * (1.0 + 1e-9) if kind.whole_kick else 0.0,
        }
        for name, value in fixed.items():
            object.__setattr__(self, name, value)
        if kind.whole_kick:
            object.__setattr__(self, "_goal_state", self._make_goal_state())
            object.__setattr__(self, "_observed", operator.itemgetter(*columns[:3], TERMINAL_COLUMN))

    @classmethod
    def of_settings(cls, config: SoccerConfig, settings) -> "StateSpace":
        return cls(config, settings.state, settings.bearing_bins, settings.goal_bins)

    @property
    def kind(self) -> StateSpaceKind:
        return STATE_SPACES[self.name]

    @property
    def goal_aware(self) -> bool:
        """The state holds the field goal's bearing β (the goal-aware state)."""
        return self._goal_aware

    @property
    def whole_kick(self) -> bool:
        """The state holds the ball's distance to the goal, the ball in the goal a state of its own (the kick)."""
        return self._whole_kick

    @property
    def dimension_names(self) -> tuple:
        """The state's dimensions, each an observed number (``envs.soccer.observation.OBSERVATION_FIELDS``); the
        state of an observation (its tuple, or a row of them) is ``of_observation(observation)``, its numbers
        named by these (picked in one C call where they are the observed numbers as they are: it runs once per
        world step)."""
        return self.kind.dimension_names

    @property
    def n_dims(self) -> int:
        return len(self.dimension_names)

    @property
    def shape(self) -> tuple:
        c = self.config
        base = (c.n_angle_bins, c.n_distance_bins)
        if not self.goal_aware:
            return base
        return base + ((self.bearing_bins, self.goal_bins + 1) if self.whole_kick else (self.bearing_bins,))

    # ---------------------------------------------------------------- the goal as a state
    def _make_goal_state(self) -> tuple:
        grid = self.grid(1.0)
        centre = grid.cell_centres()[0]  # the first cell of every dimension: angle, distance and bearing bin 0
        return (float(centre[0]), float(centre[1]), float(centre[2]), float(grid.lows[3]))

    def goal_state(self) -> tuple:
        """The state of the ball in the goal (the whole kick's absorbing end): the centre of the first angle,
        distance and bearing bin and g at the lower edge of the goal bin, where its memberships are the goal cell's
        alone (its cell is 0)."""
        if not self._whole_kick:
            raise ValueError(f"the {self.name!r} state has no goal state")
        return self._goal_state

    def _kick_of_observation(self, observation) -> tuple:
        """The whole kick's state of an observation (compiled: ``observed_state``)."""
        a, d, b, code = self._observed(observation)
        if code == GOAL_CODE:
            return self._goal_state
        return a, d, b, max(float(observation[self._goal_column]), self._goal_floor)

    _goal_column = OBSERVATION_FIELDS.index("goal_distance")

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
        return soccer_grid(self.config, width, self.bearing_bins if self.goal_aware else 0,
                           self.goal_bins if self.whole_kick else 0)

    def kernel_grid(self, width: float = 1.0, grid: FuzzyGrid | None = None) -> StateGrid:
        """The grid (:meth:`grid` of ``width``, or ``grid`` itself: a task's) and the cells as compiled code takes
        them."""
        lows, highs, counts, wrap, width = (self.grid(width) if grid is None else grid).kernel_args()
        n_angle, n_distance, upper, bearing_bins, goal_bins, goal_upper = self._cell_args
        goal = self._goal_state if self._whole_kick else (0.0, 0.0, 0.0, 0.0)
        return StateGrid(tuple(float(v) for v in lows), tuple(float(v) for v in highs), tuple(int(v) for v in counts),
                         tuple(bool(v) for v in wrap), float(width), n_angle, n_distance, upper, bearing_bins,
                         goal_bins, goal_upper, float(self._goal_floor), tuple(float(v) for v in goal))

    # ---------------------------------------------------------------- states
    def state(self, robot_pose, ball_xy) -> tuple:
        """x of a robot pose (x, y, θ) and a ball position (x, y): the state of what the world would observe there
        (``envs.soccer.geometry.ball_geometry``: α, d, β; ``goal_distance``: D; the whole kick's goal state if the ball
        is in the goal, ``rules.ball_in_goal_at``, as :func:`observed_state`)."""
        gx, gy = self._field_goal
        bx, by = float(ball_xy[0]), float(ball_xy[1])
        x = self._of_geometry(ball_geometry(float(robot_pose[0]), float(robot_pose[1]), float(robot_pose[2]), bx, by,
                                            gx, gy))
        if not self._whole_kick:
            return x
        if ball_in_goal_at(bx, by, *self._goal_lines):
            return self._goal_state
        return x + (max(float(goal_distance(bx, by, gx, gy)), self._goal_floor),)

    def padded(self, states) -> np.ndarray:
        """States as compiled code holds them: an (N, 4) array of (α, d, β, g), zeros where the space has none."""
        xs = np.zeros((len(states), 4))
        if len(states):
            xs[:, :self.n_dims] = np.asarray(states, dtype=np.float64)
        return xs

    def kernel_state(self, x) -> np.ndarray:
        """One state as compiled code holds it: (α, d, β, g), zeros where the space has none."""
        return np.array((*x, 0.0, 0.0, 0.0)[:4], dtype=np.float64)

    def cell(self, x) -> int:
        """The crisp cell of a state (the module docstring's numbering; :func:`cell_of`)."""
        n_angle, n_distance, upper, bearing_bins, goal_bins, goal_upper = self._cell_args
        return int(cell_of(float(x[0]), float(x[1]), float(x[2]) if self._goal_aware else 0.0,
                           float(x[3]) if self._whole_kick else 0.0, n_angle, n_distance, upper, bearing_bins,
                           goal_bins, goal_upper))

    def model_step(self, model: TransitionModel, x, prev: int, action: int) -> tuple:
        """(x', touched): one step of the measured model from x (:func:`model_state_step`, in Python)."""
        a, d, touched = model.step(x[0], x[1], prev, action)
        if self.goal_aware:
            b = float(turned_bearing(x[2], model.bearing_turn(x[0], x[1], prev, action)))
            return ((a, d, b) + tuple(x[3:4]) if self._whole_kick else (a, d, b)), touched
        return (a, d), touched

    # ---------------------------------------------------------------- the grid on the wire
    def grid_upper(self) -> list:
        """The upper edge of each grid dimension (``IrlTask.grid_upper``)."""
        return ([TWO_PI, float(self.config.distance_upper)] + ([TWO_PI] if self.goal_aware else [])
                + ([goal_distance_upper(self.config)] if self.whole_kick else []))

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
        goal_bins = int(shape[3]) - 1 if kind.whole_kick else StateSpace.goal_bins
        if goal_bins < 1:
            raise ValueError(f"grid shape {list(shape)}: no goal-distance bins besides the goal's")
        if n_angle < 1 or n_distance < 1 or not (math.isfinite(upper[1]) and upper[1] > 0):
            raise ValueError(f"grid shape {list(shape)} / upper {list(upper)} out of range")
        gx, gy = float(field_goal[0]), float(field_goal[1])
        if not (math.isfinite(gx) and gx > 0 and gy == 0.0):
            raise ValueError(f"goal ({field_goal[0]!r}, {field_goal[1]!r}) is not on the +x end line (x > 0, y = 0)")
        config = SoccerConfig(n_angle_bins=n_angle, n_distance_bins=n_distance, distance_max=float(upper[1]),
                              field_length=2.0 * gx)
        space = cls(config, kind.name, bearing_bins, goal_bins)
        if kind.whole_kick and not math.isclose(goal_distance_upper(config), float(upper[3]), rel_tol=1e-12):
            raise ValueError(f"grid upper {list(upper)}: the goal distance's upper edge is not this field's "
                             f"({goal_distance_upper(config)!r})")
        return space
