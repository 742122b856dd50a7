"""colcon builds both packages in a workspace, and an installed node starts from install/ and stops on SIGINT.

The README says the package builds in a colcon workspace (``ros2 run fuzzy_irl_ros simulator``). Here, with
colcon from PyPI (colcon-core, colcon-ros, colcon-cmake, colcon-python-setup-py, colcon-library-path; pinned
in requirements.txt) on top of the venv as the underlay:

* workspace ``<tmp>/ws/src/`` holds two symlinks, ``fuzzy_irl_ros_msgs -> msg_defs/`` and
  ``fuzzy_irl_ros -> <repository root>``; ``colcon build --base-paths src/fuzzy_irl_ros_msgs
  src/fuzzy_irl_ros`` (the repository root is identified as a package, so colcon never crawls into its
  ``.venv/``, ``build/`` or ``msg_defs/``) with ``AMENT_PREFIX_PATH`` and ``CMAKE_PREFIX_PATH`` = the venv,
  the venv's ``bin/`` first on ``PATH`` and ``-DPython3_EXECUTABLE=<venv python> -DBUILD_TESTING=OFF``;
  build, install and log folders in the workspace. It must succeed with exactly these 2 packages, install
  the ament_python layout (``lib/fuzzy_irl_ros/<exe>`` via setup.cfg, the ament index marker, package.xml,
  config/ and bags/ under share/) and the message package's libraries and Python module, and write nothing
  into the repository.
* ``install/fuzzy_irl_ros/lib/fuzzy_irl_ros/simulator`` is started the way a user would after
  ``. install/setup.sh`` (colcon's generated script: prepends ``install/fuzzy_irl_ros_msgs/lib`` to
  ``LD_LIBRARY_PATH``, both ``install/*/lib/python3.X/site-packages`` to ``PYTHONPATH``, both install
  prefixes to ``AMENT_PREFIX_PATH`` in front of the venv), with default parameters, on loopback with its own
  domain: its startup line must appear, it must import ``fuzzy_irl_ros`` (and ``fuzzy_irl_ros_msgs``) from the
  install tree -- not from the source checkout that the venv's editable install also puts on ``sys.path`` --
  and it must exit 0 on SIGINT. Where the modules came from is read from ``PYTHONVERBOSE=1``'s import log;
  which shared libraries of the messages it mapped, from ``/proc/<pid>/maps``.

Each failure names its step and shows the tail of the output that explains it (colcon's, or the node's).
About 35-45 s here (the message package's cmake build is most of it).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fuzzy_irl_ros.executables import NODE_EXECUTABLES

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
PY_DIR = f"python{sys.version_info.major}.{sys.version_info.minor}"
COLCON = VENV / "bin" / "colcon"
PKG, MSGS = "fuzzy_irl_ros", "fuzzy_irl_ros_msgs"
EXECUTABLES = tuple(NODE_EXECUTABLES)
BUILD_TIMEOUT_S = 240.0
READY_TIMEOUT_S = 30.0
READY = re.compile(r"\[simulator\]: mode=\w+ control period")  # the simulator's startup line
TAIL = 3000

pytestmark = [
    pytest.mark.ros,
    pytest.mark.slow,
    pytest.mark.skipif(not COLCON.exists(), reason=f"{COLCON} missing: pip install -r requirements.txt"),
]


def _tail(text: str, n: int = TAIL) -> str:
    return text[-n:]


def _build_env() -> dict:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("COLCON_", "AMENT_", "CMAKE_PREFIX_PATH", "PYTHONPATH"))}
    env.update(AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=os.pathsep.join([str(VENV / "bin"), env.get("PATH", "")]))
    return env


def _repo_entries() -> set[str]:
    return set(os.listdir(ROOT)) | {f"msg_defs/{n}" for n in os.listdir(ROOT / "msg_defs")}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """(workspace path, colcon's exit code, its output, seconds, repository entries it added)."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    (ws / "src").mkdir()
    (ws / "src" / MSGS).symlink_to(ROOT / "msg_defs", target_is_directory=True)
    (ws / "src" / PKG).symlink_to(ROOT, target_is_directory=True)
    before = _repo_entries()
    cmd = [str(COLCON), "--log-base", str(ws / "log"), "build",
           "--base-paths", f"src/{MSGS}", f"src/{PKG}",
           "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
           "--event-handlers", "console_direct+", "console_start_end+",
           "--cmake-args", f"-DPython3_EXECUTABLE={VENV / 'bin' / 'python3'}", "-DBUILD_TESTING=OFF"]
    t0 = time.monotonic()
    try:
        p = subprocess.run(cmd, cwd=ws, env=_build_env(), stdin=subprocess.DEVNULL, capture_output=True, text=True,
                           timeout=BUILD_TIMEOUT_S)
        code, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired as e:
        code = None
        partial = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
        out = f"{partial}\n(colcon build still running after {BUILD_TIMEOUT_S:.0f} s: killed)"
    elapsed = time.monotonic() - t0
    added = sorted(_repo_entries() - before)
    print(f"colcon build: exit {code} after {elapsed:.1f} s in {ws}")
    yield ws, code, out, elapsed, added
    # the workspace is pytest's tmp folder; symlinks only point into the repository
    shutil.rmtree(ws / "build", ignore_errors=True)


def _require_build(workspace):
    ws, code, out, elapsed, _ = workspace
    if code != 0:
        pkg_logs = ""
        for log in sorted((ws / "log").glob("latest_build/*/stdout_stderr.log")):
            pkg_logs += f"\n---- {log.relative_to(ws)} (tail) ----\n{_tail(log.read_text(errors='replace'), 1500)}"
        pytest.fail(f"step `colcon build` failed (exit {code}, {elapsed:.0f} s); colcon's output tail:\n"
                    f"{_tail(out)}{pkg_logs}")
    return ws


def test_colcon_builds_both_packages(workspace):
    ws = _require_build(workspace)
    _, _, out, elapsed, added = workspace
    started = re.findall(r"^Starting >>> (\S+)", out, re.M)
    finished = re.findall(r"^Finished <<< (\S+)", out, re.M)
    assert sorted(started) == sorted(finished) == [PKG, MSGS], (
        f"step `colcon build`: built {started}, finished {finished}, expected exactly {[MSGS, PKG]}:\n{_tail(out)}")
    inst = ws / "install"
    missing = [str(p.relative_to(ws)) for p in [
        *(inst / PKG / "lib" / PKG / exe for exe in EXECUTABLES),
        inst / PKG / "share" / "ament_index" / "resource_index" / "packages" / PKG,
        inst / PKG / "share" / PKG / "package.xml",
        inst / PKG / "share" / PKG / "config" / "soccer.yaml",
        inst / PKG / "share" / PKG / "bags" / "soccer_expert_demo" / "metadata.yaml",
        inst / PKG / "lib" / PY_DIR / "site-packages" / PKG / "__init__.py",
        inst / PKG / "lib" / PY_DIR / "site-packages" / PKG / "nodes" / "simulator.py",
        inst / MSGS / "lib" / f"lib{MSGS}__rosidl_typesupport_c.so",
        inst / MSGS / "lib" / PY_DIR / "site-packages" / MSGS / "msg" / "__init__.py",
        inst / MSGS / "share" / "ament_index" / "resource_index" / "packages" / MSGS,
        inst / "setup.sh",
    ] if not p.exists()]
    assert not missing, f"step `install layout`: missing after the build: {missing}"
    assert not added, f"step `build out of the source tree`: colcon wrote into the repository: {added}"
    print(f"built in {elapsed:.1f} s")


def _mapped(pid: int, needle: str) -> list[str]:
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return []
    return sorted({line.split()[-1] for line in maps.splitlines() if needle in line and "/" in line})


_IMPORTED_FROM = re.compile(r"^# (?:code object from '?|\S+ matches )(\S+?)'?$", re.M)


def _module_origin(log: str, module: str) -> str | None:
    """The file a module's __init__ was loaded from, per PYTHONVERBOSE's import log (the first one wins)."""
    suffix = f"/{module}/__init__.py"
    for path in _IMPORTED_FROM.findall(log):
        if path.endswith(suffix):
            return path
    return None


def _ros_lines(text: str) -> str:
    """The node's own output: PYTHONVERBOSE's import log left out."""
    return "\n".join(ln for ln in text.splitlines() if not ln.startswith(("#", "import ", "Processing ", "Adding ")))


def test_installed_simulator_starts_and_stops(workspace, fresh_ros_env, tmp_path):
    ws = _require_build(workspace)
    inst = ws / "install"
    exe = inst / PKG / "lib" / PKG / "simulator"
    env = {k: v for k, v in fresh_ros_env.items()
           if k not in ("PYTHONPATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE") and not k.startswith("COLCON_")}
    env.update(AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV), PYTHONVERBOSE="1",
               PATH=os.pathsep.join([str(VENV / "bin"), env.get("PATH", "")]))
    log_path = tmp_path / "simulator.log"
    # what a user types: `. install/setup.sh`, then the executable (exec: the pid stays the node's)
    shell = f'. "{inst}/setup.sh" && exec "$0" "$@"'
    with open(log_path, "w") as log:
        proc = subprocess.Popen(["sh", "-c", shell, str(exe)], cwd=tmp_path, env=env, stdin=subprocess.DEVNULL,
                                stdout=log, stderr=subprocess.STDOUT)
    msgs_libs, msgs_ext, node_env, code = [], [], {}, None
    try:
        end = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < end and proc.poll() is None and not READY.search(log_path.read_text(errors="replace")):
            time.sleep(0.2)
        ready = bool(READY.search(log_path.read_text(errors="replace")))
        if ready:
            time.sleep(1.0)  # let it settle into spinning
            msgs_libs = _mapped(proc.pid, f"lib{MSGS}__")
            msgs_ext = _mapped(proc.pid, f"/{MSGS}/{MSGS}_s__")
            try:
                environ = Path(f"/proc/{proc.pid}/environ").read_bytes().split(b"\0")
                node_env = dict(e.decode(errors="replace").split("=", 1) for e in environ if b"=" in e)
            except OSError:
                pass
            proc.send_signal(signal.SIGINT)
            try:
                code = proc.wait(15)
            except subprocess.TimeoutExpired:
                code = None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    text = log_path.read_text(errors="replace")
    origin, msgs_origin = _module_origin(text, PKG), _module_origin(text, MSGS)
    print(f"fuzzy_irl_ros imported from {origin}\nfuzzy_irl_ros_msgs imported from {msgs_origin}\n"
          f"message libraries mapped: {msgs_libs}\nmessage extension modules mapped: {msgs_ext}\n"
          f"node environment: AMENT_PREFIX_PATH={node_env.get('AMENT_PREFIX_PATH')} "
          f"PYTHONPATH={node_env.get('PYTHONPATH')}")

    site = inst / PKG / "lib" / PY_DIR / "site-packages"
    assert origin is not None, "step `import origin`: no import of fuzzy_irl_ros in the PYTHONVERBOSE log:\n" \
        + _tail(_ros_lines(text))
    assert Path(origin).is_relative_to(site), (
        f"step `import origin`: the installed simulator imported fuzzy_irl_ros from {origin}, not from {site}")
    assert ready, (f"step `start {exe.relative_to(ws)}` (after `. install/setup.sh`, default parameters): no "
                   f"startup line within {READY_TIMEOUT_S:.0f} s, exit code {proc.returncode}; its output, tail:\n"
                   f"{_tail(_ros_lines(text))}")
    assert code == 0, (f"step `SIGINT`: exit code {code} (None = still running 15 s later), tail:\n"
                       f"{_tail(_ros_lines(text))}")
    msgs_site = inst / MSGS / "lib" / PY_DIR / "site-packages"
    assert msgs_origin and Path(msgs_origin).is_relative_to(msgs_site), (
        f"step `import origin`: fuzzy_irl_ros_msgs came from {msgs_origin}, not from {msgs_site}")
    assert msgs_ext and all(Path(p).is_relative_to(msgs_site) for p in msgs_ext), (
        f"step `message type support`: extension modules mapped {msgs_ext}, expected under {msgs_site}")
    ament = node_env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    assert str(inst / PKG) in ament and str(inst / MSGS) in ament, (
        f"step `. install/setup.sh`: the node's AMENT_PREFIX_PATH={ament}")
