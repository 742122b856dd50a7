"""Shared pieces of the fuzzed-handler tests (test_fuzz_handlers.py, test_fuzz_dds.py): nodes built in this process
on a domain of their own, a run in progress for the coordinator and the learner, and strategies of generated
messages that a node must refuse — each with at least one defect (NaN/inf, a value out of range, a wrong array
length from 0 to 10**6, another or an empty run id, an unknown enum string, an iteration that is a duplicate or
out of order), beside harmless noise in the other fields."""

from __future__ import annotations

import array
import copy
import math

import numpy as np
from hypothesis import strategies as st

from fuzzy_irl_ros.coordination.run import Run, task_of
from fuzzy_irl_ros.nodes.task_msgs import MAX_EXPLORING_STARTS
from fuzzy_irl_ros.tasks.soccer.evaluation import SoccerEvaluation

BIG = 10**6  # the longest array a generated message carries
U32 = 2**32 - 1
TOUCH = 10


class Episode:
    """A made-up demonstration: the robot drives at the ball and pushes it from step TOUCH."""

    def __init__(self, e: int, steps: int = 15):
        self.robots = [(-0.6 + 0.03 * t, 0.1 * e, 0.0) for t in range(steps)]
        self.balls = [(0.02 * max(0, t - TOUCH + 1), 0.0) for t in range(steps)]


def start_run(coordinator) -> Run:
    """A run of made-up demonstrations in ``coordinator``, its first iteration counted (so iteration 1 is a
    duplicate and 2 the expected one)."""
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation

    settings = coordinator._run_settings()
    task = task_of(coordinator.soccer, [Episode(e) for e in range(int(settings["demo_episodes"]))], settings)
    coordinator._start_run(Run.start(task, settings, "goal"))
    coordinator._on_learner_mu(answer(FeatureExpectation, coordinator.run, 1))
    assert coordinator.run.iteration == 1
    return coordinator.run


def answer(msg_cls, run: Run, iteration: int):
    """A valid learner answer to ``iteration`` of ``run`` (not matched)."""
    from fuzzy_irl_ros.nodes.task_msgs import evaluation_message

    task = run.task
    k = len(task.starts)
    steps = [c + 5 for c in task.caps]
    cell = task.cell((0.0, 0.3))
    ev = SoccerEvaluation(mu=np.asarray(run.mu_expert) * 0.5, trajectory=[cell], goal_reached=True, steps=sum(steps),
                          touched=[True] * k, touch_steps=steps, touch_cells=[cell] * k, cell_paths=[[cell]],
                          learner_matched=False, learner="/learner")
    return evaluation_message(msg_cls, ev, source="learner", run_id=run.run_id, iteration=iteration, learner="/learner")


# ---------------------------------------------------------------------------------------------- values
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
huge = st.sampled_from([1e300, -1e300, 1.7976931348623157e308, -1e12, 1e12])
#: strings no field expects; without NUL, which the wire cuts a string at ("fuzzy\0x" arrives as "fuzzy")
odd_text = st.one_of(st.just(""), st.text(st.characters(blacklist_characters="\x00"), max_size=24),
                     st.sampled_from(["matched ", "LEARNING", "fuzzy\t", "é" * 30]))
#: array lengths: 0, 1, a few hundred, and now and then 10**6
bad_length = st.integers(0, 419).map(lambda i: BIG if i >= 400 else i)


def doubles(n: int, value=None):
    """``n`` float64 values (array: a 10**6 array is assigned in milliseconds)."""
    return array.array("d", [0.0 if value is None else value]) * n


def uints(n: int, value: int = 0, code: str = "I"):
    return array.array(code, [value]) * n


@st.composite
def spoiled(draw, values, allow_length=True):
    """``values`` (a list of floats) with a defect: a NaN/inf somewhere, or another length."""
    out = list(values)
    if allow_length and draw(st.booleans()):
        n = draw(bad_length.filter(lambda m: m != len(out)))
        return doubles(n, draw(finite | non_finite)) if n > 400 else [draw(finite) for _ in range(n)]
    i = draw(st.integers(0, max(0, len(out) - 1)))
    if out:
        out[i] = draw(non_finite)
    return out


def mutate(msg, changes: dict):
    m = copy.deepcopy(msg)
    for name, value in changes.items():
        setattr(m, name, value)
    return m


