"""The main job: the whole IRL node graph as separate processes on a fresh loopback domain.

    fuzzy-irl demo [--out DIR] [--bag BAG] [--method fuzzy] [--rounds 30] [--max-steps 60]
                   [--demos 3] [--worlds 8] [--max-iterations 60] [--timeout 600]
    python -m fuzzy_irl_ros.graph.demo ...

Starts (each `.venv/bin/fuzzy-irl <node>` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a
ROS_DOMAIN_ID reserved for this run): simulator (lockstep, physics preset ``fast``,
``--worlds`` batch worlds), learner (same ``worlds``: with N > 1 it trains N rounds at once on
the simulator's batched lockstep, one round trip stepping all of them), coordinator (checkpoint in the output folder), recorder (poses, actions, ω, μ,
status → ``OUT/run_bag``) and finally expert_player on the bundled demo bag
(``bags/soccer_expert_demo``, rate 0 = as fast as possible). The task is the batch soccer
experiment's (experiments/soccer.py): the coordinator builds μ_E from the first ``--demos``
replayed episodes, each up to the expert's first touch of the ball, and publishes their
starts on /irl/demo_starts; the learner trains and evaluates from those starts until the
first touch; "matched" = from every demo start the greedy policy touches the ball with its
front within ceil(1.25 × the expert's steps). This process listens to
/irl/status etc. itself (an rclpy node on the same domain), prints one line per IRL
iteration, stops when the coordinator reports ``matched`` / ``failed`` or at ``--timeout``,
then SIGINTs every child (recorder last, so its bag is closed) and writes plots:
``delta_mu.png`` (‖Δμ‖ per iteration), ``omega.png`` (ω as an 18×10 heat map),
``paths.png`` (learner's greedy path vs the first demonstration), plus ``summary.json``
(with ``learner_steps_per_s``: the learner's lockstep steps/s per iteration, from its log)
and ``logs/<node>.log``.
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

NODES_ORDER = ("simulator", "learner", "coordinator", "recorder", "expert_player")
RUN_TOPICS = ("/soccer/robot_pose", "/soccer/ball_pose", "/soccer/action", "/soccer/episode",
              "/irl/reward_weights", "/irl/reward_weights_full", "/irl/status",
              "/irl/learner_feature_expectations", "/irl/expert_feature_expectations", "/irl/demo_starts")


def _exe() -> str:
    cand = Path(sys.prefix) / "bin" / "fuzzy-irl"
    return str(cand) if cand.exists() else "fuzzy-irl"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=None, help="output folder (default runs/demo_<time>)")
    p.add_argument("--bag", default=None, help="demonstration bag (default the bundled bags/soccer_expert_demo)")
    p.add_argument("--method", default="fuzzy", choices=("projection", "ensemble", "dissimilarity", "fuzzy"))
    p.add_argument("--crisp", action="store_true", help="crisp (one-hot) Q-learning and features")
    p.add_argument("--rounds", type=int, default=30, help="training rounds per IRL iteration")
    p.add_argument("--max-steps", type=int, default=60, help="steps per training round (cap; ends at the first touch)")
    p.add_argument("--max-iterations", type=int, default=60)
    p.add_argument("--demos", type=int, default=3,
                   help="demonstration episodes (up to the first touch) for μ_E and the learner's starts")
    p.add_argument("--worlds", type=int, default=8,
                   help="lockstep worlds, passed to simulator and learner (1 = single world, one step per round trip)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--physics", default="fast", choices=("config", "fast", "accurate"))
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock cap (s)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true")


def run(args) -> int:
    from ..resources import data_path
    from ..rosenv import loopback_env, release_domain_id, unique_domain_id

    out = Path(args.out or f"runs/demo_{time.strftime('%Y%m%d_%H%M%S')}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(exist_ok=True)
    bag = Path(args.bag) if args.bag else data_path("bags", "soccer_expert_demo")
    ckpt = out / "coordinator_checkpoint.json"
    if ckpt.exists():
        ckpt.unlink()
    if (out / "run_bag").exists():
        import shutil

        shutil.rmtree(out / "run_bag")
    domain = unique_domain_id()
    env = loopback_env(domain)
    os.environ.update(env)  # this process joins the same loopback domain
    fuzzy = "false" if args.crisp else "true"
    exe = _exe()
    cmds = {
        "simulator": ["-p", "mode:=lockstep", "-p", f"physics_preset:={args.physics}", "-p", "marker_rate_hz:=0.0",
                      "-p", f"worlds:={args.worlds}"],
        "learner": ["-p", f"rounds_per_iteration:={args.rounds}", "-p", f"max_steps:={args.max_steps}",
                    "-p", f"worlds:={args.worlds}",
                    "-p", f"fuzzy:={fuzzy}", "-p", f"seed:={args.seed}"],
        "coordinator": ["-p", f"method:={args.method}", "-p", f"fuzzy_features:={fuzzy}",
                        "-p", f"demo_episodes:={args.demos}", "-p", f"max_iterations:={args.max_iterations}",
                        "-p", f"checkpoint:={ckpt}", "-p", f"seed:={args.seed}"],
        "recorder": ["-p", f"output:={out / 'run_bag'}", "-p", "topics:=[" + ",".join(RUN_TOPICS) + "]"],
        "expert_player": ["-p", f"bag:={bag}", "-p", "rate:=0.0", "-p", "wait_for_subscribers:=1",
                          "-p", "wait_timeout_s:=60.0",
                          "-p", "topics:=[/soccer/robot_pose,/soccer/ball_pose,/soccer/episode,/soccer/episode_start]"],
    }
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    say(f"demo: ROS_DOMAIN_ID={domain} (loopback only), output {out}")
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    import rclpy

    rclpy.init()
    node = None
    t0 = time.monotonic()
    state = {"status": None, "history": [], "omega": None, "learner": None, "expert": None, "iters_seen": set()}
    code = 1
    try:
        for name in NODES_ORDER:
            if name == "expert_player":
                time.sleep(1.0)  # let the recorder and coordinator subscribe first
            logs[name] = open(out / "logs" / f"{name}.log", "w")
            procs[name] = subprocess.Popen([exe, name, "--ros-args", *cmds[name]], env=env,
                                           stdout=logs[name], stderr=subprocess.STDOUT)
        from fuzzy_irl_ros_msgs.msg import FeatureExpectation, IrlStatus, RewardWeights

        from ..nodes import interfaces as ifc

        node = rclpy.create_node("demo_monitor")

        def on_status(m):
            state["status"] = m
            if m.iteration > 0 and m.iteration not in state["iters_seen"]:
                state["iters_seen"].add(m.iteration)
                state["history"].append({"iteration": int(m.iteration), "delta_mu_norm": float(m.delta_mu_norm),
                                         "dissimilarity": float(m.dissimilarity), "matched": bool(m.matched),
                                         "t_s": round(time.monotonic() - t0, 2)})
                say(f"[{time.monotonic() - t0:6.1f} s] iteration {m.iteration:3d}  ‖Δμ‖={m.delta_mu_norm:.4f}  "
                    f"S={m.dissimilarity:.4f}  matched={m.matched}  phase={m.phase}")

        node.create_subscription(IrlStatus, ifc.STATUS, on_status, ifc.LATCHED)

        def on_demo_starts(m):
            from .soccer_defs import parse_demo_starts

            try:
                starts, steps = parse_demo_starts(m.data)
            except ValueError:
                return
            state["demo_starts"] = list(m.data)
            say(f"[{time.monotonic() - t0:6.1f} s] {len(starts)} demo starts, expert steps to first touch {steps}")

        from std_msgs.msg import Float64MultiArray

        node.create_subscription(Float64MultiArray, ifc.DEMO_STARTS, on_demo_starts, ifc.LATCHED)
        node.create_subscription(RewardWeights, ifc.REWARD_WEIGHTS_FULL, lambda m: state.__setitem__("omega", m), ifc.LATCHED)
        node.create_subscription(FeatureExpectation, ifc.LEARNER_MU, lambda m: state.__setitem__("learner", m), ifc.LATCHED)
        node.create_subscription(FeatureExpectation, ifc.EXPERT_MU, lambda m: state.__setitem__("expert", m), ifc.LATCHED)
        last_phase = None
        while time.monotonic() - t0 < args.timeout:
            rclpy.spin_once(node, timeout_sec=0.2)
            s = state["status"]
            if s is not None and s.phase != last_phase:
                last_phase = s.phase
                say(f"[{time.monotonic() - t0:6.1f} s] phase {s.phase}")
            if s is not None and s.phase in ("matched", "failed"):
                break
            dead = [n for n, p in procs.items() if n != "expert_player" and p.poll() is not None]
            if dead:
                say(f"node(s) exited early: {', '.join(dead)} (see {out / 'logs'})")
                break
        for _ in range(5):  # last messages (final ω / μ)
            rclpy.spin_once(node, timeout_sec=0.05)
        elapsed = time.monotonic() - t0
        s = state["status"]
        matched = s is not None and s.phase == "matched"
        code = 0 if matched else 1
    except KeyboardInterrupt:
        say("demo: interrupted")
        code = 130
    finally:
        for name in reversed(NODES_ORDER):  # recorder after the producers stop? stop producers first
            p = procs.get(name)
            if p is not None and p.poll() is None and name != "recorder":
                p.send_signal(signal.SIGINT)
        for name, p in procs.items():
            if name != "recorder":
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(5)
        rec = procs.get("recorder")
        if rec is not None and rec.poll() is None:
            rec.send_signal(signal.SIGINT)
            try:
                rec.wait(15)
            except subprocess.TimeoutExpired:
                rec.kill()
                rec.wait(5)
        for f in logs.values():
            f.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        release_domain_id(domain)
    rates = learner_steps_per_s(out / "logs" / "learner.log")
    summary = {
        "matched": code == 0,
        "iterations": int(state["status"].iteration) if state["status"] else 0,
        "phase": state["status"].phase if state["status"] else None,
        "wall_s": round(time.monotonic() - t0, 2),
        "method": args.method, "fuzzy": not args.crisp, "rounds": args.rounds, "max_steps": args.max_steps,
        "physics": args.physics, "worlds": args.worlds, "bag": str(bag), "domain_id": domain,
        "learner_steps_per_s": rates,
        "demo_starts": state.get("demo_starts"),
        "history": state["history"],
        "omega": list(state["omega"].weights) if state["omega"] is not None else None,
        "learner_xy": list(state["learner"].trajectory_xy) if state["learner"] is not None else None,
        "expert_xy": list(state["expert"].trajectory_xy) if state["expert"] is not None else None,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    rate = f", learner lockstep median {np.median(rates):.0f} steps/s ({args.worlds} worlds)" if rates else ""
    say(f"demo: {'MATCHED' if summary['matched'] else 'not matched'} (phase {summary['phase']}) after "
        f"{summary['iterations']} iterations, {summary['wall_s']:.1f} s{rate}")
    if not args.no_plots:
        from .plots import plot_run

        for path in plot_run(summary, out):
            say(f"wrote {path}")
    say(f"run bag: {out / 'run_bag'}")
    return code


def learner_steps_per_s(log: Path) -> list:
    """The learner's lockstep steps/s of each IRL iteration, from its log lines
    ("iteration i: ... lockstep N steps/s ...")."""
    import re

    try:
        text = log.read_text(errors="replace")
    except OSError:
        return []
    return [float(m) for m in re.findall(r"lockstep (\d+(?:\.\d+)?) steps/s", text)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="fuzzy-irl demo", description=__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
