"""The node graph as a user assembles it: the four `ros2 run` commands with default parameters, in any start
order, reach `matched`; a `kill -9` and restart of the simulator, the learner or the coordinator mid-run heals
by itself, and the run counts every iteration exactly once.

Each test runs its own loopback domain and ROS_HOME. The lockstep run is deterministic for the seeds (the
world count is negotiated, the learner restores Q and its RNG after a fault, the coordinator resumes from its
checkpoint), so a disturbed run must match at the same iteration as an undisturbed one.
"""

from __future__ import annotations

import random
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fuzzy_irl_ros.resources import data_path
from ros_support import interrupt

ROOT = Path(__file__).resolve().parents[2]
BAG = data_path("bags", "soccer_expert_demo")


def readme_block(heading: str) -> str:
    text = (ROOT / "README.md").read_text()
    return text.split(heading, 1)[1].split("```bash", 1)[1].split("```", 1)[0]


def readme_commands() -> dict[str, list[str]]:
    """The README's "Assemble the graph yourself" commands, exactly as printed: node name → argv."""
    block = readme_block("### Assemble the graph yourself")
    commands = {}
    for line in block.splitlines():
        if line.startswith(".venv/bin/"):
            argv = shlex.split(line)
            argv[0] = str(Path(sys.prefix) / "bin" / Path(argv[0]).name)  # the venv running the tests
            commands[Path(argv[0]).name] = argv
        else:
            assert not line.strip() or line.startswith("export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "), line
    return commands


COMMANDS = readme_commands()
pytestmark = [pytest.mark.ros, pytest.mark.skipif(not BAG.exists(), reason="bundled demo bag missing")]


def test_readme_lists_the_four_nodes_with_defaults():
    assert list(COMMANDS) == ["simulator", "learner", "coordinator", "expert_player"]
    assert [len(argv) for argv in COMMANDS.values()] == [1, 1, 1, 4]  # no parameters but the bag


