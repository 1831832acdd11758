#!/usr/bin/env bash
# Digests of seeded episodes, for checking that a change is behaviour-preserving: run it before
# and after, and compare the two lists (`diff`). Each line is an episode (task, agent, seed) or
# an output (the wbc benchmark's per-episode metrics without the solve timings, the
# demonstration files of a noise-injected and a DAgger collection) and the first 16 hex digits
# of its SHA-256.
#
#   scripts/behaviour_digests.sh [M4D_BINARY] [SCRATCH_FOLDER] > digests.txt
set -euo pipefail
bin=${1:-target/release/m4d}
out=${2:-$(mktemp -d)}
python=${PYTHON:-python3}
rm -rf "$out" && mkdir -p "$out"
digest() { sha256sum "$1" | cut -c1-16; }
rollout() { # task (- for a bare scene), agent, seed, extra flags
  local task=$1 agent=$2 seed=$3 d="$out/${1}_${2}_${3}"
  local flags=(--agent "$agent" --seed "$seed" --out "$d")
  [ "$task" = - ] || flags+=(--task "$task")
  "$bin" rollout "${flags[@]}" ${4:-} >/dev/null 2>&1 || { echo "$task $agent $seed FAILED"; return; }
  echo "$task $agent $seed $(digest "$d/episode.json")"
}
# every registered task, as `m4d info` lists them
tasks=$("$bin" info --json | "$python" -c 'import json, sys; print(" ".join(t["name"] for t in json.load(sys.stdin)["tasks"]))')
for task in $tasks; do
  for agent in expert planner; do for seed in 0 7; do rollout $task $agent $seed; done; done
done
rollout - random 3; rollout - zero 0; rollout - random 5 "--scene kitchen"
rollout reach-easy m4diffuser 100000 "--steps 120"
rollout pick-place-easy m4diffuser 100001 "--steps 120"
for agent in dp-multi-remqp dp-multi dp-single; do rollout pick-place-easy $agent 100000 "--steps 60"; done
"$bin" wbc-bench --seeds 1 --out "$out/wbc" >/dev/null 2>&1 || echo "wbc-bench FAILED"
echo "wbc-bench seed 0 $("$python" -c '
import json, sys
episodes = json.load(open(sys.argv[1]))["episodes"]
for e in episodes:
    for timing in ("solve_us_mean", "solve_us_max"):
        e["metrics"].pop(timing)
print(json.dumps(episodes, sort_keys=True))' "$out/wbc/results.json" | sha256sum | cut -c1-16)"
"$bin" collect --task pick-place-easy --episodes 2 --goal-noise 0.03 --keep-failures --out "$out/noise" >/dev/null 2>&1 || echo "noise collection FAILED"
"$bin" collect --task reach-easy --episodes 1 --seed 4 --driver m4diffuser --size 32 --out "$out/dagger" >/dev/null 2>&1 || echo "DAgger collection FAILED"
for file in "$out"/noise/*.safetensors "$out"/dagger/*.safetensors; do
  echo "collect ${file#"$out"/} $(digest "$file")"
done
