"""The robot-soccer experiment of §4.3–4.4 / Tables 4–5: one seeded IRL run.

The task (state, features, μ_E, the match test) is :mod:`fuzzy_irl_ros.tasks.soccer`; the
in-process learner is :class:`fuzzy_irl_ros.tasks.soccer.learner.SoccerLearner`. In short: the
learner state is the ball's (angle, distance) relative to the robot on the paper's 18 × 10
grid; an episode runs from a demonstration start until the robot first touches the ball; μ_E
comes from the expert's demonstrations up to that touch; the learner Q-learns on a measured
transition model (``--learner model``, default) or directly in pymunk (``--learner pymunk``);
μ_i and the match test always come from greedy rollouts in the real pymunk world from the
demonstration starts (docs/method.md, "Soccer").

Beyond the demonstration starts, a run's final greedy policy is evaluated on held-out starts
(``eval_starts`` > 0; :func:`heldout_baselines`) of an evaluation set (``tasks.soccer.starts.EVAL_SETS``:
validation or test): the shares of them from which it touches the ball and scores, next to the scripted
expert's and a random policy's from the same starts, and the **reward transfer** (:func:`transfer_shares`):
a fresh Q-learner trained from zero on the run's final ω alone — from the training starts
(:data:`TRANSFER_STARTS` ``training``: the demonstration and exploring starts, none a held-out start) or,
as the goal-aware tables before the split did, from the held-out starts themselves (``heldout``) — and its
shares on the held-out starts. ``method="cloning"`` is tabular behaviour cloning
(``tasks.soccer.baselines``), evaluated the same way (no IRL iterations, no transfer).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..engine.loop import IrlLoop
from ..engine.qlearning import QLearningConfig
from ..engine.readings import Reading
from ..envs.soccer.config import SoccerConfig
from ..envs.soccer.model import TransitionModel, load_or_build_model
from ..tasks.soccer.baselines import CLONERS, ExpertPolicy, RandomPolicy
from ..tasks.soccer.evaluation import Shares, outcome_shares
from ..tasks.soccer.learner import SoccerLearner
from ..tasks.soccer.match import MATCH_TESTS, scored
from ..tasks.soccer.policy import evaluate_policy, evaluate_scoring, play_out
from ..tasks.soccer.settings import SoccerSettings, default_rounds
from ..tasks.soccer.state_space import STATE_SPACES
from ..tasks.soccer.starts import HELDOUT_SEED, HeldoutStarts, heldout_starts
from ..tasks.soccer.task import SoccerTask, demonstrations_task
from ..tasks.soccer.worlds import PymunkWorlds
from .results import RunResult, run_until_done


# ------------------------------------------------------------------ one run
_TASKS: dict = {}
_MODELS: dict = {}


def cached_task(config: SoccerConfig, settings: SoccerSettings) -> SoccerTask:
    key = (repr(config), settings)
    if key not in _TASKS:
        _TASKS[key] = demonstrations_task(config, settings)
    return _TASKS[key]


def cached_model(config: SoccerConfig, settings: SoccerSettings, cache_dir=None) -> TransitionModel:
    key = (repr(config), settings.angle_sub, settings.distance_sub, str(cache_dir))
    if key not in _MODELS:
        _MODELS[key] = load_or_build_model(config, settings.angle_sub, settings.distance_sub, cache_dir)
    return _MODELS[key]


@dataclass
class SoccerRunResult(RunResult):
    """A maze :class:`RunResult` plus the soccer task outcome of the final greedy policy."""

    touched: int = 0  # evaluation starts where the final greedy policy touched the ball
    goals: int = 0  # … and went on to score (rolled out to the world's max_steps)
    cell_agreement: float = 0.0  # mean share of the expert's cell sequence reproduced from the start
    q_learning_s: float = 0.0
    rollout_s: float = 0.0
    rounds: int = 0  # Q-learning rounds per IRL iteration
    q: list | None = None
    match_touch: bool | None = None  # the final greedy policy passes the frontal-touch match (match.touch_matches)
    match_score: bool | None = None  # … and the scoring match (policy.evaluate_scoring), whichever stopped the run
    # held-out starts (None without them): shares 0–1 of the starts from which the policy touched / scored
    heldout_touched: float | None = None
    heldout_scored: float | None = None
    # reward transfer: a fresh learner on the final ω alone, trained and played out from the held-out starts; None: n/a
    transfer_touched: float | None = None
    transfer_scored: float | None = None
    expert_heldout_touched: float | None = None  # the scripted expert from the same starts
    expert_heldout_scored: float | None = None
    random_heldout_touched: float | None = None  # a uniformly random policy (seed = the held-out seed)
    random_heldout_scored: float | None = None
    transfer_rounds: int | None = None  # Q-learning rounds of the reward-transfer learner
    heldout_s: float = 0.0  # time of the held-out evaluation and the transfer (not in wall_s)


#: Q-learning rounds per IRL iteration when not given, per state space (``state_space.STATE_SPACES``): Table 1's 100
#: for the paper's task; the goal-aware task has 12× the cells and half its rounds start from exploring starts
DEFAULT_ROUNDS = {name: default_rounds(name) for name in STATE_SPACES}


# ------------------------------------------------------------------ held-out evaluation
#: the CLI's held-out starts: a run's share has a standard error of at most √(0.25/100) = 0.05, enough to tell
#: 0.2 from 0.6; the play-outs (up to 2 × max_steps pymunk steps per start) are most of a run's evaluation time
DEFAULT_EVAL_STARTS = 100


class HeldoutBaselines(NamedTuple):
    """The held-out starts of a task and what the expert and a random policy do from them."""

    starts: HeldoutStarts
    expert: Shares
    random: Shares
    seed: int  # the held-out seed: start k from start seed seed + k (skips aside), the random policy's seed


_BASELINES: dict = {}


def heldout_baselines(config: SoccerConfig, settings: SoccerSettings, n: int, seed: int = HELDOUT_SEED
                      ) -> HeldoutBaselines:
    """``n`` held-out starts (``tasks.soccer.starts.heldout_starts``: start seeds ``seed``, ``seed`` + 1, …, none a
    demonstration start) and the shares of them from which the scripted expert and a uniformly random policy
    (``RandomPolicy(seed)``) touch the ball and score, each played out with ``tasks.soccer.policy.play_out`` for the
    world's ``max_steps`` (cached per config, settings, n and seed)."""
    key = (repr(config), settings, int(n), int(seed))
    if key not in _BASELINES:
        task = cached_task(config, settings)
        starts = heldout_starts(config, n, task.starts, seed)
        worlds = PymunkWorlds(config, space=task.space)
        expert = heldout_shares(ExpertPolicy(worlds), worlds, task, starts.starts)
        rand = heldout_shares(RandomPolicy(seed), worlds, task, starts.starts)
        _BASELINES[key] = HeldoutBaselines(starts, expert, rand, int(seed))
    return _BASELINES[key]


