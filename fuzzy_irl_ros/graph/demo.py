"""The main job: the whole IRL node graph as separate processes on a fresh loopback domain.

    fuzzy-irl demo [--task goal|paper] [--out DIR] [--bag BAG] [--method fuzzy] [--rounds N] [--max-steps N]
                   [--demos 3] [--worlds 8] [--max-iterations N] [--timeout 600]
    python -m fuzzy_irl_ros.graph.demo ...

Starts (each `.venv/bin/fuzzy-irl <node>` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a
ROS_DOMAIN_ID reserved for this run): simulator (lockstep), learner (it asks the simulator for
``--worlds`` batched-lockstep worlds), coordinator (checkpoint in the output folder), recorder (poses, ω, μ, task, status →
``OUT/run_bag``) and finally expert_player on the bundled demo bag (``bags/soccer_expert_demo``,
rate 0 = as fast as acknowledged). The task is the soccer task of :mod:`fuzzy_irl_ros.tasks.soccer`,
owned by the coordinator and sent to the learner on /irl/task:

* ``--task goal`` (default): the goal-aware state and the scoring match — the run ends when the learner's
  greedy policy puts the ball into the goal from every demonstration start within 1.5× the expert's steps.
  The learner Q-learns on the transition model of the simulator's world (``q_learning_on:=model``; the
  simulator runs the packaged world config) and rolls out on the simulator.
* ``--task paper``: the paper's state and the frontal-touch match; the learner trains in the simulator
  (physics preset ``fast``, 30 rounds × 60 steps per iteration).

This process listens to /irl/status
etc. itself (an rclpy node on the same domain), prints one line per IRL iteration, stops when the
coordinator reports ``matched`` / ``failed`` or at ``--timeout``, then SIGINTs every child (recorder
last, so its bag is closed) and writes plots: ``delta_mu.png`` (‖Δμ‖ per iteration), ``omega.png`` (ω
over angle × distance; bearing bin 0 for the goal task), ``paths.png`` (the robot's and the ball's paths of
the learner's greedy rollout and of the first demonstration, with the goal), plus
``summary.json`` (with ``learner_steps_per_s``: the learner's lockstep steps/s per iteration, from the field
``lockstep_steps_per_s`` of its answers on /irl/learner_feature_expectations) and ``logs/<node>.log``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..engine.methods import GRAPH_METHODS, methods_help

NODES_ORDER = ("simulator", "learner", "coordinator", "recorder", "expert_player")
RUN_TOPICS = ("demo/soccer/robot_pose", "demo/soccer/ball_pose", "demo/soccer/episode", "irl/task",
              "irl/reward_weights", "irl/reward_weights_full", "irl/status", "irl/learner_feature_expectations",
              "irl/expert_feature_expectations")


def _exe() -> str:
    cand = Path(sys.prefix) / "bin" / "fuzzy-irl"
    return str(cand) if cand.exists() else "fuzzy-irl"


#: what ``fuzzy-irl demo --help`` says about the network (its graph is private, whatever the environment says)
NETWORK_NOTE = ("The demo's nodes run on a ROS_DOMAIN_ID reserved for this run with "
                "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and no static peers, whatever the environment says: the "
                "graph is private to this machine. Nodes started on their own (fuzzy-irl <node>) use the "
                "environment's settings.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.epilog = NETWORK_NOTE
    p.add_argument("--out", default=None, help="output folder (default runs/demo_<time>)")
    p.add_argument("--bag", default=None, help="demonstration bag (default the bundled bags/soccer_expert_demo)")
    p.add_argument("--task", default="goal", choices=tuple(TASKS),
                   help="goal (default: goal-aware state, the run ends when the learner scores like the expert) or "
                        "paper (the paper's state and the frontal-touch match)")
    p.add_argument("--method", default="fuzzy", choices=GRAPH_METHODS,
                   help=f"IRL method (default fuzzy): {methods_help(GRAPH_METHODS)}")
    p.add_argument("--crisp", action="store_true", help="crisp (one-hot) Q-learning and features")
    p.add_argument("--rounds", type=int, default=None, help="training rounds per IRL iteration (default: the task's)")
    p.add_argument("--max-steps", type=int, default=None,
                   help="steps per training round (cap; ends at the first touch; default: the task's)")
    p.add_argument("--max-iterations", type=int, default=None, help="IRL iterations before failing (default: the task's)")
    p.add_argument("--demos", type=int, default=3,
                   help="demonstration episodes (up to the first touch) for μ_E and the learner's starts")
    p.add_argument("--worlds", type=int, default=8,
                   help="batched-lockstep worlds the learner asks the simulator for (rounds at once)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--physics", default=None, choices=("config", "fast", "accurate"),
                   help="simulator physics preset (default: the task's; the goal task's model is of 'config')")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock cap (s)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true")


#: per demo task: the coordinator's task parameters and the defaults of the options left unset
TASKS = {
    "goal": {"coordinator": {"state": "goal", "match": "score"}, "learner": {"q_learning_on": "model"},
             "rounds": 300, "max_steps": 100, "max_iterations": 150, "physics": "config"},
    "paper": {"coordinator": {}, "learner": {}, "rounds": 30, "max_steps": 60, "max_iterations": 60,
              "physics": "fast"},
}


def apply_task_defaults(args) -> None:
    """Options left unset take the demo task's values (:data:`TASKS`)."""
    for key in ("rounds", "max_steps", "max_iterations", "physics"):
        if getattr(args, key) is None:
            setattr(args, key, TASKS[args.task][key])


