"""envs.soccer.config: the world's parameters and config/soccer.yaml."""

import math

import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig

CFG = SoccerConfig()


def test_config_yaml_matches_defaults():
    assert SoccerConfig.from_yaml() == CFG
    with pytest.raises(ValueError):
        SoccerConfig.from_dict({"no_such_key": 1})


def test_distance_upper_defaults_to_the_field_diagonal():
    cfg_diag = SoccerConfig(distance_max=None)
    assert cfg_diag.distance_upper == pytest.approx(math.hypot(2.2, 1.8))
    assert CFG.distance_upper == 1.5 and CFG.goal_center == (1.1, 0.0)
