#!/usr/bin/env bash
# Re-measure every table in README.md. Outputs (tables, CSV, JSON, plots) land in runs/<name>/,
# the printed tables in runs/<name>.log. Takes about 1.5 hours on 2 cores; pass names to run a subset:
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
}
want() { [ $# -eq 0 ] || [[ " $* " == *" $NAME "* ]]; }
ALL=("$@")
for NAME in maze maze-fuzzy-features mountain-car mountain-car-fuzzy-features soccer-table4 soccer-fuzzy-features soccer-table5 soccer-table5-paper100; do
  want "${ALL[@]}" || continue
  case $NAME in
    maze) run maze experiment maze --seeds "$SEEDS" --readings paper,ours,extended \
            --methods projection,ensemble,dissimilarity,fuzzy,maxent ;;
    maze-fuzzy-features) run maze-fuzzy-features experiment maze --seeds "$SEEDS" --readings ours,extended \
            --methods projection,ensemble,dissimilarity --features fuzzy ;;
    mountain-car) run mountain-car experiment mountain-car --seeds "$SEEDS" --readings paper,ours ;;
    mountain-car-fuzzy-features) run mountain-car-fuzzy-features experiment mountain-car --seeds "$SEEDS" \
            --readings paper,ours --methods projection --features fuzzy ;;
    soccer-table4) run soccer-table4 experiment soccer --seeds "$SEEDS" --readings paper,ours ;;
    soccer-fuzzy-features) run soccer-fuzzy-features experiment soccer --seeds "$SEEDS" --readings paper,ours \
            --methods projection --features fuzzy ;;
    soccer-table5) run soccer-table5 experiment soccer --seeds "${TABLE5_SEEDS:-20}" --readings paper,ours \
            --rounds 100,200,300,400,500 ;;
    soccer-table5-paper100) run soccer-table5-paper100 experiment soccer --seeds "$SEEDS" --readings paper \
            --rounds 100,200,300,400,500 ;;
  esac
done
