"""The chaos run's plan and verdict (graph/faults.py), without ROS."""

import pytest

from fuzzy_irl_ros.graph.faults import (KINDS, NODES, Fault, FaultPlan, FaultRecord, RunRecord, Verdict,
                                        parse_scripted, rss_growth, summary_lines)

REF = [(1, 2.0), (2, 1.5), (3, 0.25)]


def test_a_plan_is_drawn_from_its_seed_and_spreads_its_faults():
    a, b = FaultPlan(7, 600, 4), FaultPlan(7, 600, 4)
    assert a.faults == b.faults and a.faults != FaultPlan(8, 600, 4).faults
    times = [f.at_s for f in a.random]
    assert times == sorted(times) and all(10.0 <= t < 600 for t in times)
    assert 30 <= len(a.random) <= 39  # 4 a minute over 590 s, less those whose every node was still busy
    assert {f.kind for f in a.random} == set(KINDS) and {f.node for f in a.random} == set(NODES)


def test_two_faults_never_overlap_on_one_node():
    plan = FaultPlan(3, 1200, 12)
    last_back = {}
    for f in plan.random:
        assert f.at_s >= last_back.get(f.node, 0.0), f
        last_back[f.node] = f.at_s + f.hold_s


def test_a_plan_keeps_to_its_nodes_and_kinds():
    plan = FaultPlan(1, 300, 6, nodes=("learner",), kinds=("freeze",))
    assert plan.random and all(f.node == "learner" and f.kind == "freeze" and 2 <= f.hold_s <= 6
                               for f in plan.random)
    assert FaultPlan(1, 300, 0).random == []


@pytest.mark.parametrize("kwargs, message", [
    ({"duration_s": 0}, "--duration-s"), ({"duration_s": float("nan")}, "--duration-s"),
    ({"rate_per_min": -1}, "--fault-rate"), ({"rate_per_min": float("inf")}, "--fault-rate"),
    ({"nodes": ("navigator",)}, "unknown node 'navigator'"), ({"kinds": ("reboot",)}, "unknown fault kind"),
])
def test_a_bad_plan_is_refused_naming_the_option(kwargs, message):
    args = {"seed": 0, "duration_s": 60, "rate_per_min": 2, **kwargs}
    with pytest.raises(ValueError, match=message):
        FaultPlan(**args)


def test_a_scripted_fault_is_tied_to_an_iteration():
    f = parse_scripted("simulator:kill@4+0.2")
    assert (f.node, f.kind, f.iteration, f.after_s, f.at_s) == ("simulator", "kill", 4, 0.2, None)
    assert parse_scripted("learner:freeze@2").after_s == 0.0
    assert "0.2 s into iteration 4" in f.describe()
    for bad in ("simulator:kill", "simulator@4", "sim:kill@4", "simulator:explode@4", "simulator:kill@x+1"):
        with pytest.raises(ValueError, match="--fault"):
            parse_scripted(bad)
    with pytest.raises(ValueError, match="not both"):
        Fault("learner", "kill", 1.0, at_s=1.0, iteration=2)


def _verdict(*runs, rss=None, bags=(), duration_s=100.0):
    return Verdict(len(REF), REF, runs=list(runs), rss=rss or {}, bags=list(bags), duration_s=duration_s)


def test_a_run_like_the_undisturbed_one_holds():
    v = _verdict(RunRecord("a", "matched", 3, list(REF)), RunRecord("b", "matched", 3, list(REF)),
                 rss={"learner": [(t, 100) for t in range(100)]}, bags=[("bag_1", 40, "read")])
    assert v.problems() == [] and v.iterations_lost == 0
    assert summary_lines(v)[-1] == "chaos: every invariant held"


@pytest.mark.parametrize("record, problem", [
    (RunRecord("a", "matched", 3, [(1, 2.0), (2, 1.5), (2, 1.5), (3, 0.25)]), "not once each in order"),
    (RunRecord("a", "matched", 3, [(1, 2.0), (3, 0.25)]), "not once each in order"),
    (RunRecord("a", "failed", 3, list(REF)), "failed at iteration 3"),
    (RunRecord("a", "matched", 4, list(REF) + [(4, 0.1)]), "matched at iteration 4"),
    (RunRecord("a", "matched", 3, [(1, 2.0), (2, 1.5000001), (3, 0.25)]), "iteration 2 is 1.5000001"),
])
def test_each_broken_invariant_is_named(record, problem):
    v = _verdict(record)
    assert any(problem in p for p in v.problems()), v.problems()
    assert summary_lines(v)[-1].endswith("invariant(s) broken")


def test_iterations_counted_twice_or_never_are_lost():
    assert _verdict(RunRecord("a", "matched", 3, [(1, 2.0), (1, 2.0), (3, 0.25)])).iterations_lost == 2


def test_memory_growth_is_measured_between_the_first_and_last_quarter():
    steady = [(t, 100 + (t % 3)) for t in range(100)]
    growing = [(t, 100 + t) for t in range(100)]
    assert abs(rss_growth(steady, 100)) < 0.05
    assert rss_growth(growing, 100) == pytest.approx((100 + 87) / (100 + 12) - 1, rel=0.02)
    assert rss_growth([(50, 1)], 100) is None and rss_growth(steady, 0) is None
    v = _verdict(RunRecord("a", "matched", 3, list(REF)), rss={"recorder": growing})
    assert v.problems() == ["recorder: memory grew 66% between the first and the last quarter of the run"]


def test_an_unreadable_bag_or_no_run_breaks_the_verdict():
    assert _verdict().problems() == ["no IRL run ended"]
    v = _verdict(RunRecord("a", "matched", 3, list(REF)), bags=[("run_bag_2", None, "no chunk")])
    assert v.problems() == ["run bag run_bag_2 cannot be read (no chunk)"]


def test_the_summary_gives_recovery_times_by_kind():
    r1 = FaultRecord(Fault("learner", "kill", 1.0, at_s=10.0), 10.0, back_at_s=11.0, recovered_at_s=14.0)
    r2 = FaultRecord(Fault("simulator", "kill", 1.0, at_s=30.0), 30.0, back_at_s=31.0, recovered_at_s=32.0)
    r3 = FaultRecord(Fault("recorder", "freeze", 3.0, at_s=50.0), 50.0, back_at_s=53.0)
    v = _verdict(RunRecord("a", "matched", 3, list(REF)), duration_s=100.0)
    v.faults = [r1, r2, r3]
    lines = summary_lines(v)
    kill = next(line for line in lines if line.strip().startswith("kill"))
    assert "2 (simulator 1, learner 1)" in kill and "median 3.0 s, max 4.0 s" in kill
    assert any(line.strip().startswith("freeze") and "recovery —" in line for line in lines)
    assert "  iterations lost: 0" in lines
