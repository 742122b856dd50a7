"""Greedy soccer rollouts in compiled code: the policy, the physics and the stopping rules in one loop.

``engine.episodes.greedy_rollouts`` on in-process pymunk worlds (``worlds.PymunkWorlds``) alternates a Python call
of the agent's ``greedy`` with a compiled control step; between them it builds a ``Step`` and asks
``record_greedy_step`` whether to go on. Here the whole rollout runs in :func:`greedy_control_steps` (numba): the
greedy action of ``engine.fuzzy_q.GridQAgent`` (crisp: the first maximum of Q over the state's cell; fuzzy:
``fuzzy_greedy_decided``), the control step of ``envs.soccer.chipmunk.traction_control_step_observe`` and the
stopping rules of ``record_greedy_step``. It stops where the fuzzy greedy action is one rounding could change (a
near tie): the caller then asks NumPy, as ``GridQAgent.greedy`` does, and goes on with that action.

Each start runs in a space built by chipmunk's C API (``envs.soccer.chipmunk.RawSpace``, the calls of a world
reset). The observations come back as rows with the kernel's phase counts (steps to the touch, steps after it),
from which :class:`CompiledRollouts` records them in bulk as ``record_greedy_step`` would one by one; the rollouts
are the generic loop's (``test/tasks/soccer/test_soccer_rollouts.py`` compares them whole, every field).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit

from ...engine.episodes import Rollout
from ...engine.fuzzy_q import GridQAgent, fuzzy_greedy_decided
from ...envs.soccer.chipmunk import RawSpace, body_poses, observe_bodies, traction_control_step_observe
from ...envs.soccer.observation import OBSERVATION_COLUMNS, TERMINAL_COLUMN, TOUCHED_COLUMN
from ...envs.soccer.rules import TERMINAL_REASONS
from .state_space import StateGrid, learner_cell, observed_state
from .worlds import Frame, PymunkWorlds

#: :func:`greedy_control_steps` status: the rollout stopped (a rule of ``record_greedy_step``, or the buffer is full)
STOPPED = 0
#: status: the greedy action of the current state is a near tie; the caller decides it and passes it as ``action``
NEEDS_ACTION = 1

_new_tuple = tuple.__new__


class ControlPhysics(NamedTuple):
    """A world's control step as the kernel takes it: ``SoccerWorld.traction_args``, ``traction_limits`` and the
    (linear, angular) command of each action (``discrete_twists``), passed to the kernel as a plain tuple
    (:func:`greedy_control_steps`)."""

    substeps: int
    dt: float
    limits: np.ndarray  # (dv_max, dω_max, dlat_max, ball decay, ball dv)
    twists: np.ndarray  # (4, 2)


class GreedyPolicy(NamedTuple):
    """A ``GridQAgent``'s greedy policy as the kernel takes it (a plain tuple, as :class:`ControlPhysics`): Q, the
    Q-learner's kind and its grid packed for ``fuzzy_greedy_decided``."""

    q: np.ndarray
    fuzzy: bool
    grid_floats: np.ndarray
    grid_ints: np.ndarray


@njit(cache=True)
def greedy_action(a, d, b, g, q, fuzzy, grid_floats, grid_ints, grid):
    """``GridQAgent.greedy`` of the learner state (α, d, β, g), or −1 where the fuzzy value is a near tie
    (``fuzzy_greedy_decided``, over as many of the numbers as the grid has dimensions). Crisp: ``np.argmax`` of Q's
    row of the state's cell (``StateSpace.cell``). ``q`` … ``grid_ints``: a :class:`GreedyPolicy`'s; ``grid``:
    ``StateSpace.kernel_grid``."""
    if fuzzy:
        if len(grid.counts) == 4:
            return fuzzy_greedy_decided(q, (a, d, b, g), grid_floats, grid_ints)
        if len(grid.counts) == 3:
            return fuzzy_greedy_decided(q, (a, d, b), grid_floats, grid_ints)
        return fuzzy_greedy_decided(q, (a, d), grid_floats, grid_ints)
    return int(np.argmax(q[learner_cell(a, d, b, g, grid)]))


