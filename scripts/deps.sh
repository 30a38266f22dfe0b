#!/usr/bin/env bash
# Install the Debian 12 packages jolimas needs (only the missing ones). Works as root or via sudo.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config libceres-dev libopencv-dev libopenexr-dev
      openexr libeigen3-dev libjansson-dev libinih-dev libcmocka-dev liblapacke-dev libxxhash-dev libpng-dev libdeflate-dev libsqlite3-dev libavformat-dev libavcodec-dev libavutil-dev
      colmap ffmpeg valgrind clang libfuzzer-14-dev
      slurmctld slurmd slurm-client munge)  # the last four: test_slurm brings up a one-node Slurm
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "jolimas: installing Debian packages: ${missing[*]}" >&2
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
