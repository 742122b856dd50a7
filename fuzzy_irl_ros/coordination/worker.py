"""The learner's iteration worker: a thread that takes each job from the :class:`~.requests.RequestBook`,
computes its answer and delivers it.

One job (:meth:`IterationWorker.serve`): the run's agent (made, or restored from the state file, at the
run's first job), a snapshot of Q and the RNG, then ``compute(job, agent)``. If the simulator stops
answering (``compute`` raises :class:`SimulatorUnavailable`), Q and the RNG go back to the snapshot and the
same job is computed again every ``retry_s`` while it is still the current one; if it is superseded (a new
run or request, its run ended), Q and the RNG go back too and the worker takes the next job. An answered
job is recorded in the book, then delivered (``deliver(job, answer)``: publish, save the state).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from .learner_state import QSnapshot
from .requests import Job, RequestBook, Superseded


class SimulatorUnavailable(Exception):
    """The simulator did not answer (no session, or a lockstep request timed out)."""


class IterationWorker:
    """``agent_for(run)``: the run's Q-learner (the same object for every job of a run); ``compute(job, agent)``:
    the answer; ``deliver(job, answer)``; ``retry_s()``: seconds between retries; ``on_retry(job, exc)`` and
    ``on_error(exc)``: told about a retry and a failed job (which is then dropped until its request comes
    again); ``alive()``: False once the node shuts down (a failure then is not reported)."""

    def __init__(self, book: RequestBook, *, agent_for: Callable, compute: Callable, deliver: Callable,
                 answer_again: Callable, retry_s: Callable[[], float], on_retry: Callable, on_error: Callable,
                 alive: Callable[[], bool] = lambda: True, name: str = "learner-iterations"):
        self.book = book
        self.agent_for, self.compute, self.deliver, self.answer_again = agent_for, compute, deliver, answer_again
        self.retry_s, self.on_retry, self.on_error, self.alive = retry_s, on_retry, on_error, alive
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    def _loop(self) -> None:
        while True:
            job = self.book.next_job(self.answer_again)
            if job is None:
                return
            try:
                self.serve(job)
            except Superseded:
                continue
            except Exception as exc:  # keep the node alive; the node says it in one line
                if self.book.closing or not self.alive():
                    return  # shutting down: the job is dropped, answered after a restart
                self.on_error(exc)
                time.sleep(1.0)

    def serve(self, job: Job) -> None:
        """Compute ``job``'s answer (retrying while the simulator is unavailable) and deliver it; Superseded if the
        job stops being the current one first."""
        agent = self.agent_for(job.run)
        snapshot = QSnapshot.of(agent)
        while True:
            self.book.check_current(job)
            try:
                answer = self.compute(job, agent)
                break
            except SimulatorUnavailable as exc:
                snapshot.restore(agent)
                self.on_retry(job, exc)
                self.wait(float(self.retry_s()), job)
            except Superseded:
                snapshot.restore(agent)
                raise
        self.book.answered(job, answer)
        self.deliver(job, answer)

    def wait(self, seconds: float, job: Job) -> None:
        """Sleep ``seconds``, leaving early (Superseded) if ``job`` stops being the current one."""
        end = time.monotonic() + seconds
        while True:
            self.book.check_current(job)
            left = end - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(0.1, left))
