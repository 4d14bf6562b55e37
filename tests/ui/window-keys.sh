#!/usr/bin/env bash
# Drives `interp ui` in a real GLFW window on a virtual X display (Debian's xvfb) with xdotool: a
# key goes down and up again between two frames, as a quick hand does it. A script selects a row;
# then xdotool keeps it (K), exports (Ctrl+E) and quits (Ctrl+Q, which quits at once with the
# export up to date). The window must quit by itself; the caller checks the session and the set.
# Each chain is sent while the workbench is stopped (SIGSTOP), so that all of it waits in the X
# connection and GLFW reads it in one poll: every time, not only when the timing happens to fall
# that way (ImGui's per-frame key state alone lost the keys, and the window never quit).
#   usage: tests/ui/window-keys.sh INTERP MODEL CACHE CANDIDATES SESSION SET SCRIPT.json
# Exit status 3 when xvfb-run or xdotool is missing, 4 when the window did not quit within 30 s.
set -euo pipefail
command -v xvfb-run >/dev/null || { echo "window-keys: xvfb-run is not installed (apt-get install xvfb)" >&2; exit 3; }
command -v xdotool >/dev/null || { echo "window-keys: xdotool is not installed (apt-get install xdotool)" >&2; exit 3; }

# Runs inside the virtual display (xvfb-run is a /bin/sh script: it would not pass on an exported
# bash function, so the script calls itself).
inside() {
    local interp=$1 model=$2 cache=$3 candidates=$4 session=$5 set=$6 script=$7
    "$interp" ui --model "$model" --cache "$cache" --candidates "$candidates" --session "$session" --out "$set" \
        --script "$script" --size 900x600 &
    local pid=$! wid=""
    for _ in $(seq 200); do  # the window, once it is mapped (10 s at most)
        wid=$(xdotool search --onlyvisible --name '^interp ui$' 2>/dev/null | head -n 1) && [ -n "$wid" ] && break
        kill -0 "$pid" 2>/dev/null || { wait "$pid"; exit; }
        sleep 0.05
    done
    [ -n "$wid" ] || { echo "window-keys: no window titled 'interp ui' appeared" >&2; kill "$pid"; exit 1; }
    xdotool windowfocus "$wid"
    sleep 1  # the script's frames (the select) have run
    chain() {
        kill -STOP "$pid"
        xdotool "$@"
        sleep 0.2  # the server has sent the events on
        kill -CONT "$pid"
        sleep 0.5
    }
    chain keydown k keyup k
    chain keydown ctrl keydown e keyup e keyup ctrl
    chain keydown ctrl keydown q keyup q keyup ctrl
    wait "$pid"
}
if [ "${1:-}" = --inside ]; then
    shift
    inside "$@"
    exit
fi

status=0
timeout 30 xvfb-run -a -s "-screen 0 964x664x24" bash "$0" --inside "$@" || status=$?
[ "$status" -eq 124 ] && { echo "window-keys: the window did not quit within 30 s (Ctrl+Q lost?)" >&2; exit 4; }
exit "$status"
