#!/usr/bin/env bash
# Record an expert demonstration bag with our recorder (bags/README.md).
#
#   scripts/record_demo.sh [lockstep|realtime] OUTPUT_DIR [EPISODES]
#
# lockstep (the default): the discrete SoccerExpert, one /soccer/action per 0.1 s control period.
# realtime: the simulator steps on its ticker thread (rate_hz 50: a pose pair every 20 ms of sim time)
#           and the continuous SoccerVelocityExpert drives it through /cmd_vel.
# EPISODES (default 10): episode i starts from reset seed i (expert seed 0). Default physics.
#
# Starts simulator, recorder and expert in the ROS domain ROS_DOMAIN_ID if it is set; if not, on a
# fresh domain it draws (reserved for the script's lifetime with the same lock files as
# fuzzy_irl_ros.rosenv.unique_domain_id, and skipped if any UDP port of that domain is bound).
# Discovery: ROS_AUTOMATIC_DISCOVERY_RANGE as set, LOCALHOST if unset. Waits for the expert to exit,
# SIGINTs the recorder (the bag is closed: metadata.yaml) and the simulator, then opens the bag with
# fuzzy_irl_ros.bagio.BagReader and prints its topics and counts. Any failure: exit 1 with one
# "record_demo.sh: error: ..." line; the node logs are kept and named in it.
# Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, START_DELAY_S (expert's start delay,
# default 2.0), RECORD_TIMEOUT_S (expert wall time limit, default 60 + 60 per episode).
set -uo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
FI="$ROOT/.venv/bin/fuzzy-irl"
PY="$ROOT/.venv/bin/python"
ME=record_demo.sh
LOGDIR=""
SIM="" REC="" EXP=""

die() {
    local msg="$ME: error: $*"
    [ -n "$LOGDIR" ] && msg+=" (logs in $LOGDIR)"
    echo "$msg" >&2
    exit 1
}
usage() { echo "usage: $ME [lockstep|realtime] OUTPUT_DIR [EPISODES]" >&2; exit 2; }

# ------------------------------------------------------------------ arguments
MODE=lockstep
case "${1:-}" in
    lockstep|realtime) MODE=$1; shift ;;
    -h|--help) usage ;;
