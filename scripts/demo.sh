#!/usr/bin/env bash
# make demo: run the whole pipeline on the bundled sample capture.
set -euo pipefail
build=${1:-build}
cd "$(dirname "$0")/.."
"$build/jolimas" run samples/sample.mp4 -o demo_ws "${@:2}"
