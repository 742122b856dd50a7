#!/usr/bin/env python3
"""Maze benchmark: Q-learning kernel speed, cost per IRL iteration per method, full experiment time.

    PYTHONPATH=. .venv/bin/python bench/bench_maze.py [--steps 2000000] [--seeds 5] [--skip-full] [--kernel-only]

1. Environment steps/s of ``q_learning_tabular`` on the default 20×20 maze (one core, after
   a warm-up call so compilation / cache loading is not timed), beside its ceiling measured in the
   same run: a bare numba loop that walks the same transition table with one random draw per step
   and nothing else (:func:`bare_walk`), drawn as the kernel draws (engine.qlearning.numba_random,
   ``np.random.random()`` inlined), and the kernel's rate as a ratio to it. Also the same walk with
   ``np.random.random()`` itself, i.e. a call per draw (:func:`bare_walk_np_call`: what inlining the
   draws saves).
2. Milliseconds per IRL iteration per method (reading ``ours``), split into the Q-learning
   kernel (soft value iteration for maxent), the rest of the learner (greedy rollout, μ), and
   the update rule + loop bookkeeping.
3. Wall time of the full experiment, 100 seeds × the 4 paper methods, ``--jobs 2``, reading
   ``ours``, run as a subprocess of the CLI.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fuzzy_irl_ros.engine import tabular  # noqa: E402
from fuzzy_irl_ros.engine.features import OneHotFeatures  # noqa: E402
from fuzzy_irl_ros.engine.loop import IrlLoop, exact_path_match  # noqa: E402
from fuzzy_irl_ros.engine.methods import METHODS, paper_methods  # noqa: E402
from fuzzy_irl_ros.engine.qlearning import QLearningConfig, numba_random, q_learning_tabular, seed_kernels  # noqa: E402
from fuzzy_irl_ros.engine.readings import get_reading  # noqa: E402
from fuzzy_irl_ros.envs.maze import DEFAULT_MAP, load_maze, shortest_path  # noqa: E402
from fuzzy_irl_ros.experiments.maze import maze_features, maze_task  # noqa: E402

PAPER_METHODS = paper_methods()


def pin_one_core() -> str:
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError):
        return "not pinned"


@njit(cache=True)
def bare_walk(next_state, terminal, start, steps):
    """The ceiling of a tabular Q-learning step: the random walk on the transition table alone (one draw of
    numba's RNG as the kernel draws, one table read per step, a restart at a terminal state), no values read or
    written."""
    n_actions = next_state.shape[1]
    s = start
    visited = 0
    for _ in range(steps):
        s = next_state[s, int(numba_random() * n_actions)]
        visited += s
        if terminal[s]:
            s = start
    return visited


@njit(cache=True)
def bare_walk_np_call(next_state, terminal, start, steps):
    """:func:`bare_walk` drawing with ``np.random.random()`` (a call per draw, which numba does not inline)."""
    n_actions = next_state.shape[1]
    s = start
    visited = 0
    for _ in range(steps):
        s = next_state[s, int(np.random.random() * n_actions)]
        visited += s
        if terminal[s]:
            s = start
    return visited


def bench_ceiling(maze, total_steps: int, walk=bare_walk) -> float:
    """Steps/s of ``walk`` (:func:`bare_walk`) on the same maze, best of 3."""
    task = maze_task(maze, OneHotFeatures(maze.n_cells).matrix())
    seed_kernels(0)
    walk(task.next_state, task.terminal, task.start, 10)
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        walk(task.next_state, task.terminal, task.start, total_steps)
        best = max(best, total_steps / (time.perf_counter() - t0))
    return best


def bench_kernel(maze, total_steps: int) -> tuple[float, int]:
    """Steps/s of the tabular Q-learning kernel with the Table 1 settings."""
    task = maze_task(maze, OneHotFeatures(maze.n_cells).matrix())
    c = QLearningConfig()
    rng = np.random.default_rng(0)
    reward = rng.normal(0.0, 0.1, task.n_states)  # a non-trivial reward; rounds seldom end at the goal
    q = np.zeros((task.n_states, task.n_actions))
    seed_kernels(0)
    q_learning_tabular(q, task.next_state, task.terminal, reward, task.start, 10, c.max_steps, c.alpha, c.gamma,
                       c.epsilon)  # warm-up: compile or load from cache
    rounds = max(1, total_steps // c.max_steps)
    best = 0.0
    steps = 0
    for _ in range(3):  # best of 3 (the machine may be shared)
        q[:] = 0.0
        t0 = time.perf_counter()
        steps = q_learning_tabular(q, task.next_state, task.terminal, reward, task.start, rounds, c.max_steps,
                                   c.alpha, c.gamma, c.epsilon)
        dt = time.perf_counter() - t0
        best = max(best, steps / dt)
    return best, steps


class Timer:
    """Accumulates the time spent in a wrapped function."""

    def __init__(self, fn):
        self.fn, self.seconds, self.calls = fn, 0.0, 0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - t0
            self.calls += 1


def bench_iterations(maze, method: str, seeds: int, reading) -> dict:
    """Run ``seeds`` full IRL runs of ``method``; time the kernel, the rest of learn(), and the update."""
    c = QLearningConfig(warm_start=reading.warm_start)
    kernel_name = "soft_value_iteration" if method == "maxent" else "q_learning_tabular"
    original = getattr(tabular, kernel_name)
    kernel = Timer(original)
    setattr(tabular, kernel_name, kernel)  # tabular looks the kernel up at call time
    learn_s = update_s = 0.0
    iterations = matched = 0
    try:
        task = maze_task(maze, maze_features(maze, method, reading))
        expert = shortest_path(maze)
        mu_e = task.mu(expert, c.gamma)
        for seed in range(seeds):
            learner = (tabular.SoftValueIterationLearner(task, c) if method == "maxent"
                       else tabular.TabularQLearner(task, c, seed=seed))
            loop = IrlLoop(method, mu_e, exact_path_match(expert), rule_options=reading.rule_options(method),
                           max_iterations=300, seed=seed)
            while not loop.done:
                t0 = time.perf_counter()
                ev = learner.learn(loop.omega.copy())
                t1 = time.perf_counter()
                loop.observe(ev)
                t2 = time.perf_counter()
                learn_s += t1 - t0
                update_s += t2 - t1
            iterations += loop.iteration
            matched += loop.matched_at is not None
    finally:
        setattr(tabular, kernel_name, original)
    per = 1e3 / max(iterations, 1)
    return {
        "method": method, "runs": seeds, "matched": matched, "iterations": iterations,
        "kernel_ms": kernel.seconds * per, "learn_rest_ms": (learn_s - kernel.seconds) * per,
        "update_ms": update_s * per, "total_ms": (learn_s + update_s) * per,
    }


def bench_full(seeds: int, jobs: int) -> tuple[float, str, int]:
    cmd = [sys.executable, "-m", "fuzzy_irl_ros.cli", "experiment", "maze", "--seeds", str(seeds),
           "--jobs", str(jobs), "--methods", ",".join(PAPER_METHODS), "--readings", "ours", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    dt = time.perf_counter() - t0
    table = "\n".join(line for line in proc.stdout.splitlines() if line.startswith("|"))
    if proc.returncode != 0:
        table += "\n" + proc.stderr.strip()
    return dt, table, proc.returncode


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2_000_000, help="Q-learning steps to time (default 2M)")
    p.add_argument("--seeds", type=int, default=5, help="full IRL runs per method for the per-iteration cost")
    p.add_argument("--full-seeds", type=int, default=100, help="seeds per method of the full experiment")
    p.add_argument("--jobs", type=int, default=2, help="worker processes of the full experiment")
    p.add_argument("--skip-full", action="store_true", help="skip the full experiment")
    p.add_argument("--kernel-only", action="store_true", help="only the kernel speed (part 1)")
    args = p.parse_args(argv)

    maze = load_maze(DEFAULT_MAP)
    reading = get_reading("ours")
    print(f"maze benchmark: {DEFAULT_MAP.name} {maze.shape[0]}×{maze.shape[1]}, expert path "
          f"{len(shortest_path(maze)) - 1} moves, {os.cpu_count()} CPUs, load avg "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")

    affinity = pin_one_core()
    rate, steps = bench_kernel(maze, args.steps)
    ceiling = bench_ceiling(maze, steps)
    np_call = bench_ceiling(maze, steps, bare_walk_np_call)
    print(f"\n1. q_learning_tabular ({affinity}): {rate / 1e6:.1f} M steps/s "
          f"(best of 3 × {steps:,} steps; one IRL iteration is ≤ 10,000 steps → ≥ {10_000 / rate * 1e3:.3f} ms); "
          f"ceiling, the bare random walk on the same table: {ceiling / 1e6:.1f} M steps/s → ratio {rate / ceiling:.2f}")
    print(f"   the same walk with a np.random.random() call per draw: {np_call / 1e6:.1f} M steps/s "
          f"(ratio {rate / np_call:.2f})")
    if args.kernel_only:
        return 0

    print(f"\n2. cost per IRL iteration, reading 'ours', {args.seeds} seeds per method (one core)")
    print("| method | runs matched | iterations | kernel ms/it | rest of learn ms/it | update+loop ms/it | total ms/it |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for method in METHODS:
        bench_iterations(maze, method, 1, reading)  # warm-up (kernel cache, first calls)
        r = bench_iterations(maze, method, args.seeds, reading)
        kernel = "soft VI" if method == "maxent" else "Q-learning"
        print(f"| {method} | {r['matched']}/{r['runs']} | {r['iterations']} | {r['kernel_ms']:.3f} ({kernel}) | "
              f"{r['learn_rest_ms']:.3f} | {r['update_ms']:.3f} | {r['total_ms']:.3f} |")

    if not args.skip_full:
        try:
            os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))  # let the CLI's workers use every core
        except (AttributeError, OSError):
            pass
        dt, table, rc = bench_full(args.full_seeds, args.jobs)
        print(f"\n3. full experiment: {args.full_seeds} seeds × {len(PAPER_METHODS)} methods, --jobs {args.jobs}, "
              f"reading 'ours': {dt:.1f} s wall (CLI subprocess, exit {rc})")
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
