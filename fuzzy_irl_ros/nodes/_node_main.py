"""Run one node: ``rclpy.init``, spin, clean shutdown, exit code.

    def main(args=None):
        return run_node(MyNode, args)

* The user's network settings are kept (``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``,
  ``ROS_DOMAIN_ID``) and logged in one info line at start-up
  (:func:`~fuzzy_irl_ros.rosenv.network_summary`); only ``AMENT_PREFIX_PATH`` gains the venv
  (:func:`~fuzzy_irl_ros.rosenv.prepare_node_env`). Whoever wants a private loopback graph sets it up
  before starting the node (the tests, ``fuzzy-irl demo``, the Makefile and scripts).
* SIGINT and SIGTERM: rclpy's own handlers (installed by ``rclpy.init``) shut the context
  down, ``spin`` raises ``ExternalShutdownException`` and the ``finally`` block runs, so
  ``node.close()`` (e.g. finishing a bag) happens on either signal. Exit code 0. The Python
  handlers they chain to do nothing, so no KeyboardInterrupt lands inside a callback.
* A node that is done (expert after its episodes, player after the bag) calls
  ``node.finish(code)``; spinning stops and ``code`` is the process exit code.
* Startup errors raised as :class:`NodeStartupError`, an invalid parameter value given with ``-p``
  or in a params file, a ``--params-file`` that cannot be read and ROS arguments rcl refuses are
  logged as ONE error line and give exit code 2 (1 for ``NodeStartupError(..., code=1)``), without a
  traceback.
* A parameter given at start-up that the node does not declare (a misspelled ``-p mehtod:=fuzzy``)
  is warned about in one line naming the closest declared name (:func:`~.params.warn_undeclared`);
  the node runs on.
* Python ``logging`` records of ``fuzzy_irl_ros.*`` (e.g. bagio recovery warnings) go to
  the node's ROS logger.
"""

from __future__ import annotations

import logging
import os
import re
import signal
import sys
import tempfile

from ..rosenv import network_summary, prepare_node_env

__all__ = ["NodeStartupError", "FinishMixin", "run_node", "wall_timer"]


def wall_timer(node, period_s: float, callback):
    """A timer on the steady (wall) clock, whatever ``use_sim_time`` says: the nodes' timers pace I/O
    (ticks, status, retries, discovery), and sim time stands still while no simulator steps, so a timer on
    it would never fire (the lockstep simulator publishes /clock only when it steps)."""
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


