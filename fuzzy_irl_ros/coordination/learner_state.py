"""The learner's state across faults: a snapshot of Q and the exploration RNG, and the state file.

An iteration starts from a snapshot (:class:`QSnapshot`) and goes back to it when the simulator stops
answering, so the retried iteration is computed exactly as if nothing had happened. After every
answered iteration the learner saves Q, the RNG's state and its answer (:class:`LearnerStateFile`,
written atomically); a restarted learner of the same run takes Q and the RNG back from it and gives
that answer again if the coordinator asks for that iteration once more.

File format (JSON): ``run_id``, ``iteration``, ``q`` (a list of rows), ``rng`` (numpy's bit generator
state) and ``answer`` (the serialized answer, base64).
"""

from __future__ import annotations

import base64
import json
import os
from dataclasses import dataclass

import numpy as np

from .files import atomic_write


@dataclass(frozen=True)
class QSnapshot:
    """Q and the exploration RNG of an agent (anything with ``q``, an array, and ``rng``, a numpy Generator)."""

    q: np.ndarray
    rng_state: dict

    @classmethod
    def of(cls, agent) -> "QSnapshot":
        return cls(agent.q.copy(), agent.rng.bit_generator.state)

    def restore(self, agent) -> None:
        agent.q[:] = self.q
        agent.rng.bit_generator.state = self.rng_state


@dataclass(frozen=True)
class SavedState:
    run_id: str
    iteration: int
    snapshot: QSnapshot
    answer: bytes  # the serialized answer to ``iteration``

    def restore_into(self, agent, run_id: str) -> str | None:
        """Put Q and the RNG back into ``agent`` of run ``run_id``: None if done, else why not."""
        if self.run_id != run_id:
            return f"it is of run {self.run_id}"
        q = self.snapshot.q
        if q.shape != agent.q.shape:
            return f"Q of shape {q.shape}, the run's is {agent.q.shape}"
        if not np.all(np.isfinite(q)):
            return "Q has NaN or inf values"
        self.snapshot.restore(agent)
        return None


class LearnerStateFile:
    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)

    def save(self, run_id: str, iteration: int, agent, answer: bytes) -> None:
        """Q, the RNG and the answer after ``iteration`` (OSError if the file cannot be written)."""
        state = {"run_id": str(run_id), "iteration": int(iteration), "q": agent.q.tolist(),
                 "rng": agent.rng.bit_generator.state, "answer": base64.b64encode(bytes(answer)).decode()}
        atomic_write(self.path, lambda f: json.dump(state, f))

    def load(self) -> SavedState | None:
        """The saved state (None if there is no file); ValueError saying why an existing file is unusable."""
        try:
            with open(self.path) as f:
                state = json.load(f)
            saved = SavedState(str(state["run_id"]), int(state["iteration"]),
                               QSnapshot(np.asarray(state["q"], dtype=np.float64), dict(state["rng"])),
                               base64.b64decode(state["answer"], validate=True))
        except FileNotFoundError:
            return None
        except KeyError as exc:
            raise ValueError(f"no {exc}") from None
        except (OSError, ValueError, TypeError) as exc:
            raise ValueError(" ".join(str(exc).split())) from None
        if saved.snapshot.q.ndim != 2:
            raise ValueError(f"Q of shape {saved.snapshot.q.shape} is not a table")
        return saved