def heldout_shares(agent, worlds, task: SoccerTask, starts) -> Shares:
    """Touched and scored shares of a greedy policy from ``starts``: ``play_out`` for the world's ``max_steps``
    to the first touch, then as many more or until the episode ends."""
    return outcome_shares(play_out(agent, worlds, task, starts, task.config.max_steps))


#: Where the reward-transfer learner trains (``transfer_from``): each name and what it means
TRANSFER_STARTS = {
    "training": "the training starts: the demonstration starts and the exploring starts, alternating as in the IRL "
                "runs (none a held-out start)",
    "heldout": "the held-out starts themselves, round r from held-out start r mod N, no exploring starts (the "
               "goal-aware tables before the split: not a held-out measure)",
}


def default_transfer_from(state: str) -> str:
    """Where the transfer learner trains when not told: from the training starts for the whole kick, from the held-out
    starts for the states whose tables predate the split (their commands give the committed results)."""
    return "training" if STATE_SPACES[state].whole_kick else "heldout"


def transfer_task(task: SoccerTask, transfer_from: str, heldout) -> SoccerTask:
    """The task the transfer learner trains on (:data:`TRANSFER_STARTS`): the run's own (``training``), or the run's
    with the held-out starts ``heldout`` as its starts and no exploring starts (``heldout``)."""
    if transfer_from not in TRANSFER_STARTS:
        raise ValueError(f"unknown transfer starts {transfer_from!r}; choose from {', '.join(TRANSFER_STARTS)}")
    if transfer_from == "training":
        return task
    return dataclasses.replace(task, starts=list(heldout), settings=dataclasses.replace(task.settings,
                                                                                        exploring_starts=0))


def transfer_shares(task: SoccerTask, method: str, q_config: QLearningConfig, seed: int,
                    model: TransitionModel | None, features: str, omega, starts, q_learner: str = "auto",
                    transfer_from: str = "heldout") -> Shares:
    """Reward transfer: a fresh Q-learner of the run's kind (``method``, ``features``, ``q_learner``, the task's
    learner, Q from zero, ``q_config``'s rounds and settings) trained once on R = ω·φ with ``omega`` alone from the
    starts ``transfer_from`` names (:func:`transfer_task`); the shares of the held-out ``starts`` from which its
    greedy policy touches and scores (``heldout_shares``)."""
    trained_on = transfer_task(task, transfer_from, starts)
    q_config = dataclasses.replace(q_config, warm_start=False)
    learner = SoccerLearner(trained_on, method, q_config, seed, model, features=features, q_learner=q_learner)
    learner.train(np.asarray(omega, dtype=np.float64))
    return heldout_shares(learner.agent, learner.play_worlds, trained_on, starts)


