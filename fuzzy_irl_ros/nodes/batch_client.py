"""Client side of the simulator's batched lockstep (``/soccer/batch/*``, protocol in nodes/simulator.py).

A plain helper, not a node: give it a node whose executor spins in another thread and call its
blocking methods (:meth:`~BatchClient.configure`, :meth:`~BatchClient.step`, :meth:`~BatchClient.hold`,
:meth:`~BatchClient.reset`) synchronously from a worker thread::

    client = BatchClient(node, worlds=8)
    client.wait_for_simulator(timeout=20.0)
    client.configure()                       # a new session of 8 worlds (each reset once from its RNG)
    rows = client.hold()                     # (8, len(BATCH_STATE_FIELDS)) current state
    rows = client.step([0] * 8)              # every world one control period forward
    rows = client.step(codes)                # codes[i] in 0..3, BATCH_HOLD or BATCH_RESET_CODE
    rows = client.reset({3: ((-0.5, 0.0, 0.0), (0.0, 0.0)), 5: 17})   # world 3 posed, world 5 seed 17

Threads: any thread may call the blocking methods except one the answer needs, i.e. not the
thread spinning the node's executor (with a SingleThreadedExecutor: not from any callback of
that node; with a MultiThreadedExecutor: not from a callback in the ``callback_group`` given
here, nor in a mutually exclusive group shared with it). Calls from several threads are
serialised (one request in flight).

Pairing: :meth:`configure` calls ``/soccer/batch/configure`` and takes the session it grants;
each request then carries that session and the next request number (1, 2, ... per session),
and the answer is the BatchState with that session and request number. Anything else on
``/soccer/batch/state`` is dropped (answers to other clients, to an older session, or the late
answer to a request that timed out), so after a :class:`BatchTimeout` the client stays usable:
the next request simply waits for its own number, and :meth:`configure` (e.g. after the
simulator restarted, when the old session is unknown to it) starts a new session. A configure
by another client ends this client's session: the simulator then rejects its requests
without an answer (they time out) until it configures again. Every request is validated here
before it is sent, so the simulator never ignores one of ours for being malformed.

Retries: an answer can be lost when a reply writer has not matched this client's reader yet (DDS
discovery is not symmetric: ``service_is_ready`` and a matched publisher say only that this side
sees the other). Both kinds of call are safe to repeat, and are repeated every ``resend_s`` until
an answer comes or the timeout passes: a configure carries a random ``request_id``, and the
simulator answers a repeat of the configure that made its current session with that session
(nothing re-created); a batch request is resent with its number, and the simulator answers a
repeat of the request it answered last again without stepping.
The returned rows are a fresh numpy array (N, K); columns ``interfaces.B_*``.
"""

from __future__ import annotations

import array
import math
import secrets
import threading
import time
from typing import Mapping, Sequence

import numpy as np

from . import interfaces as ifc

__all__ = ["BatchClient", "BatchTimeout", "BatchConfigureError", "BatchNotConfigured"]

_K = len(ifc.BATCH_STATE_FIELDS)
_VALID = frozenset((0, 1, 2, 3, ifc.BATCH_HOLD, ifc.BATCH_RESET_CODE))


class BatchTimeout(TimeoutError):
    """No answer from the simulator in time."""


class BatchConfigureError(RuntimeError):
    """The simulator refused the configure request (``success`` false); the message says why."""


class BatchNotConfigured(RuntimeError):
    """A request before :meth:`BatchClient.configure` succeeded (or after it failed)."""


