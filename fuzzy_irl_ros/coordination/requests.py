"""The learner's bookkeeping: the current run, the latest request, the last answer, the runs that ended.

Messages come in on the executor's thread (:meth:`RequestBook.set_task`, :meth:`~RequestBook.offer`,
:meth:`~RequestBook.end_run`); the iteration worker takes jobs on its own (:meth:`~RequestBook.next_job`)
and checks while it works that its job is still the current one (:meth:`~RequestBook.check_current`). The
rules:

* a task with a new run id makes that run the current one; the same run's task again changes nothing;
* a request counts if it is of the current run (or no run is known yet), its iteration is not 0 and ω has
  the run's length and finite values (before the task: finite values; the task then drops it if its length
  is not the run's) (:class:`Offer` says why not); a request for the iteration being
  worked on changes nothing (the coordinator re-sends until answered), one for the iteration answered last
  is answered again (perhaps after a restart: the answer comes from the state file), any other replaces
  the latest request;
* the job is the current run's latest request, while that run has not ended and the request is not
  answered.
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .run import RunTask
from .vectors import vector_check


#: ended runs remembered besides the current one (a stream of statuses of made-up runs cannot grow memory)
DONE_RUNS_KEPT = 256


class Superseded(Exception):
    """The job being worked on is no longer the current one (a new run or request, its run ended, closing)."""


@dataclass(frozen=True)
class Request:
    run_id: str
    iteration: int
    omega: np.ndarray

    @property
    def key(self) -> tuple[str, int]:
        return self.run_id, self.iteration


@dataclass(frozen=True)
class Job:
    run: RunTask
    request: Request


class Offer(enum.Enum):
    NEW = "new"  # the latest request now: the worker takes it
    IN_PROGRESS = "in progress"  # re-sent while it is being worked on: nothing changes
    ANSWER_AGAIN = "answer again"  # the one answered last: its answer is published again
    FOREIGN_RUN = "foreign run"  # another run's
    ITERATION_0 = "iteration 0"  # iterations count from 1
    BAD_WEIGHTS = "bad weights"  # wrong length, NaN or inf


@dataclass(frozen=True)
class OfferResult:
    offer: Offer
    problem: str = ""  # BAD_WEIGHTS: what is wrong with ω
    kind: str = ""  # BAD_WEIGHTS: the kind of problem (length, non-finite)

    @property
    def taken(self) -> bool:
        return self.offer in (Offer.NEW, Offer.IN_PROGRESS, Offer.ANSWER_AGAIN)


class RequestBook:
    def __init__(self) -> None:
        self._cv = threading.Condition()
        self.run: RunTask | None = None  # the current run (from the task)
        self.request: Request | None = None  # the latest valid request
        self.done_runs: dict[str, None] = {}  # the runs whose status said they ended (the newest DONE_RUNS_KEPT)
        self.answer: tuple[str, int, object] | None = None  # (run id, iteration, answer) of the last answered request
        self._resend = False
        self.closing = False

    # ------------------------------------------------------------------ messages in
    def set_task(self, run: RunTask) -> bool:
        """Make ``run`` the current run; False if it already was (the coordinator re-publishes its task)."""
        with self._cv:
            if self.run is not None and self.run.run_id == run.run_id:
                return False
            req = self.request
            if req is not None and req.run_id == run.run_id and len(req.omega) != run.n_features:
                self.request = None  # came before the task, with another length: never a job
            self.run = run
            self._cv.notify_all()
            return True

    def offer(self, run_id: str, iteration: int, weights) -> OfferResult:
        """A request received: whether it counts and what it changes."""
        with self._cv:
            run = self.run
            if run is not None and run_id != run.run_id:
                return OfferResult(Offer.FOREIGN_RUN)
            if int(iteration) == 0:
                return OfferResult(Offer.ITERATION_0)
            problem = vector_check(list(weights), run.n_features if run is not None else len(weights))
            if problem is not None:
                return OfferResult(Offer.BAD_WEIGHTS, problem.text, problem.kind)
            key = (str(run_id), int(iteration))
            if self.answer is not None and self.answer[:2] == key:
                self._resend = True
                verdict = Offer.ANSWER_AGAIN
            elif self.request is not None and self.request.key == key:
                return OfferResult(Offer.IN_PROGRESS)
            else:
                verdict = Offer.NEW
            self.request = Request(*key, np.asarray(weights, dtype=np.float64))
            self._cv.notify_all()
            return OfferResult(verdict)

    def end_run(self, run_id: str) -> bool:
        """The run's status said it ended; True the first time."""
        with self._cv:
            if not run_id or run_id in self.done_runs:
                return False
            self.done_runs[run_id] = None
            if len(self.done_runs) > DONE_RUNS_KEPT:  # a stream of statuses of made-up runs cannot grow memory
                current = self.run.run_id if self.run is not None else None
                del self.done_runs[next(r for r in self.done_runs if r != current)]
            self._cv.notify_all()
            return True

    def restore_answer(self, run_id: str, iteration: int, answer) -> None:
        """The answer given before a restart (from the state file), to give again if asked."""
        with self._cv:
            self.answer = (str(run_id), int(iteration), answer)

    def close(self) -> None:
        with self._cv:
            self.closing = True
            self._cv.notify_all()

    # ------------------------------------------------------------------ the worker's side
    def next_job(self, answer_again: Callable[[object], None], poll_s: float = 0.5) -> Job | None:
        """Block until there is a job (None when closing); meanwhile give an answer again when asked
        (``answer_again(answer)``, called without the book's lock held)."""
        while True:
            with self._cv:
                if self.closing:
                    return None
                again = None
                if self._resend and self.answer is not None:
                    self._resend, again = False, self.answer[2]
                else:
                    job = self._job()
                    if job is not None:
                        return job
                    self._cv.wait(poll_s)
                    continue
            answer_again(again)

    def _job(self) -> Job | None:
        run, req = self.run, self.request
        if (run is None or req is None or req.run_id != run.run_id or run.run_id in self.done_runs
                or (self.answer is not None and self.answer[:2] == req.key)):
            return None
        return Job(run, req)

    def check_current(self, job: Job) -> None:
        """:class:`Superseded` unless ``job`` is still the one to work on."""
        with self._cv:
            if (self.closing or self.run is not job.run or self.request is None
                    or self.request.key != job.request.key or job.run.run_id in self.done_runs):
                raise Superseded()

    def answered(self, job: Job, answer) -> None:
        """``job`` is answered with ``answer`` (given again if its request comes again)."""
        with self._cv:
            self.answer = (*job.request.key, answer)
