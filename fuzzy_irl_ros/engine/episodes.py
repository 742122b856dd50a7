"""Q-learning rounds and greedy rollouts against any set of episodic worlds — written once.

Algorithm 1 step 2 ("compute the optimal policy π_i") and step 3 (μ_i from the greedy policy)
need two loops: ε-greedy training rounds and greedy rollouts. They live here, behind the
:class:`EpisodicWorlds` protocol, and every soccer learner calls them: the ROS learner node
against the simulator's batched lockstep, the batch experiment's ``--learner pymunk`` against
in-process pymunk worlds, the measured transition model (a compiled twin of
:func:`train_rounds` runs on it for speed, tested equal to this loop), and the tests.

The protocol is vectorised: ``n_worlds`` independent worlds that one call steps together, so a
transport with a high per-call cost (a DDS round trip) moves many worlds per call. With one
world the schedule is the plain sequential loop: round r from start r mod k, one step at a
time. With N worlds up to N rounds run at once, all updating the same Q: per call the running
worlds' ε-greedy actions are drawn in world order, the worlds step together, then their Q
updates are applied in world order; a world whose round ends takes the next round not yet
begun. The result is deterministic for a seed and N, whatever the transport (docs/method.md,
"The node graph").

A world reports, per step, the state entered and two flags: ``absorbed`` — the state entered
is absorbing (the soccer touch: the episode is over and the state repeats forever), and
``ended`` — the episode ended otherwise (a terminal event of the world); a round also ends at
``max_steps``. An absorbing step's Q target is R(x')/(1−γ) = R(x') + γR(x') + … when
``absorbing`` is on (docs/method.md, "Soccer"), else R(x') with no successor value; an ended or
capped round bootstraps from x' as usual.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

__all__ = ["EpisodicWorlds", "Step", "Rollout", "TrainingStats", "train_rounds", "greedy_rollouts",
           "record_greedy_step", "absorbing_target"]


class Step(NamedTuple):
    """What a world reports after a reset (``absorbed`` False) or a step (immutable; a NamedTuple, the cheapest
    record to make once per world step)."""

    state: object  # the learner's state x (e.g. (angle, distance))
    absorbed: bool = False  # entered an absorbing state (soccer: the ball was touched)
    ended: bool = False  # the episode ended otherwise (a terminal event of the world)
    info: object = None  # transport-specific extras (e.g. the robot's pose), ignored by the loops


class EpisodicWorlds(Protocol):
    """N independent episodic worlds, stepped together."""

    n_worlds: int

    def reset(self, starts: Mapping[int, object]) -> Mapping[int, Step]:
        """Put each listed world at its start; the Step of each (its start state)."""

    def step(self, actions: Mapping[int, int]) -> Mapping[int, Step]:
        """Advance each listed world one control period with its action; worlds not listed stay as they are."""


class Agent(Protocol):
    """What the loops need from a Q-learner (e.g. :class:`~fuzzy_irl_ros.engine.fuzzy_q.GridQAgent`)."""

    def act(self, x) -> int: ...

    def greedy(self, x) -> int: ...

    def update(self, x, action: int, target_reward: float, x_next, terminal: bool) -> float: ...


@dataclass
class TrainingStats:
    rounds: int = 0
    steps: int = 0  # world steps taken
    absorbed: int = 0  # rounds that ended in an absorbing state (soccer: touches)


@dataclass
class Rollout:
    """A greedy rollout: states x_0 … x_T, stopped at the first absorbing state, an end or the cap."""

    states: list
    absorbed: bool = False
    ended: bool = False
    infos: list = field(default_factory=list)  # Step.info of x_0 … x_T
    actions: list = field(default_factory=list)
    after: list = field(default_factory=list)  # Step.info of the steps played after the absorbing state
    ended_after: bool = False  # the episode ended during those steps
    after_state: object = None  # the current state while playing on

    @property
    def steps(self) -> int:
        return len(self.states) - 1


def absorbing_target(reward: float, gamma: float, absorbing: bool) -> float:
    """Q target on entering an absorbing state: R(x')/(1−γ) (the state repeats forever), or R(x') if off."""
    return reward / (1.0 - gamma) if absorbing else reward


def train_rounds(agent: Agent, worlds: EpisodicWorlds, reward: Callable[[object], float], starts: Sequence,
                 rounds: int, max_steps: int, gamma: float, absorbing: bool = True,
                 check: Callable[[], None] | None = None) -> TrainingStats:
    """``rounds`` ε-greedy Q-learning rounds on ``worlds`` with R(x') = ``reward(x')``; round r starts at
    ``starts[r % len(starts)]`` and runs until an absorbing state, an end or ``max_steps`` steps.

    ``check()`` is called before every reset; it may raise to abort (e.g. a newer request arrived).
    """
    n = worlds.n_worlds
    state: list = [None] * n  # current state per running world (None = idle)
    steps = [0] * n
    pending: dict = {}
    stats = TrainingStats()
    next_round = 0

    def take_next_round(i: int) -> None:
        nonlocal next_round
        state[i] = None
        if next_round < rounds:
            pending[i] = starts[next_round % len(starts)]
            next_round += 1

    for i in range(min(n, rounds)):
        take_next_round(i)
    while True:
        while pending:
            if check is not None:
                check()
            batch, pending = pending, {}
            answers = worlds.reset(batch)
            stats.rounds += len(batch)
            for i in sorted(batch):
                if answers[i].ended:  # a round that starts in an ended state takes no step
                    take_next_round(i)
                else:
                    state[i], steps[i] = answers[i].state, 0
        running = [i for i in range(n) if state[i] is not None]
        if not running:
            return stats
        actions = {i: agent.act(state[i]) for i in running}
        answers = worlds.step(actions)
        stats.steps += len(running)
        for i in running:
            step, x = answers[i], state[i]
            steps[i] += 1
            r = reward(step.state)
            if step.absorbed:
                agent.update(x, actions[i], absorbing_target(r, gamma, absorbing), step.state, True)
                stats.absorbed += 1
                take_next_round(i)
                continue
            agent.update(x, actions[i], r, step.state, False)  # an end or the cap bootstraps from x'
            state[i] = step.state
            if step.ended or steps[i] >= max_steps:
                take_next_round(i)


def greedy_rollouts(agent: Agent, worlds: EpisodicWorlds, starts: Sequence, caps: Sequence[int],
                    play_on: int = 0, check: Callable[[], None] | None = None) -> list[Rollout]:
    """One greedy rollout (no exploration, no learning) from each start, each stopped at the first
    absorbing state, an end, or ``caps[j]`` steps. With ``play_on`` > 0 a rollout that reached the
    absorbing state is played on for up to that many more steps or until the episode ends (to see what
    happens next, e.g. whether the ball goes into the goal); those steps are in ``Rollout.after``.

    Rollouts run up to ``n_worlds`` at once (start j of a chunk in world j); each is the same as run alone.
    Worlds that can run this agent's whole rollout in compiled code offer ``compiled_greedy_rollouts`` (same
    arguments, same rollouts, or None where they cannot), which is used first.
    """
    compiled = getattr(worlds, "compiled_greedy_rollouts", None)
    if compiled is not None:
        rolls = compiled(agent, starts, caps, play_on, check)
        if rolls is not None:
            return rolls
    n = worlds.n_worlds
    out: list[Rollout] = []
    for c0 in range(0, len(starts), n):
        if check is not None:
            check()
        chunk = list(range(c0, min(c0 + n, len(starts))))
        answers = worlds.reset({j - c0: starts[j] for j in chunk})
        rolls, running, state = [], [], {}
        for j in chunk:
            first = answers[j - c0]
            rolls.append(Rollout([first.state], ended=first.ended, infos=[first.info]))
            if not first.ended and caps[j] > 0:
                running.append(j - c0)
                state[j - c0] = first.state
        while running:  # state[k]: the state rollout k acts in (the last one, also while playing on)
            actions = {k: agent.greedy(state[k]) for k in running}
            answers = worlds.step(actions)
            going = []
            for k in running:
                step = answers[k]
                if record_greedy_step(rolls[k], actions[k], step, caps[c0 + k], play_on):
                    going.append(k)
                    state[k] = step.state
            running = going
        out += rolls
    return out


def record_greedy_step(roll: Rollout, action: int, step: Step, cap: int, play_on: int) -> bool:
    """Record one greedy step of a rollout (:func:`greedy_rollouts`' rules); whether it goes on."""
    roll.actions.append(action)
    if roll.absorbed:  # playing on after the absorbing state
        roll.after.append(step.info)
        roll.after_state = step.state
        if step.ended:
            roll.ended_after = True
        return not step.ended and len(roll.after) < play_on
    roll.states.append(step.state)
    roll.infos.append(step.info)
    if step.absorbed:
        roll.absorbed = True
        roll.after_state = step.state
        roll.ended_after = step.ended
        return play_on > 0 and not step.ended
    if step.ended:
        roll.ended = True
        return False
    return roll.steps < cap
