#!/usr/bin/env bash
# Builds the fuzz targets (CMakeLists.txt beside this script) with clang into BUILD_DIR and runs
# each named TARGET (default: all of them) for SECONDS (default 30) from its seed corpus
# seeds/TARGET/, with TARGET.dict when there is one. Every input runs under a 10 s limit: one that
# takes longer is a hang, and fails the run as a crash does. Exit status 1 if the fuzzer finds a crash, an
# exception other than interp::Error, a leak, undefined behaviour or a hang (the reproducer is left
# in BUILD_DIR/crash-* or timeout-*); 77 (CTest's "skipped") when clang++ is not installed.
#   usage: tests/fuzz/run.sh [--no-build] BUILD_DIR [SECONDS [TARGET...]]
#   --no-build: the targets are built already (CTest builds them once, in its fuzz.build entry)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build_first=1
if [ "${1:-}" = --no-build ]; then build_first=0; shift; fi
build=$(mkdir -p "${1:?usage: run.sh [--no-build] BUILD_DIR [SECONDS [TARGET...]]}" && cd "$1" && pwd)
seconds=${2:-30}
shift $(($# < 2 ? $# : 2))
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=($(sed -n 's/^add_fuzz_target(\(.*\))$/\1/p' "$here/CMakeLists.txt"))
fi
if ! command -v clang++ >/dev/null; then
  echo "fuzz: skipped: clang++ not found (scripts/setup.sh installs clang and libclang-rt-14-dev)" >&2
  exit 77
fi
if [ $build_first = 1 ]; then
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" >/dev/null
  cmake --build "$build" >/dev/null
fi
[ "$seconds" -gt 0 ] || exit 0
cd "$build"
export LSAN_OPTIONS="suppressions=$here/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
for target in "${targets[@]}"; do
  mkdir -p "corpus/$target"
  dict=()
  [ -f "$here/$target.dict" ] && dict=(-dict="$here/$target.dict")
  # Inputs as long as the longest seed (a real eval file's traces), and at least 8 KiB.
  max_len=$(find "$here/seeds/$target" -type f -printf '%s\n' | sort -n | tail -1)
  max_len=$(( ${max_len:-0} > 8192 ? max_len : 8192 ))
  echo "== $target, $seconds s"
  # libFuzzer exits 77 on a crash by default: CTest would read that as skipped.
  if ! "./${target}_fuzz" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 -error_exitcode=1 -timeout_exitcode=1 \
      -print_final_stats=1 "${dict[@]}" -artifact_prefix="$build/" "corpus/$target" "$here/seeds/$target" \
      >"$target.log" 2>&1; then
    tail -n 60 "$target.log"
    echo "fuzz: $target failed (log: $build/$target.log)" >&2
    exit 1
  fi
  tail -n 12 "$target.log"
done
