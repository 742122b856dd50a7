"""coordination.waiting: a wait is said at once, then at most every period; a changed wait at once."""

from fuzzy_irl_ros.coordination.waiting import WaitNotice


def test_rate_limited_per_wait():
    w = WaitNotice(10.0)
    assert w.due("demos", 0.0) and not w.due("demos", 5.0) and w.due("demos", 10.0)
    assert w.due(("answer", 3), 11.0) and not w.due(("answer", 3), 12.0)
    assert w.due(("answer", 4), 12.5)  # another iteration awaited: at once
    w.clear()
    assert w.due(("answer", 4), 13.0)
