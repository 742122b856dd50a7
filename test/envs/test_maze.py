"""The maze (envs/maze.py): map errors, the CLI's error path, the expert's tie-break, the gym env."""

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from fuzzy_irl_ros.envs.maze import (
    ACTIONS,
    DEFAULT_MAP,
    MazeEnv,
    MazeMapError,
    load_maze,
    parse_maze,
    shortest_path,
)

ROOT = Path(__file__).resolve().parents[2]
UP, DOWN, LEFT, RIGHT = (ACTIONS.index(a) for a in ("up", "down", "left", "right"))


def write(tmp_path, name, content):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def map_error(path) -> str:
    with pytest.raises(MazeMapError) as info:
        load_maze(path)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message, f"not one line: {message!r}"
    assert message.startswith(f"{path}:"), message
    return message


# --------------------------------------------------------------------------- map errors
# (content, expected "line:col" or None when no position applies, words in the message)
MAP_ERRORS = {
    "no_start": ("...\n.#.\n..G\n", None, "start"),
    "two_starts": ("S..\n.#S\n..G\n", "2:3", "more than one start"),
    "no_goal": ("S..\n.#.\n...\n", None, "goal"),
    "two_goals": ("S.G\n.#.\n..G\n", "3:3", "more than one goal"),
    "ragged_short": ("S...\n.#.\n...G\n", "2:4", "columns"),
    "ragged_long": ("S..\n.#..\n..G\n", "2:4", "columns"),
    "unknown_char": ("S..\n.x.\n..G\n", "2:2", "unknown character"),
    "unknown_char_tab": ("S..\n..\t\n..G\n", "2:3", "unknown character"),
    "unreachable_goal": ("S.#..\n..#..\n..#.G\n", "3:5", "unreachable"),
    "goal_walled_in": ("S....\n...#.\n..#G#\n...#.\n", "3:4", "unreachable"),
    "empty": ("", None, "empty"),
    "only_blank_lines": ("\n\n   \n", None, "empty"),
}


@pytest.mark.parametrize("name", MAP_ERRORS)
def test_map_errors_are_one_line_with_position(tmp_path, name):
    content, where, words = MAP_ERRORS[name]
    path = write(tmp_path, f"{name}.txt", content)
    message = map_error(path)
    if where is None:
        assert re.match(rf"{re.escape(str(path))}: ", message), message
    else:
        assert message.startswith(f"{path}:{where}: "), message
    assert words in message, message


def test_form_feed_inside_a_row_is_an_unknown_character_at_its_position(tmp_path):
    # A form feed is not a line break in a map file; rows must be counted at '\n' (and '\r\n') only,
    # so the error should point at line 1, column 3 of the file as an editor shows it.
    path = write(tmp_path, "ff.txt", "S.\x0c.\n...G\n")
    message = map_error(path)
    assert message.startswith(f"{path}:1:3: unknown character"), message


