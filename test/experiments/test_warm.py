"""experiments.warm: the tiny runs that fill numba's cache parse as the experiments' own commands (make venv runs
them; a renamed option would fail the set-up)."""

import pytest

from fuzzy_irl_ros.experiments import EXPERIMENTS
from fuzzy_irl_ros.experiments.warm import RUNS, SMALL, _experiment_parser


@pytest.mark.parametrize("experiment, extra", RUNS, ids=[f"{e}-{k}" for k, (e, _) in enumerate(RUNS)])
def test_each_warm_up_run_is_a_valid_command(experiment, extra, tmp_path):
    args = _experiment_parser().parse_args([experiment, *SMALL, *extra, "--out", str(tmp_path)])
    assert callable(args.run) and args.env == experiment


def test_every_experiment_is_warmed():
    assert {e for e, _ in RUNS} == set(EXPERIMENTS)
