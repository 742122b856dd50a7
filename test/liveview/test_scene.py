"""The scene's messages, decoded from the bytes a client receives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer import SoccerConfig
from fuzzy_irl_ros.liveview.channels import FIELD_FRAME, ROBOT_FRAME
from fuzzy_irl_ros.liveview.scene import COLORS, Rollout, SceneBuilder
from fuzzy_irl_ros.liveview.wire import decode

CFG = SoccerConfig()
B = SceneBuilder(CFG)


def _xyz(p):
    return tuple(float(p.get(k, 0.0)) for k in ("x", "y", "z"))


def _entities(update):
    return {e["id"]: e for e in decode(update).get("entities", [])}


def test_field_walls_leave_the_goal_mouth_open():
    ents = _entities(B.field(123))
    assert set(ents) == {"field", "goal"}
    pitch = ents["field"]["cubes"][0]
    assert _xyz(pitch["size"])[:2] == (CFG.field_length, CFG.field_width)
    pts = [_xyz(p)[:2] for p in ents["field"]["lines"][0]["points"]]
    segments = list(zip(pts[::2], pts[1::2]))
    hl, gw = CFG.field_length / 2, CFG.goal_width / 2
    on_goal_wall = [s for s in segments if s[0][0] == s[1][0] == hl]
    covered = sorted(sorted((a[1], b[1])) for a, b in on_goal_wall)
    assert covered == [[-CFG.field_width / 2, -gw], [gw, CFG.field_width / 2]]  # the mouth (-gw, gw) is open
    goal = [_xyz(p)[:2] for p in ents["goal"]["lines"][0]["points"]]
    assert goal[0] == (hl, -gw) and goal[2] == (hl + CFG.goal_depth, gw)
    assert all(e["frame_id"] == FIELD_FRAME for e in ents.values())
    assert ents["field"]["timestamp"] == "1970-01-01T00:00:00.000000123Z"


def test_robot_in_its_own_frame_placed_by_the_transform():
    ents = _entities(B.bodies(0, (0.3, -0.2, math.pi / 2), (0.5, 0.1), caption="learning · run abc"))
    robot, ball = ents["robot"], ents["ball"]
    assert robot["frame_id"] == ROBOT_FRAME and robot["frame_locked"]
    assert _xyz(robot["cubes"][0]["size"])[:2] == (CFG.robot_size, CFG.robot_size)
    assert _xyz(ball["spheres"][0]["pose"]["position"]) == pytest.approx((0.5, 0.1, CFG.ball_radius))
    assert ents["caption"]["texts"][0]["text"] == "learning · run abc"
    tf = decode(B.transforms(0, (0.3, -0.2, math.pi / 2)))["transforms"][0]
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == (FIELD_FRAME, ROBOT_FRAME)
    assert _xyz(tf["translation"]) == pytest.approx((0.3, -0.2, 0.0))
    q = tf["rotation"]
    assert 2 * math.atan2(q["z"], q["w"]) == pytest.approx(math.pi / 2)


def test_no_robot_or_ball_yet():
    assert _entities(B.bodies(0, None, None)) == {}


def test_paths_ghosts_and_deletions():
    path = np.linspace([-0.5, 0.0], [0.0, 0.0], 11)
    ball = np.linspace([0.0, 0.0], [0.4, 0.0], 11)
    r = Rollout("/learner", 3, path.reshape(-1), ball.reshape(-1))  # flat, as on the wire
    expert = Rollout("expert", 0, path, ball)
    upd = decode(B.paths(0, [r], expert, stale_ids=["rollout/1"]))
    ents = {e["id"]: e for e in upd["entities"]}
    assert set(ents) == {"expert", "rollout/0"}
    robot_line, ball_line = ents["rollout/0"]["lines"]
    assert [_xyz(p)[0] for p in robot_line["points"]] == pytest.approx(list(path[:, 0]))
    assert robot_line["color"]["b"] == pytest.approx(COLORS["rollout_robot"][2])
    assert len(ball_line["points"]) == 11
    assert upd["deletions"] == [{"timestamp": "1970-01-01T00:00:00Z", "id": "rollout/1"}]
    ghost = _entities(B.ghosts(0, [r], step=14))["rollout/0/ghost"]  # 14 mod 11 = 3
    assert _xyz(ghost["cylinders"][0]["pose"]["position"])[:2] == pytest.approx(tuple(path[3]))
    assert _xyz(ghost["spheres"][0]["pose"]["position"])[:2] == pytest.approx(tuple(ball[3]))


def test_a_path_with_nan_or_odd_values_is_drawn_without_them():
    r = Rollout("/l", 1, [0.0, 0.0, math.nan, 1.0, 0.2, 0.2, 0.3], [])
    (line,) = _entities(B.paths(0, [r], None))["rollout/0"]["lines"]
    assert [_xyz(p)[:2] for p in line["points"]] == [(0.0, 0.0), (0.2, 0.2)]
    assert _entities(B.ghosts(0, [Rollout("/l", 1, [], [])], 0)) == {}


def test_starts():
    ents = _entities(B.starts(0, [(-0.5, 0.0, 0.0), (0.2, 0.3, 1.0)], [(0.0, 0.0), (0.5, -0.4)]))
    assert len(ents["starts"]["arrows"]) == 2 and len(ents["starts"]["spheres"]) == 2
