"""``fuzzy-irl run``: start an IRL run on a running coordinator (the irl/run action), follow it, cancel with Ctrl-C.

    fuzzy-irl run [--method fuzzy] [--reading ours] [--features fuzzy|onehot] [--gamma G]
                  [--max-iterations N] [--seed S] [--namespace /robot1] [--timeout 600]

Options not given keep the coordinator's parameters. The client uses the ROS network settings of its
environment (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``), like the nodes.
Prints one line per IRL iteration (the action's feedback) and the result; exit 0 if the run matched the
expert, 1 if it failed, was canceled or preempted, 2 if no coordinator answered within ``--wait`` seconds.
Ctrl-C cancels the run.
"""

from __future__ import annotations

import argparse
import sys
import time

from ..engine.methods import GRAPH_METHODS, methods_help
from ..engine.readings import READINGS


#: ``--features`` → the goal's ``fuzzy_features`` (-1: the coordinator's parameter)
FEATURES = {"": -1, "fuzzy": 1, "onehot": 0}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default="", choices=("", *GRAPH_METHODS),
                   help=f"IRL method (default: the coordinator's): {methods_help(GRAPH_METHODS)}")
    p.add_argument("--reading", default="", choices=("", *READINGS),
                   help="decision set on the paper's ambiguities, docs/method.md (default: the coordinator's)")
    p.add_argument("--features", default="", choices=tuple(FEATURES),
                   help="feature map φ: fuzzy memberships or one-hot cells (default: the coordinator's)")
    p.add_argument("--gamma", type=float, default=-1.0, help="discount in [0, 1) (default: the coordinator's)")
    p.add_argument("--max-iterations", type=int, default=0)
    p.add_argument("--seed", type=int, default=-1)
    p.add_argument("--namespace", default="", help="the coordinator's namespace, e.g. /robot1")
    p.add_argument("--wait", type=float, default=20.0, help="seconds to wait for the coordinator's action server")
    p.add_argument("--timeout", type=float, default=600.0, help="give up (and cancel) after this many seconds")


def run(args) -> int:
    from ..rosenv import prepare_node_env

    prepare_node_env()  # the user's network settings: the coordinator may be on another machine
    import rclpy
    from fuzzy_irl_ros_msgs.action import RunIrl
    from rclpy.action import ActionClient

    from ..nodes import interfaces as ifc

    rclpy.init()
    node = rclpy.create_node("irl_run_client")
    name = f"{args.namespace.rstrip('/')}/{ifc.RUN_ACTION}" if args.namespace else ifc.RUN_ACTION
    client = ActionClient(node, RunIrl, name)
    try:
        return _follow(node, client, args, RunIrl, node.resolve_topic_name(name))
    except KeyboardInterrupt:
        return 130
    finally:
        client.destroy()
        node.destroy_node()
        rclpy.try_shutdown()


def _spin_until(node, cond, timeout: float) -> bool:
    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        if cond():
            return True
    return False


def _follow(node, client, args, RunIrl, name: str) -> int:
    if not _spin_until(node, client.server_is_ready, args.wait):
        from ..rosenv import network_summary

        print(f"error: no coordinator's {name} action server within {args.wait:g} s "
              f"({network_summary(node.context.get_domain_id())})", file=sys.stderr)
        return 2
    goal = RunIrl.Goal(method=args.method, reading=args.reading, gamma=args.gamma,
                       max_iterations=args.max_iterations, seed=args.seed,
                       fuzzy_features=FEATURES[args.features])

    def on_feedback(msg):
        f = msg.feedback
        print(f"run {f.run_id or '-'} iteration {f.iteration:3d}  ‖Δμ‖={f.delta_mu_norm:.4f}  "
              f"S={f.dissimilarity:.4f}  phase={f.phase}", flush=True)

    sent = client.send_goal_async(goal, feedback_callback=on_feedback)
    if not _spin_until(node, sent.done, args.wait) or not sent.result().accepted:
        print(f"error: {name} refused the goal (see the coordinator's log)", file=sys.stderr)
        return 2
    handle = sent.result()
    result = handle.get_result_async()
    try:
        finished = _spin_until(node, result.done, args.timeout)
    except KeyboardInterrupt:
        finished = False
    if not finished:
        cancel = handle.cancel_goal_async()
        _spin_until(node, cancel.done, 10.0)
        _spin_until(node, result.done, 10.0)
        print("canceled", flush=True)
        return 1
    r = result.result().result
    print(f"run {r.run_id}: {r.phase} after {r.iterations} iterations", flush=True)
    return 0 if r.matched else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="fuzzy-irl run", description=__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
