"""config/live_view.yaml and config/teleop.yaml list every parameter of their node with its default."""

from __future__ import annotations

import pytest
import yaml

from fuzzy_irl_ros.resources import data_path


@pytest.mark.parametrize("node", ["live_view", "teleop"])
def test_the_config_file_lists_every_parameter_with_its_default(node):
    import importlib

    params = importlib.import_module(f"fuzzy_irl_ros.nodes.{node}").PARAMS
    doc = yaml.safe_load(data_path("config", f"{node}.yaml").read_text())
    listed = doc[node]["ros__parameters"]
    assert set(listed) == {p.name for p in params}
    for p in params:
        default = list(p.default) if p.array_of is not None else p.default
        assert listed[p.name] == default, p.name
