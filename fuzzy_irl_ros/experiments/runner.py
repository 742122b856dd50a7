"""Seeds × methods across worker processes (local fork pool, or Ray tasks), with a progress bar."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Mapping, Sequence

from tqdm import tqdm

BACKENDS = ("local", "ray")
LOCAL_JOBS = 2  # --jobs default of a local run


def _call(args):
    job, method, seed = args
    return job(method, seed)


class _BackendFlag(argparse.Action):
    """--backend / --address: --address alone implies --backend ray; with --backend local it is an error.

    Checked as each flag is parsed (either order), since argparse has no hook after a subcommand's parse.
    """

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        if self.dest == "address" and namespace.backend is None:
            namespace.backend = "ray"
        if namespace.backend == "local" and namespace.address is not None:
            parser.error("argument --address: only with --backend ray (a local run uses no Ray cluster)")


def add_backend_args(p: argparse.ArgumentParser, jobs_type: Callable[[str], int]) -> None:
    """--jobs, --backend and --address of every experiment CLI; ``jobs_type`` parses a whole number >= 1."""
    p.add_argument("--jobs", type=jobs_type, default=None,
                   help=f"local worker processes (default {LOCAL_JOBS}); with --backend ray the most tasks in "
                        f"flight at once (default: no cap, Ray runs one per free CPU of the cluster)")
    p.add_argument("--backend", choices=BACKENDS, default=None, action=_BackendFlag,
                   help="where the (method, seed) runs execute: 'local' (default) a pool of forked processes; "
                        "'ray' one Ray task per run, on a one-node Ray started for this command (loopback only) "
                        "or on the cluster of --address")
    p.add_argument("--address", default=None, action=_BackendFlag, metavar="ADDRESS",
                   help="Ray cluster to run on (implies --backend ray): 'auto' (the cluster this machine "
                        "started or joined with `ray start`) or HEAD:6379 (the head node's GCS port)")


def _run_pairs(job, pairs: list, jobs: int | None, backend: str | None, address: str | None):
    """``job(method, seed)`` of every pair on ``backend`` (see :func:`run_many`), yielded as each finishes."""
    if backend == "ray":
        from . import ray_backend

        yield from ray_backend.run_tasks(job, pairs, address, max_in_flight=jobs)
        return
    if backend not in (None, "local"):
        raise ValueError(f"unknown backend {backend!r}; choose from {', '.join(BACKENDS)}")
    if address is not None:
        raise ValueError("address is for backend='ray' only")
    jobs = LOCAL_JOBS if jobs is None else jobs
    tasks = [(job, m, s) for m, s in pairs]
    if jobs <= 1:
        for t in tasks:
            yield _call(t)
        return
    ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
    with ctx.Pool(processes=jobs) as pool:
        yield from pool.imap_unordered(_call, tasks, chunksize=max(1, len(tasks) // (jobs * 16)))


@contextlib.contextmanager
def _setup_objects_frozen():
    """While the runs go: every object alive at their start (imports, numba's dispatchers and their IR, the tasks,
    the model: millions of them) out of the cyclic garbage collector's reach (``gc.freeze``). Otherwise each
    collection of the oldest generation, which the runs' allocations trigger again and again, walks them all: the
    soccer rollouts record Python objects per step, so the collections come often. Forked workers
    inherit the frozen state. Afterwards they are the collector's again (``gc.unfreeze``), unless the caller had
    frozen objects itself, which then stay frozen as it left them."""
    already = gc.get_freeze_count()
    gc.freeze()
    try:
        yield
    finally:
        if not already:
            gc.unfreeze()


def run_many(
    job: Callable[[str, int], object],
    methods: Sequence[str],
    seeds: Sequence[int],
    jobs: int | None = 1,
    desc: str = "runs",
    progress: bool = True,
    backend: str | None = "local",
    address: str | None = None,
    seed_free: Callable[[str], bool] | None = None,
    done: Mapping[tuple[str, int], object] | None = None,
) -> list:
    """Run ``job(method, seed)`` for every pair; results ordered by method then seed.

    A method for which ``seed_free(method)`` holds uses no random numbers: its run of the first seed stands for
    every seed (a copy with the seed changed, wall time included), so it runs once.

    ``backend`` "local" (or None): ``jobs`` worker processes (None: LOCAL_JOBS), forked so that the compiled
    kernels the parent loaded are shared; ``job`` must be picklable (a module-level function or a
    functools.partial of one) when there is more than one. "ray": one Ray task per pair
    (experiments.ray_backend), on a Ray started for this process or on the cluster at ``address``;
    ``jobs`` then caps the tasks in flight (None: no cap). The progress bar counts runs as they finish.

    ``done`` maps pairs already run (e.g. read back from an earlier sweep's JSON) to their results: those pairs
    are not run again, their results are returned as they are (not with ``seed_free``).
    """
    seeds = list(seeds)
    done = dict(done or {})
    if done and seed_free is not None:
        raise ValueError("run_many: done and seed_free together are not supported")
    once = [m for m in methods if seed_free is not None and seed_free(m)] if seeds else []
    pairs = [(m, s) for m in methods for s in (seeds[:1] if m in once else seeds) if (m, s) not in done]
    bar = tqdm(total=len(methods) * len(seeds), desc=desc, disable=not progress, file=sys.stderr,
               dynamic_ncols=True)
    results = [done[m, s] for m in methods for s in seeds if (m, s) in done]
    bar.update(len(results))
    try:
        with _setup_objects_frozen():
            for r in _run_pairs(job, pairs, jobs, backend, address) if pairs else ():
                results.append(r)
                bar.update()
        copies = [dataclasses.replace(r, seed=s) for r in results if r.method in once for s in seeds[1:]]
        results += copies
        bar.update(len(copies))
    finally:
        bar.close()
    order = {m: i for i, m in enumerate(methods)}
    return sorted(results, key=lambda r: (order[r.method], r.seed))
