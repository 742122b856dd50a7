#!/usr/bin/env bash
# Set up the project venv (.venv/ at the repo root) on a fresh machine.
#
#   1. create .venv with python3.11 (fallback python3.12)    [$PYTHON overrides]
#   2. pip install -r requirements.txt (all pins live there)
#   3. build msg_defs/ (ROS 2 interface package fuzzy_irl_ros_msgs) with cmake
#      and install it into the venv prefix
#   4. editable install of fuzzy_irl_ros (pip install -e, compat mode) and check
#      that the ament index marker and share/fuzzy_irl_ros/package.xml are there
#   5. link .venv/lib/fuzzy_irl_ros/<exe> -> ../../bin/<exe> (for `ros2 run`)
#
# Idempotent: each step keeps a stamp keyed on a hash of its inputs, so a
# re-run with nothing changed takes well under a second.  FORCE=1 redoes all.
# Logs of the heavy steps: build/setup_env/*.log
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
VPY="$VENV/bin/python"
LOGDIR="$ROOT/build/setup_env"
MSG_BUILD="$ROOT/build/fuzzy_irl_ros_msgs"
STAMPDIR="$VENV/.setup_stamps"
T0=$(date +%s)

say()  { printf '[setup_env] %s\n' "$*"; }
die()  { printf '[setup_env] ERROR: %s\n' "$*" >&2; exit 1; }
elapsed() { echo "$(( $(date +%s) - $1 ))s"; }
trap 'rc=$?; printf "[setup_env] ERROR: unexpected failure (exit %s) at line %s: %s\n" "$rc" "$LINENO" "$BASH_COMMAND" >&2' ERR

# run_logged NAME CMD... : run CMD with output to $LOGDIR/NAME.log; on failure
# show the log's tail and stop.
run_logged() {
  local name="$1"; shift
  mkdir -p "$LOGDIR"
  local log="$LOGDIR/$name.log"
  if ! "$@" >"$log" 2>&1; then
    printf '[setup_env] ERROR: step "%s" failed: %s\n' "$name" "$*" >&2
    printf '[setup_env] ---- last 40 lines of %s ----\n' "$log" >&2
    tail -n 40 "$log" >&2 || true
    exit 1
  fi
}

hash_files() {  # sha256 over the names and contents of the given files/dirs
  local f
  {
    for f in "$@"; do
      if [ -d "$f" ]; then
        find "$f" -type f ! -name '*.pyc' ! -path '*/__pycache__/*' | LC_ALL=C sort | while read -r g; do
          echo "== $g"; cat "$g"
        done
      elif [ -e "$f" ]; then
        echo "== $f"; cat "$f"
      else
        echo "== $f (missing)"
      fi
    done
  } | sha256sum | cut -c1-16
}

hash_names_sizes() {  # cheap key for possibly large data (bags/): names + sizes
  local d
  for d in "$@"; do
    if [ -d "$d" ]; then find "$d" -type f -printf '%p %s\n'; fi
  done | LC_ALL=C sort | sha256sum | cut -c1-16
}

