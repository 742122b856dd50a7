"""The package's layers: imports only go down the stack (DEVELOPERS: engine ← envs ← tasks ← teleop, liveview,
coordination ← experiments, nodes ← graph, cli). Read from the source with ``ast``, so an import inside a function counts too."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "fuzzy_irl_ros"

#: layer of each subpackage / top-level module; a module may import its own layer and those below it.
#: experiments and nodes are side by side (neither may import the other).
LAYERS = {
    "rosenv": 0, "resources": 0, "executables": 0, "ratelimit": 0,
    "engine": 1,
    "envs": 2, "bagio": 2,
    "tasks": 3,
    "teleop": 3.5, "liveview": 3.5,  # drivers and the live view: ROS-free logic the nodes adapt
    "coordination": 3.5,  # the node graph's run logic without ROS (test/coordination checks: no rclpy, no messages)
    "experiments": 4, "nodes": 4,
    "graph": 5,
    "cli": 6, "__init__": 6, "__main__": 6,
}
SIDE_BY_SIDE = {("experiments", "nodes"), ("nodes", "experiments"), ("envs", "bagio"), ("bagio", "envs"),
                *{pair for other in ("teleop", "liveview") for pair in (("coordination", other), (other, "coordination"))}}


def _unit(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imported_units(path: Path, source: str | None = None) -> set[str]:
    tree = ast.parse(path.read_text() if source is None else source, filename=str(path))
    package_parts = path.relative_to(PACKAGE.parent).parts[:-1]  # e.g. ("fuzzy_irl_ros", "nodes")
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(package_parts[: len(package_parts) - node.level + 1])
                target = base + (node.module.split(".") if node.module else [])
                names = [target + [a.name] for a in node.names] if not node.module else [target]
            else:
                names = [node.module.split(".")] if node.module else []
            for parts in names:
                if parts and parts[0] == "fuzzy_irl_ros" and len(parts) > 1:
                    found.add(parts[1])
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "fuzzy_irl_ros" and len(parts) > 1:
                    found.add(parts[1])
    return found


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_unit_has_a_layer():
    units = {_unit(p) for p in _modules()}
    assert units <= set(LAYERS), f"give these a layer in test_layers.LAYERS: {sorted(units - set(LAYERS))}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_only_go_down(path):
    me = _unit(path)
    bad = []
    for other in _imported_units(path):
        if other == me or other not in LAYERS:
            continue
        if LAYERS[other] > LAYERS[me] or (LAYERS[other] == LAYERS[me] and (me, other) in SIDE_BY_SIDE):
            bad.append(other)
    assert not bad, f"{path.relative_to(PACKAGE)} ({me}, layer {LAYERS[me]}) imports {sorted(bad)} from above"


def test_the_checker_sees_upward_imports():
    """The checker itself: relative and absolute imports of other layers, inside a function, are found."""
    fake = PACKAGE / "engine" / "_layer_probe.py"  # never written: the source is given
    source = "def f():\n    from ..nodes import learner\n    from . import loop\n    import fuzzy_irl_ros.graph.demo\n"
    assert _imported_units(fake, source) == {"nodes", "engine", "graph"}
