"""Named sets of decisions on the paper's ambiguities (docs/method.md, "Readings").

``paper`` is the literal reproduction: Table 1 settings, Q re-learned from zero in every
IRL iteration ("compute the optimal policy π_i"), Algorithm 1 step 5 as printed (D
squared), eq. (11) as one scalar. ``ours`` is our best documented reading: Q warm-started
across iterations, AdaBoost.M1's D update, per-feature dissimilarity. ``extended`` is our
extension beyond the paper; only it makes the goal absorbing (the maze's goal and the mountain car's).
All use the exact feature test of Algorithm 1 step 4 and ω₀ = 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from .methods import get_method


#: MaxEnt's best Adam step by whether the maze's goal is absorbing: of the grid 0.1 … 100 measured on the default
#: map and 20 generated mazes, the best on the generated mazes and within one iteration of the best on the default
#: map (docs/method.md, "MaxEnt's step size"; runs/maze-maxent-steps).
MAXENT_BEST_STEP = {False: 3.0, True: 30.0}


@dataclass(frozen=True)
class Reading:
    name: str
    warm_start: bool
    ensemble_literal_squared: bool
    dissimilarity_scale: str
    feature_match_atol: float = 1e-6
    omega_init: str = "zero"
    fuzzy_width: float = 1.1  # triangle half-width in cells for the maze's fuzzy features (docs/method.md)
    # MaxEnt's Adam step; None: the best measured step for this reading's goal (MAXENT_BEST_STEP)
    maxent_learning_rate: float | None = None
    # the goal (maze, mountain car) repeats forever in μ and in the Q target (docs/method.md, "The maze's absorbing goal")
    absorbing_goal: bool = False

    def rule_options(self, method: str) -> dict:
        """The options this reading gives ``method``'s rule (engine.methods: each method names the ones it takes)."""
        return get_method(method).rule_options(self)

    def maxent_step(self) -> float:
        """MaxEnt's Adam step size: ``maxent_learning_rate`` if set, else the best for the goal (MAXENT_BEST_STEP)."""
        if self.maxent_learning_rate is not None:
            return float(self.maxent_learning_rate)
        return MAXENT_BEST_STEP[self.absorbing_goal]

    def to_dict(self) -> dict:
        return asdict(self)

    def with_options(self, **changes) -> "Reading":
        return replace(self, **changes)


READINGS = {
    "paper": Reading("paper", warm_start=False, ensemble_literal_squared=True, dissimilarity_scale="rms"),
    "ours": Reading("ours", warm_start=True, ensemble_literal_squared=False, dissimilarity_scale="per_feature"),
    # Our extension, reported beside the reproduction: eq. (11)'s normalised difference as the
    # step and a narrow fuzzy neighbour credit (docs/method.md, "Beyond the reproduction").
    "extended": Reading(
        "extended", warm_start=True, ensemble_literal_squared=False, dissimilarity_scale="normalized",
        absorbing_goal=True,
    ),
}


def get_reading(name: str) -> Reading:
    try:
        return READINGS[name]
    except KeyError:
        raise ValueError(f"unknown reading {name!r}; choose from {', '.join(READINGS)}") from None
