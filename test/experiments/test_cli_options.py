"""experiments.cli_options and the method choices of every experiment CLI: each offers exactly the registry's
methods (engine.methods; soccer adds its cloning baselines), refuses any other name with one argparse error naming
the choices, and the experiments without a tabular model refuse the model-based ones in one line."""

from __future__ import annotations

import argparse

import pytest

from fuzzy_irl_ros import cli
from fuzzy_irl_ros.engine.methods import METHODS
from fuzzy_irl_ros.experiments import cli_options
from fuzzy_irl_ros.tasks.soccer.baselines import CLONERS

REGISTRY = tuple(METHODS)
#: every experiment CLI with its method option: (argv prefix, option, names it must offer)
CONSUMERS = {
    "maze": (["experiment", "maze"], "--methods", REGISTRY),
    "mountain-car": (["experiment", "mountain-car"], "--methods", REGISTRY),
    "soccer": (["experiment", "soccer"], "--methods", (*REGISTRY, *CLONERS)),
    "render": (["render", "soccer"], "--method", REGISTRY),
}


def _parse(argv):
    return cli.build_parser().parse_args(argv)


def _refusal(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        _parse(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


@pytest.mark.parametrize("consumer", list(CONSUMERS))
def test_every_cli_offers_exactly_the_registrys_methods(consumer, capsys):
    prefix, option, names = CONSUMERS[consumer]
    for name in names:
        args = _parse([*prefix, option, name])
        assert (args.methods if option == "--methods" else [args.method]) == [name]
    err = _refusal([*prefix, option, "nonsense"], capsys)
    lines = [ln for ln in err.splitlines() if ln.startswith(f"{cli.build_parser().prog}") and "error:" in ln]
    assert len(lines) == 1, err
    listed = lines[0].split("choose from ", 1)[1].replace("'", "").rstrip(")")
    listed = listed.split(" (got")[0]
    assert tuple(n.strip() for n in listed.split(",")) == names, lines[0]


def test_the_method_lists_parse_and_refuse_by_name(capsys):
    assert _parse(["experiment", "maze", "--methods", "fuzzy, maxent"]).methods == ["fuzzy", "maxent"]
    assert _parse(["experiment", "maze"]).methods == ["projection", "ensemble", "dissimilarity", "fuzzy"]
    assert _parse(["experiment", "soccer"]).methods == ["projection", "fuzzy"]
    assert "cloning" in _refusal(["experiment", "maze", "--methods", "cloning"], capsys)  # soccer's baseline only


def test_the_method_help_comes_from_the_registry(capsys):
    with pytest.raises(SystemExit):
        _parse(["experiment", "soccer", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name, m in METHODS.items():
        assert f"{name}: {' '.join(m.help.split())}" in text
    assert "cloning: tabular behaviour cloning of the demonstrations, no IRL" in text


@pytest.mark.parametrize("argv, line", [
    (["experiment", "mountain-car", "--methods", "projection,maxent", "--seeds", "1"],
     "error: maxent needs a known tabular model; not available for the mountain car"),
    (["experiment", "soccer", "--methods", "maxent", "--seeds", "1"],
     "error: maxent needs a known tabular model; not available for soccer (use the maze)"),
    (["render", "soccer", "--method", "maxent"],
     "error: maxent needs a known tabular model; not available for soccer (use the maze)"),
])
def test_model_based_methods_are_refused_where_there_is_no_model(argv, line, capsys, tmp_path):
    assert cli.main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [line]


def test_refuse_model_based_names_all_of_them():
    assert cli_options.refuse_model_based(["projection", "fuzzy"], "x") is None
    assert cli_options.refuse_model_based(["maxent"], "x", "hint") == \
        "error: maxent needs a known tabular model; not available for x (hint)"


# ------------------------------------------------------------------ argparse types
@pytest.mark.parametrize("parse, text, value", [
    (cli_options.positive_int, "3", 3), (cli_options.nonnegative_int, "0", 0),
    (cli_options.int_at_least(-1), "-1", -1), (cli_options.positive_int_list, "100, 200", [100, 200]),
    (cli_options.positive_float, "0.5", 0.5), (cli_options.positive_float_list, "1,3,1", [1.0, 3.0]),
    (cli_options.comma_list(("a", "b")), "b, a", ["b", "a"]),
])
def test_types_accept(parse, text, value):
    assert parse(text) == value


@pytest.mark.parametrize("parse, text, says", [
    (cli_options.positive_int, "0", "expected a number >= 1, got 0"),
    (cli_options.positive_int, "1.5", "expected a whole number, got '1.5'"),
    (cli_options.nonnegative_int, "-1", "expected a number >= 0, got -1"),
    (cli_options.positive_int_list, "100,0", "expected numbers >= 1, got '100,0'"),
    (cli_options.positive_int_list, "a", "expected comma-separated whole numbers, got 'a'"),
    (cli_options.positive_int_list, ",", "expected numbers >= 1, got ','"),
    (cli_options.positive_float, "0", "expected a number > 0, got 0.0"),
    (cli_options.positive_float, "nan", "expected a number > 0, got nan"),
    (cli_options.positive_float_list, "", "expected comma-separated numbers > 0, got ''"),
    (cli_options.comma_list(("a", "b")), "a,c", "choose from a, b (got 'a,c')"),
    (cli_options.comma_list(("a", "b")), ",", "choose from a, b (got ',')"),
])
def test_types_refuse_with_one_clear_line(parse, text, says):
    with pytest.raises(argparse.ArgumentTypeError) as exc:
        parse(text)
    assert str(exc.value) == says


def test_features_note():
    assert cli_options.features_note("auto") == ""
    assert cli_options.features_note("onehot", "fuzzy") == \
        ", onehot features for every method, fuzzy Q-learner for every method"
