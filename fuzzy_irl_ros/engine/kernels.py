"""The compiled Q-learning kernels' common shape: one schedule argument, and one kernel per pair of flags.

A domain writes its ε-greedy Q-learning rounds once, as an ``@njit(cache=True, inline='always')`` function

    rounds(q, omega, starts, world, grid, schedule, fuzzy_q, fuzzy_features) -> steps taken

(``world`` the domain's dynamics, ``grid`` its typed grid, ``schedule`` a :class:`QSchedule`, ``fuzzy_q`` the
membership-weighted Q-learner rather than the tabular one, ``fuzzy_features`` the fuzzy feature map in R = ω·φ
rather than the one-hot one), and :func:`flag_kernels` compiles it into four kernels, one per pair of flags, with
the flags constants in each: LLVM then drops the other pairs' branches and keeps a crisp cell in registers, which a
kernel taking the flags as arguments does not. The typed arguments are named tuples; a rounds function takes any
arrays out of them once, before its loops (numba counts a reference each time an array is taken out of a tuple),
and a grid is best numbers and tuples only.

numba's on-disk cache keys a function by its source file, its name and line, and its bytecode and closure
variables (pickled). Each kernel is made from one template whose only closure variables are its two flags, named
after the rounds function and placed at its line in its file: the cache sits beside the domain's own cache files,
is invalidated when that file changes, and loads in a new process (``test/engine/test_kernels.py``). numba's cache
does not see edits to a compiled function in another file that a kernel inlines: after changing one, clear the
kernels' ``__pycache__/*.nb[ic]``.
"""

from __future__ import annotations

import builtins
import types
from typing import NamedTuple

from numba import njit

from .qlearning import QLearningConfig

#: the pairs (fuzzy Q-learner, fuzzy features) a kernel is compiled for
FLAG_PAIRS = ((False, False), (False, True), (True, False), (True, True))


class QSchedule(NamedTuple):
    """The schedule of one call of a Q-learning kernel: ``rounds`` rounds of at most ``max_steps`` steps with
    learning rate α, discount γ and exploration ε; with ``absorbing`` an absorbing state's target is R/(1−γ)."""

    rounds: int
    max_steps: int
    alpha: float
    gamma: float
    epsilon: float
    absorbing: bool

    @classmethod
    def of(cls, config: QLearningConfig, absorbing: bool, rounds: int | None = None,
           max_steps: int | None = None) -> "QSchedule":
        """A config's schedule (``rounds`` and ``max_steps`` override its own)."""
        return cls(int(config.rounds if rounds is None else rounds),
                   int(config.max_steps if max_steps is None else max_steps), float(config.alpha),
                   float(config.gamma), float(config.epsilon), bool(absorbing))


_ROUNDS = None  # placeholder: each kernel's own globals bind this name to its domain's rounds function


def _template(fuzzy_q, fuzzy_features):
    def kernel(q, omega, starts, world, grid, schedule):
        return _ROUNDS(q, omega, starts, world, grid, schedule, fuzzy_q, fuzzy_features)

    return kernel


def kernel_name(rounds_name: str, fuzzy_q: bool, fuzzy_features: bool) -> str:
    """The name of the kernel of a pair of flags, e.g. ``model_rounds_crisp_q_fuzzy``."""
    return f"{rounds_name}_{'fuzzy' if fuzzy_q else 'crisp'}_q_{'fuzzy' if fuzzy_features else 'onehot'}"


def flag_kernels(rounds) -> dict:
    """(fuzzy Q-learner, fuzzy features) → the compiled kernel ``(q, omega, starts, world, grid, schedule)`` of
    ``rounds`` (an ``@njit(inline='always')`` function, see the module docstring) with those flags."""
    py = rounds.py_func
    code = py.__code__
    kernels = {}
    for fuzzy_q, fuzzy_features in FLAG_PAIRS:
        template = _template(fuzzy_q, fuzzy_features)
        name = kernel_name(py.__name__, fuzzy_q, fuzzy_features)
        where = {"co_filename": code.co_filename, "co_firstlineno": code.co_firstlineno, "co_name": name}
        if hasattr(code, "co_qualname"):  # Python 3.11+
            where["co_qualname"] = name
        scope = {"__name__": py.__module__, "__builtins__": builtins, "_ROUNDS": rounds}
        fn = types.FunctionType(template.__code__.replace(**where), scope, name, None, template.__closure__)
        fn.__qualname__ = name
        fn.__doc__ = (f"``{py.__name__}`` with fuzzy_q={fuzzy_q}, fuzzy_features={fuzzy_features} "
                      "(engine.kernels.flag_kernels).")
        kernels[fuzzy_q, fuzzy_features] = njit(cache=True)(fn)
    return kernels
