#!/usr/bin/env bash
# Takes a screenshot of an HTML page with headless Chromium (Debian's chromium package), the way
# the report tests look at reports: offline, in a fresh profile, without background networking.
#   usage: scripts/screenshot.sh PAGE.html OUT.png [WIDTHxHEIGHT]
set -euo pipefail
page=$(realpath "${1:?usage: screenshot.sh PAGE.html OUT.png [WIDTHxHEIGHT]}")
out=$(realpath -m "${2:?usage: screenshot.sh PAGE.html OUT.png [WIDTHxHEIGHT]}")
size=${3:-1280x2400}
command -v chromium >/dev/null || { echo "screenshot: chromium is not installed (scripts/setup.sh installs it)" >&2; exit 3; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
chromium --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking \
  --disable-component-update --disable-sync --disable-quic --user-data-dir="$profile" \
  --hide-scrollbars --window-size="${size/x/,}" --screenshot="$out" "file://$page" >/dev/null 2>&1
test -s "$out"
