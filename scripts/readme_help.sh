#!/usr/bin/env bash
# Prints the README's command reference from the binary's own help texts:
#   bash scripts/readme_help.sh build/jolimas
# tests/test_cli.c checks that README.md holds exactly this (so the two cannot drift apart).
set -euo pipefail
bin=${1:-build/jolimas}
for c in "" run predict detect eval info export batch dataset; do
  echo '```'
  echo "\$ jolimas help${c:+ $c}"
  "$bin" help $c
  echo '```'
  echo
done
