#!/usr/bin/env bash
# Builds the safetensors fuzz target with clang and runs it for SECONDS (default 30) from the
# seed corpus beside this script. Exit status non-zero if the fuzzer finds a crash, a leak or
# undefined behaviour; the reproducer is left in BUILD_DIR/crash-*.
#   usage: tests/fuzz/run.sh BUILD_DIR [SECONDS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(mkdir -p "${1:?usage: run.sh BUILD_DIR [SECONDS]}" && cd "$1" && pwd)
seconds=${2:-30}
if ! command -v clang++ >/dev/null; then
  echo "fuzz: clang++ not found (scripts/setup.sh installs clang and libclang-rt-14-dev)" >&2
  exit 1
fi
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" >/dev/null
mkdir -p "$build/corpus"
cd "$build"
./safetensors_fuzz -max_total_time="$seconds" -max_len=4096 -print_final_stats=1 \
  -dict="$here/safetensors.dict" -artifact_prefix="$build/" corpus "$here/seeds" 2>&1 | tail -n 12