def bad_answers(run, n_cells: int):
    """Learner answers to the run's expected iteration, each with at least one defect, and harmless noise."""
    from fuzzy_irl_ros_msgs.msg import FeatureExpectation

    base = answer(FeatureExpectation, run, run.expected)
    k, n = len(run.task.starts), len(base.mu)
    defects = {
        "source": st.sampled_from(["expert", "", "Learner", "learner "]) | st.text(max_size=8).filter(
            lambda s: s != "learner"),
        "run_id": st.sampled_from(["", run.run_id + "x", run.run_id.upper(), " " + run.run_id]) | odd_text.filter(
            lambda s: s != run.run_id),
        "iteration": st.sampled_from([0, run.expected - 1, run.expected + 1, U32]) | st.integers(
            run.expected + 1, U32),
        "mu": spoiled(list(base.mu)) | st.builds(lambda i, v: [*base.mu[:i], v, *base.mu[i + 1:]],
                                                 st.integers(0, n - 1), st.sampled_from([-1e-3, -1.0, 11.0, 1e300])),
        "rollout_steps": bad_length.filter(lambda m: m != k).map(lambda m: uints(m, 3)),
        "rollout_touched": st.integers(0, 3).filter(lambda m: m != k).map(lambda m: [True] * m),
        "rollout_final_cells": st.integers(n_cells, U32).map(lambda c: uints(k, c)),
        "trajectory_cells": st.tuples(st.integers(0, 5), st.integers(n_cells, U32)).map(
            lambda t: uints(t[0], 0) + uints(1, t[1])),
        "trajectory_xy": st.one_of(st.integers(0, 20).map(lambda m: doubles(2 * m + 1)),
                                   non_finite.map(lambda v: doubles(4) + doubles(1, v) + doubles(1))),
        "ball_xy": non_finite.map(lambda v: doubles(2, v)),
        "rollout_goal_steps": st.one_of(st.integers(1, 5).filter(lambda m: m != k).map(lambda m: uints(m, 3, "i")),
                                        st.integers(-2**31, -2).map(lambda g: uints(k, g, "i"))),
    }
    return defective(base, defects, st.fixed_dictionaries({}, optional={
        "matched": st.booleans(), "learner": odd_text, "episodes": st.integers(0, U32),
        "lockstep_steps_per_s": finite | non_finite}))


def defective(base, defects: dict, noise=st.just({})):
    """``base`` with 1 to 3 of the ``defects`` (field -> strategy of a bad value) and ``noise`` (harmless changes).
    The strategies are built once, outside the draws (Hypothesis describes each one it builds, slowly)."""
    names = st.lists(st.sampled_from(sorted(defects)), min_size=1, max_size=3, unique=True)

    @st.composite
    def draw_one(draw):
        chosen = draw(names)
        changes = {name: draw(defects[name]) for name in chosen}
        return mutate(base, {**draw(noise), **changes}), chosen

    return draw_one()


def bad_tasks(base):
    """IrlTasks of a new run, each with at least one defect (a good one would make that run the learner's)."""
    from geometry_msgs.msg import Point, Pose2D

    k = len(base.expert_steps)
    defects = {
        "run_id": st.just(""),
        "gamma": non_finite | huge | st.sampled_from([1.0, -0.1, 1.5]),
        "method": odd_text.filter(lambda s: s not in ("fuzzy", "projection", "ensemble", "dissimilarity")),
        "dimension_names": st.lists(st.sampled_from(["angle", "distance", "bearing", "x", ""]), max_size=4).filter(
            lambda d: d not in (["angle", "distance"], ["angle", "distance", "bearing"])),
        "grid_shape": st.sampled_from([[], [18], [0, 10], [18, 0], [U32, U32], [10**4, 10**4], [18, 10, 5, 5]]),
        "grid_upper": st.sampled_from([[], [6.28], [6.28, math.nan], [6.28, -1.0], [6.28, math.inf],
                                       [6.28, 0.0]]),
        "fuzzy_width": non_finite | st.sampled_from([0.0, -1.0]),
        "tolerance": non_finite | st.sampled_from([-0.5, 1e4, 1e300]),
        "expert_steps": st.sampled_from([[], [0] * k, [U32] * k, [5] * (k + 1), [5] * BIG]),
        "robot_starts": st.just([]),
        "ball_starts": st.just([]),
        "match": odd_text.filter(lambda s: s not in ("touch", "score")),
        "score_factor": non_finite | st.sampled_from([0.0, -1.0, 1e4, 1e300]),
        "expert_goal_steps": st.sampled_from([[5] * (k + 1), [0] * k, [-7] * k, [2**31 - 1] * k, [5]]),
        "control_period_s": non_finite | st.sampled_from([0.0, -0.1]),
        "exploring_starts": st.integers(MAX_EXPLORING_STARTS + 1, U32),
        "goal": st.sampled_from([Point(x=math.nan), Point(x=-1.1), Point(x=1.1, y=0.3), Point(x=math.inf)]),
        "robot_starts ": st.builds(lambda i, v: [Pose2D(x=v) if j == i else p for j, p in enumerate(base.robot_starts)],
                                   st.integers(0, k - 1), non_finite),
    }
    defects = {name.strip(): s for name, s in defects.items() if name != "robot_starts "} | {
        "robot_starts": defects["robot_starts"] | defects["robot_starts "]}
    new_run = st.text("abcdef0123456789", min_size=1, max_size=8).map(lambda t: {"run_id": "fuzz-" + t})
    return defective(base, defects, new_run)
