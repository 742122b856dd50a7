"""coordination.checkpoint: the run and its task to and from JSON, written atomically, refused across versions."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import evaluation

from fuzzy_irl_ros.coordination import checkpoint as ck
from fuzzy_irl_ros.coordination.run import Run


@pytest.fixture
def run(task, settings):
    r = Run.start(task, settings, origin="goal")
    r.count({"/learner": evaluation(task, [0.1] * 180, matched=False)})
    r.count({"/learner": evaluation(task, [0.05] * 180, matched=False)})
    return r


def test_a_run_round_trips(run, config, tmp_path):
    path = tmp_path / "c" / "checkpoint.json"
    ck.write_checkpoint(path, run)
    state = ck.read_checkpoint(path)
    back = ck.run_of_checkpoint(state, config)
    assert (back.run_id, back.iteration, back.origin, back.settings) == (run.run_id, 2, "goal", run.settings)
    assert back.run_task.warm_start is run.run_task.warm_start and back.run_task.gamma == run.run_task.gamma
    assert np.array_equal(back.mu_expert, run.mu_expert) and np.array_equal(back.loop.omega, run.loop.omega)
    assert back.task.starts == run.task.starts and back.task.expert_touch_steps == run.task.expert_touch_steps
    assert back.loop.rule.state_dict() == run.loop.rule.state_dict()
    assert [r.__dict__ for r in back.loop.history] == [r.__dict__ for r in run.loop.history]
    # the resumed run goes on as the original would
    a, _ = run.count({"/learner": evaluation(run.task, [0.2] * 180, matched=False)})
    b, _ = back.count({"/learner": evaluation(back.task, [0.2] * 180, matched=False)})
    assert a.__dict__ == b.__dict__ and np.array_equal(run.loop.omega, back.loop.omega)


def test_the_write_is_atomic(run, tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.json"
    ck.write_checkpoint(path, run)
    before = path.read_text()
    calls = []

    def failing_dump(state, f, **kw):  # writes half a file, then the process "dies"
        f.write(json.dumps(state)[:100])
        calls.append(f.name)
        raise OSError("disk full")

    monkeypatch.setattr(ck.json, "dump", failing_dump)
    with pytest.raises(OSError, match="disk full"):
        ck.write_checkpoint(path, run)
    assert calls and path.read_text() == before  # the old checkpoint, whole
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.json"]  # no temporary file left


def test_the_temporary_file_is_fsynced_before_the_rename(run, tmp_path, monkeypatch):
    import os

    from fuzzy_irl_ros.coordination import files

    order = []
    monkeypatch.setattr(files.os, "fsync", lambda fd: order.append("fsync"))
    real_replace = os.replace
    monkeypatch.setattr(files.os, "replace", lambda a, b: (order.append("replace"), real_replace(a, b)))
    ck.write_checkpoint(tmp_path / "checkpoint.json", run)
    assert order == ["fsync", "replace", "fsync"]  # the file, then the rename, then the folder holding it


def test_other_versions_and_bad_files_are_refused(run, config, tmp_path):
    path = tmp_path / "checkpoint.json"
    state = ck.checkpoint_dict(run)
    path.write_text(json.dumps({**state, "version": 3}))
    with pytest.raises(ck.CheckpointError, match="version 3, this coordinator writes 4"):
        ck.read_checkpoint(path)
    path.write_text("{not json")
    with pytest.raises(ck.CheckpointError):
        ck.read_checkpoint(path)
    path.write_text("[1, 2]")
    with pytest.raises(ck.CheckpointError, match="not an object"):
        ck.read_checkpoint(path)
    with pytest.raises(FileNotFoundError):
        ck.read_checkpoint(tmp_path / "none.json")
    broken = dict(state)
    del broken["task"]
    with pytest.raises(ck.CheckpointError, match="no 'task'"):
        ck.run_of_checkpoint(broken, config)


def test_resume_refusal(run, settings):
    state = ck.checkpoint_dict(run)
    assert ck.resume_refusal(state, {**settings, "method": "projection"}) is None  # a goal's run keeps its settings
    parameters_run = {**state, "origin": "parameters"}
    assert ck.resume_refusal(parameters_run, settings) is None
    assert ck.resume_refusal(parameters_run, {**settings, "gamma": 0.8}) == "its settings differ from the parameters"
    assert ck.resume_refusal({**state, "finished": True}, settings) == "it finished"
