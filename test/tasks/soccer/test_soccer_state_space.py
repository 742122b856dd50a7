"""tasks.soccer.state_space: the learner's states, cells and grid, and that nothing else cuts states into cells."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.env import SoccerEnv
from fuzzy_irl_ros.envs.soccer.geometry import TWO_PI, field_goal_bearing, relative_ball_from, wrap_angle
from fuzzy_irl_ros.tasks.soccer.policy import soccer_agent
from fuzzy_irl_ros.tasks.soccer.settings import (
    SoccerSettings,
    default_exploring_starts,
    default_learner,
    default_rounds,
)
from fuzzy_irl_ros.envs.soccer.rules import ball_in_goal
from fuzzy_irl_ros.tasks.soccer.state_space import (
    STATE_SPACES,
    StateSpace,
    bearing_bin,
    goal_distance_upper,
    soccer_grid,
)
from fuzzy_irl_ros.tasks.soccer.task import SoccerTask

CONFIG = CFG = SoccerConfig()
PACKAGE = Path(__file__).resolve().parents[3] / "fuzzy_irl_ros"


def _angle_bin(space, a):
    return space.cell((a, 0.0)) // CFG.n_distance_bins


def _distance_bin(space, d):
    return space.cell((0.5, d)) % CFG.n_distance_bins


def test_angle_and_distance_binning():
    paper = StateSpace(CFG)
    eps = 1e-9
    assert _angle_bin(paper, 2 * math.pi - 1e-6) == 17
    assert _angle_bin(paper, 1e-6) == 0
    assert _angle_bin(paper, -1e-6) == 17  # wraps
    assert _angle_bin(paper, -eps * 1e-9) in (0, 17)  # no crash / out of range at -0
    assert _angle_bin(paper, 2 * math.pi) == 0
    assert _angle_bin(paper, math.radians(19.99)) == 0
    assert _angle_bin(paper, math.radians(20.01)) == 1
    assert _angle_bin(paper, math.radians(-20.01)) == 16
    assert _angle_bin(paper, 4 * math.pi + math.radians(45)) == 2
    w = CFG.distance_upper / CFG.n_distance_bins
    assert _distance_bin(paper, 0.0) == 0
    assert _distance_bin(paper, w * 0.99) == 0
    assert _distance_bin(paper, w * 1.01) == 1
    assert _distance_bin(paper, 100.0) == 9  # last range catches everything beyond
    assert paper.cell((math.radians(45), w * 3.5)) == 2 * 10 + 3
    assert paper.cell((-1e-6, 100.0)) == 179
    for cell in range(paper.n_cells):
        ab, db = paper.angle_distance_bins(cell)
        assert paper.cell((math.radians(20 * ab + 10), w * (db + 0.5))) == cell
    goal = StateSpace(CFG, "goal", 12)
    for cell in range(0, goal.n_cells, 7):
        ab, db = goal.angle_distance_bins(cell)
        bb = cell % 12
        assert goal.cell((math.radians(20 * ab + 10), w * (db + 0.5), bb * TWO_PI / 12)) == cell
        assert goal.cell((0.0, 0.0, bb * TWO_PI / 12)) // goal.cells_per_angle == 0


def test_the_registry_gives_each_space_its_dimensions_and_defaults():
    assert list(STATE_SPACES) == ["paper", "goal", "kick"]
    assert StateSpace(CFG).shape == (18, 10) and StateSpace(CFG, "goal", 12).shape == (18, 10, 12)
    assert StateSpace(CFG, "goal", 12).dimension_names == ("angle", "distance", "bearing")
    assert StateSpace(CFG, "kick", 12, 4).shape == (18, 10, 12, 5)
    assert StateSpace(CFG, "kick", 12, 4).dimension_names == ("angle", "distance", "bearing", "goal_distance")
    assert [default_exploring_starts(k) for k in STATE_SPACES] == [0, 1000, 1000]
    assert [default_rounds(k) for k in STATE_SPACES] == [100, 300, 300]
    assert [default_learner(k) for k in STATE_SPACES] == ["model", "model", "pymunk"]
    assert [SoccerSettings(state=k, learner="pymunk", match="score").episode for k in STATE_SPACES] == \
        ["touch", "touch", "goal"]
    with pytest.raises(ValueError, match="transition model does not cover"):
        SoccerSettings(state="kick", match="score")
    with pytest.raises(ValueError, match="its match test is 'score'"):
        SoccerSettings(state="kick", learner="pymunk")
    with pytest.raises(ValueError, match="unknown soccer state 'polar'"):
        StateSpace(CFG, "polar")
    with pytest.raises(ValueError, match="unknown soccer state"):
        SoccerSettings(state="polar")


# the Python functions the compiled state functions replaced, kept here verbatim
def _py_wrap_angle(a):
    a = math.fmod(a, TWO_PI)
    if a < 0.0:
        a += TWO_PI
    if a >= TWO_PI:
        a = 0.0
    return a


def _py_relative_ball_from(robot_pose, ball_xy):
    x, y, th = robot_pose
    dx, dy = ball_xy[0] - x, ball_xy[1] - y
    return _py_wrap_angle(math.atan2(dy, dx) - th), math.hypot(dx, dy)


def _py_goal_bearing_from(robot_pose, ball_xy, goal_xy):
    x, y, _ = robot_pose
    bx, by = ball_xy
    return _py_wrap_angle(math.atan2(goal_xy[1] - by, goal_xy[0] - bx) - math.atan2(by - y, bx - x))


def _py_angle_distance_cell(angle, distance, c):
    b = int(_py_wrap_angle(float(angle)) * c.n_angle_bins / TWO_PI)
    a = min(max(b, 0), c.n_angle_bins - 1)
    d = min(int(max(float(distance), 0.0) * c.n_distance_bins / c.distance_upper), c.n_distance_bins - 1)
    return a * c.n_distance_bins + d


def _bits(v) -> bytes:
    return np.float64(v).tobytes()


def _points(rng, n):
    """Robot poses and ball positions over and around the field, many on the lines the tests draw."""
    c = CONFIG
    hl, hw = c.field_length / 2, c.field_width / 2
    robots = np.column_stack([rng.uniform(-hl - 0.3, hl + 0.4, n), rng.uniform(-hw - 0.2, hw + 0.2, n),
                              rng.uniform(-20.0, 20.0, n)])
    balls = np.column_stack([rng.uniform(-hl - 0.1, hl + c.goal_depth + 0.1, n), rng.uniform(-hw - 0.1, hw + 0.1, n)])
    edges = [hl + c.ball_radius, hl, -hl, hw, -hw, c.goal_width / 2, hl - c.corner_margin - c.ball_radius,
             hl + c.goal_depth + c.ball_radius, hw + c.ball_radius, 0.0, -0.0]
    k = n // 4
    balls[:k, 0] = rng.choice(edges, k) + rng.choice([0.0, 1e-16, -1e-16, 1e-9], k)
    balls[k:2 * k, 1] = rng.choice(edges, k) * rng.choice([1, -1], k)
    robots[2 * k:3 * k, 0] = rng.choice(edges, k)
    robots[2 * k:3 * k, 2] = rng.choice([0.0, -0.0, TWO_PI, -TWO_PI, math.pi, 1e-17, -1e-17], k)
    balls[3 * k:3 * k + 50] = robots[3 * k:3 * k + 50, :2]  # the ball on the robot's centre
    balls[3 * k + 50:3 * k + 100, 0] = robots[3 * k + 50:3 * k + 100, 0]  # straight above / below
    return robots, balls


def test_compiled_state_functions_are_the_python_ones_bit_for_bit():
    rng = np.random.default_rng(11)
    robots, balls = _points(rng, 20000)
    paper, goal = StateSpace(CONFIG), StateSpace(CONFIG, "goal", 12)
    gx, gy = CONFIG.goal_center
    for r, b in zip(robots.tolist(), balls.tolist()):
        a, d = _py_relative_ball_from(r, b)
        assert [_bits(v) for v in relative_ball_from(r, b)] == [_bits(a), _bits(d)]
        beta = _py_goal_bearing_from(r, b, CONFIG.goal_center)
        assert _bits(field_goal_bearing(r[0], r[1], b[0], b[1], gx, gy)) == _bits(beta)
        assert [_bits(v) for v in paper.state(r, b)] == [_bits(a), _bits(d)]
        assert [_bits(v) for v in goal.state(r, b)] == [_bits(a), _bits(d), _bits(beta)]
        assert _bits(wrap_angle(r[2])) == _bits(_py_wrap_angle(r[2]))
        for x in ((a, d), (r[2], b[0] - r[0]), (-r[2], d)):  # also angles not wrapped, distances below zero
            assert paper.cell(x) == _py_angle_distance_cell(*x, CONFIG)
            assert goal.cell(x + (beta,)) == _py_angle_distance_cell(*x, CONFIG) * 12 + int(bearing_bin(beta, 12))
    for v in (0.0, -0.0, 1e-300, -1e-300, -1e-17, TWO_PI, -TWO_PI, 1e17, -3 * TWO_PI, 5, -5):
        assert _bits(wrap_angle(v)) == _bits(_py_wrap_angle(v)), v


def test_soccer_agent_crisp_cells_are_state_cells():
    task = SoccerTask(CONFIG, SoccerSettings(), [], [], [], soccer_grid(CONFIG))
    agent = soccer_agent(task, QLearningConfig(), fuzzy=False, seed=0)
    rng = np.random.default_rng(3)
    for _ in range(200):
        x = (rng.uniform(0, 2 * math.pi), rng.uniform(0, 2.0))
        cells, weights = agent.active(x)
        assert cells.tolist() == [_py_angle_distance_cell(x[0], x[1], CONFIG)] and weights.tolist() == [1.0]


def test_the_environments_observation_has_a_cell():
    env = SoccerEnv(max_steps=5)
    _, info = env.reset(seed=3, options={"robot_pose": (-0.8, 0.0, math.pi), "ball": (0.5, 0.5)})
    cell = StateSpace(CFG).cell((info["angle"], info["distance"]))
    assert 0 <= cell < 180 and cell == StateSpace(CFG).cell(StateSpace(CFG).state(info["robot_pose"],
                                                                                   info["ball_position"]))


def test_the_grid_described_on_the_wire_gives_the_same_space_back():
    for space in (StateSpace(CFG), StateSpace(CFG, "goal", 12), StateSpace(SoccerConfig(n_angle_bins=9), "goal", 6),
                  StateSpace(CFG, "kick", 12, 3)):
        back = StateSpace.from_grid(space.dimension_names, space.shape, space.grid_upper(), space.field_goal, 12)
        assert (back.name, back.shape, back.bearing_bins, back.field_goal) == \
            (space.name, space.shape, space.bearing_bins, space.field_goal)
        x = (0.3, 0.7, 1.9, 0.8)[:space.n_dims]
        assert back.cell(x) == space.cell(x) and back.state((0.1, 0.2, 0.3), (0.5, -0.1)) == \
            space.state((0.1, 0.2, 0.3), (0.5, -0.1))
    with pytest.raises(ValueError, match="grid"):
        StateSpace.from_grid(("angle", "bearing"), (18, 12), (TWO_PI, TWO_PI), CFG.goal_center, 12)
    with pytest.raises(ValueError, match="bearing bins"):
        StateSpace.from_grid(("angle", "distance", "bearing"), (18, 10, 0), (TWO_PI, 1.5, TWO_PI), (1.1, 0.0), 12)
    with pytest.raises(ValueError, match="end line"):
        StateSpace.from_grid(("angle", "distance"), (18, 10), (TWO_PI, 1.5), (1.1, 0.2), 12)


def test_the_padded_and_kernel_states_hold_four_numbers():
    paper, goal, kick = StateSpace(CFG), StateSpace(CFG, "goal", 12), StateSpace(CFG, "kick", 12, 4)
    assert paper.padded([(1.0, 2.0)]).tolist() == [[1.0, 2.0, 0.0, 0.0]]
    assert goal.padded([(1.0, 2.0, 3.0)]).tolist() == [[1.0, 2.0, 3.0, 0.0]]
    assert kick.padded([(1.0, 2.0, 3.0, 4.0)]).tolist() == [[1.0, 2.0, 3.0, 4.0]]
    assert paper.kernel_state((1.0, 2.0)).tolist() == [1.0, 2.0, 0.0, 0.0]
    row = tuple(np.arange(11.0).tolist())  # x, y, θ, ball x, ball y, α, d, β, D, touched, code
    assert paper.of_observation(row) == (5.0, 6.0) and paper.of_observation(list(row)) == (5.0, 6.0)
    assert goal.of_observation(row) == (5.0, 6.0, 7.0)
    assert kick.of_observation(row[:-1] + (0.0,)) == (5.0, 6.0, 7.0, 8.0)  # playing: D as it is
    assert kick.of_observation(row[:-1] + (1.0,)) == kick.goal_state()  # terminal code 1: the goal
    k = goal.kernel_grid(1.0)
    assert (k.n_angle, k.n_distance, k.distance_upper, k.bearing_bins, k.goal_bins) == (18, 10, 1.5, 12, 0)
    assert paper.kernel_grid(1.0).bearing_bins == 0 and list(paper.kernel_grid(1.0).counts) == [18, 10]
    assert list(kick.kernel_grid(1.0).counts) == [18, 10, 12, 5] and kick.kernel_grid(1.0).goal_bins == 4


# ------------------------------------------------------------------ the whole kick's state
KICK = StateSpace(CFG, "kick", 12, 4)


def test_the_ball_in_the_goal_is_one_state_and_one_feature():
    """Wherever the robot is when the ball goes in, the state is the goal state: the goal cell (0) alone, weight 1,
    under the crisp and the fuzzy feature map."""
    goal = KICK.goal_state()
    cells, weights = KICK.grid(1.0).memberships(goal)
    assert cells.tolist() == [0] and weights.tolist() == [1.0] and KICK.cell(goal) == 0
    rng = np.random.default_rng(4)
    inside = CFG.field_length / 2 + CFG.ball_radius + 0.01
    for _ in range(200):
        robot = (rng.uniform(0.3, 1.0), rng.uniform(-0.8, 0.8), rng.uniform(-7, 7))
        assert KICK.state(robot, (inside + rng.uniform(0, 0.1), rng.uniform(-0.2, 0.2))) == goal
    with pytest.raises(ValueError, match="no goal state"):
        StateSpace(CFG, "goal").goal_state()


def test_no_state_but_the_goal_has_a_membership_in_the_goal_bin():
    rng = np.random.default_rng(5)
    robots, balls = _points(rng, 4000)
    grid = KICK.grid(1.0)
    for r, b in zip(robots.tolist(), balls.tolist()):
        x = KICK.state(r, b)
        cells, weights = grid.memberships(x)
        in_goal = x == KICK.goal_state()
        assert in_goal == bool(ball_in_goal(b, CFG))
        if not in_goal:
            assert not np.any(cells % 5 == 0), (r, b, x)  # goal bin 0: the last dimension's first bin
            assert KICK.cell(x) % 5 >= 1
            assert x[3] >= KICK.goal_state()[3] and x[3] == max(math.hypot(CFG.goal_center[0] - b[0], b[1]),
                                                                 x[3])
        assert KICK.cell(x) == grid.crisp_cell(x) or in_goal


def test_the_goal_distance_bins_cut_the_starts_evenly():
    upper = goal_distance_upper(CFG)
    assert upper == pytest.approx(math.hypot(1.1 + 0.7, 0.6))
    for d, want in ((0.0, 1), (upper / 4 * 0.99, 1), (upper / 4 * 1.01, 2), (upper * 0.99, 4), (5.0, 4)):
        assert KICK.cell((0.1, 0.1, 0.1, max(d, upper / 8 * 1.000001))) % 5 == want, d


def test_compiled_observed_state_is_the_spaces_state():
    """The compiled observation (``observe``) through ``observed_state`` gives ``StateSpace.state``'s numbers of the
    same pose bit for bit, the goal state where the ball is in."""
    from fuzzy_irl_ros.envs.soccer.observation import observation_params, observe
    from fuzzy_irl_ros.envs.soccer.rules import field_lines
    from fuzzy_irl_ros.tasks.soccer.state_space import observed_state

    rng = np.random.default_rng(6)
    robots, balls = _points(rng, 4000)
    grid = KICK.kernel_grid(1.0)
    params = observation_params((0.0, 0.0), CFG.goal_center, field_lines(CFG))
    for r, b in zip(robots.tolist(), balls.tolist()):
        obs = observe(r[0], r[1], r[2], b[0], b[1], params)
        want = KICK.state((r[0], r[1], wrap_angle(r[2])), b)  # the world's pose: θ wrapped, as observe wraps it
        assert [_bits(v) for v in observed_state(obs[5], obs[6], obs[7], obs[8], obs[10], grid)] == \
            [_bits(v) for v in want]
        assert [_bits(v) for v in KICK.of_observation(obs)] == [_bits(v) for v in want]


# ------------------------------------------------------------------ the one owner
def _sources():
    """The package's modules above the engine (which knows no soccer: its ``GridQAgent.cell_of`` is any task's)."""
    return {p.relative_to(PACKAGE).as_posix(): p.read_text() for p in PACKAGE.rglob("*.py")
            if "__pycache__" not in p.parts and p.relative_to(PACKAGE).parts[0] != "engine"}


def _code(text: str) -> str:
    """Source without comments and docstrings (names in prose do not count)."""
    text = re.sub(r'"""[\s\S]*?"""', "", text)
    return "\n".join(line.split("#", 1)[0] for line in text.splitlines())


def test_the_state_space_is_the_only_module_that_cuts_states_into_cells():
    """The learner's bins (the config's angle and distance bins, the bearing bins) are read, and the goal-aware
    choice made, in ``tasks/soccer/state_space.py`` alone (the world's config defines the numbers; the transition
    model refines the angle and distance bins into its own fine grid)."""
    owners = {"tasks/soccer/state_space.py"}
    allowed = {
        r"\.n_angle_bins|\.n_distance_bins": owners | {"envs/soccer/config.py", "envs/soccer/model.py"},
        r"\bgoal_aware\b": owners,
        r"\bpolar_cell\(": owners | {"envs/soccer/model.py"},
        r"\b(cell_of|bearing_bin|learner_cell|observed_state|model_state_step|turned_bearing)\(":
            owners | {"tasks/soccer/features.py", "tasks/soccer/rollouts.py", "tasks/soccer/learner.py"},
        r"\._numbers\b|\bstate_cell\b|\bangle_bin\(|\bdistance_bin\(": set(),
        r"\bbearing_bins\b": owners | {"tasks/soccer/settings.py", "nodes/task_msgs.py", "nodes/coordinator.py",
                                       "coordination/run.py", "experiments/soccer_cli.py"},
    }
    for path, text in _sources().items():
        code = _code(text)
        for pattern, where in allowed.items():
            if re.search(pattern, code):
                assert path in where, f"{path} uses {pattern!r}: the state space's business"