def test_missing_file_directory_and_binary_file(tmp_path):
    missing = tmp_path / "nope.txt"
    assert "no such" in map_error(missing)
    assert "directory" in map_error(tmp_path)
    binary = write(tmp_path, "image.png", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe")
    assert "not a text file" in map_error(binary)


def test_crlf_maps_and_trailing_blank_lines_are_fine(tmp_path):
    maze = load_maze(write(tmp_path, "crlf.txt", "S.#\r\n..G\r\n\r\n"))
    assert maze.shape == (2, 3) and maze.start == (0, 0) and maze.goal == (1, 2)
    assert maze.free.tolist() == [[True, True, False], [True, True, True]]


def test_default_map_loads():
    maze = load_maze(DEFAULT_MAP)
    assert maze.shape == (20, 20)
    assert maze.free[maze.start] and maze.free[maze.goal]


def _cli(*args, cwd):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "fuzzy_irl_ros.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120)


@pytest.mark.parametrize("name", ["unknown_char", "binary"])
def test_cli_bad_map_exits_2_with_one_error_line(tmp_path, name):
    if name == "missing":
        path = tmp_path / "missing.txt"
    elif name == "binary":
        path = write(tmp_path, "b.bin", b"\xff\xfe\x00\x01")
    else:
        path = write(tmp_path, "m.txt", MAP_ERRORS[name][0])
    proc = _cli("experiment", "maze", "--map", str(path), "--seeds", "1", "--no-progress", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"error: {path}:"), lines[0]
    assert "Traceback" not in proc.stderr and proc.stdout == ""


# --------------------------------------------------------------------------- expert path
def _check_shortest(maze, path):
    dist = maze.distances_to_goal()
    assert len(path) - 1 == dist[maze.start]
    assert path[0] == maze.index(maze.start) and path[-1] == maze.index(maze.goal)
    for a, b in zip(path, path[1:]):
        (r0, c0), (r1, c1) = maze.cell(a), maze.cell(b)
        assert abs(r0 - r1) + abs(c0 - c1) == 1 and maze.free[r1, c1]


def test_shortest_path_tie_break_up_down_left_right():
    # open 3×3: all C(4,2) = 6 shortest paths; documented choice: first action in up, down, left, right
    maze = parse_maze("S..\n...\n..G")
    path = shortest_path(maze)
    _check_shortest(maze, path)
    assert path == [0, 3, 6, 7, 8]  # down, down, right, right
    maze = parse_maze("G..\n...\n..S")
    path = shortest_path(maze)
    _check_shortest(maze, path)
    assert path == [8, 5, 2, 1, 0]  # up, up, left, left
    maze = parse_maze("..S\n...\nG..")
    assert shortest_path(maze) == [2, 5, 8, 7, 6]  # down, down, left, left
    # an obstacle forces a detour; of the two shortest detours, the one starting "up" comes first
    maze = parse_maze("...\nS#G\n...")
    path = shortest_path(maze)
    _check_shortest(maze, path)
    assert path == [3, 0, 1, 2, 5]  # up, right, right, down (not down, right, right, up)
    # "left" before "right": a goal reachable both ways round a ring
    maze = parse_maze(".....\n.###.\n..S..\n.###.\n..G..")
    path = shortest_path(maze)
    _check_shortest(maze, path)
    assert [maze.cell(s) for s in path[:3]] == [(2, 2), (2, 1), (2, 0)]  # left, left, then down


def test_shortest_path_on_default_map_is_shortest():
    maze = load_maze(DEFAULT_MAP)
    _check_shortest(maze, shortest_path(maze))


# --------------------------------------------------------------------------- transitions and env
def test_transition_table_walls_keep_the_robot_in_place():
    maze = parse_maze("S#.\n...\n.#G")
    t = maze.transition_table()
    assert t.shape == (9, 4) and t.dtype == np.int64
    # from (0,0): up (outer wall) and left (outer wall) stay; right is an obstacle → stay; down moves
    assert t[0, UP] == 0 and t[0, LEFT] == 0 and t[0, RIGHT] == 0
    assert t[0, DOWN] == 3
    # from (1,1): up and down are obstacles → stay; left/right move
    assert t[4, UP] == 4 and t[4, DOWN] == 4 and t[4, LEFT] == 3 and t[4, RIGHT] == 5
    # from (2,2) the goal: right/down outer walls, left obstacle, up moves
    assert t[8].tolist() == [5, 8, 8, 8]
    # obstacle cells map to themselves
    assert t[1].tolist() == [1, 1, 1, 1] and t[7].tolist() == [7, 7, 7, 7]
    # agreement with Maze.move everywhere
    for i in range(9):
        if maze.free[maze.cell(i)]:
            for a in range(4):
                assert t[i, a] == maze.index(maze.move(maze.cell(i), a))


def test_env_passes_gymnasium_env_checker():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("fuzzy_irl_ros:Maze-v0", render_mode="rgb_array")  # registered on import
    assert isinstance(env.unwrapped, MazeEnv)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning is a failure
        check_env(env.unwrapped, skip_render_check=False)
    direct = MazeEnv(render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*not having a spec")  # only because not made via make()
        check_env(direct, skip_render_check=False)


def test_env_step_bumps_and_reaches_goal(tmp_path):
    env = MazeEnv(write(tmp_path, "m.txt", "S#\n.G\n"), max_steps=5)
    obs, info = env.reset(seed=0)
    assert obs == 0 and info == {}
    obs, r, term, trunc, _ = env.step(RIGHT)  # into the obstacle
    assert (obs, r, term, trunc) == (0, -1.0, False, False)
    obs, r, term, trunc, _ = env.step(UP)  # into the outer wall
    assert obs == 0
    env.step(DOWN)
    obs, r, term, trunc, _ = env.step(RIGHT)
    assert (obs, r, term, trunc) == (3, 0.0, True, False)
    env.reset()
    for _ in range(4):
        obs, r, term, trunc, _ = env.step(LEFT)
        assert not trunc
    obs, r, term, trunc, _ = env.step(LEFT)
    assert trunc and not term  # the 5th move hits max_steps
    with pytest.raises(ValueError):
        env.step(4)
    img = MazeEnv(write(tmp_path, "m2.txt", "S#\n.G\n"), render_mode="rgb_array", cell_pixels=4).render()
    assert img.shape == (8, 8, 3) and img.dtype == np.uint8


# --------------------------------------------------------------------------- generated mazes
def test_random_maze_is_a_function_of_its_seed_and_keeps_its_promises():
    from fuzzy_irl_ros.envs.maze import Maze, maze_text, random_maze

    lengths = []
    for seed in range(20):
        m = random_maze(seed)
        again = random_maze(seed)
        assert np.array_equal(m.free, again.free) and (m.start, m.goal) == (again.start, again.goal)
        dist = m.distances_to_goal()
        moves = len(shortest_path(m)) - 1
        assert moves == dist[m.start] and 30 <= moves <= 48
        # the goal is as far from the start as any cell, unless that is beyond 48 moves
        from_start = Maze(m.free, m.start, m.start).distances_to_goal()
        assert moves == min(int(from_start.max()), 48)
        assert m.free[m.start] and m.free[m.goal] and m.source == f"generated:seed={seed}"
        back = parse_maze(maze_text(m))
        assert np.array_equal(back.free, m.free) and (back.start, back.goal) == (m.start, m.goal)
        lengths.append(moves)
    assert len(set(lengths)) > 5  # not one path length for every maze
    assert not np.array_equal(random_maze(0).free, random_maze(1).free)


def test_random_maze_rejects_impossible_settings():
    from fuzzy_irl_ros.envs.maze import random_maze

    with pytest.raises(ValueError):
        random_maze(0, obstacle_density=1.0)
    with pytest.raises(ValueError):
        random_maze(0, min_moves=10, max_moves=5)
    with pytest.raises(ValueError, match="no start/goal pair"):
        random_maze(0, shape=(3, 3), min_moves=20, max_moves=30)