stamp_ok() { [ -f "$STAMPDIR/$1" ] && [ "$(cat "$STAMPDIR/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPDIR"; echo "$2" >"$STAMPDIR/$1"; }

[ "${FORCE:-0}" = "1" ] && rm -rf "$STAMPDIR"

# ---------------------------------------------------------------- 1. venv ---
venv_ok() {
  [ -x "$VPY" ] && "$VPY" -c 'import sys; assert sys.version_info[:2] in ((3, 11), (3, 12))' >/dev/null 2>&1
}

pick_python() {
  local cand root=""
  if [ -n "${PYTHON:-}" ]; then echo "$PYTHON"; return 0; fi
  command -v pyenv >/dev/null 2>&1 && root="$(pyenv root 2>/dev/null || true)"
  [ -z "$root" ] && root="$HOME/.pyenv"
  for cand in python3.11 "$root"/versions/3.11*/bin/python3.11 /usr/bin/python3.11 \
              python3.12 "$root"/versions/3.12*/bin/python3.12 /usr/bin/python3.12; do
    if "$cand" -c 'import sys, venv, ensurepip; assert sys.version_info[:2] in ((3, 11), (3, 12))' >/dev/null 2>&1; then
      echo "$cand"; return 0
    fi
  done
  return 1
}

if ! venv_ok; then
  PY="$(pick_python)" || die "need python3.11 (or python3.12) with venv+ensurepip; none found (set PYTHON=/path/to/python3.11)"
  say "creating .venv with $PY ($("$PY" -c 'import sys; print(sys.version.split()[0])'))"
  rm -rf "$VENV"
  "$PY" -m venv "$VENV" || die "python -m venv failed"
  rm -rf "$MSG_BUILD"
fi
PYVER="$("$VPY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"

# ------------------------------------------------- 2. Python requirements ---
REQ_KEY="$(hash_files requirements.txt)-py$PYVER"
if ! stamp_ok requirements "$REQ_KEY"; then
  t=$(date +%s)
  say "installing requirements.txt into .venv (python $PYVER; first time takes a few minutes)"
  PIP_PIN="$(grep -E '^(pip|setuptools)==' requirements.txt | tr '\n' ' ')"
  # shellcheck disable=SC2086
  run_logged pip-bootstrap "$VPY" -m pip install --disable-pip-version-check $PIP_PIN
  run_logged pip-requirements "$VPY" -m pip install --disable-pip-version-check -r requirements.txt
  run_logged check-rclpy "$VPY" -c 'import rclpy, std_msgs.msg, geometry_msgs.msg, visualization_msgs.msg, rosgraph_msgs.msg, numpy, scipy, numba, pymunk, mcap, mcap_ros2, rosbags, gymnasium, matplotlib, yaml, tqdm, PIL, pytest'
  stamp_set requirements "$REQ_KEY"
  say "requirements installed ($(elapsed "$t"))"
fi

# ------------------------------------------- 3. interface package (msgs) ---
need_tool() { command -v "$1" >/dev/null 2>&1; }
ensure_build_tools() {
  if need_tool cmake && need_tool cc && need_tool c++ && need_tool make; then return 0; fi
  if [ "$(id -u)" = "0" ] && need_tool apt-get; then
    say "installing cmake / C and C++ compilers with apt-get"
    run_logged apt-update apt-get update
    run_logged apt-install env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends cmake make gcc g++
  fi
  need_tool cmake && need_tool cc && need_tool c++ && need_tool make \
    || die "cmake, make, cc and c++ are needed to build msg_defs/ (apt-get install cmake make gcc g++)"
}

MSG_KEY="$(hash_files msg_defs)-$REQ_KEY"
msgs_installed() {
  [ -f "$VENV/share/fuzzy_irl_ros_msgs/msg/RewardWeights.json" ] &&
  "$VPY" -c 'from fuzzy_irl_ros_msgs.msg import RewardWeights, IrlStatus, FeatureExpectation; from fuzzy_irl_ros_msgs.srv import ResetWorld' >/dev/null 2>&1
}
if ! stamp_ok msgs "$MSG_KEY" || [ ! -f "$VENV/share/fuzzy_irl_ros_msgs/package.xml" ]; then
  ensure_build_tools
  t=$(date +%s)
  say "building msg_defs/ (fuzzy_irl_ros_msgs) with cmake into the venv prefix"
  rm -rf "$MSG_BUILD"
  export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  run_logged msgs-configure cmake -S msg_defs -B "$MSG_BUILD" \
    -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$VPY" \
    -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release
  run_logged msgs-build cmake --build "$MSG_BUILD" -j "$(nproc 2>/dev/null || echo 2)"
  run_logged msgs-install cmake --install "$MSG_BUILD"
  msgs_installed || { "$VPY" -c 'from fuzzy_irl_ros_msgs.msg import RewardWeights' || true;
                      die "fuzzy_irl_ros_msgs built but does not import from .venv"; }
  stamp_set msgs "$MSG_KEY"
  say "fuzzy_irl_ros_msgs built and installed ($(elapsed "$t"))"
fi

# --------------------------------------------- 4. this package (editable) ---
PKG="fuzzy_irl_ros"
PKG_KEY="$(hash_files setup.py setup.cfg package.xml resource config)-$(hash_names_sizes bags)-$REQ_KEY"
layout_ok() {
  [ -f "$VENV/share/ament_index/resource_index/packages/$PKG" ] &&
  [ -f "$VENV/share/$PKG/package.xml" ]
}
if ! stamp_ok package "$PKG_KEY" || ! layout_ok; then
  t=$(date +%s)
  say "installing $PKG (editable) into .venv"
  # compat mode: the repo root goes on sys.path via a .pth, so modules and
  # sub-packages that other people add later import without a reinstall.
  run_logged pip-editable "$VPY" -m pip install --disable-pip-version-check \
    --no-deps --no-build-isolation --config-settings editable_mode=compat -e .
  # PEP 660 editable wheels leave setup.py's data_files out, so install them
  # here: each file as a symlink into the work tree (like colcon
  # --symlink-install), at the path a regular pip/colcon install would use.
  run_logged data-files "$VPY" - "$VENV" <<'PYEOF'
import os, runpy, shutil, sys
import setuptools
venv = sys.argv[1]
captured = {}
setuptools.setup = lambda **kw: captured.update(kw)
runpy.run_path("setup.py", run_name="__main__")
share_pkg = os.path.join(venv, "share", "fuzzy_irl_ros")
for sub in ("config", "bags"):  # drop links of files removed since last time
    shutil.rmtree(os.path.join(share_pkg, sub), ignore_errors=True)
for dest, files in captured["data_files"]:
    os.makedirs(os.path.join(venv, dest), exist_ok=True)
    for f in files:
        target = os.path.join(venv, dest, os.path.basename(f))
        if os.path.lexists(target):
            os.remove(target)
        os.symlink(os.path.abspath(f), target)
        print(target, "->", os.path.abspath(f))
PYEOF
  layout_ok || die "ament index marker or share/$PKG/package.xml missing under .venv"
  stamp_set package "$PKG_KEY"
  say "$PKG installed ($(elapsed "$t"))"
fi

# ------------------------------------------ 5. lib/<pkg>/<exe> for ros2 run ---
# Every console script of the distribution (as colcon would install them).
EXES="$("$VPY" - <<'EOF'
from importlib.metadata import distribution
eps = distribution("fuzzy_irl_ros").entry_points
print(" ".join(sorted(ep.name for ep in eps if ep.group == "console_scripts")))
EOF
)" || die "cannot read the console scripts of the installed fuzzy_irl_ros distribution"
mkdir -p "$VENV/lib/$PKG"
for exe in $EXES; do
  [ -x "$VENV/bin/$exe" ] || die "console script .venv/bin/$exe missing"
  link="$VENV/lib/$PKG/$exe"
  if [ "$(readlink "$link" 2>/dev/null || true)" != "../../bin/$exe" ]; then
    ln -sfn "../../bin/$exe" "$link"
  fi
done

# ------------------------------------------------ 6. numba's kernel cache ---
# Each compiled kernel is cached beside its source on first call; without a cache every process (the test
# suite's workers, started together) compiles the same kernels itself. One process fills the cache here.
# numba re-checks a cached function against its own file only: a kernel that inlines a function of another
# module keeps the callee's old code after that module changes (seen: a 10-value observation unpacked as 11).
# So whenever a module that uses numba changes, every cache file is dropped and the cache is filled anew
# (a few minutes of CPU; a few seconds when nothing changed). WARM_JIT=0 skips it.
JIT_KEY="$(hash_files $(grep -rl --include='*.py' numba fuzzy_irl_ros | LC_ALL=C sort))-$PKG_KEY"
if [ "${WARM_JIT:-1}" = "1" ] && ! stamp_ok jit "$JIT_KEY"; then
  t=$(date +%s)
  find fuzzy_irl_ros -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) -delete
  say "compiling the numba kernels into their cache (fuzzy_irl_ros.experiments.warm)"
  run_logged jit-warm "$VPY" -m fuzzy_irl_ros.experiments.warm
  stamp_set jit "$JIT_KEY"
  say "numba kernels cached ($(elapsed "$t"))"
fi

say "ready: .venv (python $PYVER), executables in .venv/lib/$PKG: $EXES ($(elapsed "$T0"))"
