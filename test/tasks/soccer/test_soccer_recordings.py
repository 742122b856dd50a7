"""tasks.soccer.recordings: demonstration episodes from a stream of stamped poses (by stamp, by arrival, by gaps;
resampled to the control period), and the shipped recordings through the coordinator's own pipeline: the real-time
demo (poses every 20 ms, the continuous expert driving through cmd_vel) against the lockstep demo (one pose pair per
0.1 s control step, the discrete expert), from the same ten starts (tasks.soccer.recordings → tasks.soccer.task)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.resources import data_path
from fuzzy_irl_ros.tasks.soccer.recordings import Episode, EpisodeCollector, control_step_episodes, resample
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.task import task_from_episodes

LOCKSTEP, REALTIME = data_path("bags", "soccer_expert_demo"), data_path("bags", "soccer_expert_realtime")
CONFIG = SoccerConfig()
PERIOD_NS = int(round(CONFIG.control_period * 1e9))
bags = pytest.mark.skipif(not (LOCKSTEP.exists() and REALTIME.exists()), reason="shipped bags missing")


def collected(bag) -> EpisodeCollector:
    """The bag's demonstration topics fed to an EpisodeCollector, as the coordinator receives them."""
    from rclpy.serialization import deserialize_message

    from fuzzy_irl_ros.bagio import BagReader, message_class
    from fuzzy_irl_ros.nodes import interfaces as ifc

    reader = BagReader(bag)
    types = {t: message_class(tname) for t, (tname, _n) in reader.topics().items()}
    c = EpisodeCollector()
    for m in reader.messages(["/soccer/robot_pose", "/soccer/ball_pose", "/soccer/episode", "/soccer/episode_start"]):
        msg = deserialize_message(m.data, types[m.topic])
        if m.topic == "/soccer/robot_pose":
            c.add_robot(ifc.stamp_ns(msg.header.stamp), ifc.pose_xy_yaw(msg))
        elif m.topic == "/soccer/ball_pose":
            c.add_ball(ifc.stamp_ns(msg.header.stamp), (msg.pose.position.x, msg.pose.position.y))
        elif m.topic == "/soccer/episode_start":
            c.mark_episode_start(ifc.stamp_ns(msg.stamp))
        else:
            c.mark_episode()
    return c


@pytest.fixture(scope="module")
def demos():
    out = {}
    for name, bag in (("lockstep", LOCKSTEP), ("realtime", REALTIME)):
        recorded, steps = control_step_episodes(collected(bag), PERIOD_NS, min_poses=2)
        out[name] = (recorded, steps)
    return out


def task(episodes, n=10):
    return task_from_episodes(CONFIG, SoccerSettings(n_demos=n), [(e.robots, e.balls) for e in episodes])


@bags
def test_recording_rates(demos):
    assert {e.period_ns for e in demos["lockstep"][0]} == {PERIOD_NS}
    assert {e.period_ns for e in demos["realtime"][0]} == {20_000_000}
    assert demos["lockstep"][1] == demos["lockstep"][0]  # at the control period: unchanged, bit for bit


@bags
def test_real_time_demo_counts_control_steps_like_the_lockstep_demo(demos):
    """Same starts; the expert's steps to its first touch within ±3 control steps of the lockstep demo's (the two
    experts are different controllers — four discrete actions against a continuous twist — so their touches come at
    different instants; ±3 is the largest difference over the ten shipped episodes). Counting pose messages as
    steps, as before resampling, gives about five times as many."""
    lock, rt = task(demos["lockstep"][1]), task(demos["realtime"][1])
    for (r1, b1), (r2, b2) in zip(lock.starts, rt.starts):
        assert np.allclose(r1, r2, atol=1e-9) and np.allclose(b1, b2, atol=1e-9)
    diffs = [abs(a - b) for a, b in zip(lock.expert_touch_steps, rt.expert_touch_steps)]
    assert max(diffs) <= 3, (lock.expert_touch_steps, rt.expert_touch_steps)
    raw = task(demos["realtime"][0])
    assert all(4 * a <= b for a, b in zip(lock.expert_touch_steps, raw.expert_touch_steps))


