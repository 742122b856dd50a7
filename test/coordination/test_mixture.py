"""coordination.mixture: μ of several learners is the mixture policy's; the run matches when one learner does."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_irl_ros.coordination.mixture import combined_evaluation
from fuzzy_irl_ros.tasks.soccer.evaluation import SoccerEvaluation


def ev(name, mu, ok):
    return SoccerEvaluation(np.array(mu), [], True, 1, learner_matched=ok, learner=name)


def passes(e):
    return e.learner_matched


def test_mu_is_the_mean_and_the_outcome_is_the_first_passing_learners():
    answers = {"/b/learner": ev("/b/learner", [1.0, 0.0], True), "/a/learner": ev("/a/learner", [0.0, 2.0], False)}
    got = combined_evaluation(answers, passes)
    assert np.array_equal(got.mu, [0.5, 1.0]) and got.learner == "/b/learner" and got.learner_matched


def test_none_passing_gives_the_first_by_name():
    got = combined_evaluation({"/b/learner": ev("/b/learner", [1.0, 0.0], False),
                               "/a/learner": ev("/a/learner", [0.0, 2.0], False)}, passes)
    assert got.learner == "/a/learner" and not got.learner_matched and np.array_equal(got.mu, [0.5, 1.0])


def test_one_answer_is_that_answer():
    one = ev("/a/learner", [3.0, 4.0], False)
    got = combined_evaluation({"/a/learner": one}, lambda e: False)
    assert np.array_equal(got.mu, [3.0, 4.0]) and got.learner == "/a/learner"


def test_no_answers_is_an_error():
    with pytest.raises(ValueError):
        combined_evaluation({}, passes)
