"""Raw terminal mode on a pseudo-terminal: set, restored, and keys read by the reader thread."""

from __future__ import annotations

import os
import pty
import termios
import threading

import pytest

from fuzzy_irl_ros.teleop.terminal import KeyReader, RawTerminal


@pytest.fixture
def pty_pair():
    master, slave = pty.openpty()
    try:
        yield master, slave
    finally:
        for fd in (master, slave):
            try:
                os.close(fd)
            except OSError:
                pass


def test_raw_mode_is_set_and_restored(pty_pair):
    _, slave = pty_pair
    before = termios.tcgetattr(slave)
    with RawTerminal(slave):
        raw = termios.tcgetattr(slave)
        lflag = raw[3]
        assert not lflag & termios.ECHO and not lflag & termios.ICANON
        assert lflag & termios.ISIG  # Ctrl-C still raises SIGINT (the node's shutdown restores the terminal)
        assert raw[1] & termios.OPOST  # "\n" still starts a line
        assert raw[6][termios.VMIN] == 1
    assert termios.tcgetattr(slave) == before


def test_restore_is_idempotent_and_survives_a_closed_terminal(pty_pair):
    master, slave = pty_pair
    t = RawTerminal(slave)
    t.enter()
    t.restore()
    t.restore()
    t.enter()
    os.close(slave)
    t.restore()  # the terminal is gone: no error


def test_not_a_terminal():
    r, w = os.pipe()
    try:
        with pytest.raises(OSError, match="not a terminal"):
            RawTerminal(r)
    finally:
        os.close(r)
        os.close(w)


def test_key_reader_reads_keys_and_reports_the_end_of_input(pty_pair):
    master, slave = pty_pair
    got, eof = [], threading.Event()
    with RawTerminal(slave):
        reader = KeyReader(slave, got.extend, on_eof=eof.set, poll_s=0.02)
        reader.start()
        os.write(master, b"wa\x1b[A \x1b")
        deadline = threading.Event()
        for _ in range(100):
            if len(got) >= 5:
                break
            deadline.wait(0.02)
        assert got == ["w", "a", "up", " ", "esc"]  # the lone ESC, after escape_s without a follow-up
        reader.stop()
        reader.join(2.0)
        assert not reader.is_alive()


def test_key_reader_eof_when_the_terminal_closes(pty_pair):
    master, slave = pty_pair
    eof = threading.Event()
    reader = KeyReader(slave, lambda keys: None, on_eof=eof.set, poll_s=0.02)
    reader.start()
    os.close(master)
    assert eof.wait(5.0)
    reader.join(2.0)
