"""Benchmark the soccer IRL experiment.

    PYTHONPATH=/work/main .venv/bin/python bench/bench_soccer_irl.py [--seeds 4] [--pymunk-iterations 2]

Prints the transition-model build time (uncached), seconds per IRL iteration split into
Q-learning / pymunk rollouts / update (model learner and, for a couple of iterations, the
literal pymunk learner), and a Table 4 wall-time estimate (100 seeds × 2 methods, 2 cores).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from fuzzy_irl_ros.engine.loop import IrlLoop
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.model import build_model
from fuzzy_irl_ros.experiments.soccer import cached_model, cached_task, run_soccer
from fuzzy_irl_ros.tasks.soccer.learner import SoccerLearner
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings


def per_iteration(config, settings, method, reading, q, model, iterations):
    task = cached_task(config, settings)
    learner = SoccerLearner(task, method, q, 0, model)
    loop = IrlLoop(method, learner.mu(task.expert_states), task.matches,
                   rule_options=reading.rule_options(method), max_iterations=iterations)
    update = 0.0
    n = 0
    while not loop.done:
        ev = learner.learn(loop.omega.copy())
        t = time.perf_counter()
        loop.observe(ev)
        update += time.perf_counter() - t
        n += 1
    return n, learner.timing["q_learning"] / n, learner.timing["rollouts"] / n, update / n, learner.total_steps / n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4, help="seeds per method for the Table 4 estimate")
    ap.add_argument("--pymunk-iterations", type=int, default=2)
    args = ap.parse_args()
    config = SoccerConfig()
    settings = SoccerSettings()
    reading = get_reading("ours")
    q = QLearningConfig(rounds=100, max_steps=100)

    with tempfile.TemporaryDirectory():
        t = time.perf_counter()
        m = build_model(config, settings.angle_sub, settings.distance_sub)
        print(f"model build (uncached, {m.delta.shape[0] * 20:,} pymunk transitions): {time.perf_counter() - t:.1f} s")
    model = cached_model(config, settings)
    run_soccer(config, settings, "fuzzy", 0, reading, q, max_iterations=2)  # compile the kernels

    print("\nper IRL iteration (seconds): Q-learning | pymunk rollouts | update | Q steps")
    for method in ("projection", "fuzzy"):
        n, ql, ro, up, steps = per_iteration(config, settings, method, reading, q, model, 30)
        print(f"  model learner,  {method:10s} ({n} it.): {ql:.4f} | {ro:.4f} | {up:.5f} | {steps:,.0f}")
    pym = SoccerSettings(learner="pymunk")
    for method in ("projection", "fuzzy"):
        n, ql, ro, up, steps = per_iteration(config, pym, method, reading, q, None, args.pymunk_iterations)
        print(f"  pymunk learner, {method:10s} ({n} it.): {ql:.4f} | {ro:.4f} | {up:.5f} | {steps:,.0f}")

    print(f"\nTable 4 estimate from {args.seeds} seeds per method (model learner, cap 150, reading ours):")
    total = 0.0
    for method in ("projection", "fuzzy"):
        runs = [run_soccer(config, settings, method, s, reading, q, max_iterations=150) for s in range(args.seeds)]
        mean = float(np.mean([r.wall_s for r in runs]))
        total += 100 * mean
        print(f"  {method:10s}: {mean:.2f} s/run, matched {sum(r.matched for r in runs)}/{len(runs)}")
    print(f"  100 seeds × 2 methods ≈ {total:.0f} core-s ≈ {total / 2 / 60:.1f} min on 2 cores (one reading)")


if __name__ == "__main__":
    main()
