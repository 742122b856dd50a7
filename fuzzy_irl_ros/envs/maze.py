"""The grid maze of §4.1: walls around, obstacles, a start, a goal, 4 moves of one cell.

Map files are plain text, one line per row: ``#`` obstacle, ``.`` free, ``S`` start,
``G`` goal. All rows have the same length. The expert demonstration is the shortest path
with a fixed tie-break (see :func:`shortest_path`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..resources import data_path

ACTIONS = ("up", "down", "left", "right")
MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))  # (row, col) offsets, in ACTIONS order
DEFAULT_MAP = data_path("config", "mazes", "default_20x20.txt")


class MazeMapError(ValueError):
    """A map file that cannot be used; ``str()`` is one line naming file, line and column."""

    def __init__(self, path, message: str, line: int | None = None, column: int | None = None):
        where = str(path)
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class Maze:
    free: np.ndarray  # (H, W) bool, True where the robot may stand
    start: tuple[int, int]
    goal: tuple[int, int]
    source: str = "<memory>"

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape

    @property
    def n_cells(self) -> int:
        return self.free.size

    def index(self, cell: tuple[int, int]) -> int:
        return cell[0] * self.free.shape[1] + cell[1]

    def cell(self, index: int) -> tuple[int, int]:
        return divmod(int(index), self.free.shape[1])

    def move(self, cell: tuple[int, int], action: int) -> tuple[int, int]:
        """One move; bumping into an obstacle or the outer wall leaves the robot in place."""
        r, c = cell[0] + MOVES[action][0], cell[1] + MOVES[action][1]
        h, w = self.free.shape
        if 0 <= r < h and 0 <= c < w and self.free[r, c]:
            return (r, c)
        return cell

    def transition_table(self) -> np.ndarray:
        """(H·W, 4) next-cell indices; obstacle cells map to themselves (never entered)."""
        h, w = self.free.shape
        table = np.empty((h * w, len(ACTIONS)), dtype=np.int64)
        for i in range(h * w):
            cell = self.cell(i)
            for a in range(len(ACTIONS)):
                table[i, a] = self.index(self.move(cell, a)) if self.free[cell] else i
        return table

    def distances_to_goal(self) -> np.ndarray:
        """Moves from every cell to the goal (-1 where unreachable), by breadth-first search."""
        h, w = self.free.shape
        dist = np.full((h, w), -1, dtype=np.int64)
        dist[self.goal] = 0
        queue = deque([self.goal])
        while queue:
            cell = queue.popleft()
            for dr, dc in MOVES:
                r, c = cell[0] + dr, cell[1] + dc
                if 0 <= r < h and 0 <= c < w and self.free[r, c] and dist[r, c] < 0:
                    dist[r, c] = dist[cell] + 1
                    queue.append((r, c))
        return dist


def parse_maze(text: str, source: str = "<string>") -> Maze:
    """Parse map text; raises :class:`MazeMapError` naming ``source``, line and column."""
    # Only "\n" ends a row (str.splitlines would also split on form feeds and other
    # separators, and the reported line numbers would not match an editor's).
    lines = [line[:-1] if line.endswith("\r") else line for line in text.split("\n")]
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise MazeMapError(source, "empty map file")
    width = len(lines[0])
    starts, goals = [], []
    free = np.zeros((len(lines), width), dtype=bool)
    for r, line in enumerate(lines):
        if len(line) != width:
            raise MazeMapError(source, f"row has {len(line)} columns, expected {width} like line 1", r + 1, min(len(line), width) + 1)
        for c, ch in enumerate(line):
            if ch == "#":
                continue
            if ch not in ".SG":
                raise MazeMapError(source, f"unknown character {ch!r} (use '#', '.', 'S', 'G')", r + 1, c + 1)
            free[r, c] = True
            if ch == "S":
                starts.append((r, c))
            elif ch == "G":
                goals.append((r, c))
    for name, found in (("start 'S'", starts), ("goal 'G'", goals)):
        if not found:
            raise MazeMapError(source, f"no {name} in the map")
        if len(found) > 1:
            r, c = found[1]
            raise MazeMapError(source, f"more than one {name} (first at line {found[0][0] + 1}, column {found[0][1] + 1})", r + 1, c + 1)
    maze = Maze(free, starts[0], goals[0], source)
    if maze.distances_to_goal()[maze.start] < 0:
        r, c = maze.goal
        raise MazeMapError(source, "goal is unreachable from the start", r + 1, c + 1)
    return maze


def load_maze(path: str | Path = DEFAULT_MAP) -> Maze:
    """Read and validate a map file; every problem is a one-line :class:`MazeMapError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MazeMapError(path, "no such map file") from None
    except IsADirectoryError:
        raise MazeMapError(path, "is a directory, expected a map file") from None
    except UnicodeDecodeError as err:
        raise MazeMapError(path, f"not a text file ({err.reason} at byte {err.start})") from None
    except OSError as err:
        raise MazeMapError(path, f"cannot read map file: {err.strerror}") from None
    return parse_maze(text, str(path))


def random_maze(seed: int, shape: tuple[int, int] = (20, 20), obstacle_density: float = 0.3,
                min_moves: int = 30, max_moves: int = 48) -> Maze:
    """A seeded random maze: each cell an obstacle with probability ``obstacle_density``, the start a random
    free cell, the goal a random one of the free cells farthest from it, but at most ``max_moves`` moves away
    (like the default map's corner-to-corner 41 moves; 48 leaves Table 1's 50-step rounds room to reach the
    goal). Layouts whose start has no cell at least ``min_moves`` away are redrawn from the same generator, so
    the maze is a function of the arguments alone."""
    if not 0.0 <= obstacle_density < 1.0 or not 1 <= min_moves <= max_moves:
        raise ValueError(f"random_maze: need 0 <= obstacle_density < 1 and 1 <= min_moves <= max_moves, got "
                         f"{obstacle_density}, {min_moves}, {max_moves}")
    rng = np.random.default_rng(seed)
    for _ in range(10_000):
        free = rng.random(shape) >= obstacle_density
        cells = np.argwhere(free)
        if len(cells) < 2:
            continue
        start = tuple(int(v) for v in cells[rng.integers(len(cells))])
        dist = Maze(free, start, start).distances_to_goal()  # moves from the start (the moves are symmetric)
        far = min(int(dist.max()), max_moves)
        candidates = np.argwhere(dist == far)
        if far >= min_moves:
            goal = tuple(int(v) for v in candidates[rng.integers(len(candidates))])
            return Maze(free, start, goal, f"generated:seed={seed}")
    raise ValueError(f"random_maze: no start/goal pair {min_moves}–{max_moves} moves apart in 10000 layouts")


def maze_text(maze: Maze) -> str:
    """The map file text of ``maze`` (``parse_maze(maze_text(m))`` gives ``m`` back)."""
    rows = []
    for r in range(maze.shape[0]):
        row = ["." if maze.free[r, c] else "#" for c in range(maze.shape[1])]
        if r == maze.start[0]:
            row[maze.start[1]] = "S"
        if r == maze.goal[0]:
            row[maze.goal[1]] = "G"
        rows.append("".join(row))
    return "\n".join(rows) + "\n"


def shortest_path(maze: Maze) -> list[int]:
    """The expert demonstration: a shortest start→goal path, as cell indices.

    Tie-break: at each cell take the first action in the order up, down, left, right that
    brings the robot one move closer to the goal; the result is the shortest path whose
    action sequence comes first in that order.
    """
    dist = maze.distances_to_goal()
    cell = maze.start
    path = [maze.index(cell)]
    while cell != maze.goal:
        for a in range(len(ACTIONS)):
            nxt = maze.move(cell, a)
            if nxt != cell and dist[nxt] == dist[cell] - 1:
                cell = nxt
                break
        path.append(maze.index(cell))
    return path


class MazeEnv(gym.Env):
    """The maze as a gymnasium environment (observation: the cell index).

    The default reward is −1 per move and 0 on reaching the goal; IRL replaces it with
    R(s) = ω·φ(s). Episodes end at the goal or after ``max_steps`` moves.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(self, map_path: str | Path | None = None, max_steps: int = 200, render_mode: str | None = None, cell_pixels: int = 16):
        self.maze = load_maze(map_path or DEFAULT_MAP)
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.cell_pixels = cell_pixels
        self.observation_space = spaces.Discrete(self.maze.n_cells)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._cell = self.maze.start
        self._steps = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._cell = self.maze.start
        self._steps = 0
        return self.maze.index(self._cell), {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"invalid maze action {action!r}; expected 0..3 ({', '.join(ACTIONS)})")
        self._cell = self.maze.move(self._cell, int(action))
        self._steps += 1
        terminated = self._cell == self.maze.goal
        truncated = not terminated and self._steps >= self.max_steps
        return self.maze.index(self._cell), 0.0 if terminated else -1.0, terminated, truncated, {}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        free = self.maze.free
        img = np.where(free[..., None], 235, 110).astype(np.uint8).repeat(3, axis=2)
        img[self.maze.start] = (250, 210, 40)
        img[self.maze.goal] = (220, 40, 40)
        img[self._cell] = (40, 90, 220)
        return img.repeat(self.cell_pixels, axis=0).repeat(self.cell_pixels, axis=1)
