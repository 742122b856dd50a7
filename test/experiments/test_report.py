"""The experiment tables (experiments/report.py) on small hand-made run lists.

Every expected number is worked out by hand in this file (sums written out, Welch's t and
Welch–Satterthwaite df from their closed forms), never by calling ``summarize`` on other inputs,
so that an inverted ratio, Student's t in place of Welch's, a population SD or failed runs
leaking into the statistics all change a number asserted here.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import pytest
from scipy import stats

from fuzzy_irl_ros.experiments.report import (
    CSV_FIELDS,
    MethodSummary,
    markdown_table,
    summarize,
    write_csv,
    write_json,
)


@dataclass
class FakeRun:
    """The attributes summarize / write_csv / write_json read from a run (RunResult's names)."""

    method: str
    iterations: int | None
    matched: bool
    wall_s: float = 1.0
    seed: int = 0
    reading: str = "ours"
    epsilon_iteration: int | None = None
    goal_reached: bool = True
    steps: int = 41


def _runs():
    """projection: matched 10, 12, 17 and one failure (iterations None, as RunResult records it).
    ensemble: matched 20, 21, 25, 30, 31 and one failure that carries a large iteration count
    (so a mean or SD that took failed runs in would move).  Walls chosen to have round means."""
    return [
        FakeRun("projection", 10, True, wall_s=1.0, seed=0),
        FakeRun("ensemble", 20, True, wall_s=2.0, seed=0),
        FakeRun("projection", 12, True, wall_s=2.0, seed=1),
        FakeRun("ensemble", 21, True, wall_s=2.0, seed=1),
        FakeRun("projection", None, False, wall_s=6.0, seed=2),
        FakeRun("ensemble", 25, True, wall_s=2.0, seed=2),
        FakeRun("projection", 17, True, wall_s=3.0, seed=3),
        FakeRun("ensemble", 30, True, wall_s=2.0, seed=3),
        FakeRun("ensemble", 300, False, wall_s=5.0, seed=4),
        FakeRun("ensemble", 31, True, wall_s=2.0, seed=5),
        FakeRun("maxent", 7, True, wall_s=0.5),  # a method not asked for: ignored
    ]


# Hand-worked statistics of _runs():
# projection: mean (10+12+17)/3 = 13; squared deviations 9+1+16 = 26; var (ddof 1) 26/2 = 13.
P_MEAN, P_SS, P_N = 13.0, 26.0, 3
# ensemble: mean (20+21+25+30+31)/5 = 127/5 = 25.4;
# squared deviations 5.4²+4.4²+0.4²+4.6²+5.6² = 29.16+19.36+0.16+21.16+31.36 = 101.2; var 101.2/4 = 25.3.
E_MEAN, E_SS, E_N = 25.4, 101.2, 5


def _welch_p(mean_a, ss_a, n_a, mean_b, ss_b, n_b):
    """Two-sided Welch test p from the closed form: t = Δ/√(va/na + vb/nb), Welch–Satterthwaite df."""
    qa, qb = ss_a / (n_a - 1) / n_a, ss_b / (n_b - 1) / n_b
    t = (mean_a - mean_b) / math.sqrt(qa + qb)
    df = (qa + qb) ** 2 / (qa**2 / (n_a - 1) + qb**2 / (n_b - 1))
    return 2.0 * stats.t.sf(abs(t), df)


def _student_p(mean_a, ss_a, n_a, mean_b, ss_b, n_b):
    """Two-sided Student (pooled variance) p, only to show the data tells the two tests apart."""
    pooled = (ss_a + ss_b) / (n_a + n_b - 2)
    t = (mean_a - mean_b) / math.sqrt(pooled * (1.0 / n_a + 1.0 / n_b))
    return 2.0 * stats.t.sf(abs(t), n_a + n_b - 2)


def _by_method(summaries):
    return {s.method: s for s in summaries}


# --------------------------------------------------------------------------- summarize
def test_summarize_counts_runs_and_failures():
    s = _by_method(summarize(_runs(), ["projection", "ensemble"]))
    assert [x.method for x in summarize(_runs(), ["ensemble", "projection"])] == ["ensemble", "projection"]
    assert set(s) == {"projection", "ensemble"}  # maxent was not asked for
    assert (s["projection"].runs, s["projection"].matched, s["projection"].failures) == (4, 3, 1)
    assert (s["ensemble"].runs, s["ensemble"].matched, s["ensemble"].failures) == (6, 5, 1)


def test_summarize_mean_over_matched_runs_only():
    s = _by_method(summarize(_runs(), ["projection", "ensemble"]))
    assert s["projection"].mean == pytest.approx(P_MEAN, abs=1e-12)  # not NaN from the None failure
    assert s["ensemble"].mean == pytest.approx(E_MEAN, abs=1e-12)  # not (127+300)/6 = 71.17


def test_summarize_sd_is_sample_sd_ddof_1():
    s = _by_method(summarize(_runs(), ["projection", "ensemble"]))
    assert s["projection"].sd == pytest.approx(math.sqrt(P_SS / (P_N - 1)), rel=1e-12)  # √13 = 3.6056
    assert s["ensemble"].sd == pytest.approx(math.sqrt(E_SS / (E_N - 1)), rel=1e-12)  # √25.3 = 5.0299
    # the population SD (ddof 0) would be √(26/3) = 2.944 and √(101.2/5) = 4.4989
    assert abs(s["projection"].sd - math.sqrt(P_SS / P_N)) > 0.5


def test_summarize_ratio_is_method_over_projection():
    s = _by_method(summarize(_runs(), ["projection", "ensemble"]))
    assert s["ensemble"].ratio == pytest.approx(E_MEAN / P_MEAN, rel=1e-12)  # 25.4 / 13 = 1.9538
    assert s["ensemble"].ratio > 1.0  # the inverted ratio would be 0.5118
    assert s["projection"].ratio == pytest.approx(1.0)


def test_summarize_p_value_is_welch_not_student():
    s = _by_method(summarize(_runs(), ["projection", "ensemble"]))
    welch = _welch_p(E_MEAN, E_SS, E_N, P_MEAN, P_SS, P_N)  # t = 4.0459, df = 5.588, p = 0.0078367
    student = _student_p(E_MEAN, E_SS, E_N, P_MEAN, P_SS, P_N)  # t on 6 df, p = 0.010237
    assert welch == pytest.approx(0.0078367, abs=1e-7)
    assert abs(welch - student) > 2e-3  # the data separates the two tests
    assert s["ensemble"].p_value == pytest.approx(welch, rel=1e-9)
    assert s["projection"].p_value is None  # no test of the baseline against itself


def test_summarize_mean_wall_is_over_every_run():
    s = _by_method(summarize(_runs(), ["projection", "ensemble"]))
    assert s["projection"].mean_wall_s == pytest.approx((1.0 + 2.0 + 6.0 + 3.0) / 4)  # 3.0, failure included
    assert s["ensemble"].mean_wall_s == pytest.approx((5 * 2.0 + 5.0) / 6)  # 2.5


def test_summarize_all_failed_and_single_run_methods():
    runs = _runs() + [
        FakeRun("dissimilarity", None, False, wall_s=4.0),
        FakeRun("dissimilarity", None, False, wall_s=2.0),
        FakeRun("fuzzy", 26, True, wall_s=1.5),
        FakeRun("fuzzy", None, False, wall_s=0.5),
    ]
    s = _by_method(summarize(runs, ["projection", "dissimilarity", "fuzzy", "absent"]))
    d = s["dissimilarity"]
    assert (d.runs, d.matched, d.failures) == (2, 0, 2)
    assert (d.mean, d.sd, d.ratio, d.p_value) == (None, None, None, None)
    assert d.mean_wall_s == pytest.approx(3.0)
    f = s["fuzzy"]
    assert (f.runs, f.matched, f.failures) == (2, 1, 1)
    assert f.mean == 26.0
    assert f.sd is None and f.p_value is None  # one matched run: no SD, no test
    assert f.ratio == pytest.approx(26.0 / 13.0)  # = 2, not 0.5
    a = s["absent"]
    assert (a.runs, a.matched, a.mean, a.sd, a.ratio, a.p_value, a.mean_wall_s) == (0, 0, None, None, None, None, 0.0)


def test_summarize_without_the_baseline_has_no_ratio_or_p():
    s = _by_method(summarize(_runs(), ["ensemble"]))
    assert s["ensemble"].mean == pytest.approx(E_MEAN)
    assert s["ensemble"].ratio is None and s["ensemble"].p_value is None
    # another baseline (mountain_car_cli compares a method with itself this way)
    own = summarize(_runs(), ["ensemble"], baseline="ensemble")[0]
    assert own.ratio == pytest.approx(1.0) and own.p_value is None


def test_summarize_constant_samples():
    def runs(proj, other):
        return [FakeRun("projection", i, True) for i in proj] + [FakeRun("ensemble", i, True) for i in other]

    same = _by_method(summarize(runs([8, 8, 8], [8, 8]), ["projection", "ensemble"]))["ensemble"]
    assert same.p_value == 1.0 and same.sd == 0.0 and same.ratio == 1.0
    apart = _by_method(summarize(runs([8, 8, 8], [9, 9]), ["projection", "ensemble"]))["ensemble"]
    assert apart.p_value == 0.0 and apart.ratio == pytest.approx(9.0 / 8.0)
    # one constant sample against a varying one: Welch with the constant's variance 0,
    # t = (12 − 8) / √(var/n) with var = (4+0+4)/2 = 4, n = 3, df = n − 1 = 2
    one = _by_method(summarize(runs([6, 8, 10], [12, 12]), ["projection", "ensemble"]))["ensemble"]
    assert one.p_value == pytest.approx(2.0 * stats.t.sf(4.0 / math.sqrt(4.0 / 3.0), 2), rel=1e-9)


# --------------------------------------------------------------------------- markdown
HEADER = (
    "| method | runs | failures (> 300 it.) | mean iterations | SD | ratio to projection | "
    "Welch p vs projection | mean wall s/run |"
)
RULE = "|---|---:|---:|---:|---:|---:|---:|---:|"


def test_markdown_table_formats_values_failures_and_none():
    rows = [
        MethodSummary("projection", 100, 99, 109.9, 8.1234, 12.3456, 1.0, None),
        MethodSummary("ensemble", 100, 100, 171.6, 9.95, 20.0, 1.5614, 2.3456e-108),
        MethodSummary("fuzzy", 100, 0, None, None, 3.0, None, None),
        MethodSummary("maxent", 100, 100, 107.0, float("nan"), 0.5, 0.97, 0.123456),
    ]
    assert markdown_table(rows, 300).split("\n") == [
        HEADER,
        RULE,
        "| projection | 100 | 1 | 109.900 | 8.123 | 1.000 | — | 12.346 |",
        "| ensemble | 100 | 0 | 171.600 | 9.950 | 1.561 | 2.35e-108 | 20.000 |",
        "| fuzzy | 100 | 100 | — | — | — | — | 3.000 |",
        "| maxent | 100 | 0 | 107.000 | — | 0.970 | 0.123 | 0.500 |",
    ]


def test_markdown_table_of_summarize():
    table = markdown_table(summarize(_runs(), ["projection", "ensemble"]), 50)
    p = format(_welch_p(E_MEAN, E_SS, E_N, P_MEAN, P_SS, P_N), ".3g")
    assert p == "0.00784"
    assert table.split("\n") == [
        HEADER.replace("> 300", "> 50"),
        RULE,
        "| projection | 4 | 1 | 13.000 | 3.606 | 1.000 | — | 3.000 |",
        f"| ensemble | 6 | 1 | 25.400 | 5.030 | 1.954 | {p} | 2.500 |",
    ]


# --------------------------------------------------------------------------- files
def _one_run():
    return FakeRun("fuzzy", None, False, wall_s=1.23456789, seed=7, reading="paper",
                   epsilon_iteration=12, goal_reached=False, steps=200)


def test_write_csv_one_run(tmp_path):
    path = tmp_path / "runs.csv"
    write_csv([_one_run()], path)
    text = path.read_text()
    assert text.splitlines() == [
        "reading,method,seed,iterations,matched,epsilon_iteration,goal_reached,steps,wall_s",
        "paper,fuzzy,7,,False,12,False,200,1.23456789",
    ]
    rows = list(csv.DictReader(text.splitlines()))
    assert tuple(rows[0]) == CSV_FIELDS


def test_write_json_one_run(tmp_path):
    path = tmp_path / "runs.json"
    write_json([_one_run()], path, "maze", {"map": "m.txt", "features": "auto"})
    text = path.read_text()
    assert text.endswith("}\n")
    doc = json.loads(text)
    assert doc == {
        "env": "maze",
        "map": "m.txt",
        "features": "auto",
        "runs": [{"reading": "paper", "method": "fuzzy", "seed": 7, "iterations": None, "matched": False,
                  "wall_s": 1.234568, "epsilon_iteration": 12}],
    }
    assert list(doc) == ["env", "map", "features", "runs"]


def test_group_wins_counts_groups_by_mean_of_matched_runs_with_a_sign_test():
    from types import SimpleNamespace as R

    from fuzzy_irl_ros.experiments.report import group_wins, group_wins_table

    base = [R(method="projection", iterations=i, matched=True, maze=g)
            for g, i in [("a", 10), ("a", 20), ("b", 30), ("c", 5), ("d", 8), ("e", 9)]]
    runs = [R(method="fuzzy", iterations=i, matched=i is not None and i < 50, maze=g)
            for g, i in [("a", 12), ("a", 14), ("b", 29), ("c", 5), ("d", 100), ("e", None)]]
    # a: 13 < 15 fewer; b: 29 < 30 fewer; c: tie; d: only a failure (100 ≥ 50 is unmatched); e: no matched run
    [(method, n, fewer, more, p)] = group_wins(runs, ["fuzzy"], base)
    assert (method, n, fewer, more) == ("fuzzy", 3, 2, 0)
    assert p == pytest.approx(stats.binomtest(2, 2).pvalue) == pytest.approx(0.5)
    assert group_wins_table([(method, n, fewer, more, p)]).splitlines()[2] == "| fuzzy | 3 | 2 | 0 | 0.5 |"


# ------------------------------------------------------------------ the committed files, re-written
ROOT = Path(__file__).resolve().parents[2]
COMMITTED = sorted((ROOT / "runs").rglob("runs.json"))


def _writer_of(env: str):
    """The run layout the experiment of ``env`` writes: soccer its FIELDS, the maze and mountain car run_record."""
    from fuzzy_irl_ros.experiments import report
    from fuzzy_irl_ros.experiments.soccer_cli import FIELDS

    return (FIELDS, report.fields_record(FIELDS)) if env == "soccer" else (CSV_FIELDS, report.run_record)


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: str(p.relative_to(ROOT / "runs")))
def test_the_writers_reproduce_every_committed_runs_json_and_csv_byte_for_byte(path, tmp_path):
    """The maze's, the mountain car's and the soccer experiment's files come from the same two writers; fed the
    runs of a committed file (and its settings), they write that file again, byte for byte."""
    doc = json.loads(path.read_text())
    fields, record = _writer_of(doc["env"])
    extra = {k: v for k, v in doc.items() if k not in ("env", "runs")}
    write_json([SimpleNamespace(**r) for r in doc["runs"]], tmp_path / "runs.json", doc["env"], extra, record)
    assert (tmp_path / "runs.json").read_bytes() == path.read_bytes()
    committed_csv = path.with_name("runs.csv")
    if committed_csv.exists():  # its values as written (the JSON rounds floats): the layout is the writer's
        with open(committed_csv, newline="") as fh:
            rows = list(csv.DictReader(fh))
        write_csv([SimpleNamespace(**r) for r in rows], tmp_path / "runs.csv", fields)
        assert (tmp_path / "runs.csv").read_bytes() == committed_csv.read_bytes()


def test_there_are_committed_files_of_every_experiment():
    assert {json.loads(p.read_text())["env"] for p in COMMITTED} == {"maze", "mountain-car", "soccer"}
