#!/usr/bin/env bash
# check-layers.py must fail on a copy of the tree with a planted fault: a folder including a library
# it does not link, and a library linked but never included.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
copy() { (cd "$root" && tar cf - src/*/CMakeLists.txt src/*/*.h src/*/*.cpp embeddings interp reports ui) | (cd "$tmp" && tar xf -); }
copy
/usr/bin/python3 "$root/tests/check-layers.py" "$tmp" >/dev/null
printf '#include "reports/figures.h"\n' >> "$tmp/ui/state.cpp"
if out=$(/usr/bin/python3 "$root/tests/check-layers.py" "$tmp"); then echo "an include of a library ui does not link passed" >&2; exit 1; fi
grep -q '^ui/state.cpp:[0-9]*: includes "reports/figures.h", but interp_ui does not link interp_reports' <<<"$out"
rm -rf "$tmp"/* && copy
printf 'target_link_libraries(interp_vla PUBLIC interp_dist)\n' >> "$tmp/src/vla/CMakeLists.txt"
if out=$(/usr/bin/python3 "$root/tests/check-layers.py" "$tmp"); then echo "a library linked but never included passed" >&2; exit 1; fi
grep -q 'interp_vla links interp_dist, but no file of src/vla/ includes a header of src/dist/' <<<"$out"
echo "check-layers: both planted faults found"
