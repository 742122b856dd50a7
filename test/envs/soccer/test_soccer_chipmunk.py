"""The soccer world's trajectories are frozen: same seed and actions, same pymunk state, bit for bit.

``test/data/soccer_traction_reference.npz`` was recorded with the pure-Python traction loop
(``SoccerWorld._run_python``, the specification of the compiled one) by running this file as a script::

    PYTHONPATH=. .venv/bin/python test/envs/soccer/test_soccer_chipmunk.py --write

Each scenario stores its start (robot pose, ball position, initial ball velocity), its commands
(``kind, a, b`` rows: kind 0 = ``step_discrete(a)``, kind 1 = ``step_velocity(a, b)``) and the
world state after reset and after every control step (:data:`STATE_FIELDS`).  The commands are
stored, not regenerated, so the reference does not depend on the experts or on numpy's RNG
streams.  The scenarios cover random discrete actions, ball pushes, wall contacts of robot and
ball, goals (discrete and continuous experts) and ``step_velocity`` with several (v, ω),
including commands beyond the wheel-speed limit.

The compiled traction loop (``envs.soccer.chipmunk``) is also compared directly with the pure-Python
reference loop (``SoccerWorld._run_python``); its port of CPython's ``math.hypot`` is tested in
``test_soccer_hypot.py``.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.world import SoccerWorld

REFERENCE = str(Path(__file__).resolve().parents[2] / "data" / "soccer_traction_reference.npz")

#: one row per recorded world state
STATE_FIELDS = ("robot_x", "robot_y", "robot_angle", "robot_vx", "robot_vy", "robot_w",
                "ball_x", "ball_y", "ball_vx", "ball_vy", "ball_w")


#: the recorded scenarios (see _record_scenarios)
SCENARIOS = ("random_0", "random_1", "random_2", "expert_goal_0", "expert_goal_1", "velocity_expert_goal",
             "velocity_random", "robot_wall", "ball_kick")


def world_state(w: SoccerWorld) -> np.ndarray:
    r, b = w.robot, w.ball
    return np.array([r.position.x, r.position.y, r.angle, r.velocity.x, r.velocity.y, r.angular_velocity,
                     b.position.x, b.position.y, b.velocity.x, b.velocity.y, b.angular_velocity], dtype=np.float64)


def start_world(w: SoccerWorld, start: np.ndarray) -> None:
    w.reset(tuple(start[:3]), tuple(start[3:5]))
    if start[5] != 0.0 or start[6] != 0.0:
        w.ball.velocity = (float(start[5]), float(start[6]))


def apply_command(w: SoccerWorld, cmd: np.ndarray) -> None:
    if cmd[0] == 0:
        w.step_discrete(int(cmd[1]))
    else:
        w.step_velocity(float(cmd[1]), float(cmd[2]))


def replay(w: SoccerWorld, start: np.ndarray, cmds: np.ndarray) -> np.ndarray:
    start_world(w, start)
    out = [world_state(w)]
    for cmd in cmds:
        apply_command(w, cmd)
        out.append(world_state(w))
    return np.array(out)


def load_reference() -> dict:
    with np.load(REFERENCE) as z:
        names = [str(n) for n in z["names"]]
        return {n: (z[f"{n}_start"], z[f"{n}_cmds"], z[f"{n}_states"]) for n in names}


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


# --------------------------------------------------------------------------
# recording (run once, with the code whose trajectories are frozen)
# --------------------------------------------------------------------------
def _record_scenarios() -> dict:
    from fuzzy_irl_ros.envs.soccer.expert import SoccerExpert, SoccerVelocityExpert

    c = SoccerConfig()
    w = SoccerWorld(c)
    scen = {}

    def run(name, start, policy, n, tail=0):
        """policy(world) -> command row, or None once done (then ``tail`` more FORWARD steps)."""
        start_world(w, start)
        cmds = []
        for _ in range(n):
            cmd = policy(w)
            if cmd is None:
                break
            cmds.append(cmd)
            apply_command(w, np.asarray(cmd, dtype=np.float64))
        cmds += [(0.0, 0.0, 0.0)] * tail
        cmds = np.array(cmds, dtype=np.float64).reshape(-1, 3)
        scen[name] = (np.asarray(start, dtype=np.float64), cmds)

    def start_of(seed, ball_v=(0.0, 0.0)):
        rp, bp = w.sample_start(np.random.default_rng(seed))
        return np.array([*rp, *bp, *ball_v])

    # random discrete actions, each held for 1-6 control steps (so the robot travels, pushes, hits walls)
    for k in range(3):
        rng = np.random.default_rng(100 + k)
        held = {"a": 0, "left": 0}

        def random_discrete(_w, rng=rng, held=held):
            if held["left"] == 0:
                held["a"], held["left"] = int(rng.integers(4)), int(rng.integers(1, 7))
            held["left"] -= 1
            return (0.0, float(held["a"]), 0.0)

        run(f"random_{k}", start_of(10 + k), random_discrete, 150)

    # the discrete expert pushes the ball into the goal; a few steps more with the ball in the goal box
    for k in range(2):
        ex = SoccerExpert(c)

        def expert(world, ex=ex):
            return None if world.goal_scored else (0.0, float(ex.act(world.robot_pose, world.ball_position)), 0.0)

        run(f"expert_goal_{k}", start_of(20 + k), expert, 300, tail=5)

    # the continuous expert scores through step_velocity
    vex = SoccerVelocityExpert(c)

    def velocity_expert(world):
        if world.goal_scored:
            return None
        v, om = vex.act(world.robot_pose, world.ball_position)
        return (1.0, float(v), float(om))

    run("velocity_expert_goal", start_of(30), velocity_expert, 300, tail=5)

    # step_velocity with several (v, ω), some beyond the wheel-speed limit (clamped), held for 1-8 steps
    twists = [(0.3, 0.0), (0.5, 2.0), (-0.4, -1.5), (2.0, 10.0), (0.0, -4.0), (1.0, 0.5), (-2.0, 0.0), (0.15, -0.7)]
    rng_v = np.random.default_rng(7)
    held_v = {"t": twists[0], "left": 0}

    def random_twist(_w):
        if held_v["left"] == 0:
            held_v["t"], held_v["left"] = twists[int(rng_v.integers(len(twists)))], int(rng_v.integers(1, 9))
        held_v["left"] -= 1
        return (1.0, *held_v["t"])

    run("velocity_random", np.array([0.6, 0.55, 0.4, 0.75, 0.7, 0.0, 0.0]), random_twist, 150)

    # robot driven head-on into the side wall and along it; then the ball kicked at the wall near a corner
    wall = [(0.0, 0.0, 0.0)] * 30 + [(0.0, 3.0, 0.0)] * 4 + [(0.0, 0.0, 0.0)] * 20 + [(0.0, 1.0, 0.0)] * 10
    it = iter(wall)
    run("robot_wall", np.array([-0.3, 0.3, math.pi / 2 - 0.2, 0.6, -0.5, 0.0, 0.0]), lambda _w: next(it, None), 100)
    run("ball_kick", np.array([-0.8, -0.5, 0.3, 0.2, 0.1, 1.8, 1.1]),
        lambda _w, n=iter(range(80)): (0.0, 3.0, 0.0) if next(n, None) is not None else None, 80)
    return scen


def write_reference(path: str = REFERENCE) -> None:
    w = SoccerWorld(SoccerConfig())
    arrays, names = {}, []
    for name, (start, cmds) in _record_scenarios().items():
        arrays[f"{name}_start"], arrays[f"{name}_cmds"] = start, cmds
        arrays[f"{name}_states"] = replay(w, start, cmds)
        names.append(name)
    arrays["names"] = np.array(names)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.savez_compressed(path, **arrays)


# --------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------
def test_reference_covers_pushes_walls_goals_and_velocities():
    c = SoccerConfig()
    ref = load_reference()
    hl, hw, r, half = c.field_length / 2, c.field_width / 2, c.ball_radius, c.robot_size / 2
    goals = pushes = robot_walls = ball_walls = 0
    kinds = set()
    assert tuple(ref) == SCENARIOS
    for start, cmds, states in ref.values():
        assert states.shape == (len(cmds) + 1, len(STATE_FIELDS))
        kinds |= {int(k) for k in cmds[:, 0]}
        bx, by = states[:, 6], states[:, 7]
        goals += bool(np.any((bx - r > hl) & (np.abs(by) < c.goal_width / 2)))
        pushes += bool(np.hypot(bx - bx[0], by - by[0]).max() > 0.05 and start[5] == start[6] == 0.0)
        # a robot corner reaches a wall: the centre within half a diagonal of it
        rx, ry = states[:, 0], states[:, 1]
        robot_walls += bool(np.any(np.maximum(np.abs(ry) - hw, np.abs(rx) - hl) > -half * math.sqrt(2) + 0.02))
        ball_walls += bool(np.any(np.maximum(np.abs(by) - hw, np.abs(bx) - hl) > -r - 1e-3))
    assert kinds == {0, 1}
    assert goals >= 3 and pushes >= 4 and robot_walls >= 2 and ball_walls >= 2


@pytest.mark.parametrize("name", SCENARIOS)
def test_trajectory_is_bit_identical_to_reference(name):
    start, cmds, states = load_reference()[name]
    got = replay(SoccerWorld(SoccerConfig()), start, cmds)
    diff = np.nonzero(np.any(bits(got) != bits(states), axis=1))[0]
    assert diff.size == 0, (
        f"{name}: first differing state {diff[0]} of {len(states)}, "
        f"max |diff| {np.abs(got - states).max():.3g} in {STATE_FIELDS[int(np.argmax(np.abs(got - states).max(0)))]}")


def test_compiled_loop_matches_python_loop_on_the_same_world():
    """Two worlds, one on each loop, stepped in lockstep through recorded scenarios (pushes, a goal,
    clamped velocity commands); the full pymunk state compared after every control step."""
    ref = load_reference()
    a, b = SoccerWorld(SoccerConfig()), SoccerWorld(SoccerConfig())
    b._compiled = False
    assert a._compiled and not b._compiled
    for name in ("random_0", "velocity_random", "expert_goal_0"):
        start, cmds, _ = ref[name]
        for w in (a, b):
            start_world(w, start)
        for cmd in cmds:
            apply_command(a, cmd)
            apply_command(b, cmd)
            assert a.command == b.command
            assert np.array_equal(bits(world_state(a)), bits(world_state(b))), name


def test_compiled_loop_on_a_non_default_config():
    """Other dt / substeps / limits (zero limits included): compiled and Python loops agree bit for bit."""
    cfg = SoccerConfig(dt=0.02, substeps=3, max_accel=0.0, max_ang_accel=25.0, lateral_friction=0.3,
                       ball_damping=2.0, ball_rolling_decel=0.0)
    a, b = SoccerWorld(cfg), SoccerWorld(cfg)
    b._compiled = False
    rng = np.random.default_rng(5)
    for w in (a, b):
        w.reset((-0.2, 0.0, 0.1), (0.0, 0.02))
        w.robot.velocity = (0.4, -0.3)
        w.robot.angular_velocity = 1.5
        w.ball.velocity = (-0.7, 0.2)
    for _ in range(60):
        v, om = rng.uniform(-1.5, 1.5), rng.uniform(-8, 8)
        a.step_velocity(v, om)
        b.step_velocity(v, om)
        assert np.array_equal(bits(world_state(a)), bits(world_state(b)))


@njit
def _sin_cos_many(th):
    """sin and cos of the same angle side by side, as in the traction loop (where LLVM may fuse them)."""
    s, c = np.empty_like(th), np.empty_like(th)
    for i in range(th.size):
        c[i], s[i] = math.cos(th[i]), math.sin(th[i])
    return s, c


def test_libm_sin_cos_match_python():
    """The compiled loop's sin/cos (LLVM intrinsics, may be fused into sincos) equal math.sin/math.cos."""
    rng = np.random.default_rng(1)
    th = np.concatenate([rng.uniform(-40.0, 40.0, 50000), rng.normal(size=2000) * 1e-6, [0.0, -0.0, math.pi, 1e6]])
    s, c = _sin_cos_many(th)
    assert np.array_equal(bits(s), bits(np.array([math.sin(t) for t in th])))
    assert np.array_equal(bits(c), bits(np.array([math.cos(t) for t in th])))


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        write_reference()
        print(f"wrote {REFERENCE}")
    else:
        print(__doc__)
