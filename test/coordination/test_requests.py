"""coordination.requests, .worker and .learner_state: the learner's bookkeeping, its iteration thread, its Q
snapshots and its state file — with a made-up agent and compute step, no simulator, no DDS."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fuzzy_irl_ros.coordination.learner_state import LearnerStateFile, QSnapshot
from fuzzy_irl_ros.coordination.requests import Offer, RequestBook, Superseded
from fuzzy_irl_ros.coordination.run import RunTask
from fuzzy_irl_ros.coordination.worker import IterationWorker, SimulatorUnavailable


@pytest.fixture
def runs(task):
    return RunTask("r1", "fuzzy", 0.9, True, task), RunTask("r2", "fuzzy", 0.9, True, task, warm_start=False)


W = [0.0] * 180


def test_requests_of_the_run_count_and_others_are_refused(runs):
    book = RequestBook()
    r1, _ = runs
    assert book.offer("r1", 1, W).offer is Offer.NEW  # before the task: taken (checked against the task later)
    assert book.set_task(r1) and not book.set_task(r1)  # the same run's task again changes nothing
    assert book.offer("zz", 1, W).offer is Offer.FOREIGN_RUN
    assert book.offer("r1", 0, W).offer is Offer.ITERATION_0
    got = book.offer("r1", 2, W[:-1])
    assert got.offer is Offer.BAD_WEIGHTS and got.problem == "179 values, expected 180" and not got.taken
    assert book.offer("r1", 2, [float("nan")] + W[1:]).problem == "1 NaN/inf value(s)"
    assert book.offer("r1", 1, W).offer is Offer.IN_PROGRESS  # re-sent while being worked on


def test_the_job_is_the_current_runs_unanswered_latest_request(runs):
    book = RequestBook()
    r1, r2 = runs
    book.set_task(r1)
    book.offer("r1", 1, W)
    job = book.next_job(answer_again=pytest.fail, poll_s=0.01)
    assert (job.run.run_id, job.request.iteration) == ("r1", 1)
    book.check_current(job)
    book.offer("r1", 2, W)  # a newer request supersedes it
    with pytest.raises(Superseded):
        book.check_current(job)
    job = book.next_job(answer_again=pytest.fail, poll_s=0.01)
    book.answered(job, "answer-2")
    again = []
    assert book.offer("r1", 2, W).offer is Offer.ANSWER_AGAIN  # answered already (perhaps before a restart)
    threading.Timer(0.2, book.close).start()
    assert book.next_job(answer_again=again.append, poll_s=0.01) is None and again == ["answer-2"]


def test_a_run_that_ended_or_a_new_run_supersedes_the_job(runs):
    book = RequestBook()
    r1, r2 = runs
    book.set_task(r1)
    book.offer("r1", 1, W)
    job = book.next_job(answer_again=pytest.fail, poll_s=0.01)
    assert book.end_run("r1") and not book.end_run("r1")
    with pytest.raises(Superseded):
        book.check_current(job)
    book.set_task(r2)
    with pytest.raises(Superseded):
        book.check_current(job)
    book.offer("r2", 1, W)
    assert book.next_job(answer_again=pytest.fail, poll_s=0.01).run is r2


class Agent:
    """What the worker needs of a Q-learner: q and rng."""

    def __init__(self, seed=0):
        self.q = np.zeros((4, 2))
        self.rng = np.random.default_rng(seed)


def _worker(book, compute, delivered, errors=None):
    agents = {}

    def agent_for(run):
        return agents.setdefault(run.run_id, Agent())

    w = IterationWorker(book, agent_for=agent_for, compute=compute, deliver=lambda job, a: delivered.append(a),
                        answer_again=delivered.append, retry_s=lambda: 0.01, on_retry=lambda job, exc: None,
                        on_error=(errors if errors is not None else []).append)
    return w, agents


def _learn(job, agent):
    """A deterministic 'iteration': Q and the RNG move; the answer is what they became."""
    agent.q += agent.rng.random(agent.q.shape)
    return (job.request.iteration, float(agent.q.sum()))


def test_a_simulator_fault_mid_iteration_gives_the_same_answer_as_none(runs):
    """The retried iteration starts from the snapshot: Q and the RNG as before the failed attempt."""
    r1, _ = runs
    results = []
    for fail_first in (False, True):
        book = RequestBook()
        book.set_task(r1)
        book.offer("r1", 1, W)
        attempts = []

        def compute(job, agent):
            attempts.append(1)
            answer = _learn(job, agent)  # Q and the RNG change ...
            if fail_first and len(attempts) == 1:
                raise SimulatorUnavailable("lockstep request timed out")  # ... and then the simulator is gone
            return answer

        delivered = []
        w, agents = _worker(book, compute, delivered)
        w.serve(book.next_job(answer_again=pytest.fail, poll_s=0.01))
        results.append((delivered, agents["r1"].q.copy(), len(attempts)))
    (a, qa, na), (b, qb, nb) = results
    assert (na, nb) == (1, 2) and a == b and np.array_equal(qa, qb)


def test_a_superseded_job_leaves_q_as_it_was_and_the_next_job_runs(runs):
    r1, _ = runs
    book = RequestBook()
    book.set_task(r1)
    book.offer("r1", 1, W)
    delivered = []

    def compute(job, agent):
        agent.q += 1.0
        if job.request.iteration == 1:
            book.offer("r1", 2, W)  # a new request while iteration 1 is computed
            book.check_current(job)
        return job.request.iteration

    w, agents = _worker(book, compute, delivered)
    w.start()
    deadline = time.monotonic() + 5
    while delivered != [2] and time.monotonic() < deadline:
        time.sleep(0.01)
    book.close()
    w.join(2)
    assert delivered == [2] and np.all(agents["r1"].q == 1.0)  # iteration 1's change undone, iteration 2's kept


def test_a_failing_iteration_is_reported_and_the_worker_lives_on(runs):
    r1, _ = runs
    book = RequestBook()
    book.set_task(r1)
    book.offer("r1", 1, W)
    errors, delivered = [], []

    def compute(job, agent):
        if job.request.iteration == 1:
            raise KeyError("boom")
        return "ok"

    w, _ = _worker(book, compute, delivered, errors)
    w.start()
    deadline = time.monotonic() + 5
    while not errors and time.monotonic() < deadline:
        time.sleep(0.01)
    book.offer("r1", 2, W)
    while not delivered and time.monotonic() < deadline + 5:
        time.sleep(0.01)
    book.close()
    w.join(3)
    assert [type(e) for e in errors] == [KeyError] and delivered == ["ok"]


def test_the_state_file_round_trips_and_restores_q_and_the_rng(tmp_path):
    agent = Agent(3)
    agent.q[:] = np.arange(8).reshape(4, 2)
    agent.rng.random(5)
    f = LearnerStateFile(tmp_path / "d" / "learner_state.json")
    assert f.load() is None
    f.save("r1", 4, agent, b"\x00answer\xff")
    saved = f.load()
    assert (saved.run_id, saved.iteration, saved.answer) == ("r1", 4, b"\x00answer\xff")
    fresh = Agent(99)
    assert saved.restore_into(fresh, "r2") == "it is of run r1"
    assert saved.restore_into(Agent(), "r1") is None
    other = Agent()
    other.q = np.zeros((3, 2))
    assert "shape" in saved.restore_into(other, "r1")
    fresh = Agent(99)
    assert saved.restore_into(fresh, "r1") is None
    assert np.array_equal(fresh.q, agent.q) and fresh.rng.random() == agent.rng.random()


@pytest.mark.parametrize("text", ["{", "[]", '{"run_id": "r", "iteration": 1, "q": [[0]], "rng": {}}',
                                  '{"run_id": "r", "iteration": 1, "q": [0, 1], "rng": {}, "answer": ""}',
                                  '{"run_id": "r", "iteration": 1, "q": [[0]], "rng": {}, "answer": "%%%"}'])
def test_a_corrupt_state_file_says_why(tmp_path, text):
    path = tmp_path / "learner_state.json"
    path.write_text(text)
    with pytest.raises(ValueError):
        LearnerStateFile(path).load()


def test_a_snapshot_restores_q_and_the_rng():
    agent = Agent(1)
    snap = QSnapshot.of(agent)
    expected = agent.rng.random()
    agent.q += 5
    snap.restore(agent)
    assert np.all(agent.q == 0) and agent.rng.random() == expected