class NodeStartupError(Exception):
    """A node cannot start (bad bag, bad config). ``str()`` is one line."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(" ".join(str(message).split()))
        self.code = code


class _RosLogHandler(logging.Handler):
    def __init__(self, ros_logger):
        super().__init__(logging.INFO)
        self.ros_logger = ros_logger

    def emit(self, record):  # pragma: no cover - trivial
        try:
            text = " ".join(record.getMessage().split())
            if record.levelno >= logging.ERROR:
                self.ros_logger.error(text)
            elif record.levelno >= logging.WARNING:
                self.ros_logger.warning(text)
            else:
                self.ros_logger.info(text)
        except Exception:
            pass


class FinishMixin:
    """Mixin for rclpy Nodes: ``finish(code)`` ends spinning with that exit code;
    ``close()`` is called after spinning (override to release resources)."""

    exit_code = None
    _done_future = None

    def finish(self, code: int = 0) -> None:
        if self.exit_code is None:
            self.exit_code = int(code)
        if self._done_future is not None and not self._done_future.done():
            self._done_future.set_result(self.exit_code)

    def close(self) -> None:
        pass


#: The longest the executor waits before it looks at the context again. On SIGINT rclpy's signal handler thread
#: wakes the executor (its SIGINT guard condition) and shuts the context down: an executor that wakes before the
#: shutdown, still finds the context up and waits again with no timeout waited forever (seen: the realtime
#: simulator, about 1 SIGINT in 10, blocked in rcl_wait with the context down).
SHUTDOWN_CHECK_S = 0.25


def _ignore_signal(signum, frame) -> None:
    pass


def _one_line(text) -> str:
    return " ".join(str(text).split())


def rcl_error_text(exc) -> str:
    """An RCLError's message without rcl's source locations (", at /path/file.c:123") and init prefix."""
    text = re.sub(r",? at /\S+:\d+", "", _one_line(exc))
    return text.removeprefix("failed to initialize rcl: ")


def _init_holding_stderr(rclpy, argv) -> None:
    """``rclpy.init(args=argv)`` with what rcl writes to stderr meanwhile held back: replayed if init succeeds,
    dropped if it fails (rcl's "Failed to parse global arguments" says less than the RCLError, which is logged)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=argv)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        text = held.read()
    if text:
        os.write(2, text)


def run_node(node_factory, args=None) -> int:
    """Create the node with ``node_factory()`` after ``rclpy.init(args=args)``, spin it until
    shutdown or ``node.finish()``, and return the exit code (0 on SIGINT/SIGTERM)."""
    argv = list(sys.argv if args is None else args)
    user_args = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    name = getattr(node_factory, "NODE_NAME", "fuzzy_irl_ros")
    if "-h" in user_args or "--help" in user_args:
        doc = sys.modules[node_factory.__module__].__doc__ or ""
        print(f"usage: {argv[0] if argv else name} [--ros-args -p name:=value ... | --params-file FILE]\n")
        print(doc.strip())
        return 0
    prepare_node_env()
    import rclpy
    import rclpy.logging
    from rclpy.exceptions import InvalidParameterValueException, ParameterException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.task import Future

    from .params import params_file_problem, params_files, warn_undeclared

    log = rclpy.logging.get_logger(name)
    for path in params_files(argv):
        problem = params_file_problem(path)
        if problem is not None:
            log.error(problem)
            return 2
    # Python-level handlers that do nothing, installed before rclpy.init: rclpy's own handlers
    # (which shut the context down, so spin raises ExternalShutdownException) chain to these,
    # so a signal never raises KeyboardInterrupt in the middle of a callback (e.g. half-way
    # through writing a bag chunk).
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _ignore_signal)
    try:
        _init_holding_stderr(rclpy, argv)
    except Exception as exc:  # RCLError: ROS arguments rcl refuses (a params file it cannot parse, a bad -p)
        log.error(f"invalid ROS arguments: {rcl_error_text(exc)}")
        return 2
    log.info(network_summary(rclpy.get_default_context().get_domain_id()))
    node = None
    pkg_log = logging.getLogger("fuzzy_irl_ros")
    code = 0
    handler = _RosLogHandler(log)
    pkg_log.addHandler(handler)
    pkg_log.propagate = False
    try:
        try:
            node = node_factory()
        except NodeStartupError as exc:
            log.error(str(exc))
            return exc.code
        except (InvalidParameterValueException, ParameterException) as exc:
            log.error(f"invalid parameter: {_one_line(exc)}")
            return 2
        except Exception:
            if not rclpy.ok():  # SIGINT/SIGTERM while the node was being built: a shutdown, not a failure
                return 0
            raise
        warn_undeclared(node)
        if node.exit_code is not None:  # finished during construction
            return node.exit_code
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        done = Future()
        node._done_future = done
        if node.exit_code is not None:
            done.set_result(node.exit_code)
        done.add_done_callback(lambda _: ex.wake())
        try:
            while node.context.ok() and not done.done():
                ex.spin_once(timeout_sec=SHUTDOWN_CHECK_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # a signal's shutdown racing the executor's wait-set creation raises RCLError
            # ("context is not valid"): that is a shutdown too
            if node.context.ok():
                raise
        finally:
            try:
                ex.shutdown(timeout_sec=1.0)
            except Exception:
                pass
        code = node.exit_code or 0
    except (KeyboardInterrupt, ExternalShutdownException):
        code = (node.exit_code or 0) if node is not None else 0
    finally:
        if node is not None:
            try:
                node.close()
            except Exception as exc:  # one line, no traceback
                node.get_logger().error(f"error while closing: {_one_line(exc)}")
                code = code or 1
            try:
                node.destroy_node()
            except Exception:
                pass
        pkg_log.removeHandler(handler)
        rclpy.try_shutdown()
    return code
