"""ROS 2 environment helpers (no rclpy import here).

A node started by a user keeps the user's network settings (``ROS_AUTOMATIC_DISCOVERY_RANGE``,
``ROS_STATIC_PEERS``, ``ROS_DOMAIN_ID``): learners on other machines reach a coordinator only
that way. Keeping traffic on the loopback interface is the job of whoever starts a private graph
(the tests, ``fuzzy-irl demo``, the Makefile and scripts), with :func:`loopback_env`.

* :func:`prepare_node_env` -- nodes call it before ``rclpy.init()``: the venv on
  ``AMENT_PREFIX_PATH``, nothing else changed.
* :func:`network_summary` -- the one line a node logs at start-up: discovery range, static
  peers, domain id.
* :func:`loopback_env` -- environment dict for a subprocess of a private, loopback-only graph.
* :func:`unique_domain_id` -- a domain id in 1..101 derived from pid and time,
  reserved machine-wide (lock file) so concurrent runs do not share it.
"""

from __future__ import annotations

import atexit
import os
import sys
import tempfile
import time
from collections.abc import Mapping

DISCOVERY_RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
DOMAIN_ID_VAR = "ROS_DOMAIN_ID"
STATIC_PEERS_VAR = "ROS_STATIC_PEERS"
LOCALHOST_ONLY_VAR = "ROS_LOCALHOST_ONLY"  # deprecated since Jazzy; read only to report what rcl makes of it
LOCALHOST = "LOCALHOST"

#: Valid ROS_DOMAIN_ID values used by this project (232 is the DDS maximum on
#: Linux, but ids above 101 collide with the ephemeral port range).
DOMAIN_ID_MIN = 1
DOMAIN_ID_MAX = 101

__all__ = [
    "DISCOVERY_RANGE_VAR",
    "DOMAIN_ID_VAR",
    "DOMAIN_ID_MAX",
    "DOMAIN_ID_MIN",
    "LOCALHOST",
    "STATIC_PEERS_VAR",
    "ament_prefix_path",
    "loopback_env",
    "network_summary",
    "prepare_node_env",
    "release_domain_id",
    "unique_domain_id",
]


# Lock files (one per domain id) held for the life of the process that took
# the id, so concurrent test runs / experiments on this machine do not collide.
_LOCK_DIR = os.path.join(tempfile.gettempdir(), "fuzzy_irl_ros_domain_locks")
_held_locks: dict[int, object] = {}


def _try_lock(domain_id: int) -> bool:
    try:
        import fcntl
    except ImportError:  # not POSIX: no reservation, the hash alone decides
        return True
    try:
        os.makedirs(_LOCK_DIR, exist_ok=True)
        fh = open(os.path.join(_LOCK_DIR, f"{domain_id}.lock"), "a+")
    except OSError:
        return True
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return False
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    _held_locks[domain_id] = fh
    return True


