#!/usr/bin/env bash
# Re-measure every table in README.md. Outputs (tables, CSV, JSON, plots) land in runs/<name>/,
# the printed tables in runs/<name>.log, the wall time of each in runs/reproduce-times.tsv (name, seconds,
# when, load average at the end). See README "Results, as measured" for the total; pass names to run a subset:
#   bash scripts/reproduce.sh maze soccer-table4
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
make -s venv
FI=.venv/bin/fuzzy-irl
SEEDS=${SEEDS:-100}
run() {  # run NAME ARGS...: one experiment, log + outputs under runs/NAME
  local name=$1; shift
  mkdir -p runs/"$name"
  echo "== $name: fuzzy-irl $*" | tee runs/"$name".log
  local t0=$SECONDS
  "$FI" "$@" --out runs/"$name" --json runs/"$name"/runs.json --no-progress 2>&1 | tee -a runs/"$name".log
  echo "wall $((SECONDS - t0)) s" | tee -a runs/"$name".log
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
LANE_PIDS=()
lane() {  # lane CMD...: CMD in the background, two at a time, for entries that keep one core busy (one seed each)
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do sleep 0.2; done
  "$@" &
  LANE_PIDS+=($!)
}
lanes_done() {  # wait for every lane; fail if one failed
  local pid failed=0
  for pid in "${LANE_PIDS[@]}"; do wait "$pid" || failed=1; done
  LANE_PIDS=()
  return $failed
}
want() { [ $# -eq 0 ] || [[ " $* " == *" $NAME "* ]]; }
ALL=("$@")
for NAME in maze maze-fuzzy-features maze-absorbing maze-generated maze-maxent-steps mountain-car mountain-car-fuzzy-features mountain-car-decomposition mountain-car-warm-start soccer-table4 soccer-fuzzy-features soccer-decomposition soccer-table5 soccer-table5-paper100 soccer-goal soccer-goal-fuzzy-features soccer-goal-demos soccer-goal-demos-projection; do
  want "${ALL[@]}" || continue
  case $NAME in
    maze) run maze experiment maze --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy,maxent --absorbing-goal off ;;
    maze-fuzzy-features) run maze-fuzzy-features experiment maze --seeds "$SEEDS" --readings ours,extended \
            --methods projection,ensemble,dissimilarity --features fuzzy --absorbing-goal off ;;
    # the absorbing goal (reading extended) beside Table 2, against today's projection (runs/maze, `ours`)
    maze-absorbing) run maze-absorbing experiment maze --seeds "$SEEDS" --readings extended \
            --methods projection,ensemble,dissimilarity,fuzzy,maxent --compare-with runs/maze/runs.json:ours ;;
    maze-generated) run maze-generated experiment maze --generated 20 --seeds "${GENERATED_SEEDS:-5}" \
            --readings ours,extended --methods projection,ensemble,dissimilarity,fuzzy,maxent --compare-with ours ;;
    # MaxEnt's Adam step size; soft value iteration has no random numbers, so one seed is every seed (and each
    # entry runs one MaxEnt run at a time: two entries at once)
    maze-maxent-steps) for LR in 0.1 0.3 1 3 10 30 100; do
            lane run maze-maxent-steps/default-lr$LR experiment maze --seeds 1 --readings ours,extended --methods maxent \
              --maxent-learning-rate $LR
            lane run maze-maxent-steps/generated-lr$LR experiment maze --generated 20 --seeds 1 --readings ours,extended \
              --methods maxent --maxent-learning-rate $LR
          done
          lanes_done ;;
    mountain-car) run mountain-car experiment mountain-car --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy ;;
    mountain-car-fuzzy-features) run mountain-car-fuzzy-features experiment mountain-car --seeds "$SEEDS" \
            --readings paper,ours --methods projection --features fuzzy ;;
    # feature map × Q-learner × update rule (fuzzy = dissimilarity once Φ and the Q-learner are forced); the
    # one-hot/crisp corner is Table 3 itself
    mountain-car-decomposition) run mountain-car-decomposition/features-fuzzy-q-fuzzy experiment mountain-car --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner fuzzy
          run mountain-car-decomposition/features-fuzzy-q-crisp experiment mountain-car --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner crisp
          run mountain-car-decomposition/features-onehot-q-fuzzy experiment mountain-car --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features onehot --q-learner fuzzy ;;
    # why warm starting slows the fuzzy method: each iteration's ω also learned from zero (docs/method.md)
    mountain-car-warm-start) run mountain-car-warm-start experiment mountain-car --seeds "${PROBE_SEEDS:-20}" \
            --readings ours --methods projection,fuzzy --probe-fresh ;;
    # Tables 4 and 5 and the decomposition count iterations (and report outcomes from the demonstration starts);
    # the held-out evaluation (~15 s a run) belongs to the goal task below
    soccer-table4) run soccer-table4 experiment soccer --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy --eval-starts 0 ;;
    soccer-decomposition) run soccer-decomposition/features-fuzzy-q-fuzzy experiment soccer --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner fuzzy --eval-starts 0
          run soccer-decomposition/features-fuzzy-q-crisp experiment soccer --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features fuzzy --q-learner crisp --eval-starts 0
          run soccer-decomposition/features-onehot-q-fuzzy experiment soccer --seeds "${DECOMPOSITION_SEEDS:-20}" \
              --readings paper,ours --methods projection,ensemble,dissimilarity --features onehot --q-learner fuzzy --eval-starts 0 ;;
    soccer-fuzzy-features) run soccer-fuzzy-features experiment soccer --seeds "$SEEDS" --readings paper,ours \
            --methods projection --features fuzzy --eval-starts 0 ;;
    # (the literal reading's first 20 seeds would be those of soccer-table5-paper100, bit for bit: not run twice)
    soccer-table5) run soccer-table5 experiment soccer --seeds "${TABLE5_SEEDS:-20}" --readings ours \
            --rounds 100,200,300,400,500 --eval-starts 0 ;;
    soccer-table5-paper100) run soccer-table5-paper100 experiment soccer --seeds "$SEEDS" --readings paper \
            --rounds 100,200,300,400,500 --eval-starts 0 ;;
    # the goal-aware task (issue 9): the paper has no such table, so fewer seeds (the defaults are the README's)
    soccer-goal) run soccer-goal experiment soccer --state goal --match score --seeds "${GOAL_SEEDS:-10}" \
            --readings paper,ours --methods projection,fuzzy,cloning ;;
    soccer-goal-fuzzy-features) run soccer-goal-fuzzy-features experiment soccer --state goal --match score \
            --seeds "${GOAL_FEATURES_SEEDS:-5}" --readings ours --methods projection,ensemble,dissimilarity --features fuzzy ;;
    soccer-goal-demos) run soccer-goal-demos experiment soccer --state goal --match score --demos 1,3,10,30 \
            --seeds "${DEMOS_SEEDS:-5}" --readings ours --methods "${DEMOS_METHODS:-fuzzy,cloning}" ;;
    soccer-goal-demos-projection) run soccer-goal-demos-projection experiment soccer --state goal --match score \
            --demos 1,3,10,30 --seeds "${DEMOS_SEEDS:-5}" --readings ours --methods projection ;;
  esac
done
echo "reproduce.sh: done in $SECONDS s"
