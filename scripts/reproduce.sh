#!/usr/bin/env bash
# Re-measure every table in README.md. Outputs (tables, CSV, JSON, plots) land in runs/<name>/,
# the printed tables in runs/<name>.log, the wall time of each in runs/reproduce-times.tsv (name, seconds,
# when, load average at the end; a run of every entry also records its own total as "(all entries, wall)"). See README "Results, as measured" for the total; pass names to run a subset:
#   bash scripts/reproduce.sh maze soccer-table4
# The entries run in LANES lanes (default 2, one per core), each with one worker (--jobs 1), the largest first:
# an entry's start-up, demonstrations, tables and plots then overlap the other lane's runs instead of leaving a
# core idle, and no two runs share a core (the per-run wall times stay those of one core). An entry's time in
# reproduce-times.tsv is therefore one core's.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
make -s venv
FI=.venv/bin/fuzzy-irl
SEEDS=${SEEDS:-100}
LANES=${LANES:-2}
# an entry that reads another's runs.json starts after that one ends
declare -A AFTER=([maze-absorbing]=maze [soccer-table5-paper100]=soccer-table4 [soccer-table5]=soccer-table4)
declare -A ENTRY_PID=()
run() {  # run NAME ARGS...: one experiment with one worker, its printed tables in runs/NAME.log, outputs under runs/NAME
  local name=$1; shift
  local first=${AFTER[$name]:-}
  if [ -n "$first" ] && [ -n "${ENTRY_PID[$first]:-}" ]; then
    while kill -0 "${ENTRY_PID[$first]}" 2>/dev/null; do sleep 0.5; done
  fi
  mkdir -p runs/"$name"
  echo "== $name: fuzzy-irl $*" > runs/"$name".log
  local t0=$SECONDS
  if ! "$FI" "$@" --jobs 1 --out runs/"$name" --json runs/"$name"/runs.json --no-progress >> runs/"$name".log 2>&1; then
    echo "!! $name failed (runs/$name.log):"; tail -5 runs/"$name".log; return 1
  fi
  echo "wall $((SECONDS - t0)) s" >> runs/"$name".log
  echo "$name: $((SECONDS - t0)) s"
  record_time "$name" $((SECONDS - t0))
}
record_time() {  # record_time NAME SECONDS: one line per entry in runs/reproduce-times.tsv (the latest wins)
  local file=runs/reproduce-times.tsv
  ( flock 9  # entries in lanes finish at the same time
    { grep -v -P "^\Q$1\E\t" "$file" 2>/dev/null || true
      printf '%s\t%s\t%s\t%s\n' "$1" "$2" "$(date -u +%Y-%m-%dT%H:%MZ)" "$(cut -d' ' -f1 /proc/loadavg)"
    } | sort > "$file.new" && mv "$file.new" "$file"
  ) 9> runs/.reproduce-times.lock
}
LANE_STATUS=$(mktemp -d)  # one file per finished entry: its exit status (a lane's pid may be reaped by `jobs`)
trap 'rm -rf "$LANE_STATUS"' EXIT
lane() {  # lane run NAME ARGS...: that run in the background once fewer than LANES lanes are busy
  local name=$2
  while [ "$(jobs -rp | wc -l)" -ge "$LANES" ]; do sleep 0.2; done
  { if "$@"; then s=0; else s=$?; fi; echo "$s" > "$LANE_STATUS/${name//\//_}"; } &
  ENTRY_PID[$name]=$!
}
lanes_done() {  # wait for every lane; fail if one failed
  wait
  local f failed=0
  for f in "$LANE_STATUS"/*; do
    [ -e "$f" ] || continue
    [ "$(cat "$f")" = 0 ] || { echo "!! ${f##*/} exited $(cat "$f")"; failed=1; }
  done
  return $failed
}
want() { [ $# -eq 0 ] || [[ " $* " == *" $NAME "* ]]; }
ALL=("$@")
for NAME in soccer-table4 mountain-car maze soccer-table5-paper100 soccer-goal soccer-goal-demos-projection soccer-goal-demos soccer-kick soccer-kick-projection maze-generated mountain-car-fuzzy-features maze-fuzzy-features soccer-table5 soccer-goal-fuzzy-features soccer-decomposition mountain-car-decomposition soccer-fuzzy-features maze-absorbing mountain-car-warm-start maze-maxent-steps; do  # the largest first
  want "${ALL[@]}" || continue
  case $NAME in
    maze) lane run maze experiment maze --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy,maxent --absorbing-goal off ;;
    maze-fuzzy-features) lane run maze-fuzzy-features experiment maze --seeds "$SEEDS" --readings ours,extended \
            --methods projection,ensemble,dissimilarity --features fuzzy --absorbing-goal off ;;
    # the absorbing goal (reading extended) beside Table 2, against today's projection (runs/maze, `ours`)
    maze-absorbing) lane run maze-absorbing experiment maze --seeds "$SEEDS" --readings extended \
            --methods projection,ensemble,dissimilarity,fuzzy,maxent --compare-with runs/maze/runs.json:ours ;;
    maze-generated) lane run maze-generated experiment maze --generated 20 --seeds "${GENERATED_SEEDS:-5}" \
            --readings ours,extended --methods projection,ensemble,dissimilarity,fuzzy,maxent --compare-with ours ;;
    # MaxEnt's Adam step size; soft value iteration has no random numbers, so one seed is every seed
    maze-maxent-steps) lane run maze-maxent-steps/generated experiment maze --generated 20 --seeds 1 --readings ours,extended \
              --methods maxent --maxent-learning-rate 0.1,0.3,1,3,10,30,100
          lane run maze-maxent-steps/default experiment maze --seeds 1 --readings ours,extended --methods maxent \
              --maxent-learning-rate 0.1,0.3,1,3,10,30,100 ;;
    mountain-car) lane run mountain-car experiment mountain-car --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy ;;
    mountain-car-fuzzy-features) lane run mountain-car-fuzzy-features experiment mountain-car --seeds "$SEEDS" \
            --readings paper,ours --methods projection --features fuzzy ;;
    # feature map × Q-learner × update rule (fuzzy = dissimilarity once Φ and the Q-learner are forced); the
    # one-hot/crisp corner is Table 3 itself
    mountain-car-decomposition) lane run mountain-car-decomposition/features-fuzzy-q-fuzzy experiment mountain-car --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner fuzzy
          lane run mountain-car-decomposition/features-fuzzy-q-crisp experiment mountain-car --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner crisp
          lane run mountain-car-decomposition/features-onehot-q-fuzzy experiment mountain-car --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features onehot --q-learner fuzzy ;;
    # why warm starting slows the fuzzy method: each iteration's ω also learned from zero (docs/method.md)
    mountain-car-warm-start) lane run mountain-car-warm-start experiment mountain-car --seeds "${PROBE_SEEDS:-20}" \
            --readings ours --methods projection,fuzzy --probe-fresh ;;
    # Tables 4 and 5 and the decomposition count iterations (and report outcomes from the demonstration starts);
    # the held-out evaluation (~15 s a run) belongs to the goal task below
    soccer-table4) lane run soccer-table4 experiment soccer --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy --eval-starts 0 ;;
    soccer-decomposition) lane run soccer-decomposition/features-fuzzy-q-fuzzy experiment soccer --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner fuzzy --eval-starts 0
          lane run soccer-decomposition/features-fuzzy-q-crisp experiment soccer --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner crisp --eval-starts 0
          lane run soccer-decomposition/features-onehot-q-fuzzy experiment soccer --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features onehot --q-learner fuzzy --eval-starts 0 ;;
    soccer-fuzzy-features) lane run soccer-fuzzy-features experiment soccer --seeds "$SEEDS" --readings paper,ours \
            --methods projection --features fuzzy --eval-starts 0 ;;
    # Table 5's 100-rounds column is Table 4's dissimilarity and fuzzy runs: taken from its runs.json (--reuse), not
    # run twice; and the literal reading's first 20 seeds would be those of soccer-table5-paper100, bit for bit
    soccer-table5) lane run soccer-table5 experiment soccer --seeds "${TABLE5_SEEDS:-20}" --readings ours \
            --rounds 100,200,300,400,500 --eval-starts 0 --reuse runs/soccer-table4/runs.json ;;
    soccer-table5-paper100) lane run soccer-table5-paper100 experiment soccer --seeds "$SEEDS" --readings paper \
            --rounds 100,200,300,400,500 --eval-starts 0 --reuse runs/soccer-table4/runs.json ;;
    # the goal-aware task (issue 9): the paper has no such table, so fewer seeds (the defaults are the README's)
    soccer-goal) lane run soccer-goal experiment soccer --state goal --match score --seeds "${GOAL_SEEDS:-10}" \
            --readings paper,ours --methods projection,fuzzy,cloning ;;
    soccer-goal-fuzzy-features) lane run soccer-goal-fuzzy-features experiment soccer --state goal --match score \
            --seeds "${GOAL_FEATURES_SEEDS:-5}" --readings ours --methods projection,ensemble,dissimilarity --features fuzzy ;;
    soccer-goal-demos) lane run soccer-goal-demos experiment soccer --state goal --match score --demos 1,3,10,30 \
            --seeds "${DEMOS_SEEDS:-5}" --readings ours --methods "${DEMOS_METHODS:-fuzzy,cloning}" ;;
    soccer-goal-demos-projection) lane run soccer-goal-demos-projection experiment soccer --state goal --match score \
            --demos 1,3,10,30 --seeds "${DEMOS_SEEDS:-5}" --readings ours --methods projection ;;
    # the whole kick on the test set, its settings chosen on the validation set (docs/method.md, "The whole kick")
    soccer-kick) lane run soccer-kick experiment soccer --state kick --match score --demos 10 \
            --seeds "${KICK_SEEDS:-10}" --readings ours --methods fuzzy,knn,cloning --eval-set test ;;
    # projection on the same whole kick with the fuzzy feature map and Q-learner (= fuzzy's), fewer seeds for compute
    soccer-kick-projection) lane run soccer-kick-projection experiment soccer --state kick --match score --demos 10 \
            --seeds "${KICK_PROJECTION_SEEDS:-5}" --readings ours --methods projection --features fuzzy --eval-set test ;;
  esac
done
lanes_done
echo "reproduce.sh: done in $SECONDS s"
if [ ${#ALL[@]} -eq 0 ]; then record_time "(all entries, wall)" "$SECONDS"; fi  # the whole script's time, beside its entries