esac
[ $# -ge 1 ] && [ $# -le 2 ] || usage
OUT=$1
EPISODES=${2:-10}
[[ "$EPISODES" =~ ^[1-9][0-9]*$ ]] || die "EPISODES must be a positive integer, got '$EPISODES'"
[ -e "$OUT" ] && die "$OUT already exists (remove it or choose another OUTPUT_DIR)"
[ -x "$FI" ] && [ -x "$PY" ] || die "$FI not found (run 'make venv' first)"
START_DELAY_S=${START_DELAY_S:-2.0}
RECORD_TIMEOUT_S=${RECORD_TIMEOUT_S:-$((60 + 60 * EPISODES))}
if [ "$MODE" = lockstep ]; then CMD_TOPIC=/soccer/action; else CMD_TOPIC=/cmd_vel; fi
TOPICS=(/soccer/robot_pose /soccer/ball_pose /soccer/episode /soccer/episode_start /soccer/terminal
        /soccer/event "$CMD_TOPIC")
TOPIC_LIST=$(IFS=,; echo "${TOPICS[*]}")

# ------------------------------------------------------------------ cleanup
stop() {  # stop PID: SIGINT, then SIGKILL after 10 s
    local pid=$1 i
    [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null || return 0
    kill -INT "$pid" 2>/dev/null
    for ((i = 0; i < 100; i++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    return 0
}
cleanup() {
    local rc=$?
    trap - EXIT INT TERM
    stop "$EXP"; stop "$REC"; stop "$SIM"
    [ $rc -eq 0 ] && [ -n "$LOGDIR" ] && rm -rf "$LOGDIR"
    exit $rc
}
trap cleanup EXIT
trap 'die "interrupted"' INT TERM

# ------------------------------------------------------------------ the ROS domain: the user's, else one of our own
draw_domain() {  # sets DOMAIN to a free id, locked for the script's lifetime
    local lockdir dmin dmax span start k id
    read -r lockdir dmin dmax < <("$PY" -c '
import os, tempfile
from fuzzy_irl_ros.rosenv import DOMAIN_ID_MAX, DOMAIN_ID_MIN
print(os.path.join(tempfile.gettempdir(), "fuzzy_irl_ros_domain_locks"), DOMAIN_ID_MIN, DOMAIN_ID_MAX)') \
        || die "cannot import fuzzy_irl_ros.rosenv with $PY"
    mkdir -p "$lockdir" || die "cannot create $lockdir"
    span=$((dmax - dmin + 1))
    start=$(( (RANDOM * 32768 + RANDOM + $$) % span ))
    for ((k = 0; k < span; k++)); do
        id=$((dmin + (start + k) % span))
        exec {LOCKFD}>>"$lockdir/$id.lock" || continue
        if flock -n "$LOCKFD"; then
            if domain_ports_busy "$id"; then  # used by a process that took no lock
                flock -u "$LOCKFD"; exec {LOCKFD}>&-; continue
            fi
            echo $$ >"$lockdir/$id.lock"
            DOMAIN=$id
            return 0
        fi
        exec {LOCKFD}>&-
    done
    die "no free ROS domain id in $dmin..$dmax"
}
domain_ports_busy() {  # any UDP port of the domain's RTPS range (7400 + 250 * id .. +249) bound?
    local lo=$((7400 + 250 * $1)) hi=$((7400 + 250 * $1 + 249))
    command -v ss >/dev/null || return 1
    ss -Hulna 2>/dev/null | awk -v lo=$lo -v hi=$hi '{n = split($4, a, ":"); p = a[n] + 0;
        if (p >= lo && p <= hi) found = 1} END {exit !found}'
}
DOMAIN=""
if [ -n "${ROS_DOMAIN_ID:-}" ]; then
    [[ "$ROS_DOMAIN_ID" =~ ^[0-9]+$ ]] && [ "$ROS_DOMAIN_ID" -le 232 ] \
        || die "ROS_DOMAIN_ID must be an integer in 0..232, got '$ROS_DOMAIN_ID'"
    DOMAIN=$((10#$ROS_DOMAIN_ID)); HOW="from the environment"
else
    command -v flock >/dev/null || die "flock (util-linux) is needed to reserve a ROS domain id"
    draw_domain; HOW="drawn, reserved"
fi
export ROS_DOMAIN_ID=$DOMAIN ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
LOGDIR=$(mktemp -d "${TMPDIR:-/tmp}/record_demo.XXXXXX") || die "mktemp failed"
for log in simulator recorder expert; do : >"$LOGDIR/$log.log"; done  # polled before the nodes write to them
echo "$ME: $MODE, $EPISODES episodes -> $OUT (ROS_DOMAIN_ID=$DOMAIN $HOW, discovery $ROS_AUTOMATIC_DISCOVERY_RANGE)"

# ------------------------------------------------------------------ helpers
last_error() {  # last_error LOG: the node's last error line (message only), or its last line
    local line
    line=$(grep -E '\[(ERROR|FATAL)\]|Error|error' "$1" 2>/dev/null | tail -n 1)
    [ -n "$line" ] || line=$(tail -n 1 "$1" 2>/dev/null)
    echo "${line#*]: }"
}
exited() {  # exited NAME PID: die if PID is gone
    if ! kill -0 "$2" 2>/dev/null; then
        wait "$2"; local rc=$?
        die "$1 exited early with code $rc: $(last_error "$LOGDIR/$1.log")"
    fi
}
wait_exit() {  # wait_exit PID SECONDS: reaps PID into RC; returns 1 if still running after SECONDS
    local i
    for ((i = 0; i < $2 * 10; i++)); do
        if ! kill -0 "$1" 2>/dev/null; then wait "$1"; RC=$?; return 0; fi
        sleep 0.1
    done
    return 1
}

# ------------------------------------------------------------------ simulator, recorder, expert
"$FI" simulator --ros-args -p mode:=$MODE >"$LOGDIR/simulator.log" 2>&1 &
SIM=$!
for ((i = 0; i < 300; i++)); do
    grep -q 'control period' "$LOGDIR/simulator.log" && break
    exited simulator $SIM
    sleep 0.1
done
grep -q 'control period' "$LOGDIR/simulator.log" || die "simulator did not come up within 30 s"

"$FI" recorder --ros-args -p output:="$OUT" -p "topics:=[$TOPIC_LIST]" >"$LOGDIR/recorder.log" 2>&1 &
REC=$!
for ((i = 0; i < 300; i++)); do
    [ "$(grep -c 'subscribed /' "$LOGDIR/recorder.log")" -ge ${#TOPICS[@]} ] && break
    exited recorder $REC
    sleep 0.1
done
[ "$(grep -c 'subscribed /' "$LOGDIR/recorder.log")" -ge ${#TOPICS[@]} ] \
    || die "recorder did not subscribe to all of ${TOPICS[*]} within 30 s"

"$FI" expert --ros-args -p mode:=$MODE -p episodes:=$EPISODES -p seed:=0 -p start_delay_s:=$START_DELAY_S \
    >"$LOGDIR/expert.log" 2>&1 &
EXP=$!
shown=0
show_progress() {  # print the expert's new episode lines
    local lines
    lines=$(grep -E 'episode [0-9]+/|expert: ' "$LOGDIR/expert.log" | sed -e 's/^.*\]: //' | tail -n +$((shown + 1)))
    [ -n "$lines" ] && { echo "$lines" | sed -e 's/^/  /'; shown=$((shown + $(echo "$lines" | wc -l))); }
    return 0
}
t0=$SECONDS
while kill -0 $EXP 2>/dev/null; do
    show_progress
    kill -0 $SIM 2>/dev/null || { stop $EXP; EXP=""; exited simulator $SIM; }
    kill -0 $REC 2>/dev/null || { stop $EXP; EXP=""; exited recorder $REC; }
    [ $((SECONDS - t0)) -lt "$RECORD_TIMEOUT_S" ] || die "expert still running after $RECORD_TIMEOUT_S s"
    sleep 0.5
done
wait $EXP; RC=$?; EXP=""
show_progress
[ $RC -eq 0 ] || die "expert exited with code $RC: $(last_error "$LOGDIR/expert.log")"
SUMMARY=$(grep -o 'expert: [0-9]* episodes, [0-9]* goals' "$LOGDIR/expert.log" | tail -n 1)
[ -n "$SUMMARY" ] || die "expert exited without its 'expert: N episodes, G goals' line"

kill -INT $REC
wait_exit $REC 30 || die "recorder did not close the bag within 30 s of SIGINT"
REC=""
[ $RC -eq 0 ] || die "recorder exited with code $RC: $(last_error "$LOGDIR/recorder.log")"
[ -f "$OUT/metadata.yaml" ] || die "recorder exited but $OUT/metadata.yaml is missing"
kill -INT $SIM
wait_exit $SIM 30 || die "simulator did not stop within 30 s of SIGINT"
SIM=""
[ $RC -eq 0 ] || die "simulator exited with code $RC: $(last_error "$LOGDIR/simulator.log")"

# ------------------------------------------------------------------ check the bag
CHECK=$("$PY" - "$OUT" "$EPISODES" "${TOPICS[@]}" 2>&1 <<'EOF'
import statistics
import sys

from fuzzy_irl_ros.bagio import BagError, BagReader

out, episodes, wanted = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
try:
    bag = BagReader(out)
    topics = bag.topics()
    missing = [t for t in wanted if t not in topics]
    if missing:
        sys.exit(f"bag {out} lacks topic(s) {', '.join(missing)}")
    for t in ("/soccer/robot_pose", "/soccer/ball_pose", "/soccer/episode"):
        if topics[t][1] == 0:
            sys.exit(f"bag {out} has no {t} messages")
    ids = [m.msg.data for m in bag.read_messages("/soccer/episode")]
    stamps = [m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec
              for m in bag.read_messages("/soccer/robot_pose")]
    if bag.recovered:
        sys.exit(f"bag {out} was not closed cleanly (recovered)")
except BagError as exc:
    sys.exit(f"bag {out} does not open: {exc}")
lost = sorted(set(range(1, episodes + 1)) - set(ids))
if lost:
    sys.exit(f"bag {out} lacks episode(s) {lost} on /soccer/episode (got {ids})")
print(f"bag {out}: {bag.message_count} messages")
for t, (ty, n) in topics.items():
    print(f"  {t:24s} {ty:32s} {n}")
diffs = [b - a for a, b in zip(stamps, stamps[1:])]
if diffs:
    print(f"  episodes {ids}; robot_pose stamp step median {statistics.median(diffs) / 1e6:.1f} ms")
EOF
) || die "$(echo "$CHECK" | tail -n 1)"
echo "$CHECK"
echo "$ME: done: $SUMMARY; bag $OUT ($(du -sh "$OUT" | cut -f1))"
