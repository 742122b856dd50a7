"""``fuzzy-irl run``: start an IRL run on a running coordinator (the irl/run action), follow it, cancel with Ctrl-C.

    fuzzy-irl run [--method fuzzy] [--reading ours] [--features fuzzy|onehot] [--gamma G]
                  [--max-iterations N] [--seed S] [--namespace /robot1] [--timeout 600]

Options not given keep the coordinator's parameters. Prints one line per IRL iteration (the action's
feedback) and the result; exit 0 if the run matched the expert, 1 if it failed, was canceled or
preempted, 2 if no coordinator answered within ``--wait`` seconds. Ctrl-C cancels the run.
"""

from __future__ import annotations

import argparse
import sys
import time


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default="", choices=("", "projection", "ensemble", "dissimilarity", "fuzzy"))
    p.add_argument("--reading", default="", choices=("", "paper", "ours", "extended"))
    p.add_argument("--features", default="", choices=("", "fuzzy", "onehot"))
    p.add_argument("--gamma", type=float, default=-1.0, help="discount in [0, 1) (default: the coordinator's)")
    p.add_argument("--max-iterations", type=int, default=0)
    p.add_argument("--seed", type=int, default=-1)
    p.add_argument("--namespace", default="", help="the coordinator's namespace, e.g. /robot1")
    p.add_argument("--wait", type=float, default=20.0, help="seconds to wait for the coordinator's action server")
    p.add_argument("--timeout", type=float, default=600.0, help="give up (and cancel) after this many seconds")


def run(args) -> int:
    from ..rosenv import ensure_loopback

    ensure_loopback()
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
        print(f"error: no coordinator's {name} action server within {args.wait:g} s", file=sys.stderr)
        return 2
    goal = RunIrl.Goal(method=args.method, reading=args.reading, gamma=args.gamma,
                       max_iterations=args.max_iterations, seed=args.seed,
                       fuzzy_features={"": -1, "fuzzy": 1, "onehot": 0}[args.features])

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
