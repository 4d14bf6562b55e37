#!/usr/bin/env bash
# Starts `interp ui` in a real GLFW window on a virtual X display (Debian's xvfb), lets it run
# for a number of frames (replaying a script if given), and writes a screenshot of the window's
# framebuffer: proof that the window mode works on a machine without a monitor.
#   usage: scripts/ui-window-check.sh MODEL CACHE CANDIDATES OUT.png [WIDTHxHEIGHT] [SCRIPT.json] [UI OPTIONS...]
#   with no arguments: the demo's files (bash scripts/demo.sh makes them) -> demo/ui-window.png
#   UI OPTIONS go to interp ui as they are (--evidence E.json --policy DIR: the Evidence and Step view tabs).
# INTERP names the binary (default build/interp). Exit status 3 when xvfb-run is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
model=${1:-models/minivla}
cache=${2:-demo/projection.safetensors}
candidates=${3:-demo/candidates.json}
out=${4:-demo/ui-window.png}
size=${5:-1280x800}
script=${6:-}
shift $(( $# < 6 ? $# : 6 ))
interp=${INTERP:-build/interp}
command -v xvfb-run >/dev/null || { echo "ui-window-check: xvfb-run is not installed (apt-get install xvfb)" >&2; exit 3; }
width=${size%x*}
height=${size#*x}
args=(ui --model "$model" --cache "$cache" --candidates "$candidates" --screenshot "$out" --size "$size" --frames 30)
[ -n "$script" ] && args+=(--script "$script")
args+=("$@")
# A screen larger than the window, 24-bit colour; -a picks a free display number.
xvfb-run -a -s "-screen 0 $((width + 64))x$((height + 64))x24" "$interp" "${args[@]}"
test -s "$out"
echo "ui-window-check: wrote $out"
