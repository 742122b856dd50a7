"""Run one node: loopback env, ``rclpy.init``, spin, clean shutdown, exit code.

    def main(args=None):
        return run_node(MyNode, args)

* :func:`~fuzzy_irl_ros.rosenv.ensure_loopback` before ``rclpy.init`` (DDS discovery stays on
  the loopback interface).
* SIGINT and SIGTERM: rclpy's own handlers (installed by ``rclpy.init``) shut the context
  down, ``spin`` raises ``ExternalShutdownException`` and the ``finally`` block runs, so
  ``node.close()`` (e.g. finishing a bag) happens on either signal. Exit code 0. The Python
  handlers they chain to do nothing, so no KeyboardInterrupt lands inside a callback.
* A node that is done (expert after its episodes, player after the bag) calls
  ``node.finish(code)``; spinning stops and ``code`` is the process exit code.
* Startup errors raised as :class:`NodeStartupError` (or an invalid parameter value given
  with ``-p``) are logged as ONE error line and give exit code 2 (1 for
  ``NodeStartupError(..., code=1)``), without a traceback.
* Python ``logging`` records of ``fuzzy_irl_ros.*`` (e.g. bagio recovery warnings) go to
  the node's ROS logger.
"""

from __future__ import annotations

import logging
import signal
import sys

from ..rosenv import ensure_loopback

__all__ = ["NodeStartupError", "FinishMixin", "run_node", "make_executor", "wall_timer"]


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


def make_executor(kind: str = "single", context=None):
    """``single``: rclpy SingleThreadedExecutor (used by the nodes). ``events``: rclpy.experimental
    EventsExecutor -- tried for lockstep speed; a ping-pong node on it stopped answering here."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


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


def _param_error_text(exc) -> str:
    return " ".join(str(exc).split())


def run_node(node_factory, args=None, *, executor: str = "single") -> int:
    """Create the node with ``node_factory()`` after ``rclpy.init(args=args)``, spin it until
    shutdown or ``node.finish()``, and return the exit code (0 on SIGINT/SIGTERM)."""
    argv = list(sys.argv if args is None else args)
    user_args = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "-h" in user_args or "--help" in user_args:
        name = getattr(node_factory, "NODE_NAME", "node")
        doc = sys.modules[node_factory.__module__].__doc__ or ""
        print(f"usage: {argv[0] if argv else name} [--ros-args -p name:=value ... | --params-file FILE]\n")
        print(doc.strip())
        return 0
    ensure_loopback()
    import rclpy
    from rclpy.exceptions import InvalidParameterValueException, ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.task import Future

    # Python-level handlers that do nothing, installed before rclpy.init: rclpy's own handlers
    # (which shut the context down, so spin raises ExternalShutdownException) chain to these,
    # so a signal never raises KeyboardInterrupt in the middle of a callback (e.g. half-way
    # through writing a bag chunk).
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _ignore_signal)
    rclpy.init(args=argv)
    node = None
    pkg_log = logging.getLogger("fuzzy_irl_ros")
    code = 0
    handler = _RosLogHandler(rclpy.logging.get_logger(getattr(node_factory, "NODE_NAME", "fuzzy_irl_ros")))
    pkg_log.addHandler(handler)
    pkg_log.propagate = False
    try:
        try:
            node = node_factory()
        except NodeStartupError as exc:
            rclpy.logging.get_logger(getattr(node_factory, "NODE_NAME", "fuzzy_irl_ros")).error(str(exc))
            return exc.code
        except (InvalidParameterValueException, ParameterException) as exc:
            rclpy.logging.get_logger(getattr(node_factory, "NODE_NAME", "fuzzy_irl_ros")).error(
                f"invalid parameter: {_param_error_text(exc)}")
            return 2
        if node.exit_code is not None:  # finished during construction
            return node.exit_code
        ex = make_executor(executor)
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
                node.get_logger().error(f"error while closing: {' '.join(str(exc).split())}")
                code = code or 1
            try:
                node.destroy_node()
            except Exception:
                pass
        pkg_log.removeHandler(handler)
        rclpy.try_shutdown()
    return code
