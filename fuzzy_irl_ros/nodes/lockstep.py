"""The simulator's batched lockstep as worlds for the engine's loops (``engine.episodes.EpisodicWorlds``).

:class:`LockstepWorlds` wraps a :class:`~fuzzy_irl_ros.nodes.batch_client.BatchClient` session: a
reset or a step of any subset of the worlds is one request/answer round trip over DDS. The
engine's ``train_rounds`` and ``greedy_rollouts`` then run exactly as on in-process pymunk worlds
(``tasks.soccer.PymunkWorlds``): same starts, same touch test (the simulator's ``touched`` column,
``envs.soccer.ball_touched`` since the world's reset), same end of an episode (the simulator's terminal
flag = ``SoccerWorld.terminal_reason``).
"""

from __future__ import annotations

from collections.abc import Mapping

from ..engine.episodes import Step
from ..envs.soccer import TERMINAL_REASONS, relative_ball_from
from ..tasks.soccer import Frame, StateSpace
from . import interfaces as ifc


def _frame(row) -> Frame:
    event = int(row[ifc.B_EVENT])
    return Frame((float(row[ifc.B_ROBOT_X]), float(row[ifc.B_ROBOT_Y]), float(row[ifc.B_ROBOT_THETA])),
                 (float(row[ifc.B_BALL_X]), float(row[ifc.B_BALL_Y])),
                 TERMINAL_REASONS[event - 1] if 0 < event <= len(TERMINAL_REASONS) else None)


class LockstepWorlds:
    """The ``client.n`` worlds of a configured batch session; starts are ((robot x, y, θ), (ball x, y)); the state
    is ``space.state`` (default: the paper's, on the default config's grid)."""

    def __init__(self, client, space: StateSpace | None = None):
        self.client = client
        self.space = space
        self.n_worlds = int(client.n)
        self.steps = 0  # world steps taken
        self.round_trips = 0

    def _state(self, f: Frame):
        return relative_ball_from(f.robot, f.ball) if self.space is None else self.space.state(f.robot, f.ball)

    def reset(self, starts: Mapping[int, object]) -> dict[int, Step]:
        rows = self.client.reset(dict(starts)).tolist()
        self.round_trips += 1
        out = {}
        for i in starts:
            f = _frame(rows[i])
            out[i] = Step(self._state(f), ended=bool(rows[i][ifc.B_TERMINAL]), info=f)
        return out

    def step(self, actions: Mapping[int, int]) -> dict[int, Step]:
        codes = [ifc.BATCH_HOLD] * self.n_worlds
        for i, a in actions.items():
            codes[i] = int(a)
        rows = self.client.step(codes).tolist()
        self.round_trips += 1
        self.steps += len(actions)
        out = {}
        for i in actions:
            f = _frame(rows[i])
            out[i] = Step(self._state(f), absorbed=bool(rows[i][ifc.B_TOUCHED]), ended=bool(rows[i][ifc.B_TERMINAL]),
                          info=f)
        return out
