"""Everything that defines a soccer IRL task besides the world, the method and the seed: :class:`SoccerSettings`.

The choices it names come from their registries: the learner's state spaces (``state_space.STATE_SPACES``, with
their default exploring starts and Q-learning rounds), the match tests (``match.MATCH_TESTS``) and the learners
(:data:`LEARNERS`). The CLI's choices, the coordinator's parameters and their help read the same registries.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from .match import MATCH_TESTS
from .state_space import STATE_SPACES

#: where the batch experiment's Q-learning runs: on the measured transition model, or in pymunk (the literal
#: setting, slow)
LEARNERS = ("model", "pymunk")


@dataclass(frozen=True)
class SoccerSettings:
    """Everything that defines the soccer IRL task besides the world, the method and the seed."""

    n_demos: int = 3  # expert demonstrations (= evaluation starts)
    demo_seed: int = 0  # demonstration i uses start seed demo_seed + i (successful episodes only)
    tolerance: float = 0.25  # match: touch within ceil((1 + tol) × the expert's steps to touch
    front_bins: int = 1  # match: the touch happens with the ball within ± front_bins angle bins of ahead
    fuzzy_width: float = 1.0  # triangle half-width in cells (1 = paper Fig 4: 2 cells per dimension)
    learner: str = "model"  # LEARNERS: "model" (measured transition model) or "pymunk" (the literal setting)
    angle_sub: int = 2  # model resolution: fine sub-cells per learner cell
    distance_sub: int = 2
    absorbing: bool = True  # the touch state is absorbing: it repeats forever in μ and in the Q target
    match: str = "touch"  # the match test that stops a run (match.MATCH_TESTS): "touch" or "score"
    score_factor: float = 1.5  # scoring match: a goal within ceil(score_factor × the expert's steps to the goal)
    state: str = "paper"  # the learner's state space (state_space.STATE_SPACES): "paper", "goal" or "kick"
    bearing_bins: int = 12  # goal-aware state: bins of the field goal's bearing, 30° each, bin 0 centred on lined-up
    exploring_starts: int = 0  # Q-learning also starts from this many seeded random starts (training_starts)
    goal_bins: int = 4  # whole-kick state: bins of the ball's distance to the goal (besides the goal's own bin)

    def __post_init__(self):
        if self.state not in STATE_SPACES:
            raise ValueError(f"unknown soccer state {self.state!r}; choose from {', '.join(STATE_SPACES)}")
        if self.match not in MATCH_TESTS:
            raise ValueError(f"unknown match test {self.match!r}; choose from {', '.join(MATCH_TESTS)}")
        if self.learner not in LEARNERS:
            raise ValueError(f"unknown soccer learner {self.learner!r}; choose from {', '.join(LEARNERS)}")
        if self.bearing_bins < 1:
            raise ValueError(f"bearing_bins must be at least 1, got {self.bearing_bins}")
        if self.exploring_starts < 0:
            raise ValueError(f"exploring_starts must be >= 0, got {self.exploring_starts}")
        if self.goal_bins < 1:
            raise ValueError(f"goal_bins must be at least 1, got {self.goal_bins}")
        if self.episode == "goal":
            if self.learner == "model":
                raise ValueError(f"the {self.state!r} state's episodes run on from the touch to the goal, which the "
                                 "transition model does not cover: use the pymunk learner")
            if self.match != "score":
                raise ValueError(f"the {self.state!r} state's episodes end at the goal: its match test is 'score', "
                                 f"not {self.match!r}")

    @property
    def episode(self) -> str:
        """What ends an episode (``state_space.EPISODES``), the state space's: the first touch or the goal."""
        return STATE_SPACES[self.state].episode

    def to_doc(self) -> dict:
        """The settings as a JSON run file records them: every field, except ``goal_bins`` where the state has no
        goal distance (the files of the states before it have none, and ``--reuse`` compares them)."""
        doc = asdict(self)
        if not STATE_SPACES[self.state].whole_kick:
            del doc["goal_bins"]
        return doc


def default_exploring_starts(state: str) -> int:
    """The exploring starts of a state space when none are given (``STATE_SPACES[state].exploring_starts``)."""
    return STATE_SPACES[state].exploring_starts


def default_learner(state: str) -> str:
    """Where the batch experiment Q-learns when not told, per state space (``STATE_SPACES[state].learner``)."""
    return STATE_SPACES[state].learner


def default_rounds(state: str) -> int:
    """Q-learning rounds per IRL iteration of a state space when none are given (``STATE_SPACES[state].rounds``)."""
    return STATE_SPACES[state].rounds
