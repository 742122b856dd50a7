"""Benchmark the pymunk soccer world.

    PYTHONPATH=/work/main .venv/bin/python bench/bench_soccer.py [--quick]

Prints:
* world control steps/s of the compiled physics loop beside its ceiling measured
  in the same run: chipmunk alone (cpSpaceStep called from compiled code on the
  same spaces, / substeps) as a ratio; pymunk's Python space.step rate (/ substeps)
  and the pure-Python reference loop (SoccerWorld._run_python) with the
  compiled-over-Python speed-up; env.step steps/s (+ obs/info), reset cost;
* a breakdown of one control step (chipmunk vs the traction loop around it);
* cProfile top entries of SoccerEnv.step;
* for cheaper control periods (fewer substeps / bigger dt) whether the world
  still behaves: per-action displacement/rotation, expert success rate, and
  control steps/s;
* the projected cost of the target IRL workload
  (10k Q-learning steps × 80 IRL iterations × 200 runs);
* greedy rollouts of the soccer task in the real world (``tasks.soccer.policy.play_out``, what the held-out
  evaluation and every IRL iteration's μ_i run: the Q-learner's greedy action, the world's step, the state,
  touch and terminal tests, the recording; compiled in ``tasks.soccer.rollouts`` in a ``RawSpace``) in control
  steps/s beside their ceiling measured in the same run: the physics alone, i.e. the same actions from the same
  starts replayed by a compiled loop of the traction step in a ``RawSpace`` (no policy, no observation, no
  recording), as a ratio; and, for scale, the same replay through ``SoccerWorld.reset`` + ``step_discrete`` from
  Python (``--rollouts`` prints only this).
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

from numba import njit
from pymunk._chipmunk_cffi import ffi as pymunk_ffi

from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.envs.soccer.actions import FORWARD, ROTATE_CCW
from fuzzy_irl_ros.envs.soccer.chipmunk import RawSpace, cp_space_step, traction_control_step
from fuzzy_irl_ros.envs.soccer.config import SoccerConfig
from fuzzy_irl_ros.envs.soccer.env import SoccerEnv
from fuzzy_irl_ros.envs.soccer.expert import generate_demonstrations
from fuzzy_irl_ros.envs.soccer.world import SoccerWorld
from fuzzy_irl_ros.tasks.soccer.policy import play_out, soccer_agent
from fuzzy_irl_ros.tasks.soccer.settings import SoccerSettings
from fuzzy_irl_ros.tasks.soccer.starts import heldout_starts
from fuzzy_irl_ros.tasks.soccer.task import demonstrations_task
from fuzzy_irl_ros.tasks.soccer.worlds import PymunkWorlds

WORKLOAD = 10_000 * 80 * 200  # control steps of the later experiment


def timeit(fn, n):
    t = time.perf_counter()
    fn(n)
    return n / (time.perf_counter() - t)


@njit(cache=True)
def _chipmunk_steps(space, dt, k):
    for _ in range(k):
        cp_space_step(space, dt)


EPISODE = 200  # control steps between resets in the rate loops (resets are not timed there)


def _interleaved(runs: dict, k: int, seed: int, every: dict = None, repeats: int = 3) -> dict:
    """Seconds spent in each ``run(world, i0, i1)`` of ``runs`` (name -> (world, run)) over control steps
    [0, k) in segments of EPISODE steps.  The runs are interleaved segment by segment so that all see the
    same machine load; before each segment every world is reset (untimed) to the same seeded random start
    and given the same robot velocity.  Each segment is run ``repeats`` times from that same start (the world
    is deterministic) and the fastest counts: the machine is shared, and preemption only ever adds time.
    ``every[name] = m``: that run only does every m-th segment (its time is then for ~k / m steps)."""
    every = every or {}
    rng = np.random.default_rng(seed)
    total = dict.fromkeys(runs, 0.0)
    for j, i0 in enumerate(range(0, k, EPISODE)):
        start = SoccerWorld.sample_start(next(iter(runs.values()))[0], rng)
        for name, (world, run) in runs.items():
            if j % every.get(name, 1):
                continue
            best = math.inf
            for _ in range(repeats):
                world.reset(*start)
                world.robot.velocity = (0.3, 0.1)
                t = time.perf_counter()
                run(world, i0, min(k, i0 + EPISODE))
                best = min(best, time.perf_counter() - t)
            total[name] += best
    return total


def bench_rates(cfg: SoccerConfig, n: int, reference: bool = False) -> dict:
    """Control steps/s of the world's compiled loop (``control_steps_per_s``) and, measured interleaved with
    it on the same spaces from the same starts:

    * ``chipmunk_ctrl_per_s``: cpSpaceStep alone (robot coasting), called from compiled code, / substeps
      -- the ceiling;
    * ``no_chipmunk_steps_per_s``: the control step with dt = 0 passed to chipmunk (cpSpaceStep returns at
      once for dt == 0; the traction constants keep the real dt): everything but chipmunk's work;
    * ``pymunk_step_ctrl_per_s``: pymunk's Space.step from Python / substeps (``physics_steps_per_s`` x 1);
    * with ``reference``, ``python_loop_steps_per_s``: the pure-Python reference loop (``_compiled=False``).
    """
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 4, size=n)
    sub = cfg.substeps
    _chipmunk_steps(0, cfg.dt, 0)  # compile / load before timing

    def chipmunk(w, i0, i1):
        _chipmunk_steps(int(pymunk_ffi.cast("intptr_t", w.space._space)), cfg.dt, (i1 - i0) * sub)

    def pymunk_steps(w, i0, i1):
        sp, dt = w.space, cfg.dt
        for _ in range((i1 - i0) * sub):
            sp.step(dt)

    def control(w, i0, i1):
        step = w.step_discrete
        for i in range(i0, i1):
            step(int(acts[i]))

    def control_no_chipmunk(w, i0, i1):
        step = w.step_discrete
        for i in range(i0, i1):
            if i % 50 == 0:  # keep the ball rolling: its friction branch is part of the work
                w.ball.velocity = (1.5, -0.8)
            step(int(acts[i]))

    idle = SoccerWorld(cfg)
    idle.config = dataclasses.replace(cfg, dt=0.0)
    runs = {"control": (SoccerWorld(cfg), control), "chipmunk": (SoccerWorld(cfg), chipmunk),
            "pymunk": (SoccerWorld(cfg), pymunk_steps), "no_chipmunk": (idle, control_no_chipmunk)}
    every = {}
    if reference:
        python_world = SoccerWorld(cfg)
        python_world._compiled = False
        runs["python"] = (python_world, control)
        every["python"] = 10
    for world, _ in runs.values():
        world.step_discrete(0)
    t = _interleaved(runs, n, 1, every)
    out = {
        "control_steps_per_s": n / t["control"],
        "chipmunk_ctrl_per_s": n / t["chipmunk"],
        "no_chipmunk_steps_per_s": n / t["no_chipmunk"],
        "pymunk_step_ctrl_per_s": n / t["pymunk"],
        "physics_steps_per_s": n * sub / t["pymunk"],
    }
    if reference:
        n_python = sum(min(n, i0 + EPISODE) - i0 for j, i0 in enumerate(range(0, n, EPISODE)) if j % 10 == 0)
        out["python_loop_steps_per_s"] = n_python / t["python"]
    world = runs["control"][0]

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

    out["env_steps_per_s"] = timeit(env_steps, n)
    out["resets_per_s"] = timeit(resets, max(200, n // 20))
    return out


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


def chase_q(task, seed: int = 3) -> np.ndarray:
    """A Q table that turns the robot towards the ball and drives at it, with noise (seeded): its greedy rollouts
    touch the ball, push it and sometimes score, like a learned policy's (a random Q mostly spins in place)."""
    alpha = task.grid.cell_centres()[:, 0]
    q = np.stack([np.cos(alpha), -0.5 + 0.0 * alpha, -np.sin(alpha), np.sin(alpha)], axis=1)
    return q + np.random.default_rng(seed).normal(scale=0.3, size=q.shape)


