"""The learner's state is on disk before its answer leaves.

Found by ``fuzzy-irl chaos`` (seed 0, 20 minutes): the learner published its answer to iteration 19 and was
SIGKILLed before it saved Q; the coordinator counted the answer, and the restarted learner answered iteration 20
from the Q after iteration 18 (‖Δμ‖ 1.0893 instead of the undisturbed 1.0991; matched at 54 instead of 49).
"""

from __future__ import annotations

import types

import numpy as np
import pytest

pytest.importorskip("rclpy")

from fuzzy_irl_ros_msgs.msg import FeatureExpectation  # noqa: E402

from fuzzy_irl_ros.coordination.learner_state import LearnerStateFile  # noqa: E402
from fuzzy_irl_ros.nodes.learner import LearnerNode  # noqa: E402


def test_the_state_of_an_answered_iteration_is_saved_before_the_answer_is_published(tmp_path):
    state = LearnerStateFile(tmp_path / "learner_state.json")
    seen_at_publish = []

    node = object.__new__(LearnerNode)  # the delivery step alone: no DDS needed to check its order
    node.state_file = state
    node.agent = types.SimpleNamespace(q=np.arange(6.0).reshape(2, 3), rng=np.random.default_rng(3))
    node.pub_mu = types.SimpleNamespace(publish=lambda msg: seen_at_publish.append(state.load()))
    job = types.SimpleNamespace(run=types.SimpleNamespace(run_id="feedfacecafebeef"),
                                request=types.SimpleNamespace(iteration=19))
    node._deliver(job, FeatureExpectation(iteration=19, run_id="feedfacecafebeef"))
    assert len(seen_at_publish) == 1
    saved = seen_at_publish[0]
    assert saved is not None and (saved.run_id, saved.iteration) == ("feedfacecafebeef", 19)
    assert np.array_equal(saved.snapshot.q, node.agent.q)
