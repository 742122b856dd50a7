"""Mountain car benchmarks: step cost, Q steps/s through the learner, s per IRL iteration, Table 3 wall time.

    PYTHONPATH=. .venv/bin/python bench/bench_mountain_car.py [--seeds 6] [--jobs 2]

1. ``MountainCarEnv.step`` via ``gymnasium.make`` (wrappers) and unwrapped, vs the compiled
   transcription (:func:`gym_step`) — the reason the learner runs the kernel.
2. Q steps/s of :class:`MountainCarQLearner` (compiled and ``dynamics="gymnasium"``), crisp and fuzzy.
3. A few IRL runs per method: seconds per IRL iteration, and the Table 3 workload
   (100 seeds × projection, fuzzy, ``--jobs``) extrapolated from them.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv
from numba import njit

from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.envs.mountain_car import MountainCarDynamics, gym_step
from fuzzy_irl_ros.experiments.mountain_car import (
    MOUNTAIN_CAR_Q,
    MountainCarQLearner,
    MountainCarSetup,
    MountainCarTask,
    run_mountain_car,
)


@njit(cache=True)
def _kernel_steps(n, dyn):
    force, gravity, min_p, max_p, max_v, goal_p, goal_v = dyn
    p, v, goals = -0.5, 0.0, 0
    for i in range(n):
        p, v, done = gym_step(p, v, 2 if v >= 0.0 else 0, force, gravity, min_p, max_p, max_v, goal_p, goal_v)
        if done:
            p, v, goals = -0.5, 0.0, goals + 1
    return goals


def bench_env_step(n: int = 50_000) -> None:
    print("## env step cost\n")
    env = gymnasium.make("MountainCar-v0")
    env.reset(seed=0)
    t = time.perf_counter()
    for i in range(n):
        _, _, term, trunc, _ = env.step(i % 3)
        if term or trunc:
            env.reset()
    wrapped = (time.perf_counter() - t) / n
    raw = MountainCarEnv()
    raw.reset(seed=0)
    t = time.perf_counter()
    for i in range(n):
        _, _, term, _, _ = raw.step(i % 3)
        if term:
            raw.reset()
    unwrapped = (time.perf_counter() - t) / n
    dyn = MountainCarDynamics.from_gymnasium().as_tuple()
    _kernel_steps(10, dyn)
    m = 5_000_000
    t = time.perf_counter()
    _kernel_steps(m, dyn)
    kernel = (time.perf_counter() - t) / m
    print(f"- gymnasium.make('MountainCar-v0').step: {wrapped * 1e6:.1f} µs/step")
    print(f"- env.unwrapped.step (MountainCarEnv.step): {unwrapped * 1e6:.1f} µs/step")
    print(f"- compiled transcription gym_step (numba): {kernel * 1e9:.0f} ns/step ({unwrapped / kernel:.0f}× faster)\n")


def bench_learner(rounds: int = 300) -> None:
    print("## Q-learning steps/s through MountainCarQLearner (random ω, 12×12 grid)\n")
    for fuzzy in (False, True):
        task = MountainCarTask(MountainCarSetup(), fuzzy, 200, 0.99)
        omega = np.random.default_rng(0).normal(size=task.n_features)
        for dynamics, r in (("compiled", rounds), ("gymnasium", 10)):
            cfg = QLearningConfig(**{**MOUNTAIN_CAR_Q.to_dict(), "rounds": r})
            learner = MountainCarQLearner(task, cfg, seed=0, dynamics=dynamics)
            learner.learn(omega)  # compile / warm up
            learner.total_steps, learner.q_seconds = 0, 0.0
            t = time.perf_counter()
            learner.learn(omega)
            total = time.perf_counter() - t
            print(f"- {'fuzzy' if fuzzy else 'crisp'} features, {dynamics:9s}: "
                  f"{learner.total_steps / learner.q_seconds / 1e6:.3f} M Q-steps/s "
                  f"({learner.total_steps} steps in {learner.q_seconds * 1e3:.1f} ms; with greedy rollouts and μ "
                  f"{total * 1e3:.1f} ms)")
    print()


def bench_irl(seeds: int, jobs: int) -> None:
    print(f"## IRL runs (reading 'ours' and 'paper', default setup, seeds 0..{seeds - 1}, one process)\n")
    for reading in ("ours", "paper"):
        total_wall = 0.0
        for method in ("projection", "fuzzy"):
            walls, its, steps, q_s = [], [], 0, 0.0
            for seed in range(seeds):
                r = run_mountain_car(method, seed, get_reading(reading), MOUNTAIN_CAR_Q, MountainCarSetup())
                walls.append(r.wall_s)
                its.append(r.iterations or 300)
                steps += r.q_steps
                q_s += r.q_seconds
            per_it = sum(walls) / sum(its)
            total_wall += np.mean(walls) * 100
            print(f"- {reading}/{method}: {np.mean(walls):.2f} s/run, {per_it * 1e3:.1f} ms per IRL iteration, "
                  f"{steps / sum(its):.0f} Q steps per iteration, {steps / q_s / 1e6:.2f} M Q-steps/s, "
                  f"iterations {its}")
        print(f"  → Table 3 estimate for reading '{reading}' (100 seeds × 2 methods, --jobs {jobs}): "
              f"{total_wall / jobs:.0f} s wall\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    bench_env_step()
    bench_learner()
    bench_irl(args.seeds, args.jobs)


if __name__ == "__main__":
    main()
