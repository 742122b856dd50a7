"""Benchmark the pymunk soccer world.

    PYTHONPATH=/work/main .venv/bin/python bench/bench_soccer.py [--quick]

Prints:
* raw pymunk physics steps/s (space.step only) and world control steps/s
  (traction model + substeps), env.step steps/s (+ obs/info), reset cost;
* a breakdown of one control step (space.step vs the Python traction loop);
* cProfile top entries of SoccerEnv.step;
* for cheaper control periods (fewer substeps / bigger dt) whether the world
  still behaves: per-action displacement/rotation, expert success rate, and
  control steps/s;
* the projected cost of the target IRL workload
  (10k Q-learning steps × 80 IRL iterations × 200 runs).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import math
import pstats
import time

import numpy as np

from fuzzy_irl_ros.envs.soccer import FORWARD, ROTATE_CCW, SoccerConfig, SoccerEnv, SoccerWorld
from fuzzy_irl_ros.envs.soccer_expert import generate_demonstrations

WORKLOAD = 10_000 * 80 * 200  # control steps of the later experiment


def timeit(fn, n):
    t = time.perf_counter()
    fn(n)
    return n / (time.perf_counter() - t)


def bench_rates(cfg: SoccerConfig, n: int) -> dict:
    world = SoccerWorld(cfg)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 4, size=n)

    def physics_only(k):
        world.reset(rng=np.random.default_rng(1))
        sp, dt = world.space, cfg.dt
        world.robot.velocity = (0.3, 0.1)
        for _ in range(k):
            sp.step(dt)

    def control(k):
        world.reset(rng=np.random.default_rng(1))
        for i in range(k):
            if i % 200 == 0:
                world.reset(rng=rng)
            world.step_discrete(int(acts[i]))

    env = SoccerEnv(config=cfg)

    def env_steps(k):
        env.reset(seed=0)
        for i in range(k):
            _, _, term, trunc, _ = env.step(int(acts[i]))
            if term or trunc:
                env.reset()

    def resets(k):
        for _ in range(k):
            world.reset(rng=rng)

    phys = timeit(physics_only, n * cfg.substeps // 2)
    ctrl = timeit(control, n)
    envs = timeit(env_steps, n)
    rst = timeit(resets, max(200, n // 20))
    return {"physics_steps_per_s": phys, "control_steps_per_s": ctrl, "env_steps_per_s": envs, "resets_per_s": rst}


def profile_env(cfg: SoccerConfig, n: int, top: int = 14) -> str:
    env = SoccerEnv(config=cfg)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 4, size=n)
    env.reset(seed=0)
    pr = cProfile.Profile()
    pr.enable()
    for i in range(n):
        _, _, term, trunc, _ = env.step(int(acts[i]))
        if term or trunc:
            env.reset()
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


def action_effect(cfg: SoccerConfig) -> tuple:
    """(forward metres per FORWARD step, degrees per ROTATE step) in steady state."""
    w = SoccerWorld(cfg)
    w.reset((-0.8, -0.5, 0.0), (0.9, 0.8))
    for _ in range(3):
        w.step_discrete(FORWARD)
    x0 = w.robot_pose[0]
    w.step_discrete(FORWARD)
    fwd = w.robot_pose[0] - x0
    w.reset((0.0, 0.0, 0.0), (0.9, 0.8))
    for _ in range(3):
        w.step_discrete(ROTATE_CCW)
    t0 = w.robot_pose[2]
    w.step_discrete(ROTATE_CCW)
    rot = math.degrees(w.robot_pose[2] - t0)
    return fwd, rot


def containment(cfg: SoccerConfig, n: int) -> tuple:
    """Random actions plus 2 m/s ball kicks: (#steps with ball/robot out,
    max ball penetration into a wall in mm)."""
    w = SoccerWorld(cfg)
    rng = np.random.default_rng(3)
    hl, hw, r = cfg.field_length / 2, cfg.field_width / 2, cfg.ball_radius
    bad, pen = 0, 0.0
    for i in range(n):
        if i % 100 == 0:
            w.reset(rng=rng)
            a = rng.uniform(0, 2 * math.pi)
            w.ball.velocity = (2 * math.cos(a), 2 * math.sin(a))
        w.step_discrete(int(rng.integers(4)))
        bad += w.ball_out or w.robot_out
        bx, by = w.ball_position
        p = max(abs(by) + r - hw, -hl - (bx - r))
        if abs(by) >= cfg.goal_width / 2:
            p = max(p, bx + r - hl)
        else:
            p = max(p, bx + r - hl - cfg.goal_depth)
        pen = max(pen, p)
    return bad, 1000 * pen


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    n = 2000 if args.quick else 10000
    n_demo = 20 if args.quick else 100
    base = SoccerConfig()

    print(f"== default config: dt={base.dt} s, substeps={base.substeps}, control period={base.control_period:.3f} s")
    r = bench_rates(base, n)
    for k, v in r.items():
        print(f"  {k:22s} {v:12,.0f}")
    per_ctrl_us = 1e6 / r["control_steps_per_s"]
    phys_us = 1e6 / r["physics_steps_per_s"] * base.substeps
    print(f"  per control step: {per_ctrl_us:.1f} us, of which space.step x{base.substeps} ~ {phys_us:.1f} us "
          f"({100 * phys_us / per_ctrl_us:.0f} %), Python traction/damping loop ~ {per_ctrl_us - phys_us:.1f} us")
    print(f"  env.step overhead over world step: {1e6 / r['env_steps_per_s'] - per_ctrl_us:.1f} us")

    print("\n== cProfile of SoccerEnv.step (tottime)")
    print(profile_env(base, n // 2))

    print("== cheaper control periods (same 0.1 s control period unless noted)")
    print(f"  {'dt':>6s} {'sub':>4s} {'period':>6s} {'fwd m/step':>10s} {'rot deg/step':>12s} "
          f"{'expert ok':>9s} {'mean len':>8s} {'out':>4s} {'pen mm':>6s} {'ctrl steps/s':>12s}")
    variants = [(0.01, 10), (0.02, 5), (0.025, 4), (0.05, 2), (0.1, 1), (0.005, 20)]
    for dt, sub in variants:
        cfg = dataclasses.replace(base, dt=dt, substeps=sub)
        fwd, rot = action_effect(cfg)
        demos = generate_demonstrations(cfg, n_demo, seed=0)
        ok = sum(d.success for d in demos) / len(demos)
        mean_len = np.mean([len(d) for d in demos if d.success]) if any(d.success for d in demos) else float("nan")
        rate = bench_rates(cfg, n // 2)["control_steps_per_s"]
        bad, pen = containment(cfg, n // 2)
        print(f"  {dt:6.3f} {sub:4d} {cfg.control_period:6.3f} {fwd:10.4f} {rot:12.2f} {ok:9.0%} {mean_len:8.1f} "
              f"{bad:4d} {pen:6.1f} {rate:12,.0f}")

    print(f"\n== target workload: {WORKLOAD:,} control steps")
    for dt, sub in [(0.01, 10), (0.05, 2), (0.1, 1)]:
        cfg = dataclasses.replace(base, dt=dt, substeps=sub)
        rate = bench_rates(cfg, n // 2)["env_steps_per_s"]
        print(f"  dt={dt}, substeps={sub}: {rate:,.0f} env steps/s -> {WORKLOAD / rate / 3600:,.1f} core-hours")


if __name__ == "__main__":
    main()
