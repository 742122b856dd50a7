"""coordination.answers and .membership: which answer counts for the expected iteration, and when it is complete."""

from __future__ import annotations

import pytest

from conftest import evaluation

from fuzzy_irl_ros.coordination.answers import AnswerLedger, Verdict
from fuzzy_irl_ros.coordination.run import Run


@pytest.fixture
def run(task, settings):
    return Run.start(task, settings)


def _check(ledger, run_id, iteration, source="learner"):
    return ledger.check(source=source, run_id=run_id, iteration=iteration)


def test_the_header_checks(run):
    ledger = AnswerLedger(run)
    assert _check(ledger, run.run_id, 1).verdict is Verdict.COUNT
    c = _check(ledger, run.run_id, 1, source="expert")
    assert c.verdict is Verdict.REJECT and c.reason == "source 'expert', expected 'learner'" and c.kind == "source"
    c = _check(ledger, "other", 1)
    assert c.verdict is Verdict.REJECT and "belongs to run 'other'" in c.reason and c.kind == "run"
    assert "iteration 0" in _check(ledger, run.run_id, 0).reason
    c = _check(ledger, run.run_id, 3)
    assert c.verdict is Verdict.REJECT and c.reason == "iteration 3 was never requested (expecting 1)"
    assert _check(AnswerLedger(None), "any", 1).verdict is Verdict.IGNORE  # no run yet: a latched old answer


def test_a_counted_iteration_answered_again_is_ignored(task, run):
    ledger = AnswerLedger(run)
    assert ledger.admit("/learner", evaluation(task, [0.1] * 180, matched=False), now=0.0).verdict is Verdict.COUNT
    assert ledger.admit("/learner", evaluation(task, [0.2] * 180, matched=False), now=0.1).verdict is Verdict.IGNORE
    done = ledger.complete(learners=1, now=0.2, timeout_s=30)
    assert list(done.answers) == ["/learner"] and not done.short and done.answers["/learner"].mu[0] == 0.1
    run.count(done.answers)
    assert _check(ledger, run.run_id, 1).verdict is Verdict.IGNORE  # re-sent
    assert _check(ledger, run.run_id, 2).verdict is Verdict.COUNT


def test_a_stopped_or_finished_run_counts_nothing(task, run):
    ledger = AnswerLedger(run)
    run.stop("canceled")
    assert _check(ledger, run.run_id, 1).verdict is Verdict.IGNORE
    assert _check(ledger, "other", 1).verdict is Verdict.IGNORE


def test_two_learners_complete_an_iteration_then_a_member_drops_out_and_one_joins(task, run):
    ledger = AnswerLedger(run)
    ev = lambda name: evaluation(task, [0.1] * 180, matched=False, learner=name)  # noqa: E731
    ledger.admit("/a", ev("/a"), now=0.0)
    assert ledger.complete(learners=2, now=1.0, timeout_s=30) is None  # waits for the second
    ledger.admit("/b", ev("/b"), now=1.5)
    done = ledger.complete(learners=2, now=1.5, timeout_s=30)
    assert sorted(done.answers) == ["/a", "/b"] and not done.short
    assert ledger.membership.members == {"/a", "/b"}
    # iteration 2: /b is gone; /c answers but is not a member: it joins and counts from iteration 3
    ledger.admit("/a", ev("/a"), now=10.0)
    assert ledger.admit("/c", ev("/c"), now=10.5).verdict is Verdict.JOIN
    assert ledger.complete(learners=2, now=39.0, timeout_s=30) is None
    assert ledger.timed_out(now=40.0, timeout_s=30)
    done = ledger.complete(learners=2, now=40.0, timeout_s=30)
    assert list(done.answers) == ["/a"] and done.missing == ("/b",) and done.short
    assert ledger.membership.members == {"/a", "/c"} and ledger.first_answer_at is None
    ledger.admit("/c", ev("/c"), now=50.0)
    ledger.admit("/a", ev("/a"), now=50.1)
    assert sorted(ledger.complete(learners=2, now=50.1, timeout_s=30).answers) == ["/a", "/c"]


def test_iteration_1_with_fewer_than_learners_answers_goes_on_after_the_timeout(task, run):
    ledger = AnswerLedger(run)
    ledger.admit("/a", evaluation(task, [0.1] * 180, matched=False, learner="/a"), now=0.0)
    done = ledger.complete(learners=3, now=5.0, timeout_s=5.0)
    assert list(done.answers) == ["/a"] and done.missing == () and done.short


def test_no_answer_completes_nothing(run):
    assert AnswerLedger(run).complete(learners=1, now=1e9, timeout_s=0.01) is None
