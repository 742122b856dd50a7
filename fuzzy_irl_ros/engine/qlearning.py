"""Tabular and fuzzy Q-learning (the RL step of Algorithm 1, step 2).

The inner loops are numba-compiled (``cache=True``, so a warm cache costs nothing at
import) because they dominate the cost of every IRL method: 200 rounds × 50 steps per
IRL iteration with the paper's Table 1 settings.

Conventions: the reward is received on entering a state, r_{t+1} = R(s_{t+1}); a
terminal state ends the round and has no successor value.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.typing import signature
from numba.cpython.randomimpl import _randrange_impl, get_next_double, get_state_ptr
from numba.extending import intrinsic


@dataclass(frozen=True)
class QLearningConfig:
    """Q-learning settings; defaults are the paper's Table 1."""

    alpha: float = 0.7
    gamma: float = 0.9
    epsilon: float = 0.05
    rounds: int = 200
    max_steps: int = 50
    warm_start: bool = True  # carry Q across IRL iterations (docs/method.md, "Warm start")

    def __post_init__(self):
        checks = {
            "alpha": 0.0 < self.alpha <= 1.0,
            "gamma": 0.0 <= self.gamma < 1.0,
            "epsilon": 0.0 <= self.epsilon <= 1.0,
            "rounds": self.rounds >= 1,
            "max_steps": self.max_steps >= 1,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"invalid Q-learning setting(s): {', '.join(f'{b}={getattr(self, b)}' for b in bad)}")

    def to_dict(self) -> dict:
        return asdict(self)


# --------------------------------------------------------------------------- numba's NumPy RNG, inlined
# In compiled code np.random.random() and np.random.randint(n) are each a call of a small numba function that LLVM
# does not inline, which fetches the thread-local RNG state from numba's helper library on every draw. The tabular
# Q-learning step makes about two draws (the ε test, the tie breaks), and those calls are most of the cost of
# a step (bench/bench_maze.py). These intrinsics emit the code of numba's own implementations of the two calls
# (numba/np/random/legacy.py: random_impl0; np_randint_impl_2 with low = 0, which randint(n) becomes), built from the
# same numba.cpython.randomimpl helpers, but inline in the caller, where LLVM hoists the state look-up out of the
# loop: the same Mersenne Twister state (seeded by seed_kernels / np.random.seed in compiled code) and the same
# draws, bit for bit. test_qlearning.py checks q_learning_tabular against a reference recorded with the np.random
# calls. numba internals: tied to the pinned numba (requirements.txt); rerun that test after upgrading it.
@intrinsic
def numba_random(typingctx):
    """``np.random.random()`` inlined: a double in [0, 1) from numba's NumPy RNG (two 32-bit Mersenne Twister words)."""

    def codegen(context, builder, sig, args):
        return get_next_double(context, builder, get_state_ptr(context, builder, "np"))

    return signature(types.float64), codegen


