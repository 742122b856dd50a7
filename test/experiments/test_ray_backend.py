"""Sweeps on Ray (experiments.ray_backend): same results as the local pool, retries, clear errors, lazy import.

The Ray here is a one-node Ray started by the backend on loopback (module fixture, shut down at the end).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fuzzy_irl_ros import cli
from fuzzy_irl_ros.engine.qlearning import QLearningConfig
from fuzzy_irl_ros.engine.readings import get_reading
from fuzzy_irl_ros.experiments import ray_backend
from fuzzy_irl_ros.experiments.maze_cli import _maze_job
from fuzzy_irl_ros.experiments.runner import run_many

ROOT = Path(__file__).resolve().parents[2]
SMALL_MAP = "S...#.\n.##.#.\n.#....\n.#.##.\n...#..\n##...G\n"  # 6×6, expert path 10 moves
HAVE_RAY = __import__("importlib.util").util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(not HAVE_RAY, reason="ray is not installed (pip install -r requirements.txt)")


@pytest.fixture
def small_map(tmp_path):
    path = tmp_path / "small.txt"
    path.write_text(SMALL_MAP)
    return path


@pytest.fixture(scope="module")
def local_ray():
    """A one-node Ray for this module; every process it started must be gone after the backend's shutdown."""
    ray = ray_backend.connect(None)
    assert ray_backend.started_here()
    # Jobs defined in this module: the workers cannot import it (test/ is not on their path), so ship them.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield ray
    started = _descendants(os.getpid())
    assert started, "no Ray processes found under this process"
    ray_backend.shutdown()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(pid) for pid in started):
        time.sleep(0.2)
    assert not [pid for pid in started if _alive(pid)], "Ray processes outlived the shutdown"


