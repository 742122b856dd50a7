"""Terminal bytes → key names → driver actions.

:class:`KeyDecoder` turns the bytes a terminal in raw mode sends into key names: printable characters
as themselves (lower-cased), the arrow keys' escape sequences (``ESC [ A`` … and the application-mode
``ESC O A`` …) as ``up``/``down``/``right``/``left``, Ctrl-C as ``ctrl-c``, Enter as ``enter``. A
sequence split over two reads is completed by the next read; an unknown escape sequence becomes
``unknown``. :data:`KEYMAP` maps key names to :class:`Action`; :func:`help_text` is the key table
printed by the terminal driver, generated from the map so the two cannot disagree.
"""

from __future__ import annotations

import enum

__all__ = ["Action", "KeyDecoder", "KEYMAP", "help_text", "action_of"]


class Action(enum.Enum):
    FASTER = "faster"  # linear speed one step forward
    SLOWER = "slower"  # linear speed one step back (through 0 to reverse)
    LEFT = "left"  # angular speed one step anticlockwise
    RIGHT = "right"  # angular speed one step clockwise
    STOP = "stop"  # linear and angular speed 0
    NEW_RANDOM = "new_random"  # new episode from a fresh random start
    NEW_CHOSEN = "new_chosen"  # new episode from the next chosen start (parameter starts)
    END = "end"  # end the episode: stop, driving keys do nothing until a new episode
    HELP = "help"
    QUIT = "quit"


#: key name → action (several keys per action: WASD and the arrows)
KEYMAP = {
    "w": Action.FASTER, "up": Action.FASTER,
    "s": Action.SLOWER, "down": Action.SLOWER,
    "a": Action.LEFT, "left": Action.LEFT,
    "d": Action.RIGHT, "right": Action.RIGHT,
    " ": Action.STOP, "x": Action.STOP,
    "n": Action.NEW_RANDOM,
    "c": Action.NEW_CHOSEN,
    "e": Action.END,
    "h": Action.HELP, "?": Action.HELP,
    "q": Action.QUIT, "ctrl-c": Action.QUIT,
}

#: what each action does, for the help text
DESCRIPTIONS = {
    Action.FASTER: "faster forward (one linear step)",
    Action.SLOWER: "slower / backward (one linear step)",
    Action.LEFT: "turn left (one angular step)",
    Action.RIGHT: "turn right (one angular step)",
    Action.STOP: "stop",
    Action.NEW_RANDOM: "new episode from a fresh random start",
    Action.NEW_CHOSEN: "new episode from the next chosen start (parameter starts)",
    Action.END: "end the episode (the robot stops; the episode is kept)",
    Action.HELP: "this help",
    Action.QUIT: "quit (the robot stops)",
}

_ARROWS = {"A": "up", "B": "down", "C": "right", "D": "left"}
_NAMED = {b"\x03": "ctrl-c", b"\r": "enter", b"\n": "enter", b"\x7f": "backspace", b"\t": "tab"}


def action_of(key: str) -> Action | None:
    return KEYMAP.get(key)


def _display(key: str) -> str:
    return {" ": "space", "up": "↑", "down": "↓", "left": "←", "right": "→"}.get(key, key)


def help_text() -> str:
    """The key table, one line per action, from :data:`KEYMAP`."""
    lines = []
    for action in Action:
        keys = [_display(k) for k, a in KEYMAP.items() if a is action]
        lines.append(f"  {' / '.join(keys):<14} {DESCRIPTIONS[action]}")
    return "\n".join(lines)


class KeyDecoder:
    """Feed it the bytes read from the terminal; it returns the key names completed so far."""

    #: an escape sequence longer than this is not one we know: given up as ``unknown``
    MAX_SEQUENCE = 8

    def __init__(self):
        self._pending = b""

    @property
    def pending(self) -> bool:
        """An escape sequence is incomplete (a lone ESC so far, or ESC [ without its final byte)."""
        return bool(self._pending)

    def flush(self) -> list[str]:
        """Whatever is pending, as keys: a lone ESC is the Escape key (call when no byte followed for a while)."""
        out = ["esc"] if self._pending == b"\x1b" else (["unknown"] if self._pending else [])
        self._pending = b""
        return out

    def feed(self, data: bytes) -> list[str]:
        buf = self._pending + bytes(data)
        self._pending = b""
        keys: list[str] = []
        i, n = 0, len(buf)
        while i < n:
            b = buf[i:i + 1]
            if b == b"\x1b":
                if i + 1 >= n:
                    self._pending = buf[i:]
                    break
                intro = buf[i + 1:i + 2]
                if intro not in (b"[", b"O"):
                    keys.append("esc")  # ESC then a plain key (Alt+key): the Escape key, then that key
                    i += 1
                    continue
                # CSI / SS3: parameter bytes 0x30-0x3F, then one final byte 0x40-0x7E
                j = i + 2
                while j < n and 0x30 <= buf[j] <= 0x3F:
                    j += 1
                if j >= n:
                    if n - i > self.MAX_SEQUENCE:
                        keys.append("unknown")
                        i = n
                        break
                    self._pending = buf[i:]
                    break
                final = chr(buf[j])
                params = buf[i + 2:j]
                keys.append(_ARROWS.get(final, "unknown") if not params or params == b"1" else "unknown")
                i = j + 1
                continue
            if b in _NAMED:
                keys.append(_NAMED[b])
            elif 0x20 <= buf[i] < 0x7F:
                keys.append(b.decode("ascii").lower())
            else:
                keys.append("unknown")
            i += 1
        return keys
