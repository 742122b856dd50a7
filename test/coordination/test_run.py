"""coordination.run: a run's identity, what its reading decides, its phases, counting, and how it is stopped."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import evaluation

from fuzzy_irl_ros.coordination.run import (DONE_PHASES, PHASE_CANCELED, PHASE_FAILED, PHASE_LEARNING,
                                            PHASE_MATCHED, Run, task_settings)


def test_a_new_run_has_a_fresh_identity_and_waits_for_iteration_1(task, settings):
    a, b = Run.start(task, settings), Run.start(task, settings)
    assert a.run_id != b.run_id and len(a.run_id) == 16 and int(a.run_id, 16) >= 0
    assert (a.iteration, a.expected, a.phase, a.finished, a.last) == (0, 1, PHASE_LEARNING, False, None)
    iteration, omega = a.request()
    assert iteration == 1 and omega.shape == (task.grid.n_features,)
    assert np.allclose(a.mu_expert, task.expert_mu(0.9, True)) and a.origin == "parameters"


@pytest.mark.parametrize("reading, warm", [("paper", False), ("ours", True), ("extended", True)])
def test_the_reading_decides_whether_the_learners_keep_q(task, settings, reading, warm):
    run = Run.start(task, {**settings, "reading": reading})
    assert run.run_task.warm_start is warm
    assert run.loop.rule_options  # and the rule's options


def test_counting_moves_the_run_to_matched(task, settings):
    run = Run.start(task, settings)
    rec, ev = run.count({"/learner": evaluation(task, [0.1] * 180, matched=False)})
    assert (rec.iteration, rec.matched, run.phase, run.expected) == (1, False, PHASE_LEARNING, 2)
    assert not np.array_equal(run.loop.omega, np.zeros(180))  # ω moved
    rec, _ = run.count({"/learner": evaluation(task, [0.2] * 180, matched=True)})
    assert rec.matched and run.phase == PHASE_MATCHED and run.finished and run.outcome == "matched"
    with pytest.raises(RuntimeError, match="no further iterations"):
        run.count({"/learner": evaluation(task, [0.2] * 180, matched=True)})


def test_max_iterations_without_a_match_fail(task, settings):
    run = Run.start(task, {**settings, "max_iterations": 2})
    for _ in range(2):
        run.count({"/learner": evaluation(task, [0.1] * 180, matched=False)})
    assert run.phase == PHASE_FAILED and run.outcome == "failed" and run.phase in DONE_PHASES


@pytest.mark.parametrize("why", ["canceled", "preempted"])
def test_a_stopped_run_is_canceled_and_remembers_how(task, settings, why):
    run = Run.start(task, settings, origin="goal")
    run.count({"/learner": evaluation(task, [0.1] * 180, matched=False)})
    assert run.stop(why) and run.phase == PHASE_CANCELED and run.outcome == why and run.finished
    assert run.iteration == 1  # a preempted run keeps its count (the goal's result reports it)
    assert not run.stop("canceled")  # once


def test_a_finished_run_cannot_be_stopped_and_bad_names_are_refused(task, settings):
    run = Run.start(task, settings)
    run.count({"/learner": evaluation(task, [0.1] * 180, matched=True)})
    assert not run.stop("canceled") and run.outcome == "matched"
    with pytest.raises(ValueError):
        run.stop("paused")
    with pytest.raises(ValueError):
        Run.start(task, settings, origin="somebody")


def test_two_learners_answers_are_mixed(task, settings):
    run = Run.start(task, settings)
    rec, ev = run.count({"/b/learner": evaluation(task, [0.3] * 180, matched=True, learner="/b/learner"),
                         "/a/learner": evaluation(task, [0.1] * 180, matched=False, learner="/a/learner")})
    assert np.allclose(ev.mu, 0.2) and ev.learner == "/b/learner" and rec.matched


def test_task_settings_take_the_states_default_exploring_starts(settings):
    assert task_settings(settings, 3).exploring_starts == 0
    goal = task_settings({**settings, "state": "goal"}, 3)
    assert goal.exploring_starts > 0 and goal.n_demos == 3
    assert task_settings({**settings, "state": "goal", "exploring_starts": 7}, 3).exploring_starts == 7