def _children() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                ppid = int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(entry))
    return kids


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (the GCS and raylet the driver started, the raylet's workers)."""
    kids, found, todo = _children(), set(), [pid]
    while todo:
        for child in kids.get(todo.pop(), []):
            if child not in found and _alive(child):
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _listening_addresses(pids: set[int]) -> set[str]:
    """Local addresses of the TCP sockets in LISTEN state held by ``pids`` (from /proc, no extra tools)."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A = LISTEN
                found.add(fields[1].split(":")[0])
    return found


# ------------------------------------------------------------------ flags
def _parse(*argv):
    return cli.build_parser().parse_args(["experiment", "maze", *argv])


@pytest.mark.parametrize("argv", [("--backend", "local", "--address", "auto"),
                                  ("--address", "auto", "--backend", "local")])
def test_address_with_local_backend_is_an_argparse_error(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        _parse(*argv)
    assert exc.value.code == 2
    assert "argument --address" in capsys.readouterr().err


def test_backend_flags_defaults_and_address_implies_ray():
    a = _parse()
    assert (a.backend, a.address, a.jobs) == (None, None, None)  # run_many: local, 2 workers
    assert _parse("--address", "auto").backend == "ray"
    assert (_parse("--address", "h:6379", "--backend", "ray").address, _parse("--jobs", "3").jobs) == ("h:6379", 3)
    for flags in (("mountain-car", "--backend", "ray"), ("soccer", "--backend", "ray", "--jobs", "4")):
        args = cli.build_parser().parse_args(["experiment", *flags])
        assert args.backend == "ray"


def test_unknown_backend_in_run_many_is_refused():
    with pytest.raises(ValueError, match="unknown backend"):
        run_many(_echo, ["a"], [0], backend="dask", progress=False)


def _echo(method, seed):
    return _Result(method, seed, os.getpid())


@dataclasses.dataclass
class _Result:
    method: str
    seed: int
    pid: int


# ------------------------------------------------------------------ Ray's public API only
def test_the_backend_uses_only_rays_public_api():
    import ast

    tree = ast.parse(Path(ray_backend.__file__).read_text())
    names = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert not {n for n in names if "_private" in n or n.startswith("ray._")}, names


@pytest.mark.parametrize("address, target", [
    ("127.0.0.1:6379", ("127.0.0.1", 6379)), ("ray://head.lan:10001", ("head.lan", 10001)),
    ("[::1]:6379", ("::1", 6379)), ("auto", None),
])
def test_cluster_addresses_are_read_without_ray(address, target, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    assert ray_backend._host_port(address) == target


def test_auto_takes_ray_address_from_the_environment(monkeypatch):
    monkeypatch.setenv("RAY_ADDRESS", "10.1.2.3:6380")
    assert ray_backend._host_port("auto") == ("10.1.2.3", 6380)


@pytest.mark.parametrize("address", ["nohost", "host:", "host:port", ":6379"])
def test_a_malformed_address_is_one_error_line(address):
    with pytest.raises(ray_backend.RayUnavailable) as exc:
        ray_backend._probe(address)
    assert exc.value.code.startswith(f"error: cannot connect to the Ray cluster at {address}: expected HOST:PORT")


@needs_ray
def test_ray_imported_before_the_backend_is_refused_rather_than_listening_outward():
    """Ray reads its loopback switch at import: imported before the backend set it, a local Ray would bind the
    machine's outward address, so the backend says so in one line instead of starting one."""
    code = ("import os; os.environ.pop('RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER', None); import ray; "
            "from fuzzy_irl_ros.experiments import ray_backend\n"
            "try:\n    ray_backend.connect(None)\nexcept ray_backend.RayUnavailable as exc:\n    print(exc.code)\n"
            "else:\n    raise SystemExit('connected')\n"
            "assert not ray.is_initialized()")
    env = {k: v for k, v in os.environ.items() if k != "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ("error: ray was imported before --backend ray could keep its local Ray on "
                                   "127.0.0.1; set RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 before importing ray, or join "
                                   "a cluster with --address")


# ------------------------------------------------------------------ errors without Ray / without a cluster
def test_ray_missing_is_one_error_line(monkeypatch, small_map):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(SystemExit) as exc:
        cli.main(["experiment", "maze", "--map", str(small_map), "--seeds", "1", "--methods", "projection",
                  "--readings", "ours", "--no-progress", "--backend", "ray"])
    assert isinstance(exc.value, ray_backend.RayUnavailable)
    message = exc.value.code
    assert isinstance(message, str) and "\n" not in message  # a str code: Python prints it, exit status 1
    assert message.startswith("error: --backend ray needs the 'ray' package") and "requirements.txt" in message


@pytest.mark.slow
@needs_ray
def test_unreachable_cluster_is_one_error_line_and_exit_1(small_map):
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzy_irl_ros.cli", "experiment", "maze", "--map", str(small_map), "--seeds", "1",
         "--methods", "projection", "--readings", "ours", "--no-progress", "--address", "127.0.0.1:1"],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(errors) == 1 and errors[0].startswith("error: cannot connect to the Ray cluster at 127.0.0.1:1"), \
        proc.stderr
    assert time.monotonic() - t0 < 90  # not Ray's own ~20 minutes of GCS retries


@pytest.mark.slow
def test_local_run_does_not_import_ray(small_map):
    code = ("import sys; from fuzzy_irl_ros import cli; "
            f"rc = cli.main(['experiment', 'maze', '--map', {str(small_map)!r}, '--seeds', '2', '--methods', "
            "'projection', '--readings', 'ours', '--jobs', '2', '--no-progress']); "
            "assert rc == 0, rc; assert 'ray' not in sys.modules, 'ray was imported by a local run'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr


# ------------------------------------------------------------------ on a local Ray
@pytest.mark.slow
@needs_ray
def test_local_ray_listens_on_loopback_only(local_ray):
    local_ray.get(local_ray.remote(_worker_pid).remote())  # a worker is up (and serving) before looking
    pids = _descendants(os.getpid()) | {os.getpid()}
    found = _listening_addresses(pids)
    assert found, "no listening sockets found"
    loopback = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}
    assert found <= loopback, f"Ray listens on non-loopback addresses (/proc/net hex): {found - loopback}"


def _worker_pid():
    return os.getpid()


