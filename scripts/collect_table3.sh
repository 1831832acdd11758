#!/usr/bin/env bash
# Demonstrations for Table III on the current dynamics: for each of the five tasks, 360 expert
# episodes (seeds 0 to 359) and 240 noise-injected ones (seeds 360 to 599, --goal-noise 0.03),
# 32 px images of the three cameras, under data/table3/<task>/{clean,noise3}. Resumable: run it
# again after an interruption and finished episodes are kept.
#
#   scripts/collect_table3.sh [M4D_BINARY]
set -euo pipefail
bin=${1:-target/release/m4d}
tasks=(reach-easy reach-kitchen pick-place-easy pick-place-kitchen open-door-kitchen)
collect() { # task, kind, first seed, episodes, extra flags
  local out="data/table3/$1/$2"
  local resume=()
  [ -e "$out/index.json" ] && resume=(--resume)
  "$bin" collect --task "$1" --seed "$3" --episodes "$4" --size 32 ${5:-} --out "$out" "${resume[@]}"
}
for task in "${tasks[@]}"; do collect "$task" clean 0 360; done
for task in "${tasks[@]}"; do collect "$task" noise3 360 240 "--goal-noise 0.03"; done
