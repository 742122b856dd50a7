"""Calling a service so that a lost reply does not stall the caller.

``client.service_is_ready()`` says that this side has matched the server's request reader; the
server's reply writer may not have matched this client's reply reader yet (DDS discovery is not
symmetric), and DDS then drops the reply: the call waits for ever. Every service our tools call is
safe to repeat — ``set_parameters`` sets the same values again; ``/soccer/reset`` and
``/soccer/batch/configure`` take a ``request_id`` whose repeat gets the first answer again — so a
call without a reply is sent again every ``retry_s`` until a reply comes (the first one wins) or
``timeout_s`` passes.

* :class:`RetryingCall` for callers that must not block (a node's timer polls it);
* :func:`call_service` for a blocking call, from a thread other than the one spinning the client's
  node, or from that thread with ``spin`` given (e.g. ``lambda s: executor.spin_once(timeout_sec=s)``).
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable


def new_request_id() -> int:
    """A random nonzero 64-bit id for a request whose repeats must be answered as the first (``request_id``)."""
    return secrets.randbits(64) | 1


class RetryingCall:
    """One call of ``request`` on ``client``; :meth:`poll` sends it (when the service is ready), sends it again every
    ``retry_s`` while no reply came, and is True once it is over: :attr:`response` holds the reply, or
    :attr:`timed_out` is True ``timeout_s`` after the call was made."""

    def __init__(self, client, request, *, retry_s: float = 1.0, timeout_s: float = 10.0,
                 clock: Callable[[], float] = time.monotonic):
        self.client, self.request = client, request
        self.retry_s, self.timeout_s, self._clock = float(retry_s), float(timeout_s), clock
        self.started = clock()
        self.futures: list = []
        self.attempts = 0  # requests sent
        self._sent_at: float | None = None
        self.response = None
        self.timed_out = False

    @property
    def done(self) -> bool:
        return self.response is not None or self.timed_out

    def poll(self) -> bool:
        if self.done:
            return True
        for future in self.futures:
            if future.done() and future.result() is not None:
                self.response = future.result()
                self._forget()
                return True
        now = self._clock()
        if now - self.started >= self.timeout_s:
            self.timed_out = True
            self._forget()
            return True
        due = self._sent_at is None or now - self._sent_at >= self.retry_s
        if due and self.client.service_is_ready():
            self.futures.append(self.client.call_async(self.request))
            self.attempts += 1
            self._sent_at = now
        return False

    def cancel(self) -> None:
        self.timed_out = self.response is None
        self._forget()

    def _forget(self) -> None:
        for future in self.futures:
            self.client.remove_pending_request(future)
        self.futures = []


def call_service(client, request, *, timeout_s: float = 10.0, retry_s: float = 1.0,
                 spin: Callable[[float], None] | None = None):
    """The reply to ``request`` (sent again every ``retry_s`` without one); TimeoutError naming the service after
    ``timeout_s``. ``spin(seconds)`` runs the caller's executor meanwhile (None: another thread spins it)."""
    call = RetryingCall(client, request, retry_s=retry_s, timeout_s=timeout_s)
    wait = spin or time.sleep
    while not call.poll():
        wait(0.02)
    if call.timed_out:
        what = "not available" if call.attempts == 0 else f"no reply to {call.attempts} requests"
        raise TimeoutError(f"service {client.srv_name}: {what} within {timeout_s:g} s")
    return call.response
