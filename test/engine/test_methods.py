"""engine.methods: the one registry of IRL methods — what each entry says, and one clear error for a name it
does not know. (That every consumer offers exactly these names: test/experiments/test_cli_options.py,
test/graph/test_method_choices.py, test/nodes/test_coordinator_methods.py.)"""

from __future__ import annotations

import inspect

import pytest

from fuzzy_irl_ros.engine import methods
from fuzzy_irl_ros.engine.methods import (
    GRAPH_METHODS,
    METHODS,
    get_method,
    make_rule,
    method_names,
    methods_help,
    needing_a_model,
    paper_methods,
    uses_fuzzy_features,
    uses_fuzzy_q_learner,
)
from fuzzy_irl_ros.engine.readings import READINGS, get_reading
from fuzzy_irl_ros.engine.updates import DissimilarityRule, EnsembleRule, MaxEntRule, ProjectionRule, UpdateRule

# written out from docs/method.md and the paper, not read from the registry
EXPECTED = {  # name: (rule class, auto feature map fuzzy, needs a model, on the node graph, one of the paper's)
    "projection": (ProjectionRule, False, False, True, True),
    "ensemble": (EnsembleRule, False, False, True, True),
    "dissimilarity": (DissimilarityRule, False, False, True, True),
    "fuzzy": (DissimilarityRule, True, False, True, True),
    "maxent": (MaxEntRule, False, True, False, False),
}
UNKNOWN = "unknown IRL method 'nonsense'; choose from projection, ensemble, dissimilarity, fuzzy, maxent"


def test_the_registry_holds_the_methods_in_table_order():
    assert list(METHODS) == list(EXPECTED) == list(method_names())
    assert GRAPH_METHODS == method_names(graph=True) == ("projection", "ensemble", "dissimilarity", "fuzzy")
    assert paper_methods() == ("projection", "ensemble", "dissimilarity", "fuzzy")
    assert needing_a_model(["fuzzy", "maxent", "cloning"]) == ["maxent"]
    with pytest.raises(TypeError):
        METHODS["new"] = METHODS["fuzzy"]  # read-only: a method is added by its entry, nowhere else


@pytest.mark.parametrize("name", list(EXPECTED))
def test_each_entry(name):
    rule_class, fuzzy, model, graph, paper = EXPECTED[name]
    m = get_method(name)
    assert m.name == name and isinstance(m.help, str) and m.help and "\n" not in m.help
    assert (m.fuzzy_features, m.needs_model, m.on_graph, m.paper) == (fuzzy, model, graph, paper)
    rule = make_rule(name)
    assert type(rule) is rule_class and isinstance(rule, UpdateRule) and rule.name == name
    assert uses_fuzzy_features(name) is fuzzy and uses_fuzzy_q_learner(name) is fuzzy
    assert f"{name}: {m.help}" in methods_help()


@pytest.mark.parametrize("reading", list(READINGS))
@pytest.mark.parametrize("name", list(EXPECTED))
def test_every_reading_option_is_a_keyword_of_the_rule(name, reading):
    options = get_reading(reading).rule_options(name)
    assert options == get_method(name).rule_options(get_reading(reading))
    accepted = set(inspect.signature(get_method(name).rule).parameters)
    assert set(options) <= accepted, (name, set(options) - accepted)
    rule = make_rule(name, options)
    for key, value in options.items():
        assert getattr(rule, key) == value


def test_an_unknown_name_is_one_clear_error_everywhere():
    for call in (lambda: get_method("nonsense"), lambda: make_rule("nonsense"),
                 lambda: uses_fuzzy_features("nonsense"), lambda: uses_fuzzy_q_learner("nonsense"),
                 lambda: get_reading("ours").rule_options("nonsense")):
        with pytest.raises(ValueError) as exc:
            call()
        assert str(exc.value) == UNKNOWN
    with pytest.raises(ValueError, match=r"^unknown IRL method \[\]; choose from "):
        get_method([])  # not even a string


def test_an_unknown_rule_option_names_the_option_and_the_rules_options():
    with pytest.raises(ValueError, match=r"^IRL method 'ensemble' takes no option 'scale'; its options: atol, "
                                         r"literal_squared, rtol$"):
        make_rule("ensemble", {"scale": "rms"})
    with pytest.raises(ValueError, match=r"^IRL method 'projection' takes no option 'atol'; it takes none$"):
        make_rule("projection", {"atol": 1e-3})


def test_two_methods_may_share_a_rule_class_without_renaming_it():
    assert make_rule("fuzzy").name == "fuzzy" and make_rule("dissimilarity").name == "dissimilarity"
    assert DissimilarityRule.name == "dissimilarity"


def test_the_feature_map_and_q_learner_choices_validate_their_own_names():
    assert methods.FEATURE_MAPS == ("auto", "onehot", "fuzzy") and methods.Q_LEARNERS == ("auto", "crisp", "fuzzy")
    with pytest.raises(ValueError, match="unknown feature map 'crisp'; choose from auto, onehot, fuzzy"):
        uses_fuzzy_features("fuzzy", "crisp")
    with pytest.raises(ValueError, match="unknown Q-learner 'onehot'; choose from auto, crisp, fuzzy"):
        uses_fuzzy_q_learner("fuzzy", "onehot")
    assert uses_fuzzy_features("projection", "fuzzy") and not uses_fuzzy_features("fuzzy", "onehot")
    assert uses_fuzzy_q_learner("projection", "auto", "fuzzy") and not uses_fuzzy_q_learner("fuzzy", "crisp")
