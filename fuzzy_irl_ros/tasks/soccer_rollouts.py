"""Greedy soccer rollouts in compiled code: the policy, the physics and the stopping rules in one loop.

``engine.episodes.greedy_rollouts`` on in-process pymunk worlds (``tasks.soccer.PymunkWorlds``) alternates a
Python call of the agent's ``greedy`` with a compiled control step; between them it builds a ``Step`` and asks
``record_greedy_step`` whether to go on. Most of a rollout's time went into that Python between the steps. Here
the whole rollout runs in :func:`greedy_control_steps` (numba): the greedy action of
``engine.fuzzy_q.GridQAgent`` (crisp: the first maximum of Q over the state's cell; fuzzy:
``fuzzy_greedy_decided``), the control step of ``envs.soccer._traction_control_step_observe`` and the stopping
rules of ``record_greedy_step``. It stops where the fuzzy greedy action is one rounding could change (a near
tie): the caller then asks NumPy, as ``GridQAgent.greedy`` does, and goes on with that action.

The observations come back as rows with the kernel's phase counts (steps to the touch, steps after it), from which
``PymunkWorlds._record_rows`` records them in bulk as ``record_greedy_step`` would one by one; the rollouts are the
generic loop's (``test/tasks/test_soccer_rollouts.py`` compares them whole, every field).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..engine.fuzzy_q import fuzzy_greedy_decided
from ..envs.soccer import _traction_control_step_observe
from .soccer import learner_cell

#: :func:`greedy_control_steps` status: the rollout stopped (a rule of ``record_greedy_step``, or the buffer is full)
STOPPED = 0
#: status: the greedy action of the current state is a near tie; the caller decides it and passes it as ``action``
NEEDS_ACTION = 1
#: columns of an observation row (``envs.soccer.observe``): x, y, θ, ball x, ball y, α, d, β, touched, code
OBSERVATION_COLUMNS = 10


@njit(cache=True)
def greedy_action(q, a, d, b, fuzzy, goal, grid_floats, grid_ints, n_angle, n_distance, distance_upper,
                  bearing_bins):
    """``GridQAgent.greedy`` of the learner state (α, d[, β]) (compiled), or −1 where the fuzzy value is a near tie
    (``fuzzy_greedy_decided``). Crisp: ``np.argmax`` of Q's row of the state's cell (``StateSpace.cell``)."""
    if fuzzy:
        if goal:
            return fuzzy_greedy_decided(q, (a, d, b), grid_floats, grid_ints)
        return fuzzy_greedy_decided(q, (a, d), grid_floats, grid_ints)
    cell = learner_cell(a, d, b if goal else 0.0, n_angle, n_distance, distance_upper, bearing_bins)
    return int(np.argmax(q[cell]))


@njit(cache=True)
def greedy_control_steps(space, robot, ball, substeps, dt, limits, twists, params, q, fuzzy, goal, grid_floats,
                         grid_ints, cell_numbers, state, action, phase, steps, after, cap, play_on, rows, actions):
    """Greedy control steps of one rollout from the world's current state ``state`` = (α, d, β), recording each
    step's observation in ``rows`` and its action in ``actions`` from row 0; returns (rows written, status, phase,
    steps, after).

    ``action`` ≥ 0 is the first step's action (decided by the caller), else each step's is :func:`greedy_action`.
    The rollout's progress is (``phase``, ``steps``, ``after``): phase 0 before the touch with ``steps`` steps
    recorded, phase 1 playing on after it with ``after`` steps played. The stopping rules are those of
    ``engine.episodes.record_greedy_step``: in phase 0 a touch goes on (phase 1) only if ``play_on`` > 0 and the
    episode did not end, an end stops, ``steps`` = ``cap`` stops; in phase 1 an end or ``after`` = ``play_on``
    stops. ``limits``: ``SoccerWorld.traction_limits()``; ``twists``: ``SoccerWorld.discrete_twists()``;
    ``cell_numbers``: (n_angle, n_distance, distance upper, bearing bins) of ``StateSpace.cell``.
    """
    n_angle, n_distance = int(cell_numbers[0]), int(cell_numbers[1])
    upper, bearing_bins = cell_numbers[2], int(cell_numbers[3])
    a, d, b = state[0], state[1], state[2]
    k = 0
    while k < rows.shape[0]:
        act = action if k == 0 and action >= 0 else greedy_action(
            q, a, d, b, fuzzy, goal, grid_floats, grid_ints, n_angle, n_distance, upper, bearing_bins)
        if act < 0:
            return k, NEEDS_ACTION, phase, steps, after
        x, y, th, bx, by, a, d, b, touched, code = _traction_control_step_observe(
            space, robot, ball, substeps, dt, twists[act, 0], twists[act, 1], limits[0], limits[1], limits[2],
            limits[3], limits[4], params)
        row = rows[k]
        row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7] = x, y, th, bx, by, a, d, b
        row[8], row[9] = 1.0 if touched else 0.0, code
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
