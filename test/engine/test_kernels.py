"""engine.kernels: one kernel per pair of flags from one rounds function, and numba's on-disk cache of them.

numba keys a cached function by its file, name and line, and by its bytecode and closure variables (pickled): a
closure variable that pickles differently in every process (a dispatcher, say) would make every process compile
again. The kernels' only closure variables are their two flags, so a second process loads all four from the cache.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from fuzzy_irl_ros.engine.kernels import FLAG_PAIRS, QSchedule, flag_kernels, kernel_name
from fuzzy_irl_ros.engine.qlearning import QLearningConfig

ROOT = Path(__file__).resolve().parents[2]

#: a domain module with a rounds function of the engine.kernels shape, compiled per pair of flags
DOMAIN = '''
import numpy as np
from numba import njit

from fuzzy_irl_ros.engine.kernels import flag_kernels


@njit(cache=True, inline="always")
def toy_rounds(q, omega, starts, world, grid, schedule, fuzzy_q, fuzzy_features):
    total = 0.0
    for r in range(schedule.rounds):
        x = starts[r % starts.shape[0]] * world + grid
        total += x * (2.0 if fuzzy_q else 1.0) + (10.0 if fuzzy_features else 0.0)
    q[0] = total
    return schedule.rounds


KERNELS = flag_kernels(toy_rounds)
'''

#: run in a fresh process: call each kernel once, report its results and numba's cache hits and misses
PROBE = '''
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import domain
from fuzzy_irl_ros.engine.kernels import QSchedule

out = {}
for (fq, ff), kernel in domain.KERNELS.items():
    q = np.zeros(1)
    steps = kernel(q, np.zeros(1), np.array([1.0, 2.0]), 3.0, 0.5, QSchedule(3, 1, 0.1, 0.9, 0.0, True))
    out[f"{fq},{ff}"] = [float(q[0]), int(steps), sum(kernel.stats.cache_hits.values()),
                         sum(kernel.stats.cache_misses.values())]
print(json.dumps(out))
'''


def _probe(folder: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("NUMBA_DISABLE_JIT", None)
    r = subprocess.run([sys.executable, "-c", PROBE, str(folder)], capture_output=True, text=True, env=env,
                       timeout=300, check=True)
    return {tuple(k.split(",")): v for k, v in json.loads(r.stdout.strip().splitlines()[-1]).items()}


def test_a_second_process_loads_every_kernel_from_the_cache(tmp_path):
    (tmp_path / "domain.py").write_text(DOMAIN)
    first = _probe(tmp_path)
    # rounds 0, 1, 2 from starts 1, 2, 1: x = 3.5, 6.5, 3.5 → 13.5 per round set, doubled for fuzzy Q, +10 each round
    want = {("False", "False"): 13.5, ("True", "False"): 27.0, ("False", "True"): 43.5, ("True", "True"): 57.0}
    assert {k: v[0] for k, v in first.items()} == want and {v[1] for v in first.values()} == {3}
    assert all(v[3] == 1 and v[2] == 0 for v in first.values()), first  # compiled, and saved
    cached = sorted(p.name for p in (tmp_path / "__pycache__").glob("domain.toy_rounds_*.nbi"))
    assert cached == sorted(f"domain.{kernel_name('toy_rounds', *pair)}-{cached[0].split('-')[1]}"
                            for pair in FLAG_PAIRS)  # beside the domain's file, one index per kernel
    second = _probe(tmp_path)
    assert {k: v[0] for k, v in second.items()} == want
    assert all(v[2] == 1 and v[3] == 0 for v in second.values()), second  # every kernel loaded, none compiled
    # an edit of the domain's file invalidates its kernels (numba's source stamp is that file's)
    (tmp_path / "domain.py").write_text(DOMAIN.replace("10.0 if fuzzy_features", "20.0 if fuzzy_features"))
    os.utime(tmp_path / "domain.py", ns=(1, 1))
    third = _probe(tmp_path)
    assert third[("False", "True")][0] == 73.5 and all(v[3] == 1 for v in third.values()), third


@njit(cache=True, inline="always")
def _flags(q, omega, starts, world, grid, schedule, fuzzy_q, fuzzy_features):
    q[0], q[1] = 1.0 if fuzzy_q else 0.0, 1.0 if fuzzy_features else 0.0
    return schedule.rounds


def test_each_kernel_has_its_flags_as_constants_and_nothing_else_in_its_closure():
    kernels = flag_kernels(_flags)
    assert sorted(kernels) == sorted(FLAG_PAIRS)
    schedule = QSchedule.of(QLearningConfig(rounds=7), absorbing=True)
    for (fq, ff), kernel in kernels.items():
        q = np.zeros(2)
        assert kernel(q, None, None, None, None, schedule) == 7 and q.tolist() == [float(fq), float(ff)]
        closure = dict(zip(kernel.py_func.__code__.co_freevars, (c.cell_contents for c in kernel.py_func.__closure__)))
        assert closure == {"fuzzy_q": fq, "fuzzy_features": ff}
        assert kernel.py_func.__code__.co_filename == __file__ and kernel.__name__ == kernel_name("_flags", fq, ff)


def test_the_schedule_of_a_config():
    c = QLearningConfig(alpha=0.5, gamma=0.8, epsilon=0.1, rounds=30, max_steps=40)
    assert QSchedule.of(c, False) == QSchedule(30, 40, 0.5, 0.8, 0.1, False)
    assert QSchedule.of(c, True, rounds=3, max_steps=4) == QSchedule(3, 4, 0.5, 0.8, 0.1, True)


@pytest.mark.slow
def test_the_soccer_and_mountain_car_kernels_load_from_the_cache_in_a_new_process(tmp_path):
    """The real kernels: a process that calls them (compiling them if the cache is cold) and then another, which
    loads every one of them."""
    code = textwrap.dedent('''
        import json
        import numpy as np
        from fuzzy_irl_ros.engine.kernels import QSchedule
        from fuzzy_irl_ros.envs.mountain_car import MountainCarDynamics, MountainCarGrid
        from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
        from fuzzy_irl_ros.envs.soccer.model import build_model
        from fuzzy_irl_ros.experiments.mountain_car import MC_KERNELS
        from fuzzy_irl_ros.tasks.soccer.learner import MODEL_KERNELS
        from fuzzy_irl_ros.tasks.soccer.state_space import StateSpace

        cfg = SoccerConfig(n_angle_bins=2, n_distance_bins=2)
        model = build_model(cfg, 1, 1).tables()
        schedule = QSchedule(2, 3, 0.5, 0.9, 0.1, True)
        out = {}
        for name in ("paper", "goal"):
            space = StateSpace(cfg, name, 2)
            grid = space.kernel_grid(1.0)
            for pair, kernel in MODEL_KERNELS.items():
                kernel(np.zeros((space.n_cells, 4)), np.zeros(space.n_cells), np.zeros((1, 3)), model, grid, schedule)
        mc = MountainCarGrid(4, 4)
        for pair, kernel in MC_KERNELS.items():
            kernel(np.zeros((16, 3)), np.zeros(16), np.array([[-0.5, 0.0]]),
                   MountainCarDynamics.from_gymnasium().as_tuple(), mc.kernel_args(pair[0]), schedule)
        for prefix, kernels in (("model", MODEL_KERNELS), ("mc", MC_KERNELS)):
            for pair, kernel in kernels.items():
                out[f"{prefix} {pair}"] = [sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values())]
        print(json.dumps(out))
    ''')
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    runs = [json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                                      cwd=tmp_path, timeout=900, check=True).stdout.strip().splitlines()[-1])
            for _ in range(2)]
    assert len(runs[1]) == 8 and all(misses == 0 and hits >= 1 for hits, misses in runs[1].values()), runs
