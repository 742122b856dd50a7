"""Nothing lost at any byte: the writers of run state (the coordinator's checkpoint, the learner's state file) are
killed with SIGKILL at many seeded random moments while they write in a loop, and every restart reads a valid
file — the last complete one or, for a kill inside a write, the one before — never half a file, and goes on from
it exactly as an undisturbed writer would. Nothing here starts ROS (the writers are forked from this process)."""

from __future__ import annotations

import json
import multiprocessing
import os
import random
import signal
import time
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import SETTINGS, episodes, evaluation

from fuzzy_irl_ros.coordination import checkpoint as ck
from fuzzy_irl_ros.coordination.learner_state import LearnerStateFile
from fuzzy_irl_ros.coordination.run import Run, task_of
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig

KILLS = 50
SEED = 20261218
_CTX = multiprocessing.get_context("fork")  # the writer starts in milliseconds, with everything imported


def _settings() -> dict:
    return {**SETTINGS, "max_iterations": 10**6}  # a run that never ends on its own


def _mu(i: int) -> list[float]:
    """The made-up learner answer to iteration ``i`` (the same in every process)."""
    return list(np.random.default_rng(i).uniform(0.0, 0.2, 180))


def _new_run(config: SoccerConfig) -> Run:
    return Run.start(task_of(config, episodes(), _settings()), _settings(), origin="goal")


def _checkpoint_writer(path: str, report) -> None:
    """Resume the checkpoint's run (or start one), then count an iteration and checkpoint it, forever; after each
    write returned, say its iteration on ``report``."""
    config = SoccerConfig()
    run = ck.run_of_checkpoint(ck.read_checkpoint(path), config) if os.path.exists(path) else _new_run(config)
    report.send(None)  # set up: the writes begin
    while True:
        run.count({"/learner": evaluation(run.task, _mu(run.expected), matched=False)})
        ck.write_checkpoint(path, run)
        report.send(run.iteration)


def _learner_state_writer(path: str, report) -> None:
    """The learner's state file: Q (a large table, so a write takes a while) and the RNG, after every iteration."""
    state_file = LearnerStateFile(path)
    saved = state_file.load()
    agent = SimpleNamespace(q=np.zeros((2160, 4)), rng=np.random.default_rng(0))
    iteration = 0
    if saved is not None:
        assert saved.restore_into(agent, "run") is None
        iteration = saved.iteration
    report.send(None)
    while True:
        iteration += 1
        agent.q += agent.rng.uniform(size=agent.q.shape)
        state_file.save("run", iteration, agent, iteration.to_bytes(4, "little"))
        report.send(iteration)


def _kill_loop(writer, path: str, check, kills: int, seed: int, write_s: float) -> dict:
    """Start ``writer``, SIGKILL it after a seeded random delay, ``check(path, reported)`` the file it left, restart
    it; ``kills`` times. The delay is drawn after the writer is set up, up to two of its writes (``write_s``). Returns counts: kills, kills that found an iteration reported complete but not yet the
    next one (a kill before, between or inside writes), restarts that went on from the file."""
    rng = random.Random(seed)
    stats = {"kills": 0, "mid_write": 0, "iterations": 0}
    reported = 0
    for _ in range(kills):
        receive, send = _CTX.Pipe(duplex=False)
        proc = _CTX.Process(target=writer, args=(path, send), daemon=True)
        proc.start()
        send.close()
        assert receive.poll(30.0) and receive.recv() is None
        time.sleep(rng.uniform(0.0, write_s * 2))
        os.kill(proc.pid, signal.SIGKILL)
        proc.join(timeout=10.0)
        assert proc.exitcode == -signal.SIGKILL
        stats["kills"] += 1
        before = reported
        while True:
            try:
                if not receive.poll():
                    break
                reported = receive.recv()
            except EOFError:
                break
        receive.close()
        if os.path.exists(path):
            found = check(path, reported)
            assert found in (reported, reported + 1), (found, reported)  # the last complete write, or the one it was in
            stats["mid_write"] += found == reported + 1
            reported = found
        stats["iterations"] += reported - before
        if reported == before:  # a loaded machine writes slower than measured: widen the window so kills span writes
            write_s *= 1.5
    return stats


