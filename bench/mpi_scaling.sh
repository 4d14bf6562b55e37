#!/usr/bin/env bash
# Scale-out on this machine: one rank with 2 threads against 2 ranks with 1 thread each (mpirun),
# for `interp project` on a 7B-shaped model and `interp eval` on models/minivla. Each pair's
# outputs are compared byte for byte; times are medians of REPEATS runs, interleaved so that both
# see the same load. The floor beside them is perfect scaling: the same time (2 cores either way),
# so the ratio 2x1 / 1x2 is 1 at best.
# Then the cost model's inputs, measured here: seconds per 7B layer projected (from the run above);
# seconds per control step of a 7B-shaped policy (the embedded policy's step, a 25-position prompt
# and 4 words, priced at bench/engine's measured prefill and decode rates on 7B-shaped models of 2
# and 4 layers, extrapolated to 32 layers by the per-layer difference); the ranks' start-up.
# bench/scale_model turns them into wall times on 1, 8 and 64 nodes.
#   bash bench/mpi_scaling.sh [BUILD_DIR] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
REPEATS=${2:-3}
I=$BUILD/interp
MPIRUN="mpirun -n 2 --oversubscribe"
[ "$(id -u)" -eq 0 ] && MPIRUN="$MPIRUN --allow-run-as-root"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for layers in 2 4; do
  if [ ! -d "$BUILD/bench-models/openvla-7b-$layers" ]; then
    echo "writing $BUILD/bench-models/openvla-7b-$layers (interp synth --preset openvla-7b --layers $layers)" >&2
    "$I" synth "$BUILD/bench-models/openvla-7b-$layers" --preset openvla-7b --layers "$layers" -q
  fi
done
SET=$WORK/set.json
"$I" project models/minivla --out "$WORK/minivla.cache" -q
"$I" match --cache "$WORK/minivla.cache" --model models/minivla --concept motion --keep-purity 0.2 --keep-cosine 0.5 \
  --out "$WORK/candidates.json" > /dev/null
"$I" filter "$WORK/candidates.json" --auto --keep 10 --out "$SET" > /dev/null

seconds() { local t0; t0=$(date +%s.%N); "$@" > /dev/null 2>&1; awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN {printf "%.2f", b - a}'; }
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }

measure() {  # key, label, one-process output, mpirun output, the command's arguments (without --threads/--out)
  local key=$1 label=$2 out1=$3 out2=$4; shift 4
  local one=() two=()
  for _ in $(seq "$REPEATS"); do
    rm -rf "$out1" "$out2"
    one+=("$(seconds "$I" "$@" --threads 2 --out "$out1")")
    two+=("$(seconds $MPIRUN "$I" "$@" --threads 1 --out "$out2")")
  done
  local same=no m1 m2
  cmp -s "$out1" "$out2" && same=yes
  m1=$(median "${one[@]}"); m2=$(median "${two[@]}")
  printf '%-36s %8s %8s %7.3f %10s   (runs %s | %s)\n' "$label" "$m1" "$m2" "$(awk -v a="$m1" -v b="$m2" 'BEGIN {print b / a}')" \
    "$same" "${one[*]}" "${two[*]}"
  printf -v "$key" '%s' "$m1"
}

printf '%-36s %8s %8s %7s %10s\n' "job" "1x2 s" "2x1 s" "ratio" "identical"
measure project_s "project openvla-7b-4 (4 layers)" "$WORK/p1.cache" "$WORK/p2.cache" project "$BUILD/bench-models/openvla-7b-4" -q
measure eval_s "eval goal static:10, 100 episodes" "$WORK/e1.json" "$WORK/e2.json" eval --policy models/minivla --set "$SET" \
  --concept height --controller static:10 --suite goal --seeds 0-9 -q
startups=()
for _ in $(seq "$REPEATS"); do startups+=("$(seconds $MPIRUN "$I" --version)"); done
startup=$(median "${startups[@]}")
echo "mpirun -n 2 start and exit (interp --version): ${startup} s"

echo
"$BUILD/bench/engine" "$BUILD/bench-models/openvla-7b-2" "$BUILD/bench-models/openvla-7b-4" | tee "$WORK/engine.txt"
# per model: decode t/s (column 5) and prefill t/s (column 7); a step = 25 prefill positions + 4 words
step=$(awk '/^openvla-7b-2 / {d2 = $5; p2 = $7} /^openvla-7b-4 / {d4 = $5; p4 = $7}
  END {
    s2 = 25 / p2 + 4 / d2; s4 = 25 / p4 + 4 / d4; per_layer = (s4 - s2) / 2
    printf "%.3f", s2 + 30 * per_layer
  }' "$WORK/engine.txt")
layer=$(awk -v t="$project_s" 'BEGIN {printf "%.2f", t / 4}')
echo "7B-shaped policy step, extrapolated to 32 layers: ${step} s; 7B layer projected: ${layer} s"
echo
echo "cost model ($BUILD/bench/scale_model --layer-s $layer --step-s $step --startup-s $startup):"
"$BUILD/bench/scale_model" --layer-s "$layer" --step-s "$step" --startup-s "$startup"
