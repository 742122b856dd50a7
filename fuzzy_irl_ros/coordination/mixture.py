"""One iteration's evaluation from several learners' answers: the mixture policy (docs/architecture.md,
"Several learners")."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

import numpy as np

from ..engine.loop import PolicyEvaluation


def combined_evaluation(answers: Mapping[str, PolicyEvaluation],
                        passes: Callable[[PolicyEvaluation], bool]) -> PolicyEvaluation:
    """One iteration's evaluation from the answers of several learners (name → evaluation), each of which trained
    its own Q on the same ω: μ_i is the mean of their μ — the feature expectation of the mixture that picks one of
    their policies at random, eq. (3) being linear in the policy's state distribution — and the rollout outcomes
    (what the match test reads) are those of the first learner, by name, whose policy passes ``passes``, else of
    the first learner: the run matches as soon as one learner's policy does. One answer: that answer."""
    if not answers:
        raise ValueError("no answers to combine")
    names = sorted(answers)
    chosen = next((n for n in names if passes(answers[n])), names[0])
    mu = np.mean([answers[n].mu for n in names], axis=0) if len(names) > 1 else answers[chosen].mu
    return dataclasses.replace(answers[chosen], mu=mu)