@intrinsic
def numba_randint(typingctx, n):
    """``np.random.randint(n)`` inlined, i.e. ``randint(0, n)``: an int64 in [0, n) (32-bit words masked to the bit
    length of n − 1, values >= n rejected; no draw when n = 1); raises ValueError when n <= 0."""
    if not isinstance(n, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        i64 = ir.IntType(64)  # randint(0, n) of an integer n is computed in int64 (np_randint_impl_2)
        return _randrange_impl(context, builder, ir.Constant(i64, 0), args[0], ir.Constant(i64, 1), i64, True, "np")

    return signature(types.int64, types.int64), codegen


# --------------------------------------------------------------------------- per-step helpers
# Compiled and allocation-free, so every Q-learning kernel (these below, the mountain car's and the
# soccer model's) calls them instead of carrying its own copy. The membership-weighted ones take the
# active slots of a state as (cells, weights, n_active), i.e. the output of
# engine.features.memberships_into (a crisp state is one cell with weight 1).
# inline='always' (numba IR inlining): a plain call to an @njit function from another module is not
# inlined by LLVM, and a call per step is a large share of these loops' time. numba's cache does not see edits to an
# inlined or called helper from another file: after changing one, clear the callers' __pycache__/*.nb[ic].
@njit(cache=True, inline='always')
def greedy_action_random_ties(values):
    """argmax_a values[a] with uniform random tie-breaking (reservoir sampling over the maxima).

    RNG draws: one ``randint(ties)`` (:func:`numba_randint`) per value equal to the running maximum met after it,
    ``ties`` counting that maximum's occurrences so far; none without ties.
    """
    best = values[0]
    chosen = 0
    ties = 1
    for a in range(1, values.shape[0]):
        v = values[a]
        if v > best:
            best = v
            chosen = a
            ties = 1
        elif v == best:
            ties += 1
            if numba_randint(ties) == 0:  # reservoir sampling: uniform among ties
                chosen = a
    return chosen


@njit(cache=True, inline='always')
def epsilon_greedy(values, epsilon):
    """ε-greedy choice over action values with uniform random tie-breaking.

    RNG draws: one ``np.random.random()`` (:func:`numba_random`), then either one ``randint(n_actions)``
    (explore) or those of :func:`greedy_action_random_ties`.
    """
    if numba_random() < epsilon:
        return numba_randint(values.shape[0])
    return greedy_action_random_ties(values)


@njit(cache=True, inline='always')
def max_value(values):
    """max_b values[b] (the greedy successor value of the Q target)."""
    best = values[0]
    for b in range(1, values.shape[0]):
        if values[b] > best:
            best = values[b]
    return best


@njit(cache=True, inline='always')
def fuzzy_action_values_into(q, cells, weights, n_active, out):
    """Q(x, ·) = Σ_c m_c(x) Q[c, ·] over the first ``n_active`` slots, into ``out``.

    (Returns nothing: returning an array from a compiled helper costs reference-count updates per call.)
    """
    for b in range(q.shape[1]):
        out[b] = 0.0
    for i in range(n_active):
        w = weights[i]
        if w != 0.0:
            c = cells[i]
            for b in range(q.shape[1]):
                out[b] += w * q[c, b]


@njit(cache=True, inline='always')
def fuzzy_action_value(q, cells, weights, n_active, action):
    """Q(x, a) = Σ_c m_c(x) Q[c, a] (the ``action`` entry of :func:`fuzzy_action_values_into`)."""
    v = 0.0
    for i in range(n_active):
        w = weights[i]
        if w != 0.0:
            v += w * q[cells[i], action]
    return v


@njit(cache=True, inline='always')
def fuzzy_q_update_active(q, cells, weights, n_active, action, target, alpha):
    """Membership-weighted Q update Q[c, a] += α m_c(x) (target − Q(x, a)) over the active slots; returns the TD error.

    With one crisp cell of weight 1 this is the tabular update Q[s, a] += α (target − Q[s, a]).
    """
    td = target - fuzzy_action_value(q, cells, weights, n_active, action)
    for i in range(n_active):
        q[cells[i], action] += alpha * weights[i] * td
    return td


@njit(cache=True)
def fuzzy_action_values(q, cells, weights):
    """Q(x, ·) = Σ_c m_c(x) Q[c, ·] over the active cells of a fuzzy state (§3.3); allocates the result."""
    out = np.empty(q.shape[1])
    fuzzy_action_values_into(q, cells, weights, cells.shape[0], out)
    return out


@njit(cache=True)
def fuzzy_q_update(q, cells, weights, action, target, alpha):
    """Membership-weighted Q update: Q[c, a] += α m_c(x) (target − Q(x, a)) (all slots of ``cells``)."""
    fuzzy_q_update_active(q, cells, weights, cells.shape[0], action, target, alpha)


@njit(cache=True)
def seed_kernels(seed):
    """Seed numba's own RNG (separate from NumPy's global RNG)."""
    np.random.seed(seed)


@njit(cache=True)
def q_learning_tabular(q, next_state, terminal, reward, start, rounds, max_steps, alpha, gamma, epsilon):
    """Run ``rounds`` ε-greedy Q-learning rounds of at most ``max_steps`` from ``start``.

    ``q`` (S, A) is updated in place; ``next_state`` (S, A) is the deterministic
    transition table; ``reward`` (S,) is R(s) = ω·φ(s). Returns the number of steps taken.
    """
    steps = 0
    for _ in range(rounds):
        s = start
        for _t in range(max_steps):
            a = epsilon_greedy(q[s], epsilon)
            s2 = next_state[s, a]
            target = reward[s2]
            if not terminal[s2]:
                target += gamma * max_value(q[s2])
            q[s, a] += alpha * (target - q[s, a])
            steps += 1
            s = s2
            if terminal[s]:
                break
    return steps


@njit(cache=True)
def greedy_rollout_tabular(q, next_state, terminal, start, max_steps):
    """States visited by the greedy policy (first maximum on ties) from ``start``.

    Returns s_0 … s_T, ending at a terminal state or after ``max_steps`` moves.
    """
    path = np.empty(max_steps + 1, dtype=np.int64)
    path[0] = start
    s = start
    n = 1
    for _ in range(max_steps):
        s = next_state[s, np.argmax(q[s])]
        path[n] = s
        n += 1
        if terminal[s]:
            break
    return path[:n]
