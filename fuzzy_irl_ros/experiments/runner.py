"""Seeds × methods across worker processes, with a progress bar."""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Sequence

from tqdm import tqdm


def _call(args):
    job, method, seed = args
    return job(method, seed)


def run_many(
    job: Callable[[str, int], object],
    methods: Sequence[str],
    seeds: Sequence[int],
    jobs: int = 1,
    desc: str = "runs",
    progress: bool = True,
) -> list:
    """Run ``job(method, seed)`` for every pair; results ordered by method then seed.

    ``job`` must be picklable (a module-level function or a functools.partial of one)
    when ``jobs > 1``. Workers are forked, so compiled kernels are shared.
    """
    tasks = [(job, m, s) for m in methods for s in seeds]
    bar = tqdm(total=len(tasks), desc=desc, disable=not progress, file=sys.stderr, dynamic_ncols=True)
    results = []
    try:
        if jobs <= 1:
            for t in tasks:
                results.append(_call(t))
                bar.update()
        else:
            ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
            with ctx.Pool(processes=jobs) as pool:
                for r in pool.imap_unordered(_call, tasks, chunksize=max(1, len(tasks) // (jobs * 16))):
                    results.append(r)
                    bar.update()
    finally:
        bar.close()
    order = {m: i for i, m in enumerate(methods)}
    return sorted(results, key=lambda r: (order[r.method], r.seed))