@bags
def test_real_time_mu_e_is_close_to_the_lockstep_demos(demos):
    """μ_E (fuzzy features, γ 0.9, ten demonstrations): relative L2 distance to the lockstep demo's under 0.45 and
    cosine over 0.9 (measured 0.36 and 0.93; the remaining distance is the two controllers' different paths), and
    under half the distance that counting pose messages as steps gives (measured 0.81)."""
    lock = task(demos["lockstep"][1]).expert_mu(0.9, True)
    rt = task(demos["realtime"][1]).expert_mu(0.9, True)
    raw = task(demos["realtime"][0]).expert_mu(0.9, True)
    dist = np.linalg.norm(rt - lock) / np.linalg.norm(lock)
    raw_dist = np.linalg.norm(raw - lock) / np.linalg.norm(lock)
    assert dist < 0.45 and rt @ lock / np.linalg.norm(rt) / np.linalg.norm(lock) > 0.9, dist
    assert dist < 0.5 * raw_dist, (dist, raw_dist)


def test_episode_collector_by_stamp_and_by_arrival():
    c = EpisodeCollector()
    c.mark_episode_start(100)
    for s in (100, 200, 300):
        c.add_robot(s, (s, 0, 0))
        c.add_ball(s, (0, 0))
    c.mark_episode_start(400)
    c.add_ball(400, (0, 0))  # ball before robot: stamps pair them anyway
    c.add_robot(400, (400, 0, 0))
    assert [len(e.robots) for e in c.episodes(complete_last=False)] == [3]
    assert [len(e.robots) for e in c.episodes(complete_last=True)] == [3, 1]
    assert len(c.episodes(complete_last=True, min_poses=2)) == 1
    c2 = EpisodeCollector()
    for s in (1, 2):
        c2.add_robot(s, (s, 0, 0))
        c2.add_ball(s, (0, 0))
    c2.mark_episode()
    c2.add_robot(3, (3, 0, 0))
    c2.add_ball(3, (0, 0))
    assert [e.robots[0][0] for e in c2.episodes(complete_last=True)] == [1.0, 3.0]


def _stream(period_ns, n, t0=1_000_000_000):
    """A robot turning on the spot while driving, the ball still: pose k at t0 + k·period."""
    stamps = [t0 + k * period_ns for k in range(n)]
    robots = [(0.01 * k, -0.002 * k, (0.3 * k) % (2 * math.pi)) for k in range(n)]
    return Episode(stamps, robots, [(0.5, 0.0)] * n)


def test_resample_at_the_control_period_is_the_identity():
    ep = _stream(100_000_000, 30)
    assert resample(ep, 100_000_000) == ep


def test_resample_50_hz_to_10_hz_is_every_fifth_pose():
    ep = _stream(20_000_000, 136)
    out = resample(ep, 100_000_000)
    assert out.stamps == ep.stamps[::5] and out.robots == ep.robots[::5] and out.balls == ep.balls[::5]
    assert ep.period_ns == 20_000_000


def test_resample_interpolates_between_poses_and_the_heading_along_the_short_arc():
    ep = Episode([0, 300_000_000], [(0.0, 0.0, 6.2), (0.3, -0.3, 0.1)], [(1.0, 0.0), (1.0, 0.3)])
    out = resample(ep, 100_000_000)
    assert out.stamps == [0, 100_000_000, 200_000_000, 300_000_000]
    assert out.robots[1][:2] == pytest.approx((0.1, -0.1)) and out.balls[2] == pytest.approx((1.0, 0.2))
    step = ((0.1 - 6.2 + math.pi) % (2 * math.pi) - math.pi) / 3  # +0.061: across 0, not back round 2π
    assert out.robots[1][2] == pytest.approx(6.2 + step) and step > 0


def test_episodes_split_by_stamp_gaps_without_markers():
    c = EpisodeCollector()
    for s in (0, 100, 200, 5_000, 5_100):
        c.add_robot(s, (s, 0, 0))
        c.add_ball(s, (0, 0))
    assert [e.stamps for e in c.episodes(complete_last=True, gap_ns=1_000)] == [[0, 100, 200], [5_000, 5_100]]
    assert [e.stamps for e in c.episodes(complete_last=False, gap_ns=1_000)] == [[0, 100, 200]]