@njit(cache=True)
def greedy_control_steps(bodies, physics, params, policy, grid_numbers, state, progress, cap, play_on, rows,
                         actions):
    """Greedy control steps of one rollout from the world's current state ``state`` = (α, d, β, g), recording each
    step's observation in ``rows`` and its action in ``actions`` from row 0; returns (rows written, status, phase,
    steps, after).

    ``bodies``: (cpSpace*, robot cpBody*, ball cpBody*); ``physics``: a :class:`ControlPhysics`'s tuple;
    ``params``: ``SoccerWorld.observation_params`` of the episode; ``policy``: a :class:`GreedyPolicy`'s;
    ``grid_numbers``: ``tuple(StateSpace.kernel_grid(...))``, the kernel makes the ``StateGrid`` (each of these is
    a plain tuple: this kernel is called from Python at every near tie, and numba types a named tuple there
    slower). ``progress`` = (action, phase, steps, after): ``action`` ≥ 0 is the first step's
    action (decided by the caller), else each step's is :func:`greedy_action`; phase 0 before the touch with
    ``steps`` steps recorded, phase 1 playing on after it with ``after`` steps played. The stopping rules are
    those of ``engine.episodes.record_greedy_step``: in phase 0 a touch goes on (phase 1) only if ``play_on`` > 0
    and the episode did not end, an end stops, ``steps`` = ``cap`` stops; in phase 1 an end or ``after`` =
    ``play_on`` stops.
    """
    space, robot, ball = bodies
    action, phase, steps, after = progress
    substeps, dt, limits, twists = physics  # the arrays out of the tuples once (numba counts a reference per take)
    q, fuzzy, grid_floats, grid_ints = policy
    grid = StateGrid(*grid_numbers)
    a, d, b, g = state[0], state[1], state[2], state[3]
    k = 0
    while k < rows.shape[0]:
        act = action if k == 0 and action >= 0 else greedy_action(a, d, b, g, q, fuzzy, grid_floats, grid_ints, grid)
        if act < 0:
            return k, NEEDS_ACTION, phase, steps, after
        x, y, th, bx, by, alpha, dist, beta, to_goal, touched, code = traction_control_step_observe(
            space, robot, ball, substeps, dt, twists[act, 0], twists[act, 1], limits[0], limits[1], limits[2],
            limits[3], limits[4], params)
        a, d, b, g = observed_state(alpha, dist, beta, to_goal, code, grid)
        row = rows[k]
        row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7] = x, y, th, bx, by, alpha, dist, beta
        row[8], row[9], row[10] = to_goal, 1.0 if touched else 0.0, code
        actions[k] = act
        k += 1
        ended = code != 0
        if phase == 1:
            after += 1
            if ended or after >= play_on:
                return k, STOPPED, phase, steps, after
        else:
            steps += 1
            if touched:
                if play_on > 0 and not ended:
                    phase = 1
                    continue
                return k, STOPPED, phase, steps, after
            if ended or steps >= cap:
                return k, STOPPED, phase, steps, after
    return k, STOPPED, phase, steps, after


