"""Client side of the simulator's batched lockstep (``/soccer/batch/*``, see nodes/simulator.py).

A plain helper, not a node: give it a node whose executor spins in another thread and call
:meth:`BatchClient.step` / :meth:`BatchClient.reset` synchronously from a worker thread::

    client = BatchClient(node, worlds=8)
    client.wait_for_simulator(timeout=20.0)
    rows = client.hold()                     # (8, len(BATCH_STATE_FIELDS)) current state
    rows = client.step([0] * 8)              # every world one control period forward
    rows = client.step(codes)                # codes[i] in 0..3, BATCH_HOLD or BATCH_RESET_CODE
    rows = client.reset({3: ((-0.5, 0.0, 0.0), (0.0, 0.0)), 5: 17})   # world 3 posed, world 5 seed 17

Pairing: the simulator answers each accepted request with one state message whose ``seq``
column numbers the accepted requests 1, 2, ...; the client validates every request before
sending it (so the simulator never ignores one), learns the seq of the answer to its first
request and from then on waits for exactly ``first + k`` for its k-th request, dropping
anything older (e.g. the late answer of a request that timed out). One client per simulator.
The returned rows are a fresh numpy array (N, K); columns ``interfaces.B_*``.
"""

from __future__ import annotations

import array
import math
import threading
import time
from typing import Mapping, Sequence

import numpy as np

from . import interfaces as ifc

__all__ = ["BatchClient", "BatchTimeout"]

_K = len(ifc.BATCH_STATE_FIELDS)
_VALID = frozenset((0, 1, 2, 3, ifc.BATCH_HOLD, ifc.BATCH_RESET_CODE))


class BatchTimeout(TimeoutError):
    """No answer from the simulator in time."""


class BatchClient:
    def __init__(self, node, worlds: int, timeout: float = 10.0, callback_group=None):
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension, UInt8MultiArray

        if not 1 <= int(worlds) <= ifc.BATCH_MAX_WORLDS:
            raise ValueError(f"worlds must be in 1..{ifc.BATCH_MAX_WORLDS}, got {worlds!r}")
        self.node, self.n, self.timeout = node, int(worlds), float(timeout)
        self._Float64MultiArray, self._Dim = Float64MultiArray, MultiArrayDimension
        self.pub_action = node.create_publisher(UInt8MultiArray, ifc.BATCH_ACTION, ifc.RELIABLE_STREAM)
        self.pub_reset = node.create_publisher(Float64MultiArray, ifc.BATCH_RESET, ifc.RELIABLE_STREAM)
        self.sub_state = node.create_subscription(Float64MultiArray, ifc.BATCH_STATE, self._on_state,
                                                  ifc.RELIABLE_STREAM, callback_group=callback_group)
        self._cond = threading.Condition()
        self._latest = None  # (seq, rows) of the newest answer
        self._request_lock = threading.Lock()  # one request in flight
        self._first_seq = None  # seq of the answer to our first request
        self._sent = 0  # requests published
        self._action_msg = UInt8MultiArray()
        self._action_msg.layout.dim = [MultiArrayDimension(label="world", size=self.n, stride=self.n)]
        self.last_seq = None

    # ------------------------------------------------------------ plumbing
    def _on_state(self, msg) -> None:
        data = msg.data
        if len(data) != self.n * _K:
            self.node.get_logger().warning(
                f"batch state with {len(data)} values, expected {self.n}x{_K} (simulator worlds != {self.n}?)",
                throttle_duration_sec=5.0)
            return
        rows = np.frombuffer(data, dtype=np.float64) if isinstance(data, array.array) else np.asarray(data, float)
        rows = rows.reshape(self.n, _K).copy()
        with self._cond:
            self._latest = (int(rows[0, ifc.B_SEQ]), rows)
            self._cond.notify_all()

    def wait_for_simulator(self, timeout: float = 20.0) -> None:
        """Until the simulator's batch subscriptions and state publisher are matched (needs a spinning executor
        only for the graph cache, which rclpy updates on its own)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (self.pub_action.get_subscription_count() > 0 and self.pub_reset.get_subscription_count() > 0
                    and self.node.count_publishers(ifc.BATCH_STATE) > 0):
                time.sleep(0.3)  # let both ends finish matching (reliable: the first message is not lost)
                return
            time.sleep(0.02)
        raise BatchTimeout(f"no simulator with batch topics found within {timeout:.1f} s")

    def _request(self, publish) -> np.ndarray:
        with self._request_lock:
            with self._cond:
                seen = self._latest[0] if self._latest is not None else None
            k = self._sent
            publish()
            self._sent += 1
            deadline = time.monotonic() + self.timeout
            with self._cond:
                while True:
                    got = self._latest
                    if got is not None:
                        seq, rows = got
                        if self._first_seq is None:
                            if seen is None or seq != seen:  # the first answer after our first request
                                self._first_seq = seq - k
                        if self._first_seq is not None and seq == self._first_seq + k:
                            self.last_seq = seq
                            return rows
                    left = deadline - time.monotonic()
                    if left <= 0:
                        raise BatchTimeout(f"no batch state answering request {k + 1} within {self.timeout:.1f} s")
                    self._cond.wait(left)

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
        msg = self._action_msg
        msg.data = bytes(codes)
        return self._request(lambda: self.pub_action.publish(msg))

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
        msg = self._Float64MultiArray()
        m = len(starts)
        k = len(ifc.BATCH_RESET_FIELDS)
        msg.layout.dim = [self._Dim(label="world", size=m, stride=m * k), self._Dim(label="value", size=k, stride=k)]
        msg.data = array.array("d", data)
        return self._request(lambda: self.pub_reset.publish(msg))
