#!/usr/bin/env bash
# `make demo`: the shipped m4diffuser policy drives ReM-QP in pick-place-easy on the first three
# evaluation seeds of Table III (fixed before training, not picked after it). Each episode's
# files go to OUT/seed-<N>/ (episode.json with the metrics, video.mp4 with the third-person
# view, frames/, trajectory.png, contact_sheet.png); then the policy's success rate over 50
# seeds, read from the committed row of Table III.
#
#   scripts/demo.sh [M4D_BINARY] [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/m4d}
out=${2:-out/demo}
task=pick-place-easy
successes=0
for seed in 100000 100001 100002; do
  dir="$out/seed-$seed"
  rm -rf "$dir"
  "$bin" rollout --task "$task" --agent m4diffuser --seed "$seed" --render --frames-every 20 --video --out "$dir" >/dev/null
  read -r success collided phase steps < <(python3 -c '
import json, sys
e = json.load(open(sys.argv[1]))
print(str(e["success"]).lower(), str(e["collided"]).lower(), e["final_phase"] or "-", len(e["steps"]))' "$dir/episode.json")
  [ "$success" = true ] && successes=$((successes + 1))
  printf 'seed %s: %s after %s steps (collided: %s, last phase: %s); %s\n' "$seed" \
    "$([ "$success" = true ] && echo success || echo failure)" "$steps" "$collided" "$phase" "$dir/video.mp4"
done
echo "demo: $successes of 3 episodes succeeded"
row=checkpoints/table3/$task.json
if [ -f "$row" ]; then
  python3 -c '
import json, sys
entry = json.load(open(sys.argv[1]))["agents"].get("m4diffuser")
for seed, b in (entry or {}).get("blocks", {}).items():
    n, s, e, c = b["episodes"], b["success_percent"], b["success_stderr"], b["collision_percent"]
    print(f"m4diffuser on {n} seeds from {seed}: success {s:.0f} % (+- {e:.0f}), collisions {c:.0f} % (Table III row, {sys.argv[1]})")' "$row"
fi
