"""``fuzzy-irl demo``: run the whole IRL node graph (fuzzy_irl_ros.graph.demo)."""

from __future__ import annotations


def add_parser(subparsers):
    from ..graph import demo

    p = subparsers.add_parser("demo", help="run the ROS node graph (simulator, expert_player, learner, "
                                           "coordinator, recorder) until the learner matches the expert")
    demo.add_arguments(p)
    p.set_defaults(run=demo.run)
    return p