def unique_domain_id(salt: int = 0) -> int:
    """A ROS_DOMAIN_ID in ``DOMAIN_ID_MIN..DOMAIN_ID_MAX`` for a new ROS "world".

    The start value is derived from pid, time and ``salt``; from there the first
    id not reserved by another live process is taken and reserved (an flock on
    ``$TMPDIR/fuzzy_irl_ros_domain_locks/<id>.lock``, released when this process
    exits).  Each call returns a different id while ids remain; child processes
    given the id through :func:`loopback_env` share it with their parent.
    """
    span = DOMAIN_ID_MAX - DOMAIN_ID_MIN + 1
    mix = (os.getpid() * 7919) ^ (time.time_ns() // 1_000_000) ^ (salt * 104729)
    start = mix % span
    for k in range(span):
        candidate = DOMAIN_ID_MIN + (start + k) % span
        if candidate in _held_locks:
            continue
        if _try_lock(candidate):
            return candidate
    return DOMAIN_ID_MIN + start  # everything reserved: fall back to the hash


@atexit.register
def _release_all() -> None:
    for domain_id in list(_held_locks):
        release_domain_id(domain_id)


def release_domain_id(domain_id: int) -> None:
    """Give back an id reserved by :func:`unique_domain_id` (optional)."""
    fh = _held_locks.pop(int(domain_id), None)
    if fh is not None:
        fh.close()


def _valid_domain(value) -> bool:
    try:
        return DOMAIN_ID_MIN <= int(value) <= DOMAIN_ID_MAX
    except (TypeError, ValueError):
        return False


def ament_prefix_path(base: Mapping[str, str] | None = None) -> str:
    """``AMENT_PREFIX_PATH`` from ``base`` with ``sys.prefix`` (the venv) first."""
    base = os.environ if base is None else base
    parts = [p for p in base.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefix = sys.prefix
    parts = [prefix] + [p for p in parts if os.path.normpath(p) != os.path.normpath(prefix)]
    return os.pathsep.join(parts)


def loopback_env(domain_id: int | None = None, base: Mapping[str, str] | None = None) -> dict:
    """Copy of ``base`` (default ``os.environ``) set up for a loopback-only ROS process.

    * ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (always forced),
    * ``ROS_DOMAIN_ID``: ``domain_id`` if given, else the one in ``base`` if valid,
      else a fresh :func:`unique_domain_id`,
    * ``AMENT_PREFIX_PATH`` including ``sys.prefix`` (so ament_index finds the
      venv's packages),
    * ``ROS_STATIC_PEERS`` removed and ``ROS_LOCALHOST_ONLY`` dropped (deprecated;
      it conflicts with the range variable in Jazzy).
    """
    base = os.environ if base is None else base
    env = dict(base)
    env[DISCOVERY_RANGE_VAR] = LOCALHOST
    env.pop(STATIC_PEERS_VAR, None)
    env.pop(LOCALHOST_ONLY_VAR, None)
    if domain_id is None:
        current = env.get(DOMAIN_ID_VAR)
        domain_id = int(current) if _valid_domain(current) else unique_domain_id()
    if not _valid_domain(domain_id):
        raise ValueError(f"ROS domain id {domain_id!r} outside {DOMAIN_ID_MIN}..{DOMAIN_ID_MAX}")
    env[DOMAIN_ID_VAR] = str(int(domain_id))
    env["AMENT_PREFIX_PATH"] = ament_prefix_path(base)
    return env


def prepare_node_env() -> None:
    """Before ``rclpy.init()`` in a node process: put ``sys.prefix`` on ``AMENT_PREFIX_PATH`` (so ament_index
    finds the venv's packages). The network settings are the user's and stay as they are."""
    os.environ["AMENT_PREFIX_PATH"] = ament_prefix_path(os.environ)


def network_summary(domain_id: int | None = None, env: Mapping[str, str] | None = None) -> str:
    """The network settings a ROS process uses, as one line: discovery range, static peers, domain id.

    ``domain_id`` is the context's (``Context.get_domain_id()``) where known; otherwise ``ROS_DOMAIN_ID``.
    Unset variables are reported with rcl's defaults (range SUBNET, or LOCALHOST under the deprecated
    ``ROS_LOCALHOST_ONLY=1``; no static peers; domain 0).
    """
    env = os.environ if env is None else env
    given = env.get(DISCOVERY_RANGE_VAR, "").strip()
    if given:
        discovery = given.upper()
    elif env.get(LOCALHOST_ONLY_VAR, "").strip() == "1":
        discovery = f"{LOCALHOST} (unset; {LOCALHOST_ONLY_VAR}=1, deprecated)"
    else:
        discovery = "SUBNET (unset: the default)"
    peers = [p.strip() for p in env.get(STATIC_PEERS_VAR, "").split(";") if p.strip()]
    if domain_id is None:
        raw = env.get(DOMAIN_ID_VAR, "").strip()
        domain = raw if raw else "0 (unset: the default)"
    else:
        domain = str(int(domain_id))
    return (f"ROS network: discovery range {discovery}, static peers {';'.join(peers) if peers else 'none'}, "
            f"domain id {domain}")
