"""PNG plots of an experiment (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def iterations_boxplot(runs: Sequence, methods: Sequence[str], cap: int, path: Path, title: str) -> None:
    """Iterations to match per method; failures are counted under each box."""
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(methods), 4))
    data, labels = [], []
    for m in methods:
        its = [r.iterations for r in runs if r.method == m and r.matched]
        fails = sum(1 for r in runs if r.method == m and not r.matched)
        data.append(its if its else [np.nan])
        labels.append(f"{m}\n{len(its)} ok, {fails} failed")
    ax.boxplot(data, showmeans=True)
    ax.set_xticks(range(1, len(methods) + 1), labels)
    ax.set_ylabel(f"IRL iterations to match (cap {cap})")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def delta_mu_curves(curves: dict[str, Sequence[float]], path: Path, title: str) -> None:
    """‖μ_E − μ_i‖₂ per IRL iteration, one line per method."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for method, values in curves.items():
        ax.plot(np.arange(1, len(values) + 1), values, label=method)
    ax.set_yscale("log")
    ax.set_xlabel("IRL iteration")
    ax.set_ylabel("‖μ_E − μ_i‖₂")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def maze_reward_maps(
    free: np.ndarray,
    rewards: dict[str, np.ndarray],
    agent_paths: dict[str, Sequence[tuple[int, int]]],
    expert_path: Sequence[tuple[int, int]],
    path: Path,
    title: str,
) -> None:
    """The learned R(s) = ω·φ(s) over the maze per method, with the agent's and the expert's paths."""
    n = len(rewards)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.4), squeeze=False)
    for ax, (method, reward) in zip(axes[0], rewards.items()):
        masked = np.ma.masked_where(~free, reward.reshape(free.shape))
        cmap = plt.get_cmap("viridis").copy()
        cmap.set_bad("0.25")
        im = ax.imshow(masked, cmap=cmap)
        er, ec = zip(*expert_path)
        ax.plot(ec, er, "-", color="white", lw=3.0, alpha=0.8, label="expert")
        if agent_paths.get(method):
            ar, ac = zip(*agent_paths[method])
            ax.plot(ac, ar, "--", color="red", lw=1.5, label="agent (greedy)")
        ax.plot(expert_path[0][1], expert_path[0][0], "s", color="gold", ms=8)
        ax.plot(expert_path[-1][1], expert_path[-1][0], "s", color="red", ms=8)
        ax.set_title(method)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    axes[0][0].legend(loc="lower left", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def demos_vs_scoring(curves: dict[str, dict[str, Sequence[tuple[int, Sequence[float]]]]],
                     expert: dict[int, float], path: Path, title: str) -> None:
    """Held-out scored share against the number of demonstrations: one panel per reading, one line per method
    (mean over seeds, error bars ± SD), the expert's share from the same held-out starts as a reference.

    ``curves``: {reading: {method: [(count, shares of its runs), …]}}; ``expert``: {count: the expert's share}.
    """
    n = max(1, len(curves))
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2), squeeze=False, sharey=True)
    counts = sorted(expert) or sorted({d for per in curves.values() for pts in per.values() for d, _ in pts})
    for ax, (reading, per_method) in zip(axes[0], curves.items()):
        for method, points in per_method.items():
            xs = [d for d, _ in points]
            means = [float(np.mean(v)) for _, v in points]
            sds = [float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for _, v in points]
            ax.errorbar(xs, means, yerr=sds, marker="o", capsize=4, label=method)
        if expert:
            values = [expert[d] for d in counts]
            if len(set(values)) == 1:  # the same held-out starts for every count: one level
                ax.axhline(values[0], color="black", ls="--", lw=1.2, label=f"expert ({values[0]:.2f})")
            else:
                ax.plot(counts, values, "k--", lw=1.2, label="expert")
        ax.set_xscale("log")
        ax.set_xticks(counts, [str(d) for d in counts])
        ax.minorticks_off()
        ax.set_ylim(-0.03, 1.05)
        ax.set_xlabel("demonstrations")
        ax.set_title(f"reading '{reading}'")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[0][0].set_ylabel("held-out starts scored (share)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
