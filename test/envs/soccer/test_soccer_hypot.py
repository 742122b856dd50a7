"""envs.soccer.hypot: the compiled port of CPython's ``math.hypot`` gives the interpreter's bits."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from numba import njit

from fuzzy_irl_ros.envs.soccer.hypot import py_hypot, vector_norm2_fma


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@njit
def _py_hypot_many(x, y):
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = py_hypot(x[i], y[i])
    return out


def test_py_hypot_is_cpython_math_hypot():
    rng = np.random.default_rng(0)
    x = np.concatenate([
        rng.normal(size=20000) * 10.0 ** rng.integers(-12, 3, size=20000),
        [0.0, -0.0, 1.0, -3.0, 5e-324, -2e-310, 1e-200, 1e300, 3.0, math.inf, -math.inf, math.nan, 0.0],
    ])
    y = np.concatenate([
        rng.normal(size=20000) * 10.0 ** rng.integers(-12, 3, size=20000),
        [0.0, 0.0, -0.0, 4.0, 5e-324, 3e-310, 0.0, 1e300, math.nan, 1.0, math.nan, 1.0, 2e-320],
    ])
    got = _py_hypot_many(x, y)
    want = np.array([math.hypot(a, b) for a, b in zip(x, y)])
    same = (bits(got) == bits(want)) | (np.isnan(got) & np.isnan(want))
    assert same.all(), (x[~same][:5], y[~same][:5])


def _other_cpython_3_12_plus() -> list:
    """Interpreters of CPython >= 3.12 on this machine (pyenv installs included), for the 3.12+ hypot port."""
    import glob
    import shutil
    import subprocess

    cands = [shutil.which(f"python3.{m}") for m in range(12, 16)]
    cands += sorted(glob.glob(os.path.join(os.environ.get("PYENV_ROOT", os.path.expanduser("~/.pyenv")),
                                           "versions", "3.1[2-9]*", "bin", "python3")))
    found = {}
    for exe in filter(None, cands):
        try:
            r = subprocess.run([exe, "-c", "import sys; print(sys.version_info >= (3, 12), sys.version.split()[0])"],
                               capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if r.returncode == 0 and r.stdout.startswith("True"):
            found.setdefault(r.stdout.split()[1], exe)
    return sorted(found.values())


@njit
def _hypot_fma_many(x, y):
    out = np.empty_like(x)
    for i in range(x.size):
        ax, ay = abs(x[i]), abs(y[i])
        out[i] = vector_norm2_fma(ax, ay, max(ax, ay))
    return out


def test_py_hypot_fma_port_is_cpython_3_12_math_hypot(tmp_path):
    """The 3.12+ vector_norm port (not the one this interpreter uses if it is 3.11) against a real 3.12+."""
    import subprocess

    exes = _other_cpython_3_12_plus()
    if not exes:
        pytest.skip("no CPython >= 3.12 interpreter on this machine")
    rng = np.random.default_rng(2)
    n = 20000
    x = np.concatenate([rng.normal(size=n) * 10.0 ** rng.integers(-12, 3, size=n), [1.0, 3.0, 5e-324, 1e-310, 1e300]])
    y = np.concatenate([rng.normal(size=n) * 10.0 ** rng.integers(-12, 3, size=n), [0.0, 4.0, 5e-324, 3e-309, 1e300]])
    (tmp_path / "xy.bin").write_bytes(np.stack([x, y]).tobytes())
    got = _hypot_fma_many(x, y)
    code = ("import math, struct, sys; d = open(sys.argv[1], 'rb').read(); n = len(d) // 16; "
            "v = struct.unpack(f'{2 * n}d', d); "
            "sys.stdout.write(struct.pack(f'{n}d', *[math.hypot(v[i], v[n + i]) for i in range(n)]).hex())")
    for exe in exes:
        r = subprocess.run([exe, "-c", code, str(tmp_path / "xy.bin")], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        want = np.frombuffer(bytes.fromhex(r.stdout), dtype=np.float64)
        same = bits(got) == bits(want)
        assert same.all(), (exe, x[~same][:5], y[~same][:5])