def _write_time(writer, tmp_path) -> float:
    """Seconds per write of ``writer`` (over its first 5, in a scratch folder)."""
    receive, send = _CTX.Pipe(duplex=False)
    proc = _CTX.Process(target=writer, args=(str(tmp_path / "timing" / "state.json"), send), daemon=True)
    proc.start()
    send.close()
    assert receive.poll(30.0) and receive.recv() is None
    t0 = time.monotonic()
    for _ in range(5):
        assert receive.poll(30.0)
        receive.recv()
    elapsed = (time.monotonic() - t0) / 5
    os.kill(proc.pid, signal.SIGKILL)
    proc.join(timeout=10.0)
    receive.close()
    return elapsed


def _leftover_temps(path: str) -> list[str]:
    folder = os.path.dirname(path)
    return [n for n in os.listdir(folder) if n.endswith(".tmp")]


@pytest.mark.slow
def test_a_checkpoint_writer_killed_at_random_moments_always_leaves_a_valid_checkpoint(tmp_path):
    config = SoccerConfig()
    undisturbed, omegas = _new_run(config), {}

    def omega_at(i: int):
        while undisturbed.iteration < i:
            undisturbed.count({"/learner": evaluation(undisturbed.task, _mu(undisturbed.expected), matched=False)})
            omegas[undisturbed.iteration] = undisturbed.loop.omega.copy()
        return omegas[i]

    def check(path, reported):
        with open(path) as f:
            json.load(f)  # a whole JSON document, never half a file
        run = ck.run_of_checkpoint(ck.read_checkpoint(path), config)
        assert np.array_equal(run.loop.omega, omega_at(run.iteration))  # and the state the undisturbed run had
        return run.iteration

    path = str(tmp_path / "coordinator" / "checkpoint.json")
    stats = _kill_loop(_checkpoint_writer, path, check, KILLS, SEED, _write_time(_checkpoint_writer, tmp_path))
    print(f"checkpoint writer: {stats['kills']} SIGKILLs, {stats['iterations']} iterations checkpointed, "
          f"{stats['mid_write']} kills after a rename before its report, {len(_leftover_temps(path))} temporary files "
          "of killed writes")
    assert stats["kills"] >= 50 and stats["iterations"] >= KILLS // 10
    ck.write_checkpoint(path, ck.run_of_checkpoint(ck.read_checkpoint(path), config))
    assert _leftover_temps(path) == []  # the next write removes what the killed writes left


@pytest.mark.slow
def test_a_learner_state_writer_killed_at_random_moments_always_leaves_a_valid_state_file(tmp_path):
    agent = SimpleNamespace(q=np.zeros((2160, 4)), rng=np.random.default_rng(0))
    qs = {0: agent.q.copy()}

    def q_at(i: int):
        while max(qs) < i:
            agent.q += agent.rng.uniform(size=agent.q.shape)
            qs[max(qs) + 1] = agent.q.copy()
        return qs[i]

    def check(path, reported):
        with open(path) as f:
            json.load(f)
        saved = LearnerStateFile(path).load()
        assert np.array_equal(saved.snapshot.q, q_at(saved.iteration))  # Q is exactly what that many iterations made
        assert saved.run_id == "run"
        assert int.from_bytes(saved.answer, "little") == saved.iteration
        return saved.iteration

    path = str(tmp_path / "learner" / "learner_state.json")
    stats = _kill_loop(_learner_state_writer, path, check, KILLS, SEED + 1, _write_time(_learner_state_writer, tmp_path))
    print(f"learner state writer: {stats['kills']} SIGKILLs, {stats['iterations']} iterations saved, "
          f"{stats['mid_write']} kills after a rename before its report, {len(_leftover_temps(path))} temporary files "
          "of killed writes")
    assert stats["kills"] >= 50 and stats["iterations"] >= KILLS // 10
    saved = LearnerStateFile(path).load()
    LearnerStateFile(path).save("run", saved.iteration, agent, saved.answer)
    assert _leftover_temps(path) == []