def _add_heldout(result: "SoccerRunResult", base: HeldoutBaselines, mine: Shares, transfer: Shares | None,
                 started: float) -> None:
    result.heldout_touched, result.heldout_scored = mine.touched, mine.scored
    if transfer is not None:
        result.transfer_touched, result.transfer_scored = transfer.touched, transfer.scored
    result.expert_heldout_touched, result.expert_heldout_scored = base.expert.touched, base.expert.scored
    result.random_heldout_touched, result.random_heldout_scored = base.random.touched, base.random.scored
    result.heldout_s = time.perf_counter() - started


def run_soccer(
    config: SoccerConfig,
    settings: SoccerSettings,
    method: str,
    seed: int,
    reading: Reading,
    q_config: QLearningConfig,
    max_iterations: int = 300,
    epsilon: float = 1e-3,
    keep_detail: bool = False,
    outcome: bool = True,
    cache_dir=None,
    features: str = "auto",
    eval_starts: int = 0,
    eval_seed: int = HELDOUT_SEED,
    transfer_rounds: int | None = None,
    q_learner: str = "auto",
    transfer_from: str | None = None,
) -> SoccerRunResult:
    """One IRL run of ``method`` on the soccer task, deterministic for ``seed``.

    ``features`` (engine.methods.FEATURE_MAPS): one-hot or fuzzy features in R = ω·φ and μ, ``auto`` = fuzzy for
    ``fuzzy`` only; ``q_learner`` (engine.methods.Q_LEARNERS): tabular or membership-weighted Q, ``auto`` = the one
    that goes with the feature map.
    ``settings.match`` picks the match test that stops the run ("touch" or "score"); both are reported for the
    final policy. With ``outcome`` and ``eval_starts`` > 0 the final policy is also evaluated on that many
    held-out starts (:func:`heldout_baselines`, seed ``eval_seed``), with the reward transfer
    (:func:`transfer_shares`, ``transfer_rounds`` rounds, default the run's whole Q-learning budget: its
    iterations × its rounds per iteration; from the starts ``transfer_from`` names, default
    :func:`default_transfer_from`). ``method="cloning"``: :func:`run_cloning`.
    """
    if method in CLONERS:
        return cloning_run(config, settings, seed, q_config, epsilon, keep_detail, outcome, eval_starts, eval_seed,
                           method)
    transfer_from = default_transfer_from(settings.state) if transfer_from is None else transfer_from
    started = time.perf_counter()
    q_config = QLearningConfig(**{**q_config.to_dict(), "warm_start": reading.warm_start})
    task = cached_task(config, settings)
    model = cached_model(config, settings, cache_dir) if settings.learner == "model" else None
    learner = SoccerLearner(task, method, q_config, seed, model, features=features, q_learner=q_learner)
    mu_expert = task.expert_mu(q_config.gamma, learner.fuzzy)
    loop = IrlLoop(method, mu_expert, task.matches, rule_options=reading.rule_options(method),
                   max_iterations=max_iterations, epsilon=epsilon, seed=seed)
    ev = run_until_done(loop, learner)
    touched = goals = 0
    if outcome:
        outcomes = play_out(learner.agent, learner.play_worlds, task, task.starts, config.max_steps)
        touched = sum(r.absorbed for r in outcomes)
        goals = sum(scored(r) for r in outcomes)
    result = SoccerRunResult.from_loop(
        method, seed, loop, ev, started, keep_detail, agent_path=ev.cell_paths[0],  # start 0
        touched=touched, goals=goals, cell_agreement=float(np.mean(ev.cell_agreement)),
        q_learning_s=learner.timing["q_learning"], rollout_s=learner.timing["rollouts"], rounds=q_config.rounds,
        q=learner.q.tolist() if keep_detail else None,
    )
    result.match_touch, result.match_score = _match_touch_and_score(learner.agent, learner.worlds, task, ev)
    if outcome and eval_starts > 0:
        t0 = time.perf_counter()
        base = heldout_baselines(config, settings, eval_starts, eval_seed)
        mine = heldout_shares(learner.agent, learner.play_worlds, task, base.starts.starts)
        t_rounds = transfer_rounds if transfer_rounds is not None else len(loop.history) * q_config.rounds
        t_config = dataclasses.replace(q_config, rounds=t_rounds)
        transfer = transfer_shares(task, method, t_config, seed, model, features, learner.omega, base.starts.starts,
                                   q_learner, transfer_from)
        result.transfer_rounds = t_rounds
        _add_heldout(result, base, mine, transfer, t0)
    return result