def run(args) -> int:
    """The demo, step by step: output folder, domain, nodes, watch the run, stop, summary and plots."""
    from ..rosenv import loopback_env, release_domain_id, unique_domain_id

    apply_task_defaults(args)

    out, bag = prepare_output(args)
    domain = unique_domain_id()
    env = loopback_env(domain)
    os.environ.update(env)  # this process joins the same loopback domain
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    say(f"demo: ROS_DOMAIN_ID={domain} (loopback only), output {out}")
    import rclpy

    rclpy.init()
    procs, logs, monitor = {}, {}, None
    t0 = time.monotonic()
    code = 1
    try:
        procs = start_nodes(node_commands(args, out, bag), env, out)
        monitor = RunMonitor(say, t0)
        code = 0 if monitor.wait(procs, args.timeout, out) == "matched" else 1
    except KeyboardInterrupt:
        say("demo: interrupted")
        code = 130
    finally:
        stop_nodes(procs)
        if monitor is not None:
            monitor.node.destroy_node()
        rclpy.try_shutdown()
        release_domain_id(domain)
    summary = write_summary(args, out, bag, domain, code, monitor, time.monotonic() - t0)
    rates = summary["learner_steps_per_s"]
    rate = f", learner lockstep median {np.median(rates):.0f} steps/s ({args.worlds} worlds)" if rates else ""
    say(f"demo: {'MATCHED' if summary['matched'] else 'not matched'} (phase {summary['phase']}) after "
        f"{summary['iterations']} iterations, {summary['wall_s']:.1f} s{rate}")
    if not args.no_plots:
        from .plots import plot_run

        for path in plot_run(summary, out):
            say(f"wrote {path}")
    say(f"run bag: {out / 'run_bag'}")
    if summary["matched"]:
        share = share_on_test_starts(out)
        if share is not None:
            say(share[0])
            summary.update(share[1])
            (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return code


def prepare_output(args) -> tuple[Path, Path]:
    """The output folder (emptied of a previous run's checkpoint, learner state and bag) and the demo bag."""
    import shutil

    from ..resources import data_path

    out = Path(args.out or f"runs/demo_{time.strftime('%Y%m%d_%H%M%S')}").resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    for stale in (out / "coordinator_checkpoint.json", out / "learner_state.json"):
        stale.unlink(missing_ok=True)
    if (out / "run_bag").exists():
        shutil.rmtree(out / "run_bag")
    return out, (Path(args.bag) if args.bag else data_path("bags", "soccer_expert_demo"))


def node_commands(args, out: Path, bag: Path) -> dict[str, list[str]]:
    """``--ros-args`` of each node: the defaults, plus the demo's options."""
    task = TASKS[args.task]
    return {
        "simulator": ["-p", f"physics_preset:={args.physics}", "-p", "marker_rate_hz:=0.0"],
        "learner": ["-p", f"rounds_per_iteration:={args.rounds}", "-p", f"max_steps:={args.max_steps}",
                    "-p", f"worlds:={args.worlds}", "-p", f"seed:={args.seed}",
                    "-p", f"state_file:={out / 'learner_state.json'}", *_params(task["learner"])],
        "coordinator": ["-p", f"method:={args.method}", "-p", f"fuzzy_features:={'false' if args.crisp else 'true'}",
                        "-p", f"demo_episodes:={args.demos}", "-p", f"max_iterations:={args.max_iterations}",
                        "-p", f"checkpoint:={out / 'coordinator_checkpoint.json'}", "-p", f"seed:={args.seed}",
                        *_params(task["coordinator"])],
        "recorder": ["-p", f"output:={out / 'run_bag'}", "-p", "topics:=[" + ",".join(RUN_TOPICS) + "]"],
        "expert_player": ["-p", f"bag:={bag}", "-p", "rate:=0.0", "-p", "wait_for_subscribers:=1",
                          "-p", "wait_timeout_s:=60.0",
                          "-p", "topics:=[/soccer/robot_pose,/soccer/ball_pose,/soccer/episode,/soccer/episode_start]"],
    }


def _params(values: dict) -> list[str]:
    return [arg for name, value in values.items() for arg in ("-p", f"{name}:={value}")]


def start_nodes(cmds: dict, env: dict, out: Path) -> dict[str, subprocess.Popen]:
    """Each node as a ``fuzzy-irl <node>`` process logging to ``out/logs/<node>.log``; the player last."""
    exe = _exe()
    procs = {}
    for name in NODES_ORDER:
        if name == "expert_player":
            time.sleep(1.0)  # let the recorder and coordinator subscribe first
        with open(out / "logs" / f"{name}.log", "w") as log:
            procs[name] = subprocess.Popen([exe, name, "--ros-args", *cmds[name]], env=env,
                                           stdout=log, stderr=subprocess.STDOUT)
    return procs


def stop_nodes(procs: dict) -> None:
    """SIGINT the producers, then the recorder (so its bag is closed after their last messages)."""
    for name, p in procs.items():
        if name != "recorder" and p.poll() is None:
            p.send_signal(signal.SIGINT)
    for name, p in procs.items():
        if name != "recorder":
            _wait_or_kill(p, 10)
    rec = procs.get("recorder")
    if rec is not None and rec.poll() is None:
        rec.send_signal(signal.SIGINT)
        _wait_or_kill(rec, 15)


def _wait_or_kill(p: subprocess.Popen, timeout: float) -> None:
    try:
        p.wait(timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(5)


class RunMonitor:
    """An rclpy node of this process that follows the run: status, ω, μ_i, μ_E and the task."""

    def __init__(self, say, t0: float):
        import rclpy
        from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, IrlTask, RewardWeights

        from ..nodes import interfaces as ifc

        self.say, self.t0 = say, t0
        self.status = None
        self.history: list[dict] = []
        self.omega = self.learner = self.expert = self.task = None
        self.steps_per_s: dict = {}  # (run id, iteration, learner) -> its answer's lockstep steps/s
        self.node = rclpy.create_node("demo_monitor")
        self.node.create_subscription(IrlStatus, ifc.STATUS, self._on_status, ifc.LATCHED)
        self.node.create_subscription(IrlTask, ifc.IRL_TASK, self._on_task, ifc.LATCHED)
        self.node.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, lambda m: setattr(self, "omega", m),
                                      ifc.LATCHED)
        self.node.create_subscription(FeatureExpectation, ifc.LEARNER_MU, self._on_answer, ifc.LATCHED_STREAM)
        self.node.create_subscription(FeatureExpectation, ifc.EXPERT_MU, lambda m: setattr(self, "expert", m),
                                      ifc.LATCHED)

    def _elapsed(self) -> str:
        return f"[{time.monotonic() - self.t0:6.1f} s]"

    def _on_status(self, m) -> None:
        self.status = m
        if m.iteration > 0 and all(h["iteration"] != m.iteration for h in self.history):
            self.history.append({"iteration": int(m.iteration), "delta_mu_norm": float(m.delta_mu_norm),
                                 "dissimilarity": float(m.dissimilarity), "matched": bool(m.matched),
                                 "t_s": round(time.monotonic() - self.t0, 2)})
            self.say(f"{self._elapsed()} iteration {m.iteration:3d}  ‖Δμ‖={m.delta_mu_norm:.4f}  "
                     f"S={m.dissimilarity:.4f}  matched={m.matched}  phase={m.phase}")

    def _on_answer(self, m) -> None:
        self.learner = m
        if m.lockstep_steps_per_s > 0:  # a re-sent answer has the same key: counted once
            self.steps_per_s[(m.run_id, int(m.iteration), m.learner)] = float(m.lockstep_steps_per_s)

    def learner_steps_per_s(self) -> list[float]:
        """The lockstep steps/s of each answer of the run the status names, in iteration order."""
        run = self.status.run_id if self.status is not None else None
        return [v for (r, _i, _n), v in sorted(self.steps_per_s.items()) if r == run]

    def _on_task(self, m) -> None:
        if self.task is None or self.task.run_id != m.run_id:
            self.say(f"{self._elapsed()} run {m.run_id}: {len(m.expert_steps)} demo starts, expert steps to first "
                     f"touch {list(m.expert_steps)}")
        self.task = m

    def wait(self, procs: dict, timeout: float, out: Path) -> str | None:
        """Spin until the run ends (the final phase), a node dies, or ``timeout``; the last phase seen."""
        import rclpy

        last_phase = None
        while time.monotonic() - self.t0 < timeout:
            rclpy.spin_once(self.node, timeout_sec=0.2)
            s = self.status
            if s is not None and s.phase != last_phase:
                last_phase = s.phase
                self.say(f"{self._elapsed()} phase {s.phase}")
            if s is not None and s.phase in ("matched", "failed"):
                break
            dead = [n for n, p in procs.items() if n != "expert_player" and p.poll() is not None]
            if dead:
                self.say(f"node(s) exited early: {', '.join(dead)} (see {out / 'logs'})")
                break
        for _ in range(5):  # the last messages (final ω / μ)
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return self.status.phase if self.status is not None else None


def write_summary(args, out: Path, bag: Path, domain: int, code: int, monitor, wall_s: float) -> dict:
    s = monitor.status if monitor is not None else None
    task = monitor.task if monitor is not None else None
    summary = {
        "matched": code == 0,
        "iterations": int(s.iteration) if s else 0,
        "phase": s.phase if s else None,
        "run_id": s.run_id if s else None,
        "wall_s": round(wall_s, 2),
        "task": args.task, "method": args.method, "fuzzy": not args.crisp, "rounds": args.rounds,
        "max_steps": args.max_steps,
        "physics": args.physics, "worlds": args.worlds, "bag": str(bag), "domain_id": domain,
        "learner_steps_per_s": monitor.learner_steps_per_s() if monitor is not None else [],
        "expert_steps": list(task.expert_steps) if task is not None else None,
        "history": monitor.history if monitor is not None else [],
        "omega": list(monitor.omega.weights) if monitor is not None and monitor.omega is not None else None,
        "grid_shape": list(task.grid_shape) if task is not None else None,
        "dimension_names": list(task.dimension_names) if task is not None else None,
        "goal": [task.goal.x, task.goal.y] if task is not None else None,
        "learner_xy": list(monitor.learner.trajectory_xy) if monitor is not None and monitor.learner else None,
        "learner_ball_xy": list(monitor.learner.ball_xy) if monitor is not None and monitor.learner else None,
        "learner_goal_steps": list(monitor.learner.rollout_goal_steps) if monitor is not None and monitor.learner
        else None,
        "expert_xy": list(monitor.expert.trajectory_xy) if monitor is not None and monitor.expert else None,
        "expert_ball_xy": list(monitor.expert.ball_xy) if monitor is not None and monitor.expert else None,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="fuzzy-irl demo", description=__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())


def share_on_test_starts(out: Path, n: int = 20) -> tuple[str, dict] | None:
    """The final policy of the demo's run and the scripted expert played out in-process from ``n`` starts of the
    soccer test set (``tasks.soccer.starts.EVAL_SETS``: starts no choice was tuned on): the learner's Q from its
    state file, the task from the coordinator's checkpoint. One line and the numbers, or None if either file is
    missing or of another run."""
    from ..coordination.checkpoint import CheckpointError, read_checkpoint, run_of_checkpoint
    from ..coordination.learner_state import LearnerStateFile
    from ..engine.qlearning import QLearningConfig
    from ..envs.soccer.config import SoccerConfig
    from ..resources import data_path
    from ..tasks.soccer.policy import soccer_agent
    from ..tasks.soccer.scoring import score_against_expert

    try:
        state = read_checkpoint(out / "coordinator_checkpoint.json")
        run = run_of_checkpoint(state, SoccerConfig.from_yaml(data_path("config", "soccer.yaml")))
        saved = LearnerStateFile(out / "learner_state.json").load()
    except (OSError, ValueError, CheckpointError):
        return None
    if saved is None or saved.run_id != run.run_id:
        return None
    task = run.task
    agent = soccer_agent(task, QLearningConfig(gamma=run.run_task.gamma), run.run_task.fuzzy, 0)
    if saved.restore_into(agent, run.run_id) is not None:
        return None
    report = score_against_expert(agent, task, n=n, eval_set="test")
    numbers = {"test_starts": n, "policy_scored": report.policy.scored, "expert_scored": report.expert.scored,
               "of_expert": report.of_expert}
    line = (f"demo: on {n} test starts it never saw, the final policy scores from {report.policy.scored:.2f}, "
            f"the expert from {report.expert.scored:.2f} ({report.of_expert:.2f} of the expert's share)")
    return line, numbers
