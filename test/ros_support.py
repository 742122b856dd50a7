"""Node processes for the tests that start them: each node a ``fuzzy-irl <node>`` process of its own, logging to
a file in the test's folder, stopped with SIGINT (then SIGKILL) at the end."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

FUZZY_IRL = os.path.join(os.path.dirname(sys.executable), "fuzzy-irl")
ROOT = Path(__file__).resolve().parents[1]


class Procs:
    """The node processes of one test, by name (``start(name, *ros_args, node=…)``; the node defaults to the name)."""

    def __init__(self, env: dict, folder: Path):
        self.env, self.folder = env, Path(folder)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, *ros_args: str, node: str | None = None) -> subprocess.Popen:
        with open(self.folder / f"{name}.log", "w") as log:
            p = subprocess.Popen([FUZZY_IRL, node or name, "--ros-args", *ros_args], env=self.env, cwd=ROOT,
                                 stdout=log, stderr=subprocess.STDOUT)
        self.procs[name] = p
        return p

    def text(self, name: str) -> str:
        return (self.folder / f"{name}.log").read_text()

    def wait_log(self, name: str, needle: str, timeout: float = 30.0, count: int = 1) -> None:
        """Until ``needle`` appears ``count`` times in the node's log; fails naming it if the node exits first."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.text(name).count(needle) >= count:
                return
            assert self.procs[name].poll() is None, f"{name} exited: {self.text(name)[-2000:]}"
            time.sleep(0.1)
        raise AssertionError(f"{name}: no {needle!r} (x{count}) within {timeout} s: {self.text(name)[-2000:]}")

    def stop(self, name: str, timeout: float = 20.0) -> int:
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        return p.returncode

    def close(self) -> None:
        for name in list(self.procs):
            self.stop(name)


def interrupt(procs, timeout: float = 10.0) -> None:
    """SIGINT every process still running, then wait for each (SIGKILL after ``timeout``)."""
    procs = list(procs)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def spin_until(executor, seconds: float, until=None) -> bool:
    """Spin ``executor`` for up to ``seconds``, stopping early once ``until()`` holds; its last value (True
    without ``until``)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
        if until is not None and until():
            return True
    return until() if until is not None else True
