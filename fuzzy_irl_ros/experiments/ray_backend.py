"""``--backend ray`` of runner.run_many: every (method, seed) job as a Ray task.

Imported by runner only when a sweep asks for Ray, and it imports ``ray`` only inside its functions, so a
local run never loads Ray (nor needs it installed).

Either a Ray started for this process (no address) -- one node, every server on loopback, no dashboard, no
usage report, shut down when the process exits -- or an existing cluster (``--address``: ``auto`` or
``HOST:6379``; ``ray://HOST:10001`` needs the ``ray[client]`` extra). One connection per process: the CLIs
call run_many once per reading (and rounds value), and all those sweeps share it.
"""

from __future__ import annotations

import atexit
import os
import socket
import sys
from collections.abc import Callable, Iterator

#: Times Ray re-runs a task whose worker process died (SIGKILL, OOM killer, a node lost). A job that raises
#: is not retried: runs are deterministic for their seed, so it would raise again.
MAX_RETRIES = 3

_started_here = False


class RayUnavailable(SystemExit):
    """Ray cannot be used: not installed, or the cluster cannot be reached.

    A SystemExit whose code is the message: the ``fuzzy-irl`` CLI then ends with that one line on stderr and
    exit status 1 rather than a traceback from deep inside a sweep (the failure is the setup's, not the
    code's); a caller that can do without Ray catches it by name.
    """

    def __init__(self, message: str):
        super().__init__(f"error: {message}")


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return text if len(text) <= 300 else text[:297] + "..."


def _import_ray():
    try:
        import ray
    except ImportError as err:
        raise RayUnavailable(f"--backend ray needs the 'ray' package ({_one_line(err)}); "
                             f"install it with: pip install -r requirements.txt") from None
    return ray


#: Read by Ray when it is imported (and inherited by the GCS, raylet and workers ray.init starts): "0" gives a
#: node started here the address 127.0.0.1 and binds its servers there, Ray's own default on macOS/Windows; on
#: Linux Ray would otherwise take the machine's outward address.
LOOPBACK_SWITCH = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


def _host_port(address: str) -> tuple[str, int] | None:
    """``HOST:PORT`` of a cluster address (``ray://HOST:PORT``, ``[v6]:PORT``), or None for ``auto``."""
    if address == "auto":
        address = os.environ.get("RAY_ADDRESS", "")
        if not address or address == "auto":
            return None  # the newest `ray start` cluster of this machine: ray.init finds it
    if address.startswith("ray://"):
        address = address[len("ray://"):]
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"expected HOST:PORT, got {address!r}")
    return host.strip("[]"), int(port)


def _probe(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast if nothing answers at ``address``: ray.init retries an unreachable GCS for about 20 minutes."""
    try:
        target = _host_port(address)
    except ValueError as err:
        raise RayUnavailable(f"cannot connect to the Ray cluster at {address}: {_one_line(err)}") from None
    if target is None:
        return
    try:
        socket.create_connection(target, timeout=timeout_s).close()
    except OSError as err:
        raise RayUnavailable(f"cannot connect to the Ray cluster at {address} ({target[0]}:{target[1]}): "
                             f"{_one_line(err)}; is it running (`ray status`)?") from None


def connect(address: str | None):
    """The ``ray`` module, connected: to ``address``, or (None) to a one-node Ray started for this process."""
    global _started_here
    already_imported = "ray" in sys.modules
    switch_before = os.environ.get(LOOPBACK_SWITCH)
    if address is None:
        os.environ.setdefault(LOOPBACK_SWITCH, "0")
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no report to Ray's servers from a test run
    ray = _import_ray()
    if ray.is_initialized():
        return ray
    if address is None and already_imported and switch_before is None:
        # Ray read the switch when it was imported, before it was set here: a Ray started now would listen on
        # the machine's outward address (a switch the user set is theirs, as when ray is imported here)
        raise RayUnavailable(f"ray was imported before --backend ray could keep its local Ray on 127.0.0.1; set "
                             f"{LOOPBACK_SWITCH}=0 before importing ray, or join a cluster with --address")
    if address is not None:
        _probe(address)
    try:
        if address is None:
            # "local", not None: ray.init() would otherwise join the newest `ray start` cluster of this
            # machine (or $RAY_ADDRESS), and a run without --address must not use somebody else's cluster.
            ray.init(address="local", include_dashboard=False, logging_level="WARNING")
            _started_here = True
            atexit.register(shutdown)
        else:
            ray.init(address=address, logging_level="WARNING")
    except ImportError as err:  # ray:// needs the client extra (grpcio), which requirements.txt leaves out
        raise RayUnavailable(f"cannot connect to {address}: {_one_line(err)} (ray:// addresses need "
                             f"pip install 'ray[client]'; or run on a cluster node with --address auto)") from None
    except Exception as err:  # ConnectionError, TimeoutError, RuntimeError, ValueError (a malformed address)
        where = f"the Ray cluster at {address}" if address else "a local Ray"
        raise RayUnavailable(f"cannot connect to {where}: {type(err).__name__}: {_one_line(err)}") from None
    return ray


def shutdown() -> None:
    """Stop the Ray this process started (a cluster given by address is left running, only disconnected)."""
    global _started_here
    if "ray" in sys.modules:
        import ray

        if ray.is_initialized():
            ray.shutdown()
    _started_here = False


def started_here() -> bool:
    return _started_here


def _run_job(job, method, seed):
    return job(method, seed)


def run_tasks(job: Callable[[str, int], object], pairs: list[tuple[str, int]], address: str | None,
              max_in_flight: int | None = None) -> Iterator:
    """Yield ``job(method, seed)`` of every pair as each task finishes (completion order, each exactly once).

    ``max_in_flight`` caps the tasks submitted at a time (None: all at once, Ray runs one per free CPU).
    A task whose worker dies is re-run by Ray up to MAX_RETRIES times; its one ObjectRef resolves once,
    so a retried run is neither lost nor counted twice. If a task fails, the unfinished ones are cancelled.
    """
    ray = connect(address)
    remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(_run_job)
    job_ref = ray.put(job)  # pickled once, not once per task (a soccer job carries its settings)
    todo = iter(pairs)
    pending = []

    def submit(n: int) -> None:
        for method, seed in todo:
            pending.append(remote.remote(job_ref, method, seed))
            n -= 1
            if n <= 0:
                return

    submit(len(pairs) if max_in_flight is None else max_in_flight)
    try:
        while pending:
            done, rest = ray.wait(pending, num_returns=1)
            pending[:] = rest
            result = ray.get(done[0])
            submit(1)
            yield result
    finally:
        for ref in pending:  # an error, Ctrl-C, or the consumer stopped early
            try:
                ray.cancel(ref)
            except Exception:  # already finished, or the connection is gone: nothing left to stop
                pass
