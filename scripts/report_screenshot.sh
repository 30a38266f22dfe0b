#!/usr/bin/env bash
# A workspace's report.html rendered by headless Chromium into a PNG (Debian's chromium; no
# network: the page needs none). Usage: scripts/report_screenshot.sh WS OUT.png [HEIGHT]
set -euo pipefail
ws=$(realpath "$1"); out=$2; height=${3:-4400}
command -v chromium > /dev/null || { echo "report_screenshot: needs Debian's chromium (apt-get install chromium)" >&2; exit 2; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
  --disable-component-update --disable-sync --user-data-dir="$profile" --hide-scrollbars \
  --window-size=1300,"$height" --screenshot="$(realpath -m "$out")" "file://$ws/report.html" 2> /dev/null
echo "report_screenshot: $out"