class BatchClient:
    """``worlds``: the number of worlds :meth:`configure` asks for (unless told otherwise); ``n`` is the
    number granted (the simulator grants exactly what is asked, or refuses); ``session`` is None until
    configure succeeds."""

    def __init__(self, node, worlds: int, timeout: float = 10.0, callback_group=None, resend_s: float = 1.0):
        from fuzzy_irl_ros_msgs.msg import BatchAction, BatchReset, BatchState
        from fuzzy_irl_ros_msgs.srv import ConfigureBatch

        if isinstance(worlds, bool) or not 1 <= int(worlds) <= ifc.BATCH_MAX_WORLDS:
            raise ValueError(f"worlds must be in 1..{ifc.BATCH_MAX_WORLDS}, got {worlds!r}")
        self.node, self.n, self.timeout, self.resend_s = node, int(worlds), float(timeout), float(resend_s)
        self._worlds = int(worlds)  # asked for at the next configure
        self._BatchAction, self._BatchReset, self._ConfigureBatch = BatchAction, BatchReset, ConfigureBatch
        self.pub_action = node.create_publisher(BatchAction, ifc.BATCH_ACTION, ifc.RELIABLE_STREAM)
        self.pub_reset = node.create_publisher(BatchReset, ifc.BATCH_RESET, ifc.RELIABLE_STREAM)
        self.sub_state = node.create_subscription(BatchState, ifc.BATCH_STATE, self._on_state,
                                                  ifc.RELIABLE_STREAM, callback_group=callback_group)
        self.cli_configure = node.create_client(ConfigureBatch, ifc.BATCH_CONFIGURE, callback_group=callback_group)
        self._cond = threading.Condition()
        self._request_lock = threading.Lock()  # one request (or configure) in flight
        self._waiting = None  # (session, request) of the answer awaited
        self._answer = None  # its rows, set by _on_state
        self._bad_answer = None  # why an answer with our (session, request) was unusable
        self.session = None  # granted by configure
        self._request_no = 0  # last request number used in this session
        self.last_request = None  # request number of the last answer returned in this session
        self.last_seq = None  # its seq column

    # ------------------------------------------------------------ plumbing
    def _on_state(self, msg) -> None:
        with self._cond:
            if self._waiting is None or (msg.session, msg.request) != self._waiting:
                return  # not the answer we wait for: another client's, an older session's or a late one
            n = self.n
            if msg.worlds != n or len(msg.rows) != n * _K:
                self._bad_answer = (f"the answer has worlds={msg.worlds} and {len(msg.rows)} values, "
                                    f"expected {n} x {_K}")
                self._cond.notify_all()
                return
            data = msg.rows
            rows = np.frombuffer(data, dtype=np.float64) if isinstance(data, array.array) else np.asarray(data, float)
            if not np.isfinite(rows).all():
                self._bad_answer = f"the answer has {int((~np.isfinite(rows)).sum())} NaN/inf values"
            else:
                self._answer = rows.reshape(n, _K).copy()
            self._cond.notify_all()

    def wait_for_simulator(self, timeout: float = 20.0) -> None:
        """Until the simulator's configure service, batch subscriptions and state publisher are matched (needs a
        spinning executor only for the graph cache, which rclpy updates on its own). Does not configure."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (self.cli_configure.service_is_ready() and self.pub_action.get_subscription_count() > 0
                    and self.pub_reset.get_subscription_count() > 0
                    and self.node.count_publishers(ifc.BATCH_STATE) > 0):
                time.sleep(0.3)  # let both ends finish matching (reliable: the first message is not lost)
                return
            time.sleep(0.02)
        raise BatchTimeout(f"no simulator with batch topics and {ifc.BATCH_CONFIGURE} found within {timeout:.1f} s")

    def configure(self, timeout: float | None = None, worlds: int | None = None) -> int:
        """Ask the simulator for a new session of ``worlds`` worlds (default: the constructor's, or the last
        ``worlds`` given here) -- it re-creates them, each reset once from its RNG stream -- and return the
        number granted (also ``n``; ``session`` is set). Raises :class:`BatchTimeout` without an answer within
        ``timeout`` (default: the client's), and :class:`BatchConfigureError` if the simulator refuses. Until it
        succeeds, requests raise :class:`BatchNotConfigured`. A later configure ends the previous session."""
        timeout = self.timeout if timeout is None else float(timeout)
        if worlds is not None:
            if isinstance(worlds, bool) or not 1 <= int(worlds) <= ifc.BATCH_MAX_WORLDS:
                raise ValueError(f"worlds must be in 1..{ifc.BATCH_MAX_WORLDS}, got {worlds!r}")
        with self._request_lock:
            if worlds is not None:
                self._worlds = int(worlds)
            self.session = None
            deadline = time.monotonic() + timeout
            cli = self.cli_configure
            while not cli.service_is_ready():
                if time.monotonic() >= deadline:
                    raise BatchTimeout(f"{ifc.BATCH_CONFIGURE} not available within {timeout:.1f} s")
                time.sleep(0.02)
            request = self._ConfigureBatch.Request(worlds=self._worlds, request_id=secrets.randbits(64) | 1)
            done = threading.Event()
            futures, sent = [], -math.inf
            while not any(f.done() for f in futures):  # (polled too: a done-callback may run as an executor task)
                now = time.monotonic()
                if now >= deadline:
                    for f in futures:
                        cli.remove_pending_request(f)
                    raise BatchTimeout(f"no answer from {ifc.BATCH_CONFIGURE} within {timeout:.1f} s "
                                       f"({len(futures)} requests)")
                if now - sent >= self.resend_s:  # the same request again: the simulator answers it with one session
                    futures.append(cli.call_async(request))
                    futures[-1].add_done_callback(lambda _f: done.set())
                    sent = now
                done.wait(min(deadline - now, self.resend_s, 0.05))
            future = next(f for f in futures if f.done())
            for f in futures:
                if f is not future:
                    cli.remove_pending_request(f)
            res = future.result()
            if res is None:  # cancelled (e.g. the node is being destroyed)
                raise BatchTimeout(f"{ifc.BATCH_CONFIGURE} call cancelled")
            if not res.success:
                raise BatchConfigureError(f"the simulator refused {self._worlds} batch worlds: {res.message}")
            if res.worlds != self._worlds or res.session == 0:
                raise BatchConfigureError(f"the simulator granted worlds={res.worlds} session={res.session} "
                                          f"for {self._worlds} worlds")
            with self._cond:
                self.n, self.session, self._request_no = int(res.worlds), int(res.session), 0
                self.last_request = self.last_seq = None
            return self.n

    def _request(self, send) -> np.ndarray:
        """``send(session, request)`` publishes one request; wait for its answer."""
        with self._request_lock:
            session = self.session
            if session is None:
                raise BatchNotConfigured("batch client not configured: call configure() (after wait_for_simulator) "
                                         "first, and again after it failed")
            self._request_no += 1
            k = self._request_no
            with self._cond:
                self._waiting, self._answer, self._bad_answer = (session, k), None, None
            try:
                send(session, k)
                deadline = time.monotonic() + self.timeout
                resend_at = time.monotonic() + self.resend_s
                with self._cond:
                    while self._answer is None:
                        now = time.monotonic()
                        left = deadline - now
                        if now >= resend_at and left > 0:  # no answer yet: the same request again (answered once)
                            send(session, k)
                            resend_at = now + self.resend_s
                        if left <= 0:
                            why = f" ({self._bad_answer})" if self._bad_answer else (
                                " (a later configure, by another client or a restarted simulator, ends a session: "
                                "call configure() again)")
                            raise BatchTimeout(f"no batch state answering request {k} of session {session:#018x} "
                                               f"within {self.timeout:.1f} s{why}")
                        self._cond.wait(min(left, max(resend_at - now, 0.0)))
                    rows = self._answer
            finally:
                with self._cond:
                    self._waiting, self._answer = None, None
            self.last_request, self.last_seq = k, int(rows[0, ifc.B_SEQ])
            return rows

    # ------------------------------------------------------------ API
    def step(self, codes: Sequence[int]) -> np.ndarray:
        """Publish one batch of N codes and return the (N, K) state rows answering it."""
        if isinstance(codes, np.ndarray):
            codes = codes.astype(np.int64).tolist()
        codes = [int(c) for c in codes]
        if len(codes) != self.n:
            raise ValueError(f"{len(codes)} codes for {self.n} worlds")
        bad = set(codes) - _VALID
        if bad:
            raise ValueError(f"invalid batch code(s) {sorted(bad)}")
        data = bytes(codes)

        def send(session, request):
            self.pub_action.publish(self._BatchAction(session=session, request=request, codes=data))
        return self._request(send)

    def hold(self) -> np.ndarray:
        """The current state of all worlds (nothing stepped)."""
        return self.step([ifc.BATCH_HOLD] * self.n)

    def reset(self, starts: Mapping[int, object]) -> np.ndarray:
        """Reset some worlds: ``{world: seed}`` (int >= 0, seeded random start) or
        ``{world: ((robot_x, robot_y, robot_theta), (ball_x, ball_y))}``. Returns the rows answering it."""
        if not starts:
            raise ValueError("no worlds to reset")
        data = []
        for wi, start in starts.items():
            wi = int(wi)
            if not 0 <= wi < self.n:
                raise ValueError(f"world {wi} not in 0..{self.n - 1}")
            if isinstance(start, (int, np.integer)) and not isinstance(start, bool):
                if not 0 <= int(start) < 2 ** 53:  # exactly representable as float64
                    raise ValueError(f"seed {start!r} not in 0..2**53-1")
                data += [wi, math.nan, math.nan, math.nan, math.nan, math.nan, float(start)]
            else:
                (rx, ry, rth), (bx, by) = start
                vals = [float(v) for v in (rx, ry, rth, bx, by)]
                if not all(math.isfinite(v) for v in vals):
                    raise ValueError(f"world {wi}: non-finite pose")
                data += [wi, *vals, -1.0]
        rows = array.array("d", data)

        def send(session, request):
            self.pub_reset.publish(self._BatchReset(session=session, request=request, rows=rows))
        return self._request(send)
