"""The learners' answers to a run's expected iteration: which answer counts, and when the iteration is complete.

An answer counts when it is a learner's, carries the run's id and the expected iteration (the iteration
the current request evaluates), fits the task (the node converts it: ``nodes.task_msgs``) and comes from
a learner the iteration waits for (:class:`~.membership.Membership`). Anything else is one of:

* ignored silently: no run, or the run finished; an earlier iteration (a re-sent answer, already counted);
  a second answer of the same learner to this iteration (re-sent);
* rejected with a reason and its ``kind`` (the node warns once per kind and period): another source, another
  run's id, iteration 0, an iteration never requested, an answer that does not fit the task.

The iteration is complete when every member has answered (iteration 1: ``learners`` answers), or
``timeout_s`` after its first answer, without the missing ones.
"""

from __future__ import annotations

import enum
from collections.abc import Collection
from dataclasses import dataclass

from .membership import Membership
from .run import Run


class Verdict(enum.Enum):
    COUNT = "count"  # counts for the expected iteration
    JOIN = "join"  # a learner the iteration does not wait for: it counts from the next iteration
    IGNORE = "ignore"  # changes nothing, says nothing (re-sent, duplicate, no run)
    REJECT = "reject"  # changes nothing, warned about


@dataclass(frozen=True)
class Check:
    verdict: Verdict
    reason: str = ""
    kind: str = ""  # REJECT: what kind of rejection (the node's warnings are rate-limited per kind)


COUNT, IGNORE = Check(Verdict.COUNT), Check(Verdict.IGNORE)


@dataclass(frozen=True)
class Completion:
    """A complete iteration: its answers (learner → evaluation) and the members that did not answer in time."""

    answers: dict
    missing: tuple[str, ...]
    short: bool  # fewer answers than the iteration waited for (missing members, or fewer than ``learners``)


class AnswerLedger:
    """The answers of one run's learners: ``run`` (None: no run yet), its membership, and the answers to the
    expected iteration so far."""

    def __init__(self, run: Run | None = None):
        self.run = run
        self.membership = Membership()
        self.answers: dict = {}  # learner name -> evaluation of its answer to the expected iteration
        self.first_answer_at: float | None = None  # when the expected iteration's first answer came

    def check(self, *, source: str, run_id: str, iteration: int, learner_source: str = "learner") -> Check:
        """Whether an answer's header (its source, run id and iteration) can count (before its content is read);
        ``learner_source``: the source a learner's answer names."""
        run = self.run
        if source != learner_source:
            return Check(Verdict.REJECT, f"source {source!r}, expected {learner_source!r}", "source")
        if run is None or run.stopped is not None:
            return IGNORE  # no run (yet, or any more): a latched answer of an earlier run
        if run_id != run.run_id:
            return Check(Verdict.REJECT, f"it belongs to run {run_id!r}, not this run {run.run_id}", "run")
        if iteration == 0:
            return Check(Verdict.REJECT, "iteration 0 (iterations count from 1)", "iteration 0")
        if run.finished or iteration < run.expected:
            return IGNORE  # the run ended, or an iteration already counted (a re-sent answer)
        if iteration > run.expected:
            return Check(Verdict.REJECT, f"iteration {iteration} was never requested (expecting {run.expected})",
                         "iteration ahead")
        return COUNT

    def admit(self, learner: str, evaluation, now: float) -> Check:
        """Take the answer of ``learner`` (its header passed :meth:`check`, its content converted)."""
        if learner in self.answers:
            return IGNORE  # its re-sent answer
        if not self.membership.admits(learner):
            return Check(Verdict.JOIN)
        self.answers[learner] = evaluation
        if self.first_answer_at is None:
            self.first_answer_at = now
        return COUNT

    def timed_out(self, now: float, timeout_s: float) -> bool:
        """The expected iteration's first answer came at least ``timeout_s`` ago."""
        return self.first_answer_at is not None and now - self.first_answer_at >= float(timeout_s)

    def complete(self, learners: int, now: float, timeout_s: float) -> Completion | None:
        """The expected iteration's answers if it is complete (every member answered, or the timeout after its
        first answer passed), and the ledger moves on to the next iteration; else None."""
        if not self.answers:
            return None
        answered: Collection[str] = self.answers.keys()
        if not self.membership.enough(answered, learners) and not self.timed_out(now, timeout_s):
            return None
        missing = tuple(sorted(self.membership.missing(answered)))
        short = bool(missing) or (not self.membership.members and len(self.answers) < int(learners))
        answers, self.answers, self.first_answer_at = self.answers, {}, None
        self.membership.advance(answers)
        return Completion(answers, missing, short)