class Graph:
    """Processes of one graph, and a monitor node that follows /irl/status."""

    def __init__(self, env: dict, folder: Path, namespace: str = "", extra: tuple = (), ctx_node=None):
        import rclpy
        from fuzzy_irl_ros_msgs.msg import IrlStatus
        from rclpy.context import Context

        from fuzzy_irl_ros.nodes import interfaces as ifc

        self.env, self.folder, self.namespace = env, folder, namespace
        self.ros_args = (["-r", f"__ns:={namespace}"] if namespace else []) + list(extra)
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, list[Path]] = {}
        self.status = []
        self.counted_at: dict[int, float] = {}  # iteration -> monotonic time it was first reported
        self.owns_node = ctx_node is None
        if self.owns_node:
            from rclpy.executors import SingleThreadedExecutor

            self.ctx = Context()
            rclpy.init(context=self.ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
            self.node = rclpy.create_node("graph_test", context=self.ctx)
            self.ex = SingleThreadedExecutor(context=self.ctx)
            self.ex.add_node(self.node)
        else:
            self.ctx, self.node, self.ex = ctx_node
        topic = f"{namespace}/{ifc.STATUS}" if namespace else ifc.STATUS
        self.node.create_subscription(IrlStatus, topic, self._on_status, ifc.LATCHED)

    def _on_status(self, m) -> None:
        self.status.append(m)
        if m.iteration and m.iteration not in self.counted_at:
            self.counted_at[m.iteration] = time.monotonic()

    def start(self, name: str) -> float:
        log = self.folder / f"{self.namespace.strip('/') or 'root'}_{name}_{len(self.logs.get(name, []))}.log"
        self.logs.setdefault(name, []).append(log)
        argv = list(getattr(self, "commands", COMMANDS)[name])
        if self.ros_args:
            argv += ([] if "--ros-args" in argv else ["--ros-args"]) + self.ros_args
        with open(log, "w") as f:
            self.procs[name] = subprocess.Popen(argv, env=self.env, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
        return time.monotonic()

    def kill(self, name: str) -> None:
        p = self.procs[name]
        p.send_signal(signal.SIGKILL)
        p.wait(10)

    def text(self, name: str) -> str:
        return "".join(log.read_text() for log in self.logs.get(name, []))

    def spin_until(self, cond, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.1)
            if cond():
                return True
            dead = [n for n, p in self.procs.items() if n != "expert_player" and p.poll() is not None]
            assert not dead, f"{dead} exited: {[self.text(n)[-2000:] for n in dead]}"
        return False

    @property
    def phase(self):
        return self.status[-1].phase if self.status else None

    @property
    def iteration(self) -> int:
        return self.status[-1].iteration if self.status else 0

    def close(self) -> None:
        interrupt(self.procs.values())
        if self.owns_node:
            self.ex.shutdown()
            self.node.destroy_node()
            self.ctx.try_shutdown()


@pytest.fixture
def graph(fresh_ros_env, tmp_path):
    g = Graph(fresh_ros_env, tmp_path)
    try:
        yield g
    finally:
        g.close()


def _iterations_counted_once(g: Graph) -> list[int]:
    """The iterations the run counted, in order: the coordinator's checkpointed IrlLoop history (written before
    anything is published about an iteration, and carried over by a restarted coordinator)."""
    import json

    home = Path(g.env["ROS_HOME"]) / "fuzzy_irl_ros" / g.namespace.strip("/") / "coordinator"
    state = json.loads((home / "checkpoint.json").read_text())
    return [int(r["iteration"]) for r in state["loop"]["history"]]


def _logged_iterations(g: Graph) -> list[int]:
    import re

    return [int(m) for m in re.findall(r"\]: iteration (\d+): ‖", g.text("coordinator"))]


#: measured: the default graph matches at this iteration (deterministic); the bound leaves room for none
MATCH_BOUND_S = 240.0


def _run_to_match(g: Graph) -> int:
    assert g.spin_until(lambda: g.phase in ("matched", "failed"), MATCH_BOUND_S), (
        f"phase {g.phase} at iteration {g.iteration}\n{g.text('learner')[-3000:]}")
    assert g.phase == "matched", g.text("coordinator")[-3000:]
    counted = _iterations_counted_once(g)
    assert counted == list(range(1, g.iteration + 1)), counted  # none lost, none twice
    logged = _logged_iterations(g)  # a SIGKILL may fall between an iteration's checkpoint and its log line
    assert len(logged) == len(set(logged)) and set(logged) <= set(counted), logged
    return g.iteration


def _start_all(g: Graph, order=tuple(COMMANDS)) -> None:
    for name in order:
        g.start(name)
        time.sleep(0.5)


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    """The iteration at which the default graph, started in the README's order and left alone, matches."""
    from fuzzy_irl_ros.rosenv import loopback_env, release_domain_id, unique_domain_id

    folder = tmp_path_factory.mktemp("undisturbed")
    domain = unique_domain_id()
    g = Graph({**loopback_env(domain), "ROS_HOME": str(folder / "ros_home")}, folder)
    try:
        _start_all(g)
        return _run_to_match(g)
    finally:
        g.close()
        release_domain_id(domain)


@pytest.mark.slow
def test_default_commands_in_any_order_reach_matched(graph, undisturbed):
    order = list(COMMANDS)
    seed = random.randrange(1000)
    random.Random(seed).shuffle(order)
    print(f"start order (shuffle seed {seed}): {order}")
    _start_all(graph, order)
    it = _run_to_match(graph)
    assert "session" in graph.text("learner") and "worlds" in graph.text("learner")
    assert it == undisturbed, f"order {order} matched at {it}, the README order at {undisturbed}"
    # then the README's "start, follow and stop runs" commands against the same graph
    for line in readme_block("### Start, follow and stop runs").splitlines():
        if not line.startswith(".venv/bin/"):
            continue
        argv = shlex.split(line)
        argv[0] = str(Path(sys.prefix) / "bin" / Path(argv[0]).name)
        out = subprocess.run(argv, env=graph.env, cwd=ROOT, capture_output=True, text=True, timeout=300)
        print(out.stdout[-2000:])
        assert "iteration   1" in out.stdout, (line, out.stdout, out.stderr)
        assert f"matched after {undisturbed} iterations" in out.stdout and out.returncode == 0, (line, out.stdout)


#: a restarted node is up and the run counts its next iteration within this (the issue's 10 s, plus the one
#: iteration that must then run from its start: < 2 s here)
RECOVERY_S = 12.0


@pytest.mark.slow
@pytest.mark.parametrize("victim", ["simulator", "learner", "coordinator"])
def test_kill_9_and_restart_heals_without_losing_or_repeating_an_iteration(graph, undisturbed, victim):
    _start_all(graph)
    assert graph.spin_until(lambda: graph.iteration >= 3, 120), graph.text("coordinator")[-2000:]
    graph.kill(victim)
    killed_at_iteration = graph.iteration
    time.sleep(1.0)
    up = graph.start(victim)
    assert graph.spin_until(lambda: graph.iteration > killed_at_iteration + 1 or graph.phase == "matched", 60), (
        f"no progress after restarting the {victim}\n{graph.text('learner')[-3000:]}")
    nxt = min(t for i, t in graph.counted_at.items() if i > killed_at_iteration)
    recovery = nxt - up
    print(f"{victim}: killed at iteration {killed_at_iteration}, next iteration counted {recovery:.1f} s after "
          "the restart")
    assert recovery <= RECOVERY_S, f"{victim}: {recovery:.1f} s from restart to the next counted iteration"
    it = _run_to_match(graph)
    assert it == undisturbed, f"a {victim} restart changed the run: matched at {it}, undisturbed at {undisturbed}"
    if victim == "coordinator":
        assert "resumed run" in graph.text("coordinator")
    if victim == "learner":
        assert "continuing from the state after iteration" in graph.text("learner")


@pytest.mark.slow
def test_foreign_publishers_change_nothing(graph, undisturbed):
    """While the default graph runs, another participant publishes valid-looking messages on every input:
    actions on /soccer/action, batched actions of a made-up session, a plain ω, a request and an answer of another
    run, and answers of this run with iteration 0 or from the future. The run matches at the undisturbed
    iteration, and each kind is warned about once."""
    from fuzzy_irl_ros_msgs.msg import BatchAction, FeatureExpectation, RewardWeights
    from std_msgs.msg import Float64MultiArray, UInt8

    from fuzzy_irl_ros.nodes import interfaces as ifc

    _start_all(graph)
    assert graph.spin_until(lambda: graph.iteration >= 1, 120)
    node = graph.node
    pubs = {"action": node.create_publisher(UInt8, ifc.ACTION, ifc.RELIABLE_STREAM),
            "batch": node.create_publisher(BatchAction, ifc.BATCH_ACTION, ifc.RELIABLE_STREAM),
            "omega": node.create_publisher(Float64MultiArray, ifc.REWARD_WEIGHTS, ifc.LATCHED),
            "request": node.create_publisher(RewardWeights, ifc.REWARD_WEIGHTS_FULL, ifc.LATCHED),
            "mu": node.create_publisher(FeatureExpectation, ifc.LEARNER_MU, ifc.LATCHED)}
    run = graph.status[-1].run_id

    def answer(run_id, iteration):
        return FeatureExpectation(source="learner", run_id=run_id, iteration=iteration, mu=[1.0] * 180,
                                  matched=True, rollout_steps=[1, 1, 1], rollout_touched=[True] * 3,
                                  rollout_final_cells=[0, 0, 0])

    for k in range(20):
        pubs["action"].publish(UInt8(data=k % 4))
        pubs["batch"].publish(BatchAction(session=12345, request=k + 1, codes=[0] * 8))
        graph.ex.spin_once(timeout_sec=0.05)
    pubs["omega"].publish(Float64MultiArray(data=[5.0] * 180))
    pubs["request"].publish(RewardWeights(run_id="f" * 16, iteration=graph.iteration + 1, weights=[5.0] * 180))
    for msg in (answer("f" * 16, graph.iteration + 1), answer(run, 0), answer(run, graph.iteration + 5)):
        pubs["mu"].publish(msg)
        graph.ex.spin_once(timeout_sec=0.05)
    it = _run_to_match(graph)
    assert it == undisturbed, f"matched at {it} with foreign publishers, undisturbed at {undisturbed}"
    sim, lrn, crd = graph.text("simulator"), graph.text("learner"), graph.text("coordinator")
    assert sim.count("of session 0x0000000000003039") == 1  # 20 foreign batch actions, one warning
    assert crd.count("a foreign ω on /irl/reward_weights") == 1
    assert lrn.count(f"rejected reward weights for run '{'f' * 16}'") == 1
    assert crd.count(f"another publisher sends requests for run '{'f' * 16}'") == 1
    assert crd.count(f"belongs to run '{'f' * 16}'") == 1 and crd.count("iteration 0 (iterations count from 1)") == 1
    assert crd.count("was never requested") == 1


@pytest.mark.slow
def test_two_graphs_share_a_domain_under_namespaces(graph, undisturbed):
    """`-r __ns:=/robot1` moves a node's whole interface: two complete graphs run side by side in one domain and
    each matches at the undisturbed iteration (their runs, checkpoints and lockstep sessions never mix)."""
    g2 = Graph(graph.env, graph.folder, "/robot2", ctx_node=(graph.ctx, graph.node, graph.ex))
    g1 = Graph(graph.env, graph.folder, "/robot1", ctx_node=(graph.ctx, graph.node, graph.ex))
    try:
        for name in COMMANDS:
            g1.start(name)
            g2.start(name)
            time.sleep(0.5)
        assert graph.spin_until(lambda: g1.phase == "matched" and g2.phase == "matched", 2 * MATCH_BOUND_S), (
            g1.phase, g1.iteration, g2.phase, g2.iteration)
        assert (g1.iteration, g2.iteration) == (undisturbed, undisturbed)
        assert g1.status[-1].run_id != g2.status[-1].run_id
        assert not graph.status  # nothing on the root namespace's /irl/status
        home = Path(graph.env["ROS_HOME"]) / "fuzzy_irl_ros"
        assert (home / "robot1" / "coordinator" / "checkpoint.json").exists()
        assert (home / "robot2" / "learner" / "learner_state.json").exists()
    finally:
        g1.close()
        g2.close()


@pytest.mark.slow
def test_use_sim_time_on_every_node(fresh_ros_env, tmp_path, undisturbed):
    """Every node with `-p use_sim_time:=true`: the timers run on the wall clock (sim time moves only while the
    simulator steps) and the run matches as usual; the batch steps move sim time, so the run's messages carry a
    moving stamp (before, every stamp was 0 in batched mode)."""
    from fuzzy_irl_ros.nodes import interfaces as ifc

    g = Graph(fresh_ros_env, tmp_path, extra=("-p", "use_sim_time:=true"))
    try:
        _start_all(g)
        assert _run_to_match(g) == undisturbed
        assert "use_sim_time" not in g.text("coordinator")  # no complaint about the parameter
        stamps = [ifc.stamp_ns(m.header.stamp) for m in g.status if m.iteration > 0]
        assert stamps and stamps[-1] > 0 and stamps == sorted(stamps), stamps[-5:]
    finally:
        g.close()


@pytest.mark.slow
def test_real_time_recording_reaches_matched(graph):
    """The README's commands with the shipped real-time demonstration (poses every 20 ms, recorded with our recorder):
    the coordinator finds the rate, resamples to the 0.1 s control period, and the run matches."""
    realtime = data_path("bags", "soccer_expert_realtime")
    COMMANDS_RT = dict(COMMANDS, expert_player=[a.replace("bags/soccer_expert_demo", str(realtime))
                                                for a in COMMANDS["expert_player"]])
    graph.commands = COMMANDS_RT
    _start_all(graph)
    it = _run_to_match(graph)
    log = graph.text("coordinator")
    assert "demonstrations recorded at 50 Hz" in log and "steps [27, 17, 44]" in log, log[-2000:]
    print(f"real-time demonstration: matched at iteration {it}")


#: coordinator SIGKILLs at seeded random moments inside iterations (test below)
COORDINATOR_KILLS, KILL_SEED = 2, 22


@pytest.mark.slow
def test_the_coordinator_killed_inside_iterations_resumes_from_a_valid_checkpoint(graph, undisturbed):
    """kill -9 of the coordinator a seeded random fraction of an iteration after a count (inside the next
    iteration, not on its boundary), twice: each restart reads a whole checkpoint of this run — the last count, or
    the one being made when it died — resumes from it, and the run matches at the undisturbed iteration, every
    iteration counted once."""
    from fuzzy_irl_ros.coordination.checkpoint import read_checkpoint

    rng = random.Random(KILL_SEED)
    checkpoint = Path(graph.env["ROS_HOME"]) / "fuzzy_irl_ros" / "coordinator" / "checkpoint.json"
    kills = []
    _start_all(graph)
    for k in range(COORDINATOR_KILLS):
        target = 2 + 3 * k  # spread over the run
        assert graph.spin_until(lambda: graph.iteration >= target, 120), graph.text("coordinator")[-2000:]
        at = graph.counted_at[graph.iteration]
        per_iteration = (at - min(graph.counted_at.values())) / max(1, graph.iteration - 1) or 1.0
        graph.spin_until(lambda: False, max(0.0, at + rng.uniform(0.0, per_iteration) - time.monotonic()))
        reported = graph.iteration
        graph.kill("coordinator")
        state = read_checkpoint(checkpoint)  # what the restart reads: a whole file (json.load), this version
        done = len(state["loop"]["history"])
        assert done in (reported, reported + 1), (done, reported)
        kills.append((round(time.monotonic() - at, 2), reported, done))
        graph.start("coordinator")
        assert graph.spin_until(lambda: graph.text("coordinator").count("resumed run") == k + 1, 30), (
            graph.text("coordinator")[-2000:])
        assert f"iteration {done} done" in graph.text("coordinator").split("resumed run")[-1]
    it = _run_to_match(graph)
    print(f"coordinator SIGKILLs (s after the last count, iterations reported, checkpointed): {kills}; matched at "
          f"{it}, undisturbed {undisturbed}")
    assert it == undisturbed, f"coordinator kills changed the run: matched at {it}, undisturbed at {undisturbed}"