@njit(cache=True)
def _replay(space, robot, ball, substeps, dt, twists, limits, actions):
    """The physics of a rollout alone: ``actions`` replayed by the compiled traction step."""
    for a in actions:
        traction_control_step(space, robot, ball, substeps, dt, twists[a, 0], twists[a, 1], limits[0], limits[1],
                              limits[2], limits[3], limits[4])


def bench_greedy_rollouts(cfg: SoccerConfig, n_starts: int, steps: int, repeats: int = 3) -> list:
    """Greedy rollout control steps/s (``play_out`` of ``n_starts`` held-out starts, up to ``steps`` to the touch
    and as many after it) per state space × Q-learner, beside the ceiling measured interleaved with it: the
    physics alone replaying the same actions from the same starts (a ``RawSpace`` built per start and
    :func:`_replay`), and the same replay through ``SoccerWorld.reset`` + ``step_discrete`` from Python. Each is
    timed ``repeats`` times, start by start, and the fastest counts (the machine is shared; preemption only adds
    time). Returns (state, Q-learner, steps, rollout steps/s, ceiling steps/s, Python replay steps/s) rows."""
    rows = []
    for state in ("paper", "goal"):
        task = demonstrations_task(cfg, SoccerSettings(state=state))
        starts = heldout_starts(cfg, n_starts, task.starts).starts
        for fuzzy in (False, True):
            agent = soccer_agent(task, QLearningConfig(), fuzzy, seed=0)
            agent.q[:] = chase_q(task)
            worlds = PymunkWorlds(cfg, space=task.space)
            world, raw = SoccerWorld(cfg), RawSpace(cfg)
            twists, limits = world.discrete_twists(), np.array(world.traction_limits())
            substeps, dt = world.traction_args()
            play_out(agent, worlds, task, starts[:1], 5)  # compile / load before timing
            _replay(*raw.build(*starts[0]), substeps, dt, twists, limits, np.zeros(1, dtype=np.int64))
            t_roll = t_physics = t_python = 0.0
            total = 0
            for start in starts:
                best = [math.inf] * 3
                for _ in range(repeats):
                    t = time.perf_counter()
                    roll = play_out(agent, worlds, task, [start], steps)[0]
                    best[0] = min(best[0], time.perf_counter() - t)
                    acts = np.array(roll.actions, dtype=np.int64)
                    t = time.perf_counter()
                    _replay(*raw.build(*start), substeps, dt, twists, limits, acts)
                    best[1] = min(best[1], time.perf_counter() - t)
                    t = time.perf_counter()
                    world.reset(*start)
                    for a in roll.actions:
                        world.step_discrete(a)
                    best[2] = min(best[2], time.perf_counter() - t)
                t_roll, t_physics, t_python = t_roll + best[0], t_physics + best[1], t_python + best[2]
                total += len(acts)
            raw.free()
            rows.append((state, "fuzzy" if fuzzy else "crisp", total, total / t_roll, total / t_physics,
                         total / t_python))
    return rows


