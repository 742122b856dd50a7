"""Generated corruptions of a maze map file: every one is either a valid maze (one start, one goal, reachable,
rectangular) or one MazeMapError naming the file — never another exception; ``fuzzy-irl experiment maze --map``
prints one ``error:`` line and exits 2 for a bad one."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import Seen, corruptions, fuzz
from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.envs.maze import DEFAULT_MAP, MazeMapError, load_maze

ORIGINAL = Path(DEFAULT_MAP).read_bytes()
SEEN = Seen()


def _read_or_refuse(path: Path) -> None:
    try:
        maze = load_maze(path)
    except MazeMapError as err:
        assert str(path) in str(err) and "\n" not in str(err).strip(), str(err)
        return
    assert maze.free[maze.start] and maze.free[maze.goal] and maze.distances_to_goal()[maze.start] >= 0


@fuzz(400)
@given(data=corruptions(ORIGINAL))
def test_damaged_map_bytes_are_read_or_refused_naming_the_file(tmp_path_factory, data):
    SEEN("bytes")
    path = tmp_path_factory.mktemp("map") / "maze.txt"
    path.write_bytes(data)
    _read_or_refuse(path)


@fuzz(300)
@given(text=st.text(alphabet="#.SG\n\r \t", max_size=300))
def test_maps_drawn_from_the_map_alphabet_are_read_or_refused(tmp_path_factory, text):
    SEEN("alphabet")
    path = tmp_path_factory.mktemp("map") / "maze.txt"
    path.write_text(text)
    _read_or_refuse(path)


def test_counts():
    print(SEEN.report("bytes"), "|", SEEN.report("alphabet"))


@pytest.mark.parametrize("text", ["", "#S.#\n#..G#\n", "S..\n...\n", "#S#G#\n", "SG\nxx\n", b"\xff\xfe".decode("latin-1")],
                         ids=["empty", "ragged", "no goal", "unreachable", "unknown char", "binary"])
def test_experiment_refuses_a_bad_map_in_one_line(tmp_path, capsys, text):
    path = tmp_path / "maze.txt"
    path.write_text(text, encoding="latin-1")
    code = cli_main(["experiment", "maze", "--map", str(path), "--seeds", "1", "--max-iterations", "1",
                     "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error:"), (code, err)
