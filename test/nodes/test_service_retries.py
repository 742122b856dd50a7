"""A lost reply does not stall our clients: the race behind "no reply to a set_parameters request in 10 s".

``service_is_ready`` (and a matched publisher) say only that the caller has matched the server's reader; the
server's reply writer may not have matched the caller's reader yet, and DDS then drops the reply. Here the race is
made deterministic: the simulator (in this process, in a context of its own) drops the first reply of a service, or
its first batched-lockstep answer, exactly as an unmatched reply writer would. Each call must still get its
answer — by being sent again — and a repeat must not act twice: one session per configure, one reset per reset,
one step per batch step. Without the retries each of these calls times out.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros  # builds ROS 2 nodes (DDS on loopback, a domain of its own)


def drop_first(obj, method: str) -> list:
    """Make ``obj.method`` drop its first call (a reply or an answer lost); the calls it got, dropped or sent."""
    real = getattr(obj, method)
    calls = []

    def maybe(*args, **kwargs):
        calls.append(args)
        if len(calls) > 1:
            return real(*args, **kwargs)

    setattr(obj, method, maybe)
    return calls


def service_of(node, name: str):
    return next(s for s in node.services if s.srv_name.endswith(name))


def test_a_configure_whose_reply_is_lost_is_sent_again_and_gets_the_same_session(sim):
    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.batch_client import BatchClient

    simulator, node = sim
    replies = drop_first(service_of(simulator, ifc.BATCH_CONFIGURE), "send_response")
    client = BatchClient(node, worlds=3, timeout=6.0)
    client.wait_for_simulator(timeout=20.0)
    assert client.configure() == 3
    sessions = {reply[0].session for reply in replies}
    assert len(replies) >= 2 and client.session == simulator.session and sessions == {client.session}
    rows = client.step([0, 1, 2])
    assert rows[:, ifc.B_STEP].tolist() == [1.0, 1.0, 1.0]  # the session works


def test_a_lost_batch_answer_is_asked_for_again_and_the_worlds_step_once(sim):
    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.batch_client import BatchClient

    simulator, node = sim
    client = BatchClient(node, worlds=2, timeout=6.0)
    client.wait_for_simulator(timeout=20.0)
    client.configure()
    answers = drop_first(simulator.pub_batch, "publish")
    rows = client.step([0, 0])  # its first answer is lost
    assert len(answers) == 2 and rows[:, ifc.B_STEP].tolist() == [1.0, 1.0]  # answered again, not stepped again
    assert client.step([0, 0])[:, ifc.B_STEP].tolist() == [2.0, 2.0] and client.last_seq == 2


def test_a_reset_whose_reply_is_lost_is_sent_again_and_resets_once(sim):
    from fuzzy_irl_ros_msgs.srv import ResetWorld

    from fuzzy_irl_ros.nodes import interfaces as ifc
    from fuzzy_irl_ros.nodes.services import call_service, new_request_id

    simulator, node = sim
    replies = drop_first(service_of(simulator, ifc.RESET_SERVICE), "send_response")
    cli = node.create_client(ResetWorld, ifc.RESET_SERVICE)
    res = call_service(cli, ResetWorld.Request(randomize=True, seed=5, request_id=new_request_id()), timeout_s=20.0)
    assert res.success and res.message.startswith("episode 1:") and len(replies) >= 2
    assert simulator.episode == 1  # the repeat got the first answer; the world was reset once
    res = call_service(cli, ResetWorld.Request(randomize=True, seed=5, request_id=new_request_id()), timeout_s=20.0)
    assert res.message.startswith("episode 2:")  # a new request is a new reset


def test_a_set_parameters_whose_reply_is_lost_is_sent_again(sim):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from fuzzy_irl_ros.nodes.services import call_service

    simulator, node = sim
    replies = drop_first(service_of(simulator, "simulator/set_parameters"), "send_response")
    cli = node.create_client(SetParameters, "/simulator/set_parameters")
    request = SetParameters.Request(parameters=[Parameter("marker_rate_hz", value=1.0).to_parameter_msg()])
    res = call_service(cli, request, timeout_s=20.0)
    assert res.results[0].successful and len(replies) >= 2
    assert simulator.get_parameter("marker_rate_hz").value == 1.0


def test_without_a_reply_the_call_says_which_service(sim):
    from fuzzy_irl_ros_msgs.srv import ResetWorld

    from fuzzy_irl_ros.nodes.services import call_service

    _simulator, node = sim
    cli = node.create_client(ResetWorld, "/nobody/reset")
    with pytest.raises(TimeoutError, match=r"service /nobody/reset: not available within 0.5 s"):
        call_service(cli, ResetWorld.Request(), timeout_s=0.5)
