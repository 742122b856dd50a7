"""Raw terminal input for the terminal driver, restored on every way out.

:class:`RawTerminal` puts a terminal into raw input mode: no echo, no line buffering (each key arrives at
once), no flow control or CR/LF translation on input, 8-bit bytes, one byte minimum per read. Two things
stay as they were: output processing (``\\n`` still starts a new line) and signal keys (Ctrl-C still raises
SIGINT, so the node's usual SIGINT/SIGTERM shutdown runs and the terminal is restored in its ``close``).
The saved attributes are restored by :meth:`RawTerminal.restore` (idempotent), by leaving the ``with``
block, and at interpreter exit (``atexit``), whichever comes first.

:class:`KeyReader` is a thread that waits on the terminal with ``select`` (so it notices :meth:`stop`
within ``poll_s``), feeds what it reads to a :class:`~.keys.KeyDecoder` and hands the key names to a
callback. A lone ESC with nothing after it for ``escape_s`` is the Escape key. End of input (the terminal
closed) is reported once through ``on_eof``.
"""

from __future__ import annotations

import atexit
import os
import select
import termios
import threading
from collections.abc import Callable

from .keys import KeyDecoder

__all__ = ["RawTerminal", "KeyReader", "raw_attributes"]

# termios attribute list indices
_IFLAG, _OFLAG, _CFLAG, _LFLAG, _CC = 0, 1, 2, 3, 6


def raw_attributes(attrs: list) -> list:
    """A copy of termios ``attrs`` in raw input mode, output processing and signal keys kept (see module)."""
    new = [list(a) if isinstance(a, list) else a for a in attrs]
    new[_IFLAG] &= ~(termios.BRKINT | termios.ICRNL | termios.INPCK | termios.ISTRIP | termios.IXON | termios.INLCR
                     | termios.IGNCR)
    new[_CFLAG] = (new[_CFLAG] & ~(termios.CSIZE | termios.PARENB)) | termios.CS8
    new[_LFLAG] &= ~(termios.ECHO | termios.ICANON | termios.IEXTEN)
    new[_LFLAG] |= termios.ISIG
    new[_CC][termios.VMIN] = 1
    new[_CC][termios.VTIME] = 0
    return new


class RawTerminal:
    """``with RawTerminal(fd): ...``: raw input mode inside, the previous mode restored after."""

    def __init__(self, fd: int):
        if not os.isatty(fd):
            raise OSError(f"file descriptor {fd} is not a terminal")
        self.fd = fd
        self._saved = termios.tcgetattr(fd)
        self._active = False

    def enter(self) -> None:
        termios.tcsetattr(self.fd, termios.TCSANOW, raw_attributes(self._saved))
        self._active = True
        atexit.register(self.restore)

    def restore(self) -> None:
        if not self._active:
            return
        self._active = False
        try:
            termios.tcsetattr(self.fd, termios.TCSANOW, self._saved)
        except (termios.error, OSError):
            pass  # the terminal is gone: nothing left to restore
        atexit.unregister(self.restore)

    def __enter__(self) -> RawTerminal:
        self.enter()
        return self

    def __exit__(self, *exc) -> None:
        self.restore()


class KeyReader(threading.Thread):
    """Reads keys from ``fd`` until :meth:`stop`; ``on_keys(names)`` is called on this thread."""

    def __init__(self, fd: int, on_keys: Callable[[list], None], on_eof: Callable[[], None] | None = None,
                 poll_s: float = 0.1, escape_s: float = 0.05, read_size: int = 4096):
        super().__init__(name="teleop_keys", daemon=True)
        self.fd, self.on_keys, self.on_eof = fd, on_keys, on_eof
        self.poll_s, self.escape_s, self.read_size = poll_s, escape_s, read_size
        self.decoder = KeyDecoder()
        self._stopping = threading.Event()

    def stop(self) -> None:
        self._stopping.set()

    def run(self) -> None:
        while not self._stopping.is_set():
            wait = self.escape_s if self.decoder.pending else self.poll_s
            try:
                ready, _, _ = select.select([self.fd], [], [], wait)
            except (OSError, ValueError):
                break  # the descriptor was closed
            if not ready:
                if self.decoder.pending:
                    keys = self.decoder.flush()
                    if keys:
                        self.on_keys(keys)
                continue
            try:
                data = os.read(self.fd, self.read_size)
            except OSError:
                data = b""
            if not data:
                if self.on_eof is not None:
                    self.on_eof()
                break
            keys = self.decoder.feed(data)
            if keys:
                self.on_keys(keys)
