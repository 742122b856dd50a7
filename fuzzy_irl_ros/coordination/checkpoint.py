"""The coordinator's checkpoint: a run and its task as JSON, written atomically after every iteration.

Written (:func:`write_checkpoint`) with :func:`~.files.atomic_write` (temporary file, fsync, rename), so a
crash leaves the previous checkpoint or the new one. It holds the run's id and settings, its origin, the
task (starts, T_E, the expert's states, poses and whole episodes, T_G), μ_E and the whole
``IrlLoop.state_dict()`` (ω, the rule's state, the history). :func:`read_checkpoint` refuses a file of
another version; :func:`resume_refusal` says why a checkpoint's run is not resumed (it finished, or its
settings differ from the parameters while the parameters started it); :func:`run_of_checkpoint` rebuilds
the run, whose answer to its expected iteration, if latched by a learner, then counts.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping

import numpy as np

from ..engine.loop import IrlLoop
from ..engine.readings import get_reading
from ..envs.soccer.config import SoccerConfig
from ..tasks.soccer.state_space import StateSpace
from ..tasks.soccer.task import SoccerTask
from .files import atomic_write
from .run import Run, RunTask, task_settings

#: 4: goal-aware state, scoring match; 3: the coordinator owns the task (run_id, IrlTask)
CHECKPOINT_VERSION = 4


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or resumed; ``str()`` says why (one line)."""


def checkpoint_dict(run: Run) -> dict:
    """The JSON-ready checkpoint of ``run``."""
    task = run.task
    return {
        "version": CHECKPOINT_VERSION,
        "run_id": run.run_id,
        "settings": dict(run.settings),
        "task": {"starts": [[list(r), list(b)] for r, b in task.starts],
                 "expert_touch_steps": list(task.expert_touch_steps),
                 "expert_states": [np.asarray(s).tolist() for s in task.expert_states],
                 "expert_poses": [[list(p) for p in poses] for poses in task.expert_poses],
                 "goal_steps": list(task.goal_steps),
                 "expert_episodes": [[[list(p) for p in robots], [list(b) for b in balls]]
                                     for robots, balls in task.expert_episodes]},
        "mu_expert": [float(v) for v in run.mu_expert],
        "loop": run.loop.state_dict(),
        "finished": bool(run.finished),
        "origin": run.origin,
        "phase": run.phase,
    }


def write_checkpoint(path: str | os.PathLike, run: Run) -> None:
    """Write ``run``'s checkpoint to ``path`` atomically (OSError if it cannot be written)."""
    state = checkpoint_dict(run)
    atomic_write(path, lambda f: json.dump(state, f, allow_nan=True))


def read_checkpoint(path: str | os.PathLike) -> dict:
    """The checkpoint in ``path``; :class:`CheckpointError` if it cannot be read or is of another version
    (FileNotFoundError if there is none)."""
    try:
        with open(path) as f:
            state = json.load(f)
    except FileNotFoundError:
        raise
    except (OSError, ValueError) as exc:
        raise CheckpointError(str(exc)) from None
    if not isinstance(state, dict):
        raise CheckpointError(f"a JSON {type(state).__name__}, not an object")
    if state.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"version {state.get('version')!r}, this coordinator writes {CHECKPOINT_VERSION} "
                              "(delete the file to start over)")
    return state


def resume_refusal(state: Mapping, settings: Mapping) -> str | None:
    """Why the checkpoint's run is not resumed under the parameters' run ``settings`` (None: it is): it finished,
    or the parameters started it and their settings changed since (a goal's run resumes with its own)."""
    try:
        if state["finished"]:
            return "it finished"
        if state.get("origin", "parameters") == "parameters" and state["settings"] != dict(settings):
            return "its settings differ from the parameters"
    except (KeyError, TypeError) as exc:
        raise CheckpointError(f"no {exc}") from None
    return None


def run_of_checkpoint(state: Mapping, config: SoccerConfig) -> Run:
    """The unfinished run of a checkpoint (:class:`CheckpointError` naming what is missing or malformed)."""
    try:
        settings = dict(state["settings"])
        t = state["task"]
        run_task_settings = task_settings(settings, len(t["starts"]))
        task = SoccerTask(config, run_task_settings, [(tuple(r), tuple(b)) for r, b in t["starts"]],
                          [np.asarray(s, dtype=np.float64) for s in t["expert_states"]],
                          [int(v) for v in t["expert_touch_steps"]],
                          StateSpace.of_settings(config, run_task_settings).grid(run_task_settings.fuzzy_width),
                          [[tuple(pose) for pose in poses] for poses in t["expert_poses"]],
                          goal_steps=list(t["goal_steps"]),
                          expert_episodes=[([tuple(p) for p in robots], [tuple(b) for b in balls])
                                           for robots, balls in t["expert_episodes"]])
        loop = IrlLoop.from_state_dict(state["loop"], task.matches)
        mu_expert = np.asarray(state["mu_expert"], dtype=np.float64)
        run_task = RunTask(str(state["run_id"]), loop.method, float(settings["gamma"]),
                           bool(settings["fuzzy_features"]), task,
                           warm_start=get_reading(settings["reading"]).warm_start)
        return Run(run_task, settings, mu_expert, loop, state.get("origin", "parameters"))
    except KeyError as exc:
        raise CheckpointError(f"no {exc}") from None
    except (ValueError, TypeError) as exc:
        raise CheckpointError(" ".join(str(exc).split())) from None
