"""Terminal bytes → key names → actions."""

from __future__ import annotations

from fuzzy_irl_ros.teleop.keys import KEYMAP, Action, KeyDecoder, action_of, help_text


def test_printable_keys_and_arrows():
    d = KeyDecoder()
    assert d.feed(b"wasd W \x1b[A\x1b[B\x1b[C\x1b[D\x1bOA") == [
        "w", "a", "s", "d", " ", "w", " ", "up", "down", "right", "left", "up"]
    assert not d.pending


def test_an_escape_sequence_split_over_reads_is_completed_by_the_next():
    d = KeyDecoder()
    assert d.feed(b"w\x1b") == ["w"] and d.pending
    assert d.feed(b"[") == [] and d.pending
    assert d.feed(b"Cq") == ["right", "q"] and not d.pending


def test_lone_escape_unknown_sequences_and_control_bytes():
    d = KeyDecoder()
    assert d.feed(b"\x1b") == [] and d.flush() == ["esc"]
    assert d.feed(b"\x1b[1;5A") == ["unknown"]  # ctrl+up: not one of ours
    assert d.feed(b"\x1b[15~") == ["unknown"]  # F5
    assert d.feed(b"\x1bx") == ["esc", "x"]  # alt+x
    assert d.feed(b"\x03\r\x00\xff") == ["ctrl-c", "enter", "unknown", "unknown"]
    assert d.feed(b"\x1b[" + b"1" * 20) == ["unknown"]  # never a key: not kept pending forever


def test_every_action_has_a_key_and_a_help_line():
    assert set(KEYMAP.values()) == set(Action)
    text = help_text()
    assert len(text.splitlines()) == len(Action)
    assert "space" in text and "↑" in text
    assert action_of("up") is Action.FASTER and action_of("z") is None
