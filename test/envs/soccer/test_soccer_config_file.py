"""Generated corruptions of the soccer world file (config/soccer.yaml): every one is either a valid world, every
value within its field's range, or one ValueError / FileNotFoundError naming the file — never another exception;
and the commands that read it print one ``error:`` line and exit 2."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import Seen, corruptions, fuzz, odd_values
from fuzzy_irl_ros.cli import main as cli_main
from fuzzy_irl_ros.envs.soccer.config import DEFAULT_CONFIG_PATH, LIMITS, SoccerConfig

ORIGINAL = Path(DEFAULT_CONFIG_PATH).read_bytes()
KEYS = list(yaml.safe_load(ORIGINAL)["soccer"])
SEEN = Seen()


def _valid(config: SoccerConfig) -> bool:
    for key, (low, high, low_inclusive) in LIMITS.items():
        v = getattr(config, key)
        if v is None and key == "distance_max":
            continue
        if not math.isfinite(v) or (v < low if low_inclusive else v <= low) or (high is not None and v > high):
            return False
    return config.goal_width < config.field_width and all(
        lo <= hi and math.isfinite(lo) and math.isfinite(hi) for lo, hi in (config.ball_start_x, config.ball_start_y))


def _read_or_refuse(path: Path) -> None:
    try:
        config = SoccerConfig.from_yaml(str(path))
    except (ValueError, FileNotFoundError) as err:
        text = str(err)
        assert str(path) in text and "\n" not in text.strip(), text
        return
    assert _valid(config), config


@fuzz(300)
@given(key=st.sampled_from(KEYS), value=odd_values)
def test_a_value_of_any_kind_is_read_or_refused_naming_the_file(tmp_path_factory, key, value):
    SEEN("value")
    doc = yaml.safe_load(ORIGINAL)
    doc["soccer"][key] = value
    path = tmp_path_factory.mktemp("cfg") / "soccer.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))
    _read_or_refuse(path)


@fuzz(300)
@given(data=corruptions(ORIGINAL))
def test_damaged_bytes_are_read_or_refused_naming_the_file(tmp_path_factory, data):
    SEEN("bytes")
    path = tmp_path_factory.mktemp("cfg") / "soccer.yaml"
    path.write_bytes(data)
    _read_or_refuse(path)


def test_counts():
    print(SEEN.report("value"), "|", SEEN.report("bytes"))


BAD = {
    "type": "soccer:\n  field_length: wide\n",
    "nan": "soccer:\n  dt: .nan\n",
    "range": "soccer:\n  n_angle_bins: -3\n",
    "pair": "soccer:\n  ball_start_x: 5\n",
    "yaml": "soccer: [1, 2\n",
    "binary": b"\xff\xfe\x00soccer".decode("latin-1"),
    "goal wider than field": "soccer:\n  goal_width: 3.0\n",
    "no demonstrations possible": "soccer:\n  dt: 1.0e-9\n  substeps: 1\n",
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("command", [["experiment", "soccer", "--seeds", "1", "--max-iterations", "1",
                                      "--eval-starts", "0", "--no-progress"],
                                     ["render", "soccer", "--max-iterations", "1"]], ids=["experiment", "render"])
def test_commands_refuse_a_bad_world_file_in_one_line(tmp_path, capsys, case, command):
    path = tmp_path / "soccer.yaml"
    path.write_text(BAD[case], encoding="latin-1")
    code = cli_main([*command, "--config", str(path), *(["--out", str(tmp_path / "out")] if command[0] == "render"
                                                       else [])])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error:"), (code, err)
