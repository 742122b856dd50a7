"""``fuzzy-irl run``: start an IRL run on a running coordinator (the irl/run action), follow it, cancel with Ctrl-C.

    fuzzy-irl run [--method fuzzy] [--reading ours] [--features fuzzy|onehot] [--gamma G]
                  [--max-iterations N] [--seed S] [--namespace /robot1] [--wait 20] [--timeout 600]

Options not given keep the coordinator's parameters; a given one out of its range (the coordinator's
parameter's: γ in [0, 1), iterations >= 1, seed in 0..2**31-1) is refused here with one line naming it
(exit 2). The client uses the ROS network settings of its environment (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``), like the nodes. It prints one line per IRL
iteration (the action's feedback) and the result.

Exit: 0 the run matched the expert; 1 it failed, was canceled or preempted, or ``--timeout`` passed (the run
is then canceled); 2 a bad option, no coordinator within ``--wait`` seconds, or the coordinator refused the
goal (its reason is printed); 130 Ctrl-C (SIGINT): the run is canceled, the client waits for the cancel
(up to ``CANCEL_WAIT_S``), prints one line and exits (a second Ctrl-C exits at once).

Every call is safe to repeat and is repeated while no reply comes (a reply can be lost while DDS discovery
settles): the goal is sent again with the same goal id (the server then answers that the id exists: the
goal is known), the cancel again, and the result request again once the goal's status says it ended.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import uuid

from ..engine.methods import GRAPH_METHODS, methods_help
from ..engine.readings import READINGS

#: ``--features`` → the goal's ``fuzzy_features`` (-1: the coordinator's parameter)
FEATURES = {"": -1, "fuzzy": 1, "onehot": 0}
#: after Ctrl-C or --timeout, wait this long for the coordinator to confirm the cancel and send the result
CANCEL_WAIT_S = 10.0
#: a call without a reply is sent again after this long
RETRY_S = 1.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default="", choices=("", *GRAPH_METHODS),
                   help=f"IRL method (default: the coordinator's): {methods_help(GRAPH_METHODS)}")
    p.add_argument("--reading", default="", choices=("", *READINGS),
                   help="decision set on the paper's ambiguities, docs/method.md (default: the coordinator's)")
    p.add_argument("--features", default="", choices=tuple(FEATURES),
                   help="feature map φ: fuzzy memberships or one-hot cells (default: the coordinator's)")
    p.add_argument("--gamma", type=float, default=None, help="discount in [0, 1) (default: the coordinator's)")
    p.add_argument("--max-iterations", type=int, default=None, help="IRL iterations, >= 1 (default: the coordinator's)")
    p.add_argument("--seed", type=int, default=None, help="seed of ω₀, >= 0 (default: the coordinator's)")
    p.add_argument("--namespace", default="", help="the coordinator's namespace, e.g. /robot1")
    p.add_argument("--wait", type=float, default=20.0, help="seconds to wait for the coordinator's action server")
    p.add_argument("--timeout", type=float, default=600.0, help="give up (and cancel) after this many seconds")


def option_problem(args) -> str | None:
    """Why an option is invalid (one line naming it), or None; ranges are the coordinator's parameters'."""
    from ..nodes.coordinator import PARAMS
    from ..nodes.params import check_value

    specs = {p.name: p for p in PARAMS}
    for option, name in (("--gamma", "gamma"), ("--max-iterations", "max_iterations"), ("--seed", "seed")):
        value = getattr(args, name)
        if value is not None:
            problem = check_value(specs[name], value)
            if problem is not None:
                return f"{option}: {problem.removeprefix(name + ' ')}"
    for option in ("wait", "timeout"):
        value = getattr(args, option)
        if not (math.isfinite(value) and value > 0):
            return f"--{option}: must be a positive number of seconds, got {value!r}"
    return None


def goal_of(args, RunIrl):
    """The RunIrl goal of the options (left at its defaults where an option is not given)."""
    return RunIrl.Goal(method=args.method, reading=args.reading, fuzzy_features=FEATURES[args.features],
                       gamma=-1.0 if args.gamma is None else float(args.gamma),
                       max_iterations=0 if args.max_iterations is None else int(args.max_iterations),
                       seed=-1 if args.seed is None else int(args.seed))


def run(args) -> int:
    problem = option_problem(args)
    if problem is not None:
        print(f"fuzzy-irl run: error: {problem}", file=sys.stderr)
        return 2
    from ..rosenv import prepare_node_env

    prepare_node_env()  # the user's network settings: the coordinator may be on another machine
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    # SIGINT raises KeyboardInterrupt here (rclpy's handler would shut the context down first, and nothing
    # could be sent any more, not even the cancel)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    client = None
    try:
        client = RunClient(args)
        return client.follow()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr, flush=True)
        return 130
    finally:
        if client is not None:
            client.destroy()
        rclpy.try_shutdown()


class RunClient:
    """The irl/run action client of ``fuzzy-irl run``: one goal, followed to its result."""

    def __init__(self, args):
        import rclpy
        from action_msgs.msg import GoalStatusArray
        from fuzzy_irl_ros_msgs.action import RunIrl
        from rclpy.action import ActionClient
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import qos_profile_action_status_default
        from unique_identifier_msgs.msg import UUID

        from ..nodes import interfaces as ifc

        self.args, self.RunIrl = args, RunIrl
        self.node = rclpy.create_node("irl_run_client")
        name = f"{args.namespace.rstrip('/')}/{ifc.RUN_ACTION}" if args.namespace else ifc.RUN_ACTION
        self.client = ActionClient(self.node, RunIrl, name)
        self.name = self.node.resolve_topic_name(name)
        self.goal_id = UUID(uuid=list(uuid.uuid4().bytes))
        self.sent = False  # the goal was sent (it may be accepted though no answer came yet)
        self.status = None  # the goal's last GoalStatus, from the action's status topic
        self.node.create_subscription(GoalStatusArray, f"{name}/_action/status", self._on_status,
                                      qos_profile_action_status_default)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def destroy(self) -> None:
        self.client.destroy()
        self.node.destroy_node()

    def _on_status(self, msg) -> None:
        for s in msg.status_list:
            if bytes(s.goal_info.goal_id.uuid) == bytes(self.goal_id.uuid):
                self.status = s.status

    def spin_until(self, cond, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return False

    def _ended(self) -> bool:
        from action_msgs.msg import GoalStatus

        return self.status in (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_ABORTED, GoalStatus.STATUS_CANCELED)

    # ------------------------------------------------------------------ the calls, each repeated until answered
    def send_goal(self, timeout: float):
        """The goal's handle once the server answers (accepted, or: the goal id exists, i.e. an earlier copy was
        accepted and its answer lost); None without an answer within ``timeout``."""
        goal = goal_of(self.args, self.RunIrl)
        futures, sent, end = [], -math.inf, time.monotonic() + timeout
        while time.monotonic() < end:
            if time.monotonic() - sent >= RETRY_S:
                futures.append(self.client.send_goal_async(goal, feedback_callback=self._on_feedback,
                                                           goal_uuid=self.goal_id))
                sent, self.sent = time.monotonic(), True
            self.executor.spin_once(timeout_sec=0.05)
            answered = [f.result() for f in futures if f.done() and f.result() is not None]
            if any(h.accepted for h in answered):
                return next(h for h in answered if h.accepted)
            if answered:  # a repeat of a goal the server knows: it was accepted
                return self._known_goal()
        return None

    def _known_goal(self):
        """A handle of the goal id this client sent (accepted by the server, though its answer was lost)."""
        from rclpy.action.client import ClientGoalHandle

        return ClientGoalHandle(self.client, self.goal_id, self.RunIrl.Impl.SendGoalService.Response(accepted=True))

    def result(self, handle, timeout: float):
        """The goal's result (the GetResult response) within ``timeout``, else None; the request is sent again
        whenever the goal's status says it ended and no answer came."""
        futures, sent, end = [handle.get_result_async()], time.monotonic(), time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            done = [f.result() for f in futures if f.done() and f.result() is not None]
            if done:
                return done[0]
            if self._ended() and time.monotonic() - sent >= RETRY_S:
                futures.append(handle.get_result_async())
                sent = time.monotonic()
        return None

    def cancel(self, handle, timeout: float) -> bool:
        """Ask the server to cancel the goal (again every RETRY_S without an answer); True once it answered."""
        futures, sent, end = [], -math.inf, time.monotonic() + timeout
        while time.monotonic() < end:
            if time.monotonic() - sent >= RETRY_S:
                futures.append(handle.cancel_goal_async())
                sent = time.monotonic()
            self.executor.spin_once(timeout_sec=0.05)
            if any(f.done() for f in futures) or self._ended():
                return True
        return False

    # ------------------------------------------------------------------ following the run
    def _on_feedback(self, msg) -> None:
        f = msg.feedback
        dmu = "-" if math.isnan(f.delta_mu_norm) else f"{f.delta_mu_norm:.4f}"
        s = "-" if math.isnan(f.dissimilarity) else f"{f.dissimilarity:.4f}"
        print(f"run {f.run_id or '-'} iteration {f.iteration:3d}  ‖Δμ‖={dmu}  S={s}  phase={f.phase}", flush=True)

    def follow(self) -> int:
        args = self.args
        if not self.spin_until(self.client.server_is_ready, args.wait):
            from ..rosenv import network_summary

            print(f"fuzzy-irl run: error: no coordinator's {self.name} action server within {args.wait:g} s "
                  f"({network_summary(self.node.context.get_domain_id())})", file=sys.stderr)
            return 2
        handle = None
        try:
            handle = self.send_goal(args.wait)
            if handle is None:
                print(f"fuzzy-irl run: error: no answer from {self.name} to the goal within {args.wait:g} s",
                      file=sys.stderr)
                return 2
            response = self.result(handle, args.timeout)
        except KeyboardInterrupt:
            return self._stop(handle, "interrupted", 130)
        if response is None:
            return self._stop(handle, f"no result within --timeout {args.timeout:g} s", 1)
        return self._report(response)

    def _report(self, response) -> int:
        from action_msgs.msg import GoalStatus

        r = response.result
        if response.status == GoalStatus.STATUS_UNKNOWN:
            print(f"fuzzy-irl run: error: {self.name} refused the goal", file=sys.stderr)
            return 2
        if r.phase == "rejected":
            print(f"fuzzy-irl run: error: the coordinator refused the goal: {r.message}", file=sys.stderr)
            return 2
        print(f"run {r.run_id}: {r.phase} after {r.iterations} iterations", flush=True)
        return 0 if r.matched else 1

    def _stop(self, handle, why: str, code: int) -> int:
        """Cancel the goal (if it was sent), wait for the cancel and the result, say it in one line."""
        try:
            if handle is None and not self.sent:
                print(f"{why}: no goal was sent", file=sys.stderr, flush=True)
                return code
            handle = handle or self._known_goal()
            answered = self.cancel(handle, CANCEL_WAIT_S)
            response = self.result(handle, CANCEL_WAIT_S) if answered else None
        except KeyboardInterrupt:
            print(f"{why} again: not waiting for the cancel of the run", file=sys.stderr, flush=True)
            return code
        if response is None:
            print(f"{why}: canceled the goal, but {self.name} did not confirm within {CANCEL_WAIT_S:g} s",
                  file=sys.stderr, flush=True)
        else:
            r = response.result
            print(f"{why}: run {r.run_id or '-'} {r.phase} at iteration {r.iterations}", file=sys.stderr, flush=True)
        return code


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="fuzzy-irl run", description=__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
