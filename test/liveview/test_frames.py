"""Latest-value slots, the bounded queue and the pacer that drops rather than queues."""

from __future__ import annotations

import threading

from fuzzy_irl_ros.liveview.frames import BoundedQueue, Latest, Pacer, next_deadline


def test_latest_keeps_the_newest_and_counts_what_it_dropped():
    s = Latest()
    assert s.take() is None and s.peek() is None
    for i in range(5):
        s.put(i)
    assert s.take() == 4 and s.take() is None and s.peek() == 4
    assert (s.puts, s.dropped) == (5, 4)
    s.again()
    assert s.take() == 4 and s.dropped == 4


def test_latest_put_from_many_threads():
    s = Latest()
    threads = [threading.Thread(target=lambda: [s.put(k) for k in range(1000)]) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert s.puts == 4000 and s.dropped == 3999


def test_bounded_queue_drops_the_oldest():
    q = BoundedQueue(3)
    for i in range(5):
        q.put(i)
    assert q.drain() == [2, 3, 4] and q.dropped == 2 and q.drain() == []


def test_next_deadline_skips_missed_periods():
    assert next_deadline(100, 10, 105) == 110
    assert next_deadline(100, 10, 135) == 140  # 110, 120, 130 missed: no burst
    assert next_deadline(100, 10, 140) == 140


def test_pacer_is_due_once_per_period_and_counts_skips():
    now = [0]
    p = Pacer(10.0, clock=lambda: now[0])  # 100 ms
    assert p.due() and not p.due()
    now[0] = 50_000_000
    assert not p.due() and abs(p.wait_s() - 0.05) < 1e-9
    now[0] = 100_000_000
    assert p.due()
    now[0] = 450_000_000  # 200, 300, 400 ms passed unseen
    assert p.due() and p.skipped == 2 and p.deadline == 500_000_000
