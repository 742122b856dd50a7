"""scripts/compare_runs.py: per-run results of two runs.json trees, wall times ignored, every difference named."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare_runs.py"


def _tree(root: Path, runs, settings=None) -> Path:
    (root / "maze").mkdir(parents=True)
    doc = {"env": "maze", "q_learning": settings or {"alpha": 0.1}, "runs": runs}
    (root / "maze" / "runs.json").write_text(json.dumps(doc))
    return root


def _compare(before, after, *extra):
    return subprocess.run([sys.executable, str(SCRIPT), str(before), str(after), *extra], capture_output=True,
                          text=True, timeout=60)


RUN = {"reading": "ours", "method": "fuzzy", "seed": 0, "iterations": 7, "matched": True, "wall_s": 0.5}


def test_the_same_runs_with_other_wall_times_are_identical(tmp_path):
    a = _tree(tmp_path / "a", [RUN])
    b = _tree(tmp_path / "b", [{**RUN, "wall_s": 9.0}])
    got = _compare(a, b, "--out", str(tmp_path / "report.md"))
    assert got.returncode == 0 and "`maze/runs.json`: 1 runs, identical" in got.stdout
    assert (tmp_path / "report.md").read_text().startswith("- `maze/runs.json`: 1 runs, identical")


def test_a_changed_result_or_setting_is_named(tmp_path):
    a = _tree(tmp_path / "a", [RUN])
    b = _tree(tmp_path / "b", [{**RUN, "iterations": 8}], settings={"alpha": 0.2})
    got = _compare(a, b)
    assert got.returncode == 1
    assert "iterations 7 → 8" in got.stdout and "1 of 1 runs differ" in got.stdout
    assert "settings differ: q_learning {'alpha': 0.1} → {'alpha': 0.2}" in got.stdout


def test_subset_and_missing_files(tmp_path):
    a = _tree(tmp_path / "a", [RUN])
    b = _tree(tmp_path / "b", [RUN, {**RUN, "seed": 1}])
    assert _compare(a, b).returncode == 1  # the run sets differ
    assert _compare(a, b, "--subset").returncode == 0
    (tmp_path / "c").mkdir()
    got = _compare(a, tmp_path / "c")
    assert got.returncode == 1 and "missing after" in got.stdout
