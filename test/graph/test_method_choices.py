"""``fuzzy-irl run`` and ``fuzzy-irl demo`` offer exactly the node graph's methods of the registry (engine.methods:
those with ``on_graph``), the registry's readings, and refuse any other name with one argparse error."""

from __future__ import annotations

import argparse

import pytest

from fuzzy_irl_ros.engine.methods import METHODS
from fuzzy_irl_ros.engine.readings import READINGS
from fuzzy_irl_ros.graph import demo, run_client

ON_GRAPH = tuple(name for name, m in METHODS.items() if m.on_graph)


def _parser(module) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=module.__name__)
    module.add_arguments(p)
    return p


def _choices(parser, dest):
    (action,) = [a for a in parser._actions if a.dest == dest]
    return tuple(action.choices)


def test_the_graph_offers_the_registrys_methods_without_the_model_based_ones():
    assert ON_GRAPH == ("projection", "ensemble", "dissimilarity", "fuzzy")
    assert _choices(_parser(run_client), "method") == ("", *ON_GRAPH)  # "": the coordinator's parameter
    assert _choices(_parser(demo), "method") == ON_GRAPH
    assert _choices(_parser(run_client), "reading") == ("", *READINGS)


@pytest.mark.parametrize("module", [run_client, demo])
@pytest.mark.parametrize("name", [*METHODS, "nonsense"])
def test_each_name_is_taken_or_refused_by_the_registry(module, name, capsys):
    p = _parser(module)
    if name in ON_GRAPH:
        assert p.parse_args(["--method", name]).method == name
        return
    with pytest.raises(SystemExit) as exc:
        p.parse_args(["--method", name])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --method: invalid choice: '{name}'" in err


def test_the_demo_says_its_graph_is_private(capsys):
    with pytest.raises(SystemExit):
        _parser(demo).parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in text and "Nodes started on their own" in text
