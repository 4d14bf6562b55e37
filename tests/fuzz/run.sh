#!/usr/bin/env bash
# Builds the fuzz target TARGET (default safetensors: TARGET_fuzz.cpp) with clang and runs it for
# SECONDS (default 30) from its seed corpus beside this script (seeds/ for safetensors,
# seeds-TARGET/ for the others) with TARGET.dict. Exit status non-zero if the fuzzer finds a crash,
# a leak or undefined behaviour; the reproducer is left in BUILD_DIR/crash-*.
#   usage: tests/fuzz/run.sh BUILD_DIR [SECONDS [TARGET]]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(mkdir -p "${1:?usage: run.sh BUILD_DIR [SECONDS]}" && cd "$1" && pwd)
seconds=${2:-30}
target=${3:-safetensors}
seeds="$here/seeds"
[ "$target" = safetensors ] || seeds="$here/seeds-$target"
if ! command -v clang++ >/dev/null; then
  echo "fuzz: clang++ not found (scripts/setup.sh installs clang and libclang-rt-14-dev)" >&2
  exit 1
fi
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" --target "${target}_fuzz" >/dev/null
mkdir -p "$build/corpus"
cd "$build"
"./${target}_fuzz" -max_total_time="$seconds" -max_len=4096 -print_final_stats=1 \
  -dict="$here/$target.dict" -artifact_prefix="$build/" corpus "$seeds" 2>&1 | tail -n 12