def _match_touch_and_score(policy, worlds, task: SoccerTask, ev) -> tuple[bool | None, bool]:
    """Whether the policy of the evaluation ``ev`` passes the frontal-touch and the scoring match, whichever of them
    stopped the run (the scoring match's play-outs are in ``ev`` where the task's match test plays out). Where the
    episode ends at the goal there is no frontal-touch match (None)."""
    if task.settings.episode == "goal":
        return None, bool(MATCH_TESTS["score"].passes(task, ev))
    touch = bool(MATCH_TESTS["touch"].passes(task, ev))
    if ev.goal_steps is not None:
        return touch, bool(MATCH_TESTS["score"].passes(task, ev))
    return touch, bool(evaluate_scoring(policy, worlds, task))


_CLONING_RUNS: dict = {}


def cloning_run(config: SoccerConfig, settings: SoccerSettings, seed: int, q_config: QLearningConfig,
                epsilon: float = 1e-3, keep_detail: bool = False, outcome: bool = True, eval_starts: int = 0,
                eval_seed: int = HELDOUT_SEED, method: str = "cloning") -> SoccerRunResult:
    """:func:`run_cloning`, run once per process for all seeds alike: cloning draws no random number, so every seed's
    run is the first one's under its own seed (its wall time that run's)."""
    key = (repr(config), settings, q_config, float(epsilon), bool(keep_detail), bool(outcome), int(eval_starts),
           int(eval_seed), method)
    if key not in _CLONING_RUNS:
        if len(_CLONING_RUNS) > 32:
            _CLONING_RUNS.clear()
        _CLONING_RUNS[key] = run_cloning(config, settings, seed, q_config, epsilon, keep_detail, outcome,
                                         eval_starts, eval_seed, method)
    return dataclasses.replace(_CLONING_RUNS[key], seed=seed)


def run_cloning(config: SoccerConfig, settings: SoccerSettings, seed: int, q_config: QLearningConfig,
                epsilon: float = 1e-3, keep_detail: bool = False, outcome: bool = True, eval_starts: int = 0,
                eval_seed: int = HELDOUT_SEED, method: str = "cloning") -> SoccerRunResult:
    """Behaviour cloning (``method``, one of ``tasks.soccer.baselines.CLONERS``: the table or k nearest neighbours)
    evaluated as an IRL run's final policy.

    It has no IRL iterations: ``iterations`` is 1 if the table passes the match test of ``settings.match``, else
    None (a failure); ``epsilon_iteration`` is 1 if ‖μ_E − μ‖₂ ≤ ``epsilon`` (one-hot μ). It uses no seed (every
    seed gives the same table) and has no reward, so ``transfer_touched`` and ``transfer_scored`` are None.
    """
    started = time.perf_counter()
    task = cached_task(config, settings)
    policy = CLONERS[method][0](task, q_config)
    worlds = PymunkWorlds(config, space=task.space, episode=settings.episode)
    play = PymunkWorlds(config, space=task.space)  # held-out play-outs absorb at the touch for every policy
    ev = evaluate_policy(policy, worlds, task)
    match_touch, match_score = _match_touch_and_score(policy, worlds, task, ev)
    matched = task.matches(ev)
    delta = float(np.linalg.norm(task.expert_mu(q_config.gamma, False) - ev.mu))
    touched = goals = 0
    if outcome:
        outcomes = play_out(policy, play, task, task.starts, config.max_steps)
        touched = sum(r.absorbed for r in outcomes)
        goals = sum(scored(r) for r in outcomes)
    result = SoccerRunResult(
        method=method, seed=seed, iterations=1 if matched else None, matched=matched,
        epsilon_iteration=1 if delta <= epsilon else None, goal_reached=ev.goal_reached, steps=ev.steps,
        wall_s=time.perf_counter() - started, delta_mu_norms=[delta] if keep_detail else [],
        agent_path=list(ev.cell_paths[0]) if keep_detail else None,
        touched=touched, goals=goals, cell_agreement=float(np.mean(ev.cell_agreement)),
        rollout_s=time.perf_counter() - started, rounds=q_config.rounds, match_touch=match_touch,
        match_score=match_score,
    )
    if outcome and eval_starts > 0:
        t0 = time.perf_counter()
        base = heldout_baselines(config, settings, eval_starts, eval_seed)
        _add_heldout(result, base, heldout_shares(policy, play, task, base.starts.starts), None, t0)
    return result
