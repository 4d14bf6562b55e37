#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (scripts/setup.sh), builds interp and runs the whole test
# suite through CTest: the doctest cases one by one, and short libFuzzer runs of the loaders.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build
ctest --test-dir build --output-on-failure -j "$(nproc)"