class CompiledRollouts:
    """``engine.episodes.greedy_rollouts`` of a :class:`GridQAgent` on a :class:`PymunkWorlds`, each rollout in
    :func:`greedy_control_steps`, one start after another, in a ``RawSpace`` built with the calls of a reset of
    world 0: the same rollouts (``PymunkWorlds.compiled_greedy_rollouts``)."""

    def __init__(self, worlds: PymunkWorlds):
        self.worlds = worlds
        self._raw: RawSpace | None = None
        self._starts: dict = {}  # start → (observation params, first Step) in a freshly built RawSpace
        self._physics: tuple = (None, None)  # (world config, ControlPhysics tuple) last used
        self._grid: tuple = (None, None)  # (agent's FuzzyGrid, its StateGrid's numbers) last used

    def __call__(self, agent, starts: Sequence, caps: Sequence[int], play_on: int = 0, check=None
                 ) -> list[Rollout] | None:
        """The rollouts, or None where they cannot run here (another kind of agent, a crisp agent whose cells are
        not the worlds' state space's, no compiled physics)."""
        space = self.worlds.space
        if type(agent) is not GridQAgent or (not agent.fuzzy and agent.cell_of != space.cell):
            return None
        world = self.worlds.worlds[0]
        if world.compiled_pointers() is None:
            return None
        if self._raw is None:
            self._raw = RawSpace(world.config)
        if self._physics[0] is not world.config:
            self._physics = (world.config, tuple(ControlPhysics(
                *world.traction_args(), np.array(world.traction_limits(), dtype=np.float64), world.discrete_twists())))
        if self._grid[0] is not agent.grid:
            self._grid = (agent.grid, tuple(space.kernel_grid(grid=agent.grid)))
        physics, grid = self._physics[1], self._grid[1]
        policy = tuple(GreedyPolicy(agent.q, agent.fuzzy, agent._grid_floats, agent._grid_ints))
        max_rows = max([0, *caps]) + int(play_on) + 1
        rows, acts = np.empty((max_rows, OBSERVATION_COLUMNS)), np.empty(max_rows, dtype=np.int64)
        out = []
        try:
            for j, (robot, ball) in enumerate(starts):
                if check is not None:
                    check()
                bodies = self._raw.build(robot, ball)
                params, first = self._start(robot, ball, bodies, world)
                roll = Rollout([first.state], ended=first.ended, infos=[first.info])
                if not first.ended and caps[j] > 0:
                    self._rollout(bodies, physics, params, policy, grid, agent, roll, int(caps[j]), int(play_on),
                                  rows, acts)
                out.append(roll)
        finally:
            self._raw.free()
        return out

    def _start(self, robot, ball, bodies, world) -> tuple:
        """The observation params and the first Step of a start in a space just built for it (the same for every
        build of that start: the build is deterministic), read once per start."""
        key = (tuple(map(float, robot)), tuple(map(float, ball)))
        hit = self._starts.get(key)
        if hit is None:
            params = world.observation_params(body_poses(*bodies[1:])[3:])
            hit = self._starts[key] = (params, self.worlds.step_of(observe_bodies(*bodies[1:], params), True))
        return hit

    def _rollout(self, bodies, physics, params, policy, grid, agent: GridQAgent, roll: Rollout, cap: int,
                 play_on: int, rows, acts) -> None:
        """Run one greedy rollout from its start to its end (:func:`greedy_control_steps`, with NumPy deciding near
        ties) and record its steps (:meth:`_record_rows`)."""
        space = self.worlds.space
        x = roll.states[-1]
        action, phase, steps, after = -1, 0, 0, 0
        while True:
            state = space.kernel_state(x)
            before = steps
            n, status, phase, steps, after = greedy_control_steps(
                bodies, physics, params, policy, grid, state, (action, phase, steps, after), cap, play_on, rows, acts)
            if n >= rows.shape[0]:  # sized for cap + play_on steps: a full buffer would have cut the rollout
                raise AssertionError("compiled greedy rollout filled its row buffer")
            if n:
                x = self._record_rows(roll, rows[:n], acts[:n].tolist(), steps - before)
            self.worlds.steps += n
            if status != NEEDS_ACTION:
                break
            action = int(np.argmax(agent.values(x)))
        if roll.steps != steps or len(roll.after) != after:
            raise AssertionError("compiled greedy rollout disagrees with its recording")

    def _record_rows(self, roll: Rollout, rows: np.ndarray, actions: list, before_touch: int):
        """Record a run of the kernel's steps in ``roll`` as ``record_greedy_step`` would one by one (each row an
        ``envs.soccer.observation.observe`` observation, its Step that of ``PymunkWorlds.step_of``): the first
        ``before_touch`` rows up to the touch (states and infos; the touch or an end of the episode there ends that
        phase, so only their last can be one), the rest played on after it (``after``). In bulk, not one Python
        call per step. Returns the state the rollout is in (``rows`` is not empty)."""
        new = _new_tuple
        rows = rows.tolist()
        states = list(map(self.worlds.space.of_observation, rows))
        touched, terminal = TOUCHED_COLUMN, TERMINAL_COLUMN
        frames = [new(Frame, ((r[0], r[1], r[2]), (r[3], r[4]),
                              TERMINAL_REASONS[int(r[terminal]) - 1] if r[terminal] else None)) for r in rows]
        roll.actions += actions
        if before_touch:
            roll.states += states[:before_touch]
            roll.infos += frames[:before_touch]
            last = rows[before_touch - 1]
            if last[touched]:  # the touch: absorbed, played on from here if at all
                roll.absorbed = True
                roll.after_state = states[before_touch - 1]
                roll.ended_after = bool(last[terminal])
            elif last[terminal]:
                roll.ended = True
        if len(rows) > before_touch:
            roll.after += frames[before_touch:]
            roll.after_state = states[-1]
            if rows[-1][terminal]:
                roll.ended_after = True
        return states[-1]
