#!/usr/bin/env bash
# Issue #25 item 8: CTRL-STEER's tables on every suite of models/minivla, with the main job's motion
# set (demo/motion-set.json), the RL rows at the budget that learned (30 PPO iterations of 16
# episodes per controller, one controller per task and concept as the paper trains), intervals
# and paired differences (every eval summary carries them), and beside the paper's PID:
#   - 10 random control sets of the set's size and layers for the height effect, under the paper's
#     PID and under PID tuned on training seeds (`tune-pid`, seeds 1000-1003);
#   - the speed concept steered by its own tuned PID.
# Every step is resumable: the paper table continues from OUT/paper/parts and OUT/paper/rl, and a
# step whose file exists is skipped, so an interrupted run is started again with the same command.
# About 3 hours for the paper tables and 3 more for the rest on 2 cores.
#   bash bench/validation_tables.sh OUT [SUITE ...]      (default: spatial object long goal)
#   INTERP=/path/to/interp bash bench/validation_tables.sh OUT     (a copy, so rebuilding is safe)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: bash bench/validation_tables.sh OUT [SUITE ...]}
shift
SUITES=("$@")
[ ${#SUITES[@]} -eq 0 ] && SUITES=(spatial object long goal)
I=${INTERP:-build/interp}
P=(--policy models/minivla --set demo/motion-set.json --threads 2)
mkdir -p "$OUT"
step() {  # step FILE COMMAND...: runs COMMAND (its output to FILE.txt) unless FILE exists
  local file=$1
  shift
  [ -f "$file" ] && return 0
  echo "== $(date -u +%FT%TZ) $*"
  "$@" > "$file.txt" 2>&1
}

for s in "${SUITES[@]}"; do
  echo "== $(date -u +%FT%TZ) paper table, $s"
  "$I" eval --paper-table "${P[@]}" --suite "$s" --seeds 0-19 --rl-iterations 30 --rl-episodes 16 --out "$OUT/paper" -q \
    > "$OUT/paper-$s.txt" 2>&1
done
for s in "${SUITES[@]}"; do
  for c in height speed; do
    step "$OUT/pid-tuned-$c-$s.json" "$I" tune-pid "${P[@]}" --concept "$c" --suite "$s" --seeds 1000-1003 \
      --out "$OUT/pid-tuned-$c-$s.json"
  done
  step "$OUT/controls-pid-height-$s.json" "$I" eval "${P[@]}" --concept height --controller pid --controls 10 \
    --suite "$s" --seeds 0-19 -q --out "$OUT/controls-pid-height-$s.json"
  step "$OUT/controls-tuned-height-$s.json" "$I" eval "${P[@]}" --concept height \
    --controller "pid:$OUT/pid-tuned-height-$s.json" --controls 10 --suite "$s" --seeds 0-19 -q \
    --out "$OUT/controls-tuned-height-$s.json"
  step "$OUT/tuned-speed-$s.json" "$I" eval "${P[@]}" --concept speed --controller "pid:$OUT/pid-tuned-speed-$s.json" \
    --suite "$s" --seeds 0-19 -q --out "$OUT/tuned-speed-$s.json"
done
echo "== $(date -u +%FT%TZ) done: $OUT/paper/{height,speed}-SUITE.json, $OUT/*.json (each command's output beside it as .txt)"