def print_greedy_rollouts(cfg: SoccerConfig, quick: bool) -> None:
    n_starts, steps = (20, 200) if quick else (100, 400)
    print(f"== greedy rollouts (play_out, {n_starts} held-out starts, up to {steps} steps to the touch and as many "
          f"after; Q = chase_q) vs the physics alone (the same actions and starts replayed by the compiled traction "
          f"step in a RawSpace) and vs that replay through SoccerWorld.reset + step_discrete from Python")
    print(f"  {'state':>6s} {'Q':>6s} {'steps':>7s} {'rollout steps/s':>16s} {'ceiling steps/s':>16s} {'ratio':>6s} "
          f"{'Python replay/s':>16s}")
    for state, kind, total, rate, ceiling, python in bench_greedy_rollouts(cfg, n_starts, steps):
        print(f"  {state:>6s} {kind:>6s} {total:7d} {rate:16,.0f} {ceiling:16,.0f} {rate / ceiling:6.2f} "
              f"{python:16,.0f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rollouts", action="store_true", help="only the greedy rollouts against their ceiling")
    args = ap.parse_args()
    n = 2000 if args.quick else 10000
    n_demo = 20 if args.quick else 100
    base = SoccerConfig()
    if args.rollouts:
        print_greedy_rollouts(base, args.quick)
        return

    print(f"== default config: dt={base.dt} s, substeps={base.substeps}, control period={base.control_period:.3f} s")
    r = bench_rates(base, n, reference=True)
    for k, v in r.items():
        print(f"  {k:24s} {v:12,.0f}")
    ctrl, ceiling = r["control_steps_per_s"], r["chipmunk_ctrl_per_s"]
    per_ctrl_us, overhead_us = 1e6 / ctrl, 1e6 / r["no_chipmunk_steps_per_s"]
    in_run_us = per_ctrl_us - overhead_us
    print(f"  control steps/s {ctrl:,.0f}; ceiling = chipmunk alone (cpSpaceStep x{base.substeps} from compiled code, "
          f"same spaces and starts, robot coasting) {ceiling:,.0f}: ratio {ctrl / ceiling:.2f}")
    print(f"  per control step {per_ctrl_us:.1f} us = everything but chipmunk (cpSpaceStep given dt=0) "
          f"{overhead_us:.1f} us + chipmunk in the real states {in_run_us:.1f} us -> ratio to that chipmunk-only "
          f"ceiling {in_run_us / per_ctrl_us:.2f}")
    print(f"  ratio to pymunk Space.step x{base.substeps} from Python ({r['pymunk_step_ctrl_per_s']:,.0f}/s): "
          f"{ctrl / r['pymunk_step_ctrl_per_s']:.2f}; compiled loop / pure-Python loop "
          f"({r['python_loop_steps_per_s']:,.0f}/s): {ctrl / r['python_loop_steps_per_s']:.1f}x")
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

    print()
    print_greedy_rollouts(base, args.quick)


if __name__ == "__main__":
    main()
