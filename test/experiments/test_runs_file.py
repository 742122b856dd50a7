"""Generated corruptions of the runs.json files the experiments read back (``soccer --reuse FILE``, ``maze
--compare-with FILE:READING``): every one is either taken, each run with fields of the right kinds, or refused with
one ValueError naming the file — never another exception; and the commands print one ``error:`` line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import Seen, corruptions, fuzz, odd_values
from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.envs.soccer import SoccerConfig
from fuzzy_irl_ros.experiments.maze_cli import _file_baseline_runs
from fuzzy_irl_ros.experiments.soccer import SoccerRunResult
from fuzzy_irl_ros.experiments.soccer_cli import reusable_runs

ROOT = Path(__file__).resolve().parents[2]
SOCCER_ARGS = ["experiment", "soccer", "--seeds", "1", "--max-iterations", "1", "--methods", "projection",
               "--readings", "ours", "--eval-starts", "0", "--jobs", "1", "--no-progress"]
SEEN = Seen()


@pytest.fixture(scope="module")
def soccer_runs(tmp_path_factory) -> tuple[bytes, dict]:
    """A runs.json of a small soccer sweep, and the settings the same command writes (what --reuse compares)."""
    path = tmp_path_factory.mktemp("reuse") / "runs.json"
    assert cli_main([*SOCCER_ARGS, "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    return path.read_bytes(), {k: v for k, v in doc.items() if k not in ("env", "runs")}


def _reuse_or_refuse(path: Path, mine: dict) -> None:
    try:
        runs = reusable_runs(path, mine, SoccerConfig.from_yaml())
    except ValueError as err:
        assert str(path) in str(err) and "\n" not in str(err).strip(), str(err)
        return
    for key, result in runs.items():
        assert isinstance(result, SoccerRunResult) and isinstance(result.seed, int) and isinstance(key[1], int)


@fuzz(300)
@given(data=st.data())
def test_damaged_runs_json_bytes_are_taken_or_refused(tmp_path_factory, soccer_runs, data):
    SEEN("reuse bytes")
    original, mine = soccer_runs
    path = tmp_path_factory.mktemp("r") / "runs.json"
    path.write_bytes(data.draw(corruptions(original)))
    _reuse_or_refuse(path, mine)


@fuzz(300)
@given(data=st.data())
def test_runs_with_fields_of_any_kind_are_taken_or_refused(tmp_path_factory, soccer_runs, data):
    SEEN("reuse fields")
    original, mine = soccer_runs
    doc = json.loads(original)
    run = doc["runs"][0]
    where = data.draw(st.sampled_from(("field", "drop", "runs", "run")))
    if where == "field":
        run[data.draw(st.sampled_from(sorted(run)))] = data.draw(odd_values)
    elif where == "drop":
        del run[data.draw(st.sampled_from(sorted(run)))]
    elif where == "runs":
        doc["runs"] = data.draw(odd_values)
    else:
        doc["runs"][0] = data.draw(odd_values)
    path = tmp_path_factory.mktemp("r") / "runs.json"
    path.write_text(json.dumps(doc))
    _reuse_or_refuse(path, mine)


MAZE_JSON = (ROOT / "runs" / "maze" / "runs.json").read_bytes()


@fuzz(200)
@given(data=st.data())
def test_damaged_comparison_files_are_taken_or_refused(tmp_path_factory, data):
    SEEN("compare-with")
    path = tmp_path_factory.mktemp("c") / "runs.json"
    if data.draw(st.booleans()):
        path.write_bytes(data.draw(corruptions(MAZE_JSON[:4000] + b"]}")))
    else:
        doc = json.loads(MAZE_JSON)
        doc["runs"] = doc["runs"][:3]
        run = doc["runs"][data.draw(st.integers(0, 2))]
        run[data.draw(st.sampled_from(sorted(run)))] = data.draw(odd_values)
        path.write_text(json.dumps(doc))
    try:
        runs = _file_baseline_runs(str(path), "ours")
    except ValueError as err:
        assert str(path) in str(err) and "\n" not in str(err).strip(), str(err)
        return
    assert all(r.method == "projection" and (r.iterations is None or isinstance(r.iterations, int)) for r in runs)


def test_counts():
    print(SEEN.report("reuse bytes"), "|", SEEN.report("reuse fields"), "|", SEEN.report("compare-with"))


@pytest.mark.parametrize("content", ["", "{", '{"runs": 5}', '{"runs": [1]}', "\u0000\u00ff"], ids=repr)
def test_commands_refuse_a_bad_runs_file_in_one_line(tmp_path, capsys, content):
    path = tmp_path / "runs.json"
    path.write_text(content, encoding="latin-1")
    for argv in ([*SOCCER_ARGS, "--reuse", str(path)],
                 ["experiment", "maze", "--seeds", "1", "--max-iterations", "1", "--methods", "projection",
                  "--readings", "ours", "--jobs", "1", "--no-progress", "--compare-with", f"{path}:ours"]):
        code = cli_main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith("error:"), (argv[:2], code, err)
