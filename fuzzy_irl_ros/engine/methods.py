"""The IRL methods: one registry that every CLI, node parameter, action goal check and help text reads.

A method is a name for an update rule (:mod:`~fuzzy_irl_ros.engine.updates`) together with what the rest of
the project needs to know about it: the options it takes from a reading
(:class:`~fuzzy_irl_ros.engine.readings.Reading`), the feature map its ``auto`` pairs it with, whether it
needs a known tabular model, whether the ROS node graph offers it, and one line of help. Adding a rule is
its class in ``engine.updates`` and one entry in :data:`METHODS`; every list of method names (the
experiments' ``--methods``, ``fuzzy-irl render --method``, ``fuzzy-irl run --method``, ``fuzzy-irl demo
--method``, the coordinator's ``method`` parameter and its irl/run goal check) comes from here.

The feature map Φ (:data:`FEATURE_MAPS`) and the Q-learner (:data:`Q_LEARNERS`) are chosen apart from the
rule; their ``auto`` follows the method's pairing (docs/method.md, "Feature map, Q-learner, update rule").
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import MappingProxyType

from .updates import DissimilarityRule, EnsembleRule, MaxEntRule, ProjectionRule, UpdateRule


def _no_options(reading) -> dict:
    return {}


@dataclass(frozen=True)
class Method:
    """One IRL method: its update rule and how the experiments, the node graph and the help texts treat it."""

    name: str
    rule: Callable[..., UpdateRule]  # the rule's class (or a factory taking the rule options as keywords)
    help: str  # one line, for --help texts
    #: the rule options a reading decides (engine.readings.Reading → keyword arguments of ``rule``)
    reading_options: Callable[[object], dict] = _no_options
    #: the feature map of ``features="auto"``: fuzzy memberships (True) or one-hot cells (the paper's pairing)
    fuzzy_features: bool = False
    #: needs a known tabular model (soft value iteration over it), which only some experiments have
    needs_model: bool = False
    #: offered by the ROS node graph (coordinator parameter, irl/run goals, fuzzy-irl run / demo)
    on_graph: bool = True
    #: one of the paper's methods (its tables compare them; the others are our baselines)
    paper: bool = True

    def make_rule(self, options: dict | None = None) -> UpdateRule:
        """A fresh rule with ``options`` (e.g. :meth:`rule_options` of a reading); ValueError names an unknown one."""
        options = dict(options or {})
        accepted = _keywords(self.rule)
        unknown = sorted(set(options) - accepted)
        if unknown:
            raise ValueError(f"IRL method {self.name!r} takes no option {', '.join(map(repr, unknown))}"
                             + (f"; its options: {', '.join(sorted(accepted))}" if accepted else "; it takes none"))
        rule = self.rule(**options)
        rule.name = self.name  # two methods may share a rule class (dissimilarity, fuzzy)
        return rule

    def rule_options(self, reading) -> dict:
        """The options ``reading`` gives this method's rule."""
        return dict(self.reading_options(reading))