@pytest.mark.slow
@needs_ray
def test_maze_json_is_the_same_on_both_backends(local_ray, small_map, tmp_path):
    common = ["experiment", "maze", "--map", str(small_map), "--seeds", "2", "--methods", "projection,fuzzy",
              "--readings", "ours", "--no-progress"]
    assert cli.main([*common, "--json", str(tmp_path / "local.json")]) == 0
    assert cli.main([*common, "--backend", "ray", "--json", str(tmp_path / "ray.json")]) == 0
    local, on_ray = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("local", "ray"))
    assert {k: v for k, v in local.items() if k != "runs"} == {k: v for k, v in on_ray.items() if k != "runs"}
    assert [(r["method"], r["seed"]) for r in on_ray["runs"]] == [
        ("projection", 0), ("projection", 1), ("fuzzy", 0), ("fuzzy", 1)]
    for a, b in zip(local["runs"], on_ray["runs"], strict=True):
        assert set(a) == set(b)
        for key in a:
            if key != "wall_s":
                assert a[key] == b[key], (a["method"], a["seed"], key)
        assert b["wall_s"] > 0


def _sleepy(method, seed, *, slow_seed, seconds):
    if seed == slow_seed:
        time.sleep(seconds)
    return _Result(method, seed, os.getpid())


@pytest.mark.slow
@needs_ray
def test_results_stream_back_as_they_finish(local_ray):
    pairs = [("a", 0), ("a", 1)]
    job = functools.partial(_sleepy, slow_seed=0, seconds=1.5)
    got = [(r.method, r.seed) for r in ray_backend.run_tasks(job, pairs, None)]
    assert got == [("a", 1), ("a", 0)]  # completion order, not submission order
    # one task in flight at a time: submission order again, and run_many still sorts by method then seed
    assert [(r.method, r.seed) for r in ray_backend.run_tasks(job, pairs, None, max_in_flight=1)] == pairs
    assert [(r.method, r.seed) for r in run_many(job, ["b", "a"], [1, 0], backend="ray", progress=False)] == [
        ("b", 0), ("b", 1), ("a", 0), ("a", 1)]


def _dies_once(method, seed, *, victim, marker_dir, inner):
    """``inner(method, seed)``; for ``victim``, on its first attempt, SIGKILL this worker after the work is done
    (the result never leaves the process). Every attempt leaves a file in ``marker_dir``."""
    marker_dir = Path(marker_dir)
    (marker_dir / f"attempt-{method}-{seed}-{os.getpid()}-{time.monotonic_ns()}").touch()
    result = inner(method, seed)
    first = marker_dir / "killed"
    if (method, seed) == victim and not first.exists():
        first.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return result


@pytest.mark.slow
@needs_ray
def test_a_worker_killed_mid_task_is_retried_and_counted_once(local_ray, small_map, tmp_path):
    inner = functools.partial(_maze_job, map_path=str(small_map), reading=get_reading("ours"),
                              q_config=QLearningConfig(), max_iterations=150, epsilon=1e-3)
    methods, seeds = ["projection", "ensemble"], [0, 1, 2]
    expected = run_many(inner, methods, seeds, jobs=1, progress=False)
    job = functools.partial(_dies_once, victim=("ensemble", 1), marker_dir=str(tmp_path), inner=inner)
    got = run_many(job, methods, seeds, backend="ray", progress=False)

    assert (tmp_path / "killed").exists(), "the victim's worker was never killed"
    attempts = {}
    for f in tmp_path.glob("attempt-*"):
        _, method, seed, _pid, _t = f.name.split("-")
        attempts[(method, int(seed))] = attempts.get((method, int(seed)), 0) + 1
    assert attempts.pop(("ensemble", 1)) == 2  # killed once, re-run once
    assert set(attempts.values()) == {1}
    assert [(r.method, r.seed) for r in got] == [(m, s) for m in methods for s in seeds]  # each exactly once
    for a, b in zip(expected, got, strict=True):
        assert dataclasses.replace(a, wall_s=0.0) == dataclasses.replace(b, wall_s=0.0), (a.method, a.seed)
