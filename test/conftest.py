"""Session-wide test set-up: loopback-only ROS with a unique domain id.

At import time (before any test module imports rclpy) this sets, in
``os.environ`` for the whole pytest process and every subprocess it starts:

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
* ``ROS_DOMAIN_ID`` = an id in 1..101 reserved for this pytest run
  (machine-wide lock, see ``fuzzy_irl_ros.rosenv.unique_domain_id``)
* ``AMENT_PREFIX_PATH`` starting with ``sys.prefix`` (the venv)

Fixtures for other test modules:

* ``ros_env``        -- dict env for subprocesses (session domain, loopback).
* ``fresh_ros_env``  -- like ``ros_env`` but with a newly reserved domain id
                        and its own ``ROS_HOME`` (where nodes keep checkpoints),
                        for a test that needs a ROS graph of its own.
* ``ros_domain_id``  -- the session's domain id (int).
* ``rclpy_session``  -- session-scoped: initialises rclpy's default context
                        once (if nobody else did) and shuts it down at the end;
                        yields the ``rclpy`` module.
* ``rclpy_context``  -- function-scoped: a fresh, initialised
                        ``rclpy.context.Context`` (shut down afterwards), for
                        tests that want isolation from the default context.
"""
from __future__ import annotations

import os
import sys

import pytest

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if _ROOT not in sys.path:  # the editable install adds it too; be robust
    sys.path.insert(0, _ROOT)
_TEST_DIR = os.path.dirname(os.path.abspath(__file__))
if _TEST_DIR not in sys.path:  # shared test helpers (fuzz_support) for the tests in every sub-folder
    sys.path.insert(0, _TEST_DIR)


def _load_rosenv():
    """fuzzy_irl_ros/rosenv.py loaded by path, without importing the package
    (whose __init__ may import rclpy or heavy modules before the env is set)."""
    import importlib.util

    path = os.path.join(_ROOT, "fuzzy_irl_ros", "rosenv.py")
    spec = importlib.util.spec_from_file_location("_fuzzy_irl_ros_test_rosenv", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


rosenv = _load_rosenv()

SESSION_DOMAIN_ID = rosenv.unique_domain_id()
os.environ.update(rosenv.loopback_env(SESSION_DOMAIN_ID))
# Nodes keep state (checkpoints, learner state) under $ROS_HOME: never the user's ~/.ros in a test.
import tempfile  # noqa: E402

os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="fuzzy_irl_ros_test_ros_home_")


def pytest_report_header(config):
    return (
        f"ROS: {rosenv.DISCOVERY_RANGE_VAR}={os.environ[rosenv.DISCOVERY_RANGE_VAR]} "
        f"{rosenv.DOMAIN_ID_VAR}={os.environ[rosenv.DOMAIN_ID_VAR]} prefix={sys.prefix}"
    )


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return SESSION_DOMAIN_ID


@pytest.fixture
def ros_env() -> dict:
    """Environment for subprocesses: loopback discovery, the session's domain."""
    return rosenv.loopback_env(SESSION_DOMAIN_ID)


@pytest.fixture
def fresh_ros_env(tmp_path):
    """Environment for subprocesses with a domain id and a ROS_HOME (state files) of its own."""
    domain = rosenv.unique_domain_id()
    try:
        yield {**rosenv.loopback_env(domain), "ROS_HOME": str(tmp_path / "ros_home")}
    finally:
        rosenv.release_domain_id(domain)


@pytest.fixture(scope="session")
def rclpy_session():
    """rclpy's default context, initialised once for the session."""
    import rclpy

    owned = False
    if not rclpy.ok():
        rclpy.init()
        owned = True
    try:
        yield rclpy
    finally:
        if owned and rclpy.ok():
            rclpy.shutdown()


@pytest.fixture
def rclpy_context():
    """A fresh initialised rclpy Context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