def _keywords(factory) -> set[str]:
    return {name for name, p in inspect.signature(factory).parameters.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def _ensemble_options(reading) -> dict:
    return {"atol": reading.feature_match_atol, "literal_squared": reading.ensemble_literal_squared}


def _dissimilarity_options(reading) -> dict:
    return {"scale": reading.dissimilarity_scale, "omega_init": reading.omega_init}


def _maxent_options(reading) -> dict:
    return {"learning_rate": reading.maxent_step()}


#: Every IRL method by name, in the order the tables list them.
METHODS: MappingProxyType[str, Method] = MappingProxyType({m.name: m for m in (
    Method("projection", ProjectionRule, "Abbeel & Ng's projection method, the paper's counterpart"),
    Method("ensemble", EnsembleRule, "AdaBoost.M1-style feature weights of Algorithm 1 (eqs. 6–9)",
           reading_options=_ensemble_options),
    Method("dissimilarity", DissimilarityRule, "the dissimilarity step of eqs. 11–12 on one-hot features",
           reading_options=_dissimilarity_options),
    Method("fuzzy", DissimilarityRule, "the proposed method, the dissimilarity step on fuzzy features (§3.3)",
           reading_options=_dissimilarity_options, fuzzy_features=True),
    Method("maxent", MaxEntRule, "maximum causal entropy IRL (Ziebart 2010) on a known tabular model",
           reading_options=_maxent_options, needs_model=True, on_graph=False, paper=False),
)})

#: The methods the ROS node graph offers (its learners Q-learn; none of them holds a tabular model).
GRAPH_METHODS: tuple[str, ...] = tuple(name for name, m in METHODS.items() if m.on_graph)


def method_names(*, graph: bool = False) -> tuple[str, ...]:
    """The registry's names (``graph``: those the node graph offers), in table order."""
    return GRAPH_METHODS if graph else tuple(METHODS)


def paper_methods() -> tuple[str, ...]:
    """The paper's methods (the maze's default ``--methods``, Table 2's rows), in table order."""
    return tuple(name for name, m in METHODS.items() if m.paper)


def get_method(name: str) -> Method:
    """The method called ``name``; ValueError (one line, naming the choices) for an unknown name."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown IRL method {name!r}; choose from {', '.join(METHODS)}") from None


def make_rule(method: str, options: dict | None = None) -> UpdateRule:
    """The update rule behind a method name; ``options`` are the rule's documented readings."""
    return get_method(method).make_rule(options)


def needing_a_model(names: Iterable[str]) -> list[str]:
    """Which of ``names`` need a known tabular model (for experiments that have none to refuse them)."""
    return [n for n in names if n in METHODS and METHODS[n].needs_model]


def methods_help(names: Iterable[str] | None = None) -> str:
    """``name: help`` of each method (default all), for a --help text."""
    return "; ".join(f"{n}: {get_method(n).help}" for n in (METHODS if names is None else names))


#: Which feature map Φ a run uses (in R = ω·φ and μ), independent of the update rule: ``auto`` is the paper's
#: pairing (each method's ``fuzzy_features``: fuzzy memberships for the ``fuzzy`` method only, one-hot cells for
#: every other); ``onehot`` / ``fuzzy`` force one map for any method, so the feature map and the update rule can
#: be measured separately. The Q-learner is a third, separate choice (Q_LEARNERS), whose ``auto`` follows this one.
FEATURE_MAPS = ("auto", "onehot", "fuzzy")


def uses_fuzzy_features(method: str, features: str = "auto") -> bool:
    """Whether a run of ``method`` with feature-map choice ``features`` uses fuzzy features (see FEATURE_MAPS)."""
    if features not in FEATURE_MAPS:
        raise ValueError(f"unknown feature map {features!r}; choose from {', '.join(FEATURE_MAPS)}")
    spec = get_method(method)
    if features == "auto":
        return spec.fuzzy_features
    return features == "fuzzy"


#: Which Q-learner a run uses where an experiment has a choice (mountain car, soccer; the maze's Q is tabular on
#: its cells), independent of the feature map and of the update rule: ``crisp`` is tabular Q over the grid's cells
#: (the one cell containing x, weight 1); ``fuzzy`` the membership-weighted Q-learner, Q(x,a) = Σ_c m_c(x) Q[c,a]
#: with the update Q[c,a] += α m_c(x) δ; ``auto`` follows the feature map (the fuzzy Q-learner iff
#: :func:`uses_fuzzy_features`).
Q_LEARNERS = ("auto", "crisp", "fuzzy")


def uses_fuzzy_q_learner(method: str, q_learner: str = "auto", features: str = "auto") -> bool:
    """Whether a run of ``method`` uses the membership-weighted Q-learner (see Q_LEARNERS); ``features`` is the
    run's feature-map choice, which ``auto`` follows."""
    if q_learner not in Q_LEARNERS:
        raise ValueError(f"unknown Q-learner {q_learner!r}; choose from {', '.join(Q_LEARNERS)}")
    fuzzy_features = uses_fuzzy_features(method, features)  # validates method and features
    if q_learner == "auto":
        return fuzzy_features
    return q_learner == "fuzzy"
